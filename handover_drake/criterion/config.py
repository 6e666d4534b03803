"""Scenario building blocks: dataclasses that a YAML file in ``diagrams/`` fills in.

Files are read with ``pydrake.common.yaml.yaml_load_typed`` (see
:func:`handover_drake.scenario_file.load_scenario`).  A field
whose type is a ``Union`` picks its component by a YAML tag named after the system it builds,
e.g. ``selector: !ConfidenceSelector {confidence: 0.99}``; each entry here has a ``build``
method that returns that ``LeafSystem`` (from :mod:`handover_drake.criterion`), so the tag in the
file and the class in Python are the same name.  Every selector entry builds with
``build(*, contact_distance, period, noise_std)``: the estimator's delta and sigma~ and the tick,
which the entry may use as defaults for its own fields.
"""


import dataclasses
import typing
from typing import Optional, Union

from handover_drake.criterion import confidence_selector, hysteresis_selector, stats, threshold_selector


@dataclasses.dataclass
class ContactProbabilityEstimator:
    """Builds a :class:`~handover_drake.criterion.contact_probability_estimator.ContactProbabilityEstimator`."""

    window_size: int = 15
    """T_k, ticks in the window (>= 2)."""
    contact_distance: float = 0.02
    """delta [m]: in contact when the true distance is at or below it."""
    mode: str = "normal"
    """"normal", "chi" or "exact" (see handover_drake.criterion.stats)."""
    spread: str = "standard_error"
    """"standard_error" (default) or "per_sample" (see handover_drake.criterion.stats)."""
    noise_std: Optional[float] = None
    """sigma~ [m], per-axis noise of the difference; None: derived from the scenario's sensors."""
    min_valid: int = 2
    """Fewest valid samples in the window for any evidence."""

    def parameters(self, dimension: int, default_noise_std: float) -> stats.CriterionParameters:
        """The criterion, with ``default_noise_std`` standing in for an unset ``noise_std``."""
        sigma = default_noise_std if self.noise_std is None else self.noise_std
        return stats.CriterionParameters(
            dimension=dimension,
            window_size=self.window_size,
            contact_distance=self.contact_distance,
            noise_std=sigma,
            mode=self.mode,
            spread=self.spread,
            min_valid=self.min_valid,
        )


@dataclasses.dataclass
class ConfidenceSelector:
    """Builds a :class:`~handover_drake.criterion.confidence_selector.ConfidenceSelector` (eq. 9)."""

    confidence: float = 0.99
    """delta_p: contact once P(D <= delta) exceeds it."""
    release: bool = False
    """Return to free when P(D > delta) (lower-bound model) exceeds ``release_confidence``."""
    release_confidence: Optional[float] = None
    """Threshold for breaking contact; None: the same as ``confidence``."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        return confidence_selector.ConfidenceSelector(
            self.confidence, period, release=self.release, release_confidence=self.release_confidence
        )


@dataclasses.dataclass
class ThresholdSelector:
    """Builds a :class:`~handover_drake.criterion.threshold_selector.ThresholdSelector` (eq. 2)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return threshold_selector.ThresholdSelector(delta, period)


@dataclasses.dataclass
class HysteresisSelector:
    """Builds a :class:`~handover_drake.criterion.hysteresis_selector.HysteresisSelector`."""

    enter_distance: Optional[float] = None
    """Make contact at or below it [m]; None: the estimator's contact_distance."""
    exit_distance: Optional[float] = None
    """Break contact above it [m]; None: 1.5 x the enter distance."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        enter = contact_distance if self.enter_distance is None else self.enter_distance
        leave = 1.5 * enter if self.exit_distance is None else self.exit_distance
        return hysteresis_selector.HysteresisSelector(enter, leave, period)


@dataclasses.dataclass
class DebounceSelector:
    """Builds a :class:`~handover_drake.criterion.debounce_selector.DebounceSelector` (baseline)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""
    samples: int = 5
    """k: consecutive valid samples on one side of delta needed to switch."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        from handover_drake.criterion.debounce_selector import DebounceSelector as System

        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return System(delta, period, self.samples)


@dataclasses.dataclass
class DwellSelector:
    """Builds a :class:`~handover_drake.criterion.dwell_selector.DwellSelector` (baseline)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""
    min_dwell: float = 0.05
    """Minimum time in a mode [s]."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        from handover_drake.criterion.dwell_selector import DwellSelector as System

        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return System(delta, period, self.min_dwell)


@dataclasses.dataclass
class CusumSelector:
    """Builds a :class:`~handover_drake.criterion.cusum_selector.CusumSelector` (baseline).

    Drift and alarm level are given in multiples of the noise sigma of r: ``noise_std`` here if
    set, else the one the scenario builder passes (the estimator's sigma~), else delta / 4.
    """

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""
    noise_std: Optional[float] = None
    """sigma [m] of the measured distance; None: the scenario's (see above)."""
    drift_sigmas: float = 0.5
    """Drift nu = drift_sigmas * sigma (half a one-sigma shift, the classic choice)."""
    threshold_sigmas: float = 5.0
    """Alarm level h = threshold_sigmas * sigma."""

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        from handover_drake.criterion.cusum_selector import CusumSelector as System

        delta = contact_distance if self.contact_distance is None else self.contact_distance
        sigma = self.noise_std if self.noise_std is not None else noise_std
        sigma = delta / 4.0 if sigma is None else sigma
        return System(delta, period, self.drift_sigmas * sigma, self.threshold_sigmas * sigma)


Selector = Union[ConfidenceSelector, ThresholdSelector, HysteresisSelector, DebounceSelector, DwellSelector, CusumSelector]
"""Any transition selector entry; the YAML tag picks one."""

SELECTOR_NAMES = {cls.__name__.lower().removesuffix("selector"): cls for cls in typing.get_args(Selector)}
"""Short names for the command line: "confidence", "threshold", "hysteresis", ..."""
