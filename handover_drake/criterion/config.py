"""Scenario building blocks: dataclasses that a YAML file in ``diagrams/`` fills in.

Files are read with ``pydrake.common.yaml.yaml_load_typed`` (see
:func:`handover_drake.scenario_file.load_scenario`).  A field
whose type is a ``Union`` picks its component by a YAML tag named after the system it builds,
e.g. ``selector: !ConfidenceSelector {confidence: 0.99}``; each entry here has a ``build``
method that returns that ``LeafSystem`` (from :mod:`handover_drake.criterion`), so the tag in the
file and the class in Python are the same name.  Every selector entry builds with
``build(*, contact_distance, period, noise_std)``: the estimator's delta and sigma~ and the tick,
which the entry may use as defaults for its own fields.  Each entry checks its own fields with
``validate(path)`` (``path``: where the scenario keeps it, e.g. ``"selector"``), which raises an
:class:`~handover_drake.errors.InputError` naming the field: ``selector.confidence (delta_p) must
be in (0, 1), got 1.0``.  ``LIMITS`` lists what each field accepts (a label after the field name,
``confidence (delta_p)``, names the paper's symbol in the message).
"""


import dataclasses
import typing
from typing import ClassVar, Optional, Union

from handover_drake import scenario_file as sf
from handover_drake.criterion import confidence_selector, hysteresis_selector, stats, threshold_selector
from handover_drake.errors import InputError


class _Entry:
    """What every entry here shares: ``validate(path)`` against its ``LIMITS`` table, then the
    relations between its fields (:meth:`_check_relations`, none by default)."""

    LIMITS: ClassVar[dict] = {}
    PATH: ClassVar[str] = "selector"
    """Where a scenario keeps the entry: the default ``path`` of :meth:`validate`."""

    def validate(self, path: str | None = None) -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path`` (default :attr:`PATH`; e.g. ``estimator.window_size (T_k) must be an integer
        >= 2, got 1``)."""
        prefix = f"{path or self.PATH}."
        sf.check_limits(self, self.LIMITS, prefix=prefix)
        self._check_relations(prefix)

    def _check_relations(self, prefix: str) -> None:
        """Raise InputError if two fields disagree (``prefix`` is ``"<path>."``)."""


@dataclasses.dataclass
class PointToPointDistance(_Entry):
    """The paper's measurement: r = ||x - x^e||, the robot's grasp points against the object's
    markers, stacked (a norm of a noisy difference: the "normal", "chi" and "exact" readings)."""

    PATH: ClassVar[str] = "estimator.measurement"
    noise_model: ClassVar[str] = "norm"

    def build(self, num_points: int, *, default_size=None):
        return None  # the estimator measures it itself, from its two position inputs


@dataclasses.dataclass
class PointToPlaneDistance(_Entry):
    """The signed distance from the robot's points to a plane (paper Fig. 1: a surface), builds a
    :class:`~handover_drake.criterion.point_to_geometry_distance.PointToGeometryDistance` of a
    half-space.  Known: the plane through ``point`` with outward ``normal``; ``measured``: the
    plane of a tracked body (its z = 0 plane, normal its z axis), where the scenario has one."""

    normal: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 1.0])
    """The plane's outward normal in world (any length > 0), known pose."""
    point: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """A point of the plane in world [m], known pose."""
    measured: bool = False
    """Read the plane's pose from the motion capture instead."""
    reduce: str = "any"
    """With several points: "any" (the nearest touches) or "all" (every point touches)."""
    offset: float = 0.0
    """Subtracted from the distance [m]: a marker's height above its face, a plane believed off."""

    PATH: ClassVar[str] = "estimator.measurement"
    noise_model: ClassVar[str] = "signed"
    LIMITS: ClassVar[dict] = {
        "normal": sf.vector(3, sf.finite()), "point": sf.vector(3, sf.finite()),
        "reduce": sf.one_of("any", "all"), "offset": sf.finite(),
    }

    def _check_relations(self, prefix: str) -> None:
        if not any(float(v) != 0.0 for v in self.normal):
            raise InputError(f"{prefix}normal must not be zero, got {list(self.normal)!r}")

    def build(self, num_points: int, *, default_size=None):
        from pydrake.math import RigidTransform, RotationMatrix

        from handover_drake.criterion.point_to_geometry_distance import PointToGeometryDistance, Shape

        pose = None
        if not self.measured:
            pose = RigidTransform(RotationMatrix.MakeFromOneVector(self.normal, 2), self.point)
        return PointToGeometryDistance(Shape("half_space"), num_points, pose, self.reduce, self.offset)


