"""The dual-arm hand-over (paper Section IV) as one Drake Diagram: the person, the supervisor of
the task, the release planner, the scenario, the diagram builder and its metrics.

Exports ``HandoverScenario`` (and ``load_handover``, ``DEFAULT_SCENARIO``), ``build_handover``,
``simulate_handover``, ``handover_metrics``, ``run_metrics``, ``HumanCarrier``, the take-away's
``HumanTaker`` and ``TakeDetector``, ``HandoverSupervisor``, ``Phase``, ``GraspReleasePlanner``,
and the Meshcat view (``add_meshcat_view``, ``MeshcatHandoverOverlay``,
``MeshcatPushButton``, ``MeshcatPause``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "HumanCarrier": "human_carrier",
    "HumanTaker": "human_taker",
    "TakeDetector": "take_detector",
    "TakerConfig": "config",
    "TakeConfig": "config",
    "HandoverSupervisor": "handover_supervisor",
    "Phase": "handover_supervisor",
    "GraspReleasePlanner": "grasp_release_planner",
    "CarrierConfig": "config",
    "TaskConfig": "config",
    "HandoverScenario": "scenario",
    "DEFAULT_SCENARIO": "scenario",
    "load_handover": "scenario",
    "SLOTS": "builder",
    "HandoverDiagram": "builder",
    "build_handover": "builder",
    "HandoverResult": "builder",
    "simulate_handover": "builder",
    "add_carrier": "builder",
    "add_supervisor": "builder",
    "add_mode_switches": "builder",
    "add_meshcat_view": "meshcat_view",
    "MeshcatPause": "meshcat_view",
    "MeshcatHandoverOverlay": "meshcat_overlay",
    "MeshcatPushButton": "meshcat_push_button",
    "handover_metrics": "metrics",
    "run_metrics": "metrics",
    "add_taker": "builder",
    "add_take_detection": "builder",
})
