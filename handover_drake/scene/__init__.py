"""The dual-arm work cell of the paper's Section IV: two iiwa-style paddle arms, the box and the
table as a ``MultibodyPlant``, with the arms-only plant the controllers use.

Exports the settings ``SceneConfig`` and ``PoseConfig`` (in ``config.py``), ``build_scene``,
``make_parser``, ``make_arms_plant``, the iiwa facts (``iiwa_facts``), ``PaddlePositions`` and
``PaddleContactMonitor`` (Drake's contact results: the ground truth).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "PoseConfig": "config",
    "SceneConfig": "config",
    "Scene": "plant",
    "build_scene": "plant",
    "make_parser": "plant",
    "make_scene_diagram": "plant",
    "arm_state_selector": "plant",
    "arm_actuation_matrix": "plant",
    "ArmsPlant": "controller_plant",
    "make_arms_plant": "controller_plant",
    "PaddlePositions": "paddle_positions",
    "PaddleContactMonitor": "paddle_contact_monitor",
})