@dataclasses.dataclass
class PointToGeometryDistance(_Entry):
    """The signed distance from the robot's points to a shape (box, cylinder, sphere,
    half-space), builds a :class:`~handover_drake.criterion.point_to_geometry_distance.
    PointToGeometryDistance`.  In the hand-over: the paddles' contact points against the box,
    posed by the motion capture (``contact_distance`` is then the pad-to-face gap, not the
    markers' offset)."""

    shape: str = "box"
    """"box", "cylinder", "sphere" or "half_space"."""
    size: Optional[list[float]] = None
    """The box's [a, b, c], the cylinder's [radius, length], the sphere's [radius] [m]; None:
    the scenario's object (the box)."""
    pose: Optional[list[float]] = None
    """The shape's known pose in world, [qw, qx, qy, qz, x, y, z]; None: measured by the motion
    capture (the object's rigid body)."""
    reduce: str = "all"
    """With several points: "all" (every point touches: a grasp) or "any" (the nearest touches)."""
    offset: float = 0.0
    """Subtracted from the distance [m]."""

    PATH: ClassVar[str] = "estimator.measurement"
    noise_model: ClassVar[str] = "signed"
    LIMITS: ClassVar[dict] = {
        "shape": sf.one_of("box", "cylinder", "sphere", "half_space"), "size": sf.each(sf.above(0)),
        "pose": sf.vector(7, sf.finite()), "reduce": sf.one_of("all", "any"), "offset": sf.finite(),
    }

    def _check_relations(self, prefix: str) -> None:
        from handover_drake.criterion.point_to_geometry_distance import Shape

        if self.size is not None:
            expected = Shape.SIZES[self.shape]
            if len(self.size) != expected:
                raise InputError(f"{prefix}size of a {self.shape} must be {expected} values, got {list(self.size)!r}")
        if self.pose is not None and not any(float(v) != 0.0 for v in self.pose[:4]):
            raise InputError(f"{prefix}pose's quaternion must not be zero, got {list(self.pose[:4])!r}")

    def build(self, num_points: int, *, default_size=None):
        from handover_drake.criterion.point_to_geometry_distance import PointToGeometryDistance as System
        from handover_drake.criterion.point_to_geometry_distance import Shape, pose_from_vector

        size = self.size
        if size is None:
            size = () if self.shape == "half_space" else default_size
            if size is None:
                raise InputError(f"{self.PATH}.size is needed: this scenario has no object whose size it could take")
        pose = None if self.pose is None else pose_from_vector(self.pose)
        return System(Shape(self.shape, tuple(size)), num_points, pose, self.reduce, self.offset)


DistanceMeasurement = Union[PointToPointDistance, PointToPlaneDistance, PointToGeometryDistance]
"""Where the estimator's distances come from; the YAML tag picks one."""


@dataclasses.dataclass
class ContactProbabilityEstimator(_Entry):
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
    measurement: DistanceMeasurement = dataclasses.field(default_factory=PointToPointDistance)
    """Where the distances come from (YAML tag): the paper's point-to-point norm (default), a
    point-to-plane or a point-to-geometry signed distance (no "chi" reading for those)."""

    PATH: ClassVar[str] = "estimator"
    LIMITS: ClassVar[dict] = {
        "window_size (T_k)": sf.integer_at_least(2),
        "contact_distance (delta)": sf.above(0),
        "mode": sf.one_of("normal", "chi", "exact"),
        "spread": sf.one_of("standard_error", "per_sample"),
        "noise_std (sigma~)": sf.at_least(0),
        "min_valid": sf.integer_at_least(2),
    }

    def _check_relations(self, prefix: str) -> None:
        if self.min_valid > self.window_size:
            raise InputError(f"{prefix}min_valid must be <= {prefix}window_size ({self.window_size}), "
                             f"got {self.min_valid!r}")
        if self.mode == "exact" and self.noise_std == 0:
            raise InputError(f"{prefix}noise_std must be > 0 with mode 'exact', got 0")
        if self.measurement.noise_model == "signed" and self.mode == "chi":
            raise InputError(f"{prefix}mode 'chi' does not apply to a signed distance "
                             f"({type(self.measurement).__name__}): use 'normal' or 'exact'")
        self.measurement.validate(f"{prefix}measurement")

    def parameters(self, dimension: int, default_noise_std: float) -> stats.CriterionParameters:
        """The criterion, with ``default_noise_std`` standing in for an unset ``noise_std``;
        ``dimension`` is that of the stacked positions (1 for a signed distance)."""
        sigma = default_noise_std if self.noise_std is None else self.noise_std
        signed = self.measurement.noise_model == "signed"
        return stats.CriterionParameters(
            noise_model=self.measurement.noise_model,
            dimension=1 if signed else dimension,
            window_size=self.window_size,
            contact_distance=self.contact_distance,
            noise_std=sigma,
            mode=self.mode,
            spread=self.spread,
            min_valid=self.min_valid,
        )


