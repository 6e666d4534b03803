"""The surface-contact scenario's settings (``diagrams/surface_contact.yaml``, paper Fig. 1).

One arm brings its paddle down onto the table from free space; the criterion on the pad's
signed distance to the table top switches to a force controller that presses with a set normal
force while it wipes along the surface; then the force controller lifts the paddle off and the
criterion confirms the break.  Each dataclass is one entry of the scenario file and checks its
own fields (``validate(path)``), as the hand-over's do.
"""


import math
from dataclasses import dataclass, field
from typing import ClassVar, Optional

from handover_drake import scenario_file as sf
from handover_drake.criterion import config as criterion_config
from handover_drake.errors import InputError
from handover_drake.scene.config import SceneConfig


@dataclass
class SurfaceTaskConfig:
    """What the paddle does (the scenario's ``task:`` entry)."""

    contact_point: list[float] = field(default_factory=lambda: [0.45, 0.35])
    """Where on the table top the pad comes down (world x, y) [m]: beside the box, where the
    left arm reaches face down well inside its joint limits along the whole wipe."""
    move_duration: float = 2.0
    """From the home pose to ``approach_height`` above the contact point, face down [s]."""
    approach_height: float = 0.08
    """Where the descent starts, pad face above the believed surface [m]."""
    approach_speed: float = 0.05
    """The pad's speed towards the surface in the descent [m/s]."""
    press_depth: float = 0.01
    """The free-space reference goes on this far below the believed surface, so the pad meets it
    moving [m]."""
    normal_force: float = 15.0
    """The force controller's push on the surface [N]."""
    force_ramp: float = 0.1
    """Time to ramp the push up after the switch and down before the lift [s]."""
    dwell: float = 0.3
    """Pressing still before and after the wipe [s]."""
    wipe_length: float = 0.2
    """The wipe's length along the surface [m]."""
    wipe_direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    """The wipe's direction in world (projected onto the surface) []."""
    wipe_duration: float = 2.0
    """The wipe, a minimum-jerk move [s]."""
    lift_speed: float = 0.2
    """After the wipe the force controller lets go of the push and lifts the pad off at this
    speed [m/s] ..."""
    lift_height: float = 0.08
    """... and once the break is confirmed the free-space controller lifts it this far above
    the surface [m]."""

    LIMITS: ClassVar[dict] = {
        "contact_point": sf.vector(2), "move_duration": sf.above(0), "approach_height": sf.above(0),
        "approach_speed": sf.above(0), "press_depth": sf.at_least(0), "normal_force": sf.above(0),
        "force_ramp": sf.above(0), "dwell": sf.at_least(0), "wipe_length": sf.at_least(0),
        "wipe_direction": sf.vector(3), "wipe_duration": sf.above(0), "lift_speed": sf.above(0),
        "lift_height": sf.above(0),
    }

    def validate(self, path: str = "task") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if math.hypot(self.wipe_direction[0], self.wipe_direction[1]) == 0.0:
            raise InputError(f"{path}.wipe_direction must not be vertical or zero, got {self.wipe_direction!r}")


@dataclass
class SurfaceControllerConfig:
    """The two controllers of the paddle's arm (the scenario's ``controller:`` entry): u2, a
    Cartesian impedance of the pad in free space; u1, the same along the surface and a set
    normal force across it (a hybrid force/impedance law).  The other arm is held at home."""

    translational_stiffness: float = 400.0
    """Of the pad position, per unit of the task's inertia, per axis (u1: along the surface
    only) [1/s^2]: 20 rad/s."""
    translational_damping: float = 40.0
    """[1/s] (critical for the stiffness)."""
    rotational_stiffness: float = 2500.0
    """Of the pad orientation [1/s^2]: 50 rad/s, so the wipe's friction does not tilt the pad
    onto its edge."""
    rotational_damping: float = 100.0
    """[1/s]."""
    normal_damping: float = 60.0
    """u1's damping of the pad's velocity across the surface towards the desired one (0 but in
    the lift), per unit of the task's inertia [1/s]."""
    posture_stiffness: float = 25.0
    """Towards home in the arm's null space [1/s^2]."""
    joint_damping: float = 10.0
    """The arm's joint damping in that null space [1/s]."""
    hold_stiffness: float = 400.0
    """The other arm's joint stiffness at home [1/s^2] (damped critically)."""

    LIMITS: ClassVar[dict] = {name: sf.above(0) for name in (
        "translational_stiffness", "translational_damping", "rotational_stiffness", "rotational_damping",
        "normal_damping", "hold_stiffness")} | {"posture_stiffness": sf.at_least(0), "joint_damping": sf.at_least(0)}

    def validate(self, path: str = "controller") -> None:
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")


