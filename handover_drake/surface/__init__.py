"""Contact with a surface (paper Fig. 1): one arm's paddle onto the table from free space, a
force controller pressing along a wipe, and the lift-off, switched by the criterion on the pad's
signed distance to the table top.

Exports the scenario (``SurfaceScenario``, ``load_surface``), its diagram
(``build_surface_contact``, ``simulate_surface_contact``), the ``SurfaceTaskPlanner``, the
``HybridForceImpedanceController`` (u1 and u2), the ``PaddleMarker`` and ``surface_metrics``.
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "SurfaceScenario": "config",
    "load_surface": "config",
    "build_surface_contact": "builder",
    "simulate_surface_contact": "builder",
    "SurfaceTaskPlanner": "surface_task_planner",
    "SurfacePhase": "surface_task_planner",
    "HybridForceImpedanceController": "hybrid_force_impedance_controller",
    "PaddleMarker": "paddle_marker",
    "surface_metrics": "metrics",
})
