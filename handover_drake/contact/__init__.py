"""Contact control u1 (paper Appendix B): grasp algebra and projected inverse dynamics, whose
eq. (27) chooses the internal squeeze that holds the box by friction.

Exports ``grasp`` (the algebra), ``ProjectedInverseDynamicsController``, ``ContactControllerConfig``,
the branch (``make_contact_branch``, ``add_contact_branch``) and the hold test bench
(``build_contact_simulation``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ContactControllerConfig": "projected_inverse_dynamics_controller",
    "ProjectedInverseDynamicsController": "projected_inverse_dynamics_controller",
    "MinimumJerkPoseTrajectory": "min_jerk_pose_trajectory",
    "ForcePulse": "spatial_force_pulses",
    "SpatialForcePulses": "spatial_force_pulses",
    "make_contact_branch": "builder",
    "add_contact_branch": "builder",
    "build_contact_simulation": "builder",
})
