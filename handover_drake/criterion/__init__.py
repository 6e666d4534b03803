"""The paper's criterion (Section II-III): P(true distance <= delta) from noisy positions, and the
rules that switch u2 -> u1 on it.

Exports the statistics (``stats``: pure numpy/scipy, no Drake), the ``ContactProbabilityEstimator``,
the selectors (the paper's ``ConfidenceSelector`` and ``ThresholdSelector``, and the baselines
``HysteresisSelector``, ``DebounceSelector``, ``DwellSelector``, ``CusumSelector``), ``ModeSwitch``,
the signed-distance measurement ``PointToGeometryDistance`` (and its ``Shape``), the batch
criteria (``batch``) and the scenario entries that build them (``config``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "CriterionParameters": "stats",
    "RunningWindow": "stats",
    "probabilities": "stats",
    "ContactProbabilityEstimator": "contact_probability_estimator",
    "TransitionSelector": "transition_selector",
    "ConfidenceSelector": "confidence_selector",
    "ThresholdSelector": "threshold_selector",
    "HysteresisSelector": "hysteresis_selector",
    "DebounceSelector": "debounce_selector",
    "DwellSelector": "dwell_selector",
    "CusumSelector": "cusum_selector",
    "ModeSwitch": "mode_switch",
    "PointToGeometryDistance": "point_to_geometry_distance",
    "Shape": "point_to_geometry_distance",
    "Criterion": "batch",
    "add_criterion": "builder",
})
