"""Free-space control u2 (paper Appendix A): the virtual-object planner, a centralized
differential IK over both arms, and joint impedance (eq. 18).

Exports ``VirtualObjectPlanner`` (with the along-the-normal approach, ``NormalApproach``),
``CentralizedIK``, ``JointImpedanceController``, the branch's settings (``FreeSpaceConfig``, in
``config.py``) and wiring (``make_free_space_controller``, ``add_free_space_branch``, in
``builder.py``), and the reach test bench (``simulate_free_space_reach``, ``ScriptedBoxPath``, in
``reach_bench.py``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "PlannerParameters": "virtual_object_planner",
    "NormalApproach": "normal_approach",
    "NormalApproachParameters": "normal_approach",
    "VirtualObjectPlanner": "virtual_object_planner",
    "CentralizedIK": "centralized_ik",
    "JointImpedanceController": "joint_impedance_controller",
    "ScriptedBoxPath": "box_path_follower",
    "BoxPathFollower": "box_path_follower",
    "FreeSpaceConfig": "config",
    "make_free_space_controller": "builder",
    "add_free_space_branch": "builder",
    "ReachResult": "reach_bench",
    "simulate_free_space_reach": "reach_bench",
})