@dataclasses.dataclass
class ConfidenceSelector(_Entry):
    """Builds a :class:`~handover_drake.criterion.confidence_selector.ConfidenceSelector` (eq. 9)."""

    confidence: float = 0.99
    """delta_p: contact once P(D <= delta) exceeds it."""
    release: bool = False
    """Return to free when P(D > delta) (lower-bound model) exceeds ``release_confidence``."""
    release_confidence: Optional[float] = None
    """Threshold for breaking contact; None: the same as ``confidence``."""

    LIMITS: ClassVar[dict] = {
        "confidence (delta_p)": sf.between(0, 1, low_open=True, high_open=True),
        "release_confidence (delta_p)": sf.between(0, 1, low_open=True, high_open=True),
    }

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        return confidence_selector.ConfidenceSelector(
            self.confidence, period, release=self.release, release_confidence=self.release_confidence
        )


@dataclasses.dataclass
class ThresholdSelector(_Entry):
    """Builds a :class:`~handover_drake.criterion.threshold_selector.ThresholdSelector` (eq. 2)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""

    LIMITS: ClassVar[dict] = {
        "contact_distance (delta)": sf.above(0),
    }

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return threshold_selector.ThresholdSelector(delta, period)


@dataclasses.dataclass
class HysteresisSelector(_Entry):
    """Builds a :class:`~handover_drake.criterion.hysteresis_selector.HysteresisSelector`."""

    enter_distance: Optional[float] = None
    """Make contact at or below it [m]; None: the estimator's contact_distance."""
    exit_distance: Optional[float] = None
    """Break contact above it [m]; None: 1.5 x the enter distance."""

    LIMITS: ClassVar[dict] = {
        "enter_distance": sf.above(0), "exit_distance": sf.above(0),
    }

    def _check_relations(self, prefix: str) -> None:
        enter, leave = self.enter_distance, self.exit_distance
        if enter is not None and leave is not None and not leave > enter:
            raise InputError(f"{prefix}exit_distance must exceed {prefix}enter_distance ({enter!r}), got {leave!r}")

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        enter = contact_distance if self.enter_distance is None else self.enter_distance
        leave = 1.5 * enter if self.exit_distance is None else self.exit_distance
        return hysteresis_selector.HysteresisSelector(enter, leave, period)


@dataclasses.dataclass
class DebounceSelector(_Entry):
    """Builds a :class:`~handover_drake.criterion.debounce_selector.DebounceSelector` (baseline)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""
    samples: int = 5
    """k: consecutive valid samples on one side of delta needed to switch."""

    LIMITS: ClassVar[dict] = {
        "contact_distance (delta)": sf.above(0), "samples (k)": sf.integer_at_least(1),
    }

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        from handover_drake.criterion.debounce_selector import DebounceSelector as System

        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return System(delta, period, self.samples)


@dataclasses.dataclass
class DwellSelector(_Entry):
    """Builds a :class:`~handover_drake.criterion.dwell_selector.DwellSelector` (baseline)."""

    contact_distance: Optional[float] = None
    """delta [m]; None: the estimator's contact_distance."""
    min_dwell: float = 0.05
    """Minimum time in a mode [s]."""

    LIMITS: ClassVar[dict] = {
        "contact_distance (delta)": sf.above(0), "min_dwell": sf.at_least(0),
    }

    def build(self, *, contact_distance: float, period: float, noise_std: Optional[float] = None):
        from handover_drake.criterion.dwell_selector import DwellSelector as System

        delta = contact_distance if self.contact_distance is None else self.contact_distance
        return System(delta, period, self.min_dwell)


@dataclasses.dataclass
class CusumSelector(_Entry):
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

    LIMITS: ClassVar[dict] = {
        "contact_distance (delta)": sf.above(0), "noise_std (sigma)": sf.above(0),
        "drift_sigmas": sf.at_least(0), "threshold_sigmas": sf.above(0),
    }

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
