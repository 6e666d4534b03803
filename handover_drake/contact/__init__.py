"""Contact control u1 (paper Appendix B): grasp algebra and projected inverse dynamics, whose
eq. (27) chooses the internal squeeze that holds the box by friction.

Exports ``grasp`` (the algebra), ``ProjectedInverseDynamicsController``, its settings
(``ContactControllerConfig``, in ``config.py``), the branch's wiring (``make_contact_branch``,
``add_contact_branch``, in ``builder.py``), the grasp's joint angles (``grasp_configuration``, in
``grasp_ik.py``) and the hold test bench (``build_contact_simulation``, in ``hold_bench.py``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ContactControllerConfig": "config",
    "ProjectedInverseDynamicsController": "projected_inverse_dynamics_controller",
    "MinimumJerkPoseTrajectory": "min_jerk_pose_trajectory",
    "ForcePulse": "spatial_force_pulses",
    "SpatialForcePulses": "spatial_force_pulses",
    "make_contact_branch": "builder",
    "add_contact_branch": "builder",
    "grasp_configuration": "grasp_ik",
    "ContactSimulation": "hold_bench",
    "build_contact_simulation": "hold_bench",
})