@dataclass
class SurfaceSensingConfig:
    """What motion capture sees (the scenario's ``mocap:`` entry): a marker on the paddle, behind
    the pad face by ``marker_offset`` (the paper's markers, offset from the contact surface),
    and the table top's plane, known or measured."""

    rate: float = 240.0
    """[Hz]."""
    noise_std: float = 0.002
    """Per axis, on the paddle marker [m]."""
    dropout_probability: float = 0.005
    """Chance to lose a sample."""
    marker_offset: float = 0.01
    """The marker's height above the pad face, along the face normal [m] (subtracted)."""
    surface_pose: str = "known"
    """"known": the table plane as the scenario builds it (off by ``surface_error``);
    "measured": its height measured by motion capture too (markers on the table, ``noise_std``
    per sample)."""
    surface_error: float = 0.0
    """How far above the true table top the controller believes it, known pose [m]."""
    forced_dropouts: list[list[float]] = field(default_factory=list)
    """Time windows [start, end] in which every paddle marker sample is lost [s] (a burst)."""

    LIMITS: ClassVar[dict] = {
        "rate": sf.above(0), "noise_std": sf.at_least(0), "dropout_probability": sf.between(0, 1, high_open=True),
        "marker_offset": sf.at_least(0), "surface_pose": sf.one_of("known", "measured"), "surface_error": sf.finite(),
        "forced_dropouts": sf.time_windows(),
    }

    def validate(self, path: str = "mocap") -> None:
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")


def _default_estimator() -> criterion_config.ContactProbabilityEstimator:
    return criterion_config.ContactProbabilityEstimator(
        window_size=8, contact_distance=0.003, mode="exact",
        measurement=criterion_config.PointToPlaneDistance())


@dataclass
class SurfaceScenario:
    """The surface-contact scenario (paper Fig. 1): one file, one runnable diagram."""

    surface: bool = True
    """Marks the file as a surface-contact scenario (``handover-drake run`` reads it so)."""
    duration: float = 9.0
    """Simulated time [s]."""
    seed: int = 0
    """The motion capture's noise and dropouts."""
    scene: SceneConfig = field(default_factory=lambda: SceneConfig(discrete_contact_approximation="lagged"))
    """The hand-over's work cell; its contact solver "lagged": SAP made the pad's five sphere
    contacts chatter while sliding (about half of the wipe's plant steps without contact, 23 N
    RMS force error), "lagged" slides smoothly (0.8 N); docs/design.md, "Contact with a surface"."""
    mocap: SurfaceSensingConfig = field(default_factory=SurfaceSensingConfig)
    estimator: criterion_config.ContactProbabilityEstimator = field(default_factory=_default_estimator)
    """The criterion on the pad's signed distance to the table top (its ``measurement`` is a
    point-to-plane distance, built by the scenario from the table's pose)."""
    selector: criterion_config.Selector = field(
        default_factory=lambda: criterion_config.ConfidenceSelector(confidence=0.99, release=True))
    task: SurfaceTaskConfig = field(default_factory=SurfaceTaskConfig)
    controller: SurfaceControllerConfig = field(default_factory=SurfaceControllerConfig)

    LIMITS: ClassVar[dict] = {"duration": sf.above(0), "seed": sf.integer_at_least(0)}
    ENTRIES: ClassVar[tuple] = ("scene", "mocap", "estimator", "selector", "task", "controller")

    def validate(self) -> None:
        """Raise InputError naming the first bad field by its path."""
        sf.check_limits(self, self.LIMITS)
        for name in self.ENTRIES:
            getattr(self, name).validate(name)
        if not isinstance(self.estimator.measurement, criterion_config.PointToPlaneDistance):
            raise InputError("estimator.measurement must be !PointToPlaneDistance here (the table top), got "
                             f"!{type(self.estimator.measurement).__name__}")


def load_surface(path=None, *, data: Optional[str] = None) -> SurfaceScenario:
    """Read a :class:`SurfaceScenario` from a YAML file (default ``diagrams/surface_contact.yaml``)
    or from ``data``."""
    from handover_drake.paths import DIAGRAMS_DIR
    from handover_drake.scenario_file import load_scenario

    if data is not None:
        return load_scenario(SurfaceScenario, data=data)
    return load_scenario(SurfaceScenario, DIAGRAMS_DIR / "surface_contact.yaml" if path is None else path)


def is_surface_file(path) -> bool:
    """Whether the scenario file ``path`` is a surface-contact scenario (its ``surface: true``);
    False for a file that is not a YAML mapping (the hand-over's loader then names the problem)."""
    from pathlib import Path

    from handover_drake.scenario_file import parse_yaml

    try:
        document = parse_yaml(Path(path).read_text(encoding="utf-8"), str(path))
    except (OSError, UnicodeDecodeError, InputError):
        return False
    return isinstance(document, dict) and document.get("surface") is True
