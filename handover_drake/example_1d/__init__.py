"""The paper's 1-D example (eqs. 10-11, Fig. 2) as a Drake Diagram: a first-order plant that
switches from following an agent to holding it.

Exports ``Example1dScenario`` and ``load_example_1d`` (in ``scenario.py``), ``build_example_1d``,
``simulate_example_1d``, ``compute_metrics`` and ``FirstOrderSystem``.
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "DEFAULT_SCENARIO": "scenario",
    "SLOTS": "builder",
    "Example1dScenario": "scenario",
    "load_example_1d": "scenario",
    "Example1dDiagram": "builder",
    "build_example_1d": "builder",
    "Example1dResult": "builder",
    "simulate_example_1d": "builder",
    "compute_metrics": "builder",
    "FirstOrderSystem": "first_order_system",
})
