"""The hand-over's own settings: the person's (the scenario's ``carrier:`` entry) and the task's
after the take-over (``task:``), with their defaults and checks.

:class:`CarrierConfig` is what :class:`~handover_drake.handover.human_carrier.HumanCarrier` is
built from, :class:`TaskConfig` what
:class:`~handover_drake.handover.handover_supervisor.HandoverSupervisor` and
:class:`~handover_drake.handover.grasp_release_planner.GraspReleasePlanner` are; each one's
``validate(path)`` is the one place the ranges of its fields are checked.  The whole scenario
(:class:`~handover_drake.handover.scenario.HandoverScenario`) gathers them with the other
folders' configs.
"""

# No ``from __future__ import annotations``: the configs are read by yaml_load_typed.
from dataclasses import dataclass, field
from typing import ClassVar, Optional

from handover_drake import scenario_file as sf
from handover_drake.errors import InputError
from handover_drake.handover.recorded_path import RecordedPathConfig

__all__ = ["CarrierConfig", "TakeConfig", "TakeDetectorConfig", "TakerConfig", "TaskConfig", "GraspMonitorConfig",
           "HoldConfig"]


@dataclass
class CarrierConfig:
    """The person (see :class:`~handover_drake.handover.human_carrier.HumanCarrier`).

    With ``path.file`` set the hand replays that recorded giver's path
    (:class:`~handover_drake.handover.recorded_path.RecordedPath`) instead of the minimum-jerk
    approach: ``start_position``, ``start_jitter`` and ``approach_duration`` are then unused.
    """

    start_position: list[float] = field(default_factory=lambda: [1.1, 0.05, 0.35])
    """Where the person picks the box up (box centre, world) [m]."""
    start_jitter: float = 0.03
    """Seeded random offset of the start position, per axis, uniform in +-this [m]."""
    start_time: float = 0.3
    """When the person starts walking [s]."""
    approach_duration: float = 3.0
    """Minimum-jerk approach to the hand-over zone [s]."""
    sway_amplitude: float = 0.005
    """Sway of the hand while holding [m]."""
    sway_frequency: float = 0.4
    """[Hz]."""
    sway_axes: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.5])
    """Weights of the sway along world x, y, z: x at 1.3, y at 1.0 and z at 0.7 times
    ``sway_frequency`` (incommensurate, so the hand never retraces one loop); peak speed along
    axis k: ``sway_amplitude`` x weight x factor x 2 pi ``sway_frequency``."""
    drift_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """A hand that does not stop: velocity it keeps after the approach, world [m/s].  It ramps in
    with the approach (minimum jerk) and the path passes the hand-over point at its end, then
    drifts on at this velocity until the person lets go (minimum-jerk approach only)."""
    pause_fraction: float = 0.0
    """Stop and go: the person stops at this fraction of the approach's way (0: no stop) ..."""
    pause_duration: float = 0.0
    """... for this long, then walks on [s]; each leg is a minimum-jerk move taking its share of
    ``approach_duration`` (the same peak speed as one leg)."""
    stiffness: float = 400.0
    """Hand impedance [N/m] (critically damped with the box mass)."""
    rotational_stiffness: float = 10.0
    """Hand rotational impedance [N m/rad]."""
    release_delay: float = 0.5
    """Contact mode must hold this long before the person lets go [s]."""
    release_duration: float = 0.5
    """The hand's force ramps to zero over this time [s]."""
    push_force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """A second person's push during the carry (paper Fig. 4d-f), world [N]; zeros: none."""
    push_delay: float = 1.0
    """Push start after the release has finished [s]."""
    push_duration: float = 0.3
    """[s]."""
    path: RecordedPathConfig = field(default_factory=RecordedPathConfig)
    """A recorded giver's hand path to follow from ``start_time`` (``file``: a CSV; a relative name
    is looked up beside the scenario file, then in the packaged ``diagrams/`` folder, e.g.
    ``givers/kth_baton.csv``); ``file: ""`` (the default): no recorded path, the minimum-jerk
    approach."""

    LIMITS: ClassVar[dict] = {
        "start_position": sf.vector(3), "start_jitter": sf.at_least(0), "start_time": sf.at_least(0),
        "approach_duration": sf.above(0), "sway_amplitude": sf.at_least(0), "sway_frequency": sf.at_least(0),
        "sway_axes": sf.vector(3, sf.at_least(0)), "drift_velocity": sf.vector(3),
        "pause_fraction": sf.between(0, 1, high_open=True), "pause_duration": sf.at_least(0),
        "stiffness": sf.above(0), "rotational_stiffness": sf.at_least(0), "release_delay": sf.at_least(0),
        "release_duration": sf.above(0), "push_force": sf.vector(3), "push_delay": sf.at_least(0),
        "push_duration": sf.at_least(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "carrier") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``
        (``carrier.path.time_scale must be > 0, got 0.0``); the recorded path's fields only when
        its ``file`` is set."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if self.has_recorded_path():
            self.path.validate(f"{path}.path.")

    def has_recorded_path(self) -> bool:
        """Whether the person follows a recorded path: ``path.file`` is anything but ``""`` (a blank
        or non-string name is then rejected by :meth:`validate`)."""
        return self.path.file != ""


TAKER_ACTIONS = ("take", "grip_and_let_go", "push")
"""What the taker does at the held box (see :class:`TakerConfig`)."""


@dataclass
class TakerConfig:
    """The person who takes the box from the robots (paper Fig. 4 h; see
    :class:`~handover_drake.handover.human_taker.HumanTaker`).

    The hand starts at ``start_position``, reaches the presented box's ``grip_point`` over
    ``reach_duration`` (minimum jerk), ``start_delay`` s after the robots began presenting, and
    then, by ``action``:

    - ``take``: grips (the hand's impedance ramps in over ``grip_duration``), keeps still for
      ``hesitation`` s with the grip on, then pulls: a minimum-jerk move of ``pull_distance``
      along ``pull_direction`` over ``pull_duration`` (or the recorded ``path``), taking the
      box's weight as it goes;
    - ``grip_and_let_go``: grips, and ``let_go_after`` s later lets go again (the grip ramps
      out) without pulling;
    - ``push``: does not grip: pushes the box with ``push_force`` for ``push_duration`` s.

    Afterwards (a take: once the pull has ended and the box is the hand's) the hand holds its
    last target; after a let-go or a push it goes back to ``start_position``.
    """

    action: str = "take"
    """``take``, ``grip_and_let_go`` or ``push``."""
    start_position: list[float] = field(default_factory=lambda: [1.0, -0.25, 0.3])
    """Where the taker's hand waits, world [m]."""
    start_delay: float = 1.0
    """The hand sets off this long after the robots began presenting the box [s]."""
    reach_duration: float = 1.2
    """Minimum-jerk reach from the start to the grip point [s]."""
    grip_point: list[float] = field(default_factory=lambda: [0.1325, 0.0, 0.0])
    """Where the hand takes the box, box frame [m]: the centre of the face towards the person (+x)."""
    grip_duration: float = 0.2
    """The grip's impedance ramps in (and out, at a let-go) over this time [s]."""
    hesitation: float = 0.3
    """Stillness with the grip on before the pull [s]."""
    pull_direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.3])
    """Direction of the pull, world (normalized) [-]."""
    pull_distance: float = 0.3
    """[m]."""
    pull_duration: float = 1.0
    """Minimum-jerk pull: peak speed 1.875 x pull_distance / pull_duration [s]."""
    let_go_after: float = 0.5
    """``grip_and_let_go``: how long the grip is held before letting go [s]."""
    push_force: list[float] = field(default_factory=lambda: [0.0, 30.0, 0.0])
    """``push``: the force on the box, world [N] (paper Fig. 4 d-f: 20-40 N)."""
    push_duration: float = 0.3
    """``push``: [s]."""
    stiffness: float = 400.0
    """Hand impedance [N/m] (critically damped with the box mass)."""
    rotational_stiffness: float = 10.0
    """Hand rotational impedance about the box's orientation at the grip [N m/rad]."""
    path: RecordedPathConfig = field(default_factory=RecordedPathConfig)
    """A recorded take (e.g. ``givers/kth_take.csv``): the pull follows this path instead of the
    minimum-jerk pull.  ``align: auto`` moves its first sample to the grip point and turns it
    about the vertical so that its first 0.3 s head along ``pull_direction``; ``none`` follows
    the recorded world positions; ``file: ""`` (default): none."""

    LIMITS: ClassVar[dict] = {
        "action": sf.one_of(*TAKER_ACTIONS), "start_position": sf.vector(3), "start_delay": sf.at_least(0),
        "reach_duration": sf.above(0), "grip_point": sf.vector(3), "grip_duration": sf.above(0),
        "hesitation": sf.at_least(0), "pull_direction": sf.vector(3), "pull_distance": sf.at_least(0),
        "pull_duration": sf.above(0), "let_go_after": sf.at_least(0), "push_force": sf.vector(3),
        "push_duration": sf.above(0), "stiffness": sf.above(0), "rotational_stiffness": sf.at_least(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "taker") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if not any(self.pull_direction):
            raise InputError(f"{path}.pull_direction must not be zero, got {self.pull_direction!r}")
        if self.has_recorded_path():
            self.path.validate(f"{path}.path.")

    def has_recorded_path(self) -> bool:
        """Whether the pull follows a recorded path (``path.file`` set)."""
        return self.path.file != ""


@dataclass
class TakeDetectorConfig:
    """How the robots tell a take from a push (see
    :class:`~handover_drake.handover.take_detector.TakeDetector`).  The estimator that measures
    the box's departure from the held pose is the scenario's ``take.estimator``."""

    confidence: float = 0.99
    """Separation probability needed: the box has left the held pose by more than delta."""
    take_direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 1.0])
    """The way a take moves the box, world [-]: towards the taker's side (+x) and up, so that
    a horizontal pull and a hoist (Fig. 4 h) both lie 45 deg off it, while pushes down, from the
    side or towards the robots lie 90 deg or more off."""
    cone_deg: float = 70.0
    """A displacement within this angle of ``take_direction`` counts [deg]: a pull turned 30 deg
    sideways lies 53 deg off it, before the sag of a box whose weight the taker is only
    beginning to carry; a push straight sideways lies 90 deg off."""
    direction_time: float = 0.05
    """Time constant of the low-pass on the displacement whose direction is judged [s] (0: the
    latest sample): a box returning from a push is a few mm off, and one noisy sample of it
    (1.4 mm per axis) can point anywhere."""
    hand_reach: float = 0.25
    """With the taker's hand markers: the hand is at the box within this distance of its centre [m]."""
    grip_dwell: float = 0.2
    """... for this long before a departure counts [s]."""
    unmarked_dwell: float = 0.7
    """Without hand markers: the departure must last this long [s]: longer than a push
    (0.3 s) and the box's return after it (u1's 800 N/m, 150 N s/m hold: a 40 N push keeps the
    box more than 1 cm off for about 0.57 s)."""

    LIMITS: ClassVar[dict] = {
        "confidence": sf.between(0, 1, low_open=True, high_open=True), "take_direction": sf.vector(3),
        "cone_deg": sf.between(0, 180, low_open=True), "direction_time": sf.at_least(0), "hand_reach": sf.above(0), "grip_dwell": sf.at_least(0),
        "unmarked_dwell": sf.at_least(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "take.detector") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if not any(self.take_direction):
            raise InputError(f"{path}.take_direction must not be zero, got {self.take_direction!r}")


@dataclass
class TakeConfig:
    """What the robots measure to let a person take the presented box (the scenario's
    ``take:`` entry; used with ``task.finish: present`` and a ``taker:``).

    The box's departure from the pose u1 holds is the paper's criterion on a 3-D distance: the
    separation probability (footnote 1's lower-bound model) that the measured box centre lies
    more than ``displacement`` from the desired one, over ``window_size`` motion-capture samples;
    the :class:`TakeDetectorConfig` ``detector`` decides with it.
    """

    window_size: int = 8
    """T_k of the departure's window (33 ms at 240 Hz)."""
    displacement: float = 0.003
    """delta: a departure of more than this from the held pose counts [m]."""
    noise_std: Optional[float] = None
    """Per-axis noise of the measured box centre [m]; None: the motion capture's marker noise
    over sqrt(2) (the centre is the mean of two markers)."""
    mode: str = "exact"
    """The estimator's reading of the window (``normal``, ``chi`` or ``exact``; see
    :mod:`handover_drake.criterion.stats`).  ``exact``, the test on the window's sum of
    squares, is the sharpest at d T_k = 24 (the normal reading wants >= 50); see
    docs/design.md, "The take-away", for the figures."""
    hand_markers: bool = True
    """The taker's hand wears markers (seen at the motion capture's rate and noise); False: the
    detector works from the box alone and waits longer (``detector.unmarked_dwell``)."""
    detector: TakeDetectorConfig = field(default_factory=TakeDetectorConfig)

    LIMITS: ClassVar[dict] = {"window_size": sf.integer_at_least(2), "displacement": sf.above(0),
                              "noise_std": sf.at_least(0), "mode": sf.one_of("normal", "chi", "exact")}
    """What each field accepts (checked by :meth:`validate`; ``detector`` checks its own)."""

    def validate(self, path: str = "take") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if not isinstance(self.hand_markers, bool):
            raise InputError(f"{path}.hand_markers must be true or false, got {self.hand_markers!r}")
        self.detector.validate(f"{path}.detector")


@dataclass
class TouchdownConfig:
    """How the robots know the box is down on the table (the scenario's ``touchdown:`` entry).

    With ``detect`` (the default), LOWER ends when the criterion says the box's bottom is on
    the table: the signed distance of the measured box's bottom-face centre (from its
    motion-capture pose) to the table's top plane, over ``window_size`` samples, read as a
    signed distance (:mod:`handover_drake.criterion.stats`, ``noise_model="signed"``),
    P(D <= ``contact_distance``) past ``confidence``; SETTLE starts then.  If it never comes,
    LOWER still ends at ``task.lower_duration``.  ``detect: false`` is the timed version: LOWER
    always runs its duration (figures of both in docs/design.md, "Putting the box down").
    """

    detect: bool = True
    """End LOWER on the detected touchdown (false: by the clock)."""
    window_size: int = 8
    """T_k of the touchdown's window (33 ms at 240 Hz)."""
    contact_distance: float = 0.002
    """delta: the bottom within this of the table top is down [m]."""
    confidence: float = 0.99
    """delta_p: the touchdown once P(D <= delta) exceeds it."""
    noise_std: Optional[float] = None
    """Noise of the measured bottom point's height [m]; None: the motion capture's marker noise
    over sqrt(2) (the box's position is the mean of two markers; its orientation noise hardly
    moves a point straight below its centre)."""
    mode: str = "exact"
    """The reading of the window: "normal" or "exact" (the one-sided z-test)."""

    LIMITS: ClassVar[dict] = {
        "window_size (T_k)": sf.integer_at_least(2), "contact_distance (delta)": sf.above(0),
        "confidence (delta_p)": sf.between(0, 1, low_open=True, high_open=True), "noise_std": sf.above(0),
        "mode": sf.one_of("normal", "exact"),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "touchdown") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if not isinstance(self.detect, bool):
            raise InputError(f"{path}.detect must be true or false, got {self.detect!r}")


@dataclass
class TaskConfig:
    """What happens after the take-over (see :class:`~handover_drake.handover.handover_supervisor.HandoverSupervisor`)."""

    finish: str = "place"
    """How the task ends: ``place`` (carry the box to the table, put it down, let go) or
    ``present`` (carry it to ``present_position`` and hold it there until a person takes it)."""
    present_position: Optional[list[float]] = None
    """Where ``finish: present`` holds the box (box centre, world) [m]; None: the hand-over
    zone's centre."""
    present_compliance: float = 0.3
    """Factor on u1's translational box stiffness and damping while presenting (1: as stiff as
    the carry).  Softer yields to a taker's pull sooner (figures in docs/design.md, "The
    take-away"); a 30 N push then moves the box up to about 12 cm instead of 4 (it is not
    released)."""
    present_withdrawal: list[float] = field(default_factory=lambda: [-0.1, 0.0, 0.0])
    """``finish: present``: as the paddles open off the faces they also draw back by this,
    world [m] (default: towards the robots, away from the taker's side), and the arms go home
    only once that opening is complete, so that a box pulled sideways past a paddle does not
    run into it."""
    approach_timeout: float = 4.0
    """Give up if contact has not come this long after the box entered reach [s]: the paddles
    back off, the arms go home and the person keeps the box (``inf``: wait for ever)."""
    reach_radius: float = 0.25
    """The box is in reach within this distance of the hand-over zone's centre (measured box
    centre) [m]; its first entry starts the ``approach_timeout`` clock."""
    place_position: list[float] = field(default_factory=lambda: [0.5, 0.0, 0.127])
    """Box centre when placed: on the table top (z = 0) with the box half-height 0.125 [m]."""
    lift_clearance: float = 0.08
    """Height above the place pose the box is carried to before lowering [m]."""
    load_delay: float = 0.3
    """Wait after the person let go, before the carry [s]."""
    carry_duration: float = 2.5
    """[s]."""
    lower_duration: float = 1.5
    """[s]."""
    settle_duration: float = 0.5
    """[s]."""
    press_depth: float = 0.004
    """Commanded depth below the resting height, so the table takes the weight [m]."""
    opening: float = 0.06
    """How far the paddles back off the faces when releasing [m]."""
    opening_duration: float = 1.0
    """[s]."""
    retreat_duration: float = 2.0
    """Return home after the criterion confirms the release [s]."""

    LIMITS: ClassVar[dict] = {
        "finish": sf.one_of("place", "present"), "present_position": sf.vector(3),
        "present_compliance": sf.between(0, 1, low_open=True), "present_withdrawal": sf.vector(3),
        "approach_timeout": sf.Limit(lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0,
                                     "must be > 0 (.inf: never give up)"),
        "reach_radius": sf.above(0),
        "place_position": sf.vector(3), "lift_clearance": sf.at_least(0), "load_delay": sf.at_least(0),
        "carry_duration": sf.above(0), "lower_duration": sf.above(0), "settle_duration": sf.at_least(0),
        "press_depth": sf.at_least(0), "opening": sf.above(0), "opening_duration": sf.above(0),
        "retreat_duration": sf.above(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "task") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path``: ``task.carry_duration must be > 0, got 0.0``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")


@dataclass
class GraspMonitorConfig:
    """How :class:`~handover_drake.handover.grasp_monitor.GraspMonitor` judges the grasp from
    positions only (the motion-capture box pose, the paddle points from the arms' joint angles,
    the estimator's window-mean distance)."""

    filter_time: float = 0.05
    """Time constant of the low-pass on the measured paddle offsets and distance [s] (the box
    pose's 1.4 mm noise is ~0.3 mm after it)."""
    max_lateral_offset: float = 0.03
    """Largest distance of a paddle point from its face centre along the face [m] (the pads'
    support is +-0.065 m: beyond 3 cm a paddle holds on its edge spheres)."""
    max_gap: float = 0.006
    """Largest distance of a paddle point outside its face [m]: more means the paddle has tilted
    onto its edge spheres (the drop of issue 23 showed 12 mm while still pushing 24 N)."""
    max_slip: float = 0.005
    """Largest drift of a paddle point along its face since contact mode began [m]."""
    max_distance_creep: float = 0.002
    """Largest rise of the estimator's window-mean distance since contact mode began [m]: the
    selector's separation rule fires at delta, ~3 mm above the grasp's own distance."""
    stable_time: float = 0.1
    """The checks must pass this long without a break for the grasp to be stable [s]."""

    LIMITS: ClassVar[dict] = {
        "filter_time": sf.above(0), "max_lateral_offset": sf.above(0), "max_gap": sf.above(0),
        "max_slip": sf.above(0), "max_distance_creep": sf.above(0), "stable_time": sf.at_least(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "hold.monitor") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by ``path``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")


@dataclass
class HoldConfig:
    """The HOLD phase (the scenario's ``hold:`` entry): a compliant hold while the person still
    holds, and the grasp check before the carry (see
    :class:`~handover_drake.handover.handover_supervisor.HandoverSupervisor`)."""

    translational_compliance: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    """Fraction of u1's box stiffness and damping kept along world x, y, z while the person
    still holds the box (1: stiff at the pose where contact was detected, as before).  A stiff
    hold fights the person's hand: a 3 cm sway along the grasp axis then has to be resisted by
    unequal pad forces, the paddles tilt onto their edge spheres and the box is squeezed out."""
    rotational_compliance: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    """The same for the orientation (world axes); the hand's own rotational impedance is weak, so
    the arms keep holding the box's orientation."""
    compliance_ramp: float = 0.2
    """The factors go from 1 to the compliance linearly over this time after the switch to
    contact, and back to 1 over this time after the person has let go [s] (a step of the
    damping while the box still moves bumps the planned squeeze: 31 to 49 N at the let-go)."""
    monitor: GraspMonitorConfig = field(default_factory=GraspMonitorConfig)
    """The grasp check that gates the carry."""

    LIMITS: ClassVar[dict] = {
        "translational_compliance": sf.vector(3, sf.between(0.0, 1.0)),
        "rotational_compliance": sf.vector(3, sf.between(0.0, 1.0)),
        "compliance_ramp": sf.at_least(0),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "hold") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path`` (``hold.translational_compliance ...``), then the monitor's."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        self.monitor.validate(f"{path}.monitor")

    def impedance_scale(self) -> list[float]:
        """u1's ``impedance_scale`` during the compliant hold: [rotation x y z, translation x y z]."""
        return [float(v) for v in self.rotational_compliance] + [float(v) for v in self.translational_compliance]
