"""How well the criterion does, beyond the paper: Monte Carlo sweeps against the baselines, the
criteria on real recorded motion capture, benchmarks and the figures.

Exports ``montecarlo`` (``sweep``, ``SweepConfig``), ``recording_evaluation``
(``evaluate_recording``), ``benchmarks`` (``bench_estimator``, ``bench_handover``) and ``plotting``.
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "SweepConfig": "montecarlo",
    "sweep": "montecarlo",
    "evaluate_recording": "recording_evaluation",
    "bench_estimator": "benchmarks",
    "bench_handover": "benchmarks",
    "plot_example_1d": "plotting",
    "plot_handover": "plotting",
})
