"""The approach along the grasp normals: pre-grasp, align, close, back off (no Drake, pure Python).

The virtual-object planner of Appendix A places each paddle's target on the virtual object's
grasp point, moved out along the face normal by an offset c.  The paper's planner closes c
with the coordination gamma alone (``standoff + opening (1 - gamma)``), so a box that arrives
fast or from the side is met by the paddles while they still move sideways, and is hit by an
edge or the back of a paddle.  :class:`NormalApproach` drives each paddle's offset c_i with a
two-state machine instead, shared by the pair:

- ``PREGRASP``: c_i follows the pre-grasp offset ``pregrasp_standoff + opening (1 - gamma)``
  (the paddles start where they are and hover ``pregrasp_standoff`` outside the faces once the
  box is in the zone).  Meanwhile each paddle keeps out of the *measured* box, inflated by
  ``clearance`` (``clearance_normal`` along the grasp axis): while a paddle is inside that
  inflated box, its target is held outside the inflated box's face the paddle is nearest to
  (:func:`keep_out_offset`), so the paddle slides around the box instead of cutting through it.
  The virtual object lags the box while gamma < 1, and a box that arrives from the side would
  otherwise sweep into a paddle waiting at the virtual face, or meet it with a paddle's edge.
- ``CLOSE``: entered when both paddles have been aligned for ``align_dwell`` seconds: lateral
  offset from the face centre <= ``lateral_tolerance``, normal gap <= ``pregrasp_standoff +
  gap_tolerance``, speed relative to the box <= ``speed_tolerance`` (the relative velocity
  low-passed over ``relative_speed_time``, so a paddle that moves with a moving box is aligned
  while the box estimate's noise is not taken for relative motion), the virtual box's
  orientation within ``orientation_tolerance`` of the measured one, and gamma >=
  ``coordination_threshold``.  Both offsets then go to the planner's ``standoff`` (the final
  depth, negative = inside the face): at most at ``closing_speed``, slowing down smoothly
  (``closing_gain``) to ``touch_speed``, which they keep through the last ``touch_zone`` and
  into the face, so the pads touch at ``touch_speed``; at the standoff the closing stops.
- Back off: in ``CLOSE``, any of the wider limits (``backoff_lateral``, ``backoff_orientation``,
  ``backoff_speed`` on the tangential relative speed, ``backoff_coordination`` on gamma)
  returns to ``PREGRASP``: the paddles retreat to the pre-grasp offset (at most at
  ``retreat_speed``) and must align again, for the dwell, before the next closing.

Why a state machine and not a smooth gating: the decision "close now" has to be held while the
paddles close (their own approach would otherwise change the alignment measures and so the
gate), with hysteresis between the entry and back-off limits; a two-state machine with a dwell
says that in a few lines.  Smoothness is restored downstream: each c_i is the state of a
velocity- and acceleration-limited second-order filter towards the reference the state sets,
so the planner's targets (c_i, its rate and acceleration) stay C^1 through every transition.

Why one machine for the pair: the box is held compliantly by the person; a paddle that closes
alone pushes the box away from itself, towards the other, and the first paddle's lateral error
is the box's.  Closing both together from the same offset makes them touch together.
"""

# No ``from __future__ import annotations``: NormalApproachParameters is read by yaml_load_typed.
import math
from typing import ClassVar, Optional
from dataclasses import dataclass, field

from handover_drake import scenario_file as sf
from handover_drake.errors import InputError

__all__ = ["NormalApproachParameters", "NormalApproach", "PREGRASP", "CLOSE", "face_errors", "keep_out_offset",
           "smooth_relative_velocity"]

PREGRASP = 0.0
"""Phase: hover at the pre-grasp offset (also the phase after a back-off)."""
CLOSE = 1.0
"""Phase: close along the normals to the planner's standoff."""


@dataclass
class NormalApproachParameters:
    """Limits and speeds of the along-the-normal approach (see :class:`NormalApproach`)."""

    pregrasp_standoff: float = 0.06
    """Gap kept outside each face before closing, along its normal [m] (>= 0.05)."""
    lateral_tolerance: float = 0.01
    """Largest lateral offset of a paddle from its face centre at which closing may start [m]."""
    gap_tolerance: float = 0.02
    """A paddle counts as arrived at its pre-grasp when its normal gap is <= pregrasp_standoff
    plus this [m]."""
    speed_tolerance: float = 0.05
    """Largest speed of a paddle relative to the box at which closing may start [m/s]."""
    orientation_tolerance: float = 0.087
    """Largest angle between the virtual box's orientation (the paddles' reference) and the
    measured box's at which closing may start [rad] (5 degrees)."""
    coordination_threshold: float = 0.98
    """gamma needed to close (the virtual object then follows the box, not x_I)."""
    align_dwell: float = 0.1
    """All the entry limits must hold this long before closing starts [s]."""
    backoff_lateral: float = 0.03
    """Lateral offset beyond which a closing pair backs off to the pre-grasp [m]."""
    backoff_orientation: float = 0.17
    """Orientation error beyond which a closing pair backs off [rad] (10 degrees)."""
    backoff_speed: float = 0.2
    """Tangential speed of a paddle relative to the box beyond which it backs off [m/s]."""
    backoff_coordination: float = 0.9
    """gamma below which a closing pair backs off (the box is leaving the zone)."""
    closing_speed: float = 0.1
    """Largest closing speed along the normal [m/s]."""
    closing_gain: float = 5.0
    """Between the pre-grasp and the touch zone the closing speed is touch_speed + closing_gain
    x (c - touch_zone), at most closing_speed [1/s]: it slows down smoothly towards the face."""
    touch_zone: float = 0.008
    """Within this offset outside the face (c <= touch_zone) the paddles close at touch_speed,
    so they touch at it whatever the small errors of the box estimate [m]."""
    touch_speed: float = 0.05
    """Closing speed in the touch zone, down to the planner's standoff, where the closing stops
    [m/s].  Drake's (near-rigid) pad contact stops the paddle's reflected mass within about a
    time step, so the impact force grows with this speed."""
    tracking_gain: float = 10.0
    """Gain of the offset towards the pre-grasp reference [1/s]."""
    retreat_speed: float = 0.5
    """Largest speed of the offset while not closing (pre-grasp tracking, back-off) [m/s]."""
    acceleration_limit: float = 5.0
    """Largest |c_ddot| [m/s^2]."""
    smoothing_gain: float = 30.0
    """c_ddot = smoothing_gain x (c_dot_desired - c_dot), clipped [1/s]."""
    box_half_size: list[float] = field(default_factory=lambda: [0.1325, 0.1825, 0.125])
    """The box's half-extents along its own x, y, z [m] (the grasp axis is the one the grasp
    frames' normals point along)."""
    clearance: float = 0.12
    """How far the pre-grasping paddles keep out of the box across the grasp axis [m]: the
    paddle plate's half-diagonal (0.106 m) and a margin."""
    clearance_normal: float = 0.05
    """How far they keep out along the grasp axis [m] (less than pregrasp_standoff, so a paddle
    at its pre-grasp is outside)."""
    clearance_gain: float = 60.0
    """Bandwidth of the critically damped filter that smooths the keep-out offsets [1/s]."""
    clearance_lookahead: float = 0.0
    """The keep-out rule looks at the box where it will be this much later, at its estimated
    velocity, so a paddle moves aside before a fast box reaches it (and the filter's lag is
    covered) [s]."""

    dodge_speed: Optional[float] = None
    """None (default): off.  Given [m/s]: while the box moves faster than this, a pre-grasping
    paddle that lies in the box's path over the next ``dodge_horizon`` seconds has its target
    moved sideways out of that path (perpendicular to the box's velocity, see
    :func:`dodge_offset`), instead of along the box's own axes: a box carried fast past a
    waiting paddle (a walk from behind an arm) otherwise runs into its plate."""
    dodge_horizon: float = 0.4
    """How far ahead along its velocity the box's path counts for the dodge [s]."""
    relative_speed_time: float = 0.0
    """Time constant of the low-pass filter on each paddle's velocity relative to the box that
    the gate and the back-off judge [s]; 0: unfiltered.  The relative velocity is the commanded
    paddle's minus the box estimate's, whose noise (a few cm/s at a filter bandwidth that
    follows a swaying hand) is not relative motion: averaged over about the dwell it is the
    drift of the paddle against the box, which is what the gate is about
    (:func:`smooth_relative_velocity`)."""

    LIMITS: ClassVar[dict] = {
        "pregrasp_standoff": sf.at_least(0.05),
        **{name: sf.above(0) for name in (
            "lateral_tolerance", "gap_tolerance", "speed_tolerance", "orientation_tolerance", "closing_speed",
            "closing_gain", "touch_zone", "touch_speed", "tracking_gain", "retreat_speed", "acceleration_limit",
            "smoothing_gain", "clearance", "clearance_normal", "clearance_gain", "dodge_speed", "dodge_horizon")},
        "clearance_lookahead": sf.at_least(0), "align_dwell": sf.at_least(0),
        "relative_speed_time": sf.between(0, 1),
        "box_half_size": sf.vector(3, sf.above(0)),
    }
    """What each field accepts (checked by :meth:`validate`, with the relations between them)."""

    def validate(self, path: str = "approach") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path`` (the scenario's is ``free_space.approach``)."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        for wide, narrow in (("backoff_lateral", "lateral_tolerance"), ("backoff_orientation", "orientation_tolerance"),
                             ("backoff_speed", "speed_tolerance")):
            if not getattr(self, wide) > getattr(self, narrow):
                raise InputError(f"{path}.{wide} must exceed {path}.{narrow} (hysteresis), got {getattr(self, wide)!r}")
        if not 0.0 <= self.backoff_coordination < self.coordination_threshold <= 1.0:
            raise InputError(f"{path}: need 0 <= backoff_coordination < coordination_threshold <= 1, got "
                             f"{self.backoff_coordination!r} and {self.coordination_threshold!r}")
        if not self.clearance_normal < self.pregrasp_standoff:
            raise InputError(f"{path}.clearance_normal must be < {path}.pregrasp_standoff ({self.pregrasp_standoff!r}), "
                             f"got {self.clearance_normal!r}")


def face_errors(p, v, face, normal_in, axis_x, axis_y, v_box):
    """A paddle point against a box face, on 3-sequences of floats (world).

    ``face``: the face centre; ``normal_in``: its unit normal into the box; ``axis_x``,
    ``axis_y``: the face's in-plane unit axes; ``v_box``: the box's velocity.  Returns
    ``(gap, lateral_x, lateral_y, relative_speed, tangential_speed)``: the normal gap (positive
    outside the face), the lateral offsets along the face axes, and the paddle's speed relative
    to the box (all of it, and its in-plane part) [m, m/s].
    """
    d = [p[k] - face[k] for k in range(3)]
    gap = -(d[0] * normal_in[0] + d[1] * normal_in[1] + d[2] * normal_in[2])
    lx = d[0] * axis_x[0] + d[1] * axis_x[1] + d[2] * axis_x[2]
    ly = d[0] * axis_y[0] + d[1] * axis_y[1] + d[2] * axis_y[2]
    w = [v[k] - v_box[k] for k in range(3)]
    wn = w[0] * normal_in[0] + w[1] * normal_in[1] + w[2] * normal_in[2]
    speed2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    return gap, lx, ly, math.sqrt(speed2), math.sqrt(max(0.0, speed2 - wn * wn))


def smooth_relative_velocity(w_filtered, w, h: float, time_constant: float):
    """One tick of the first-order low-pass on a relative velocity (3-sequences, world).

    ``w_filtered``: the filter's value after the last tick (None: none yet, start at ``w``);
    ``w``: this tick's paddle-minus-box velocity; ``h``: the tick [s]; ``time_constant`` [s]
    (0: no filtering).  Exact discretization of w_f' = (w - w_f) / time_constant for ``w``
    held over the tick, so it is stable at any tick.  Returns the new value (a list of 3).
    """
    if w_filtered is None or time_constant <= 0.0:
        return [float(c) for c in w]
    k = 1.0 - math.exp(-h / time_constant)
    return [w_filtered[j] + k * (w[j] - w_filtered[j]) for j in range(3)]


def keep_out_offset(paddle, target, half_size):
    """The shift of ``target`` that keeps a paddle at ``paddle`` out of a box (box frame, 3-sequences).

    ``half_size``: the inflated box's half-extents.  While the paddle is inside it, the target's
    coordinate along the axis of the paddle's shallowest penetration is held outside the face
    the paddle is nearest to (the paddle may still slide along the other two axes); otherwise,
    and when the target is already outside along that axis, no shift.  Returns the shift (3).
    """
    depths = [half_size[k] - abs(paddle[k]) for k in range(3)]
    if min(depths) <= 0.0:
        return (0.0, 0.0, 0.0)
    axis = depths.index(min(depths))
    side = 1.0 if paddle[axis] >= 0.0 else -1.0
    shift = [0.0, 0.0, 0.0]
    shift[axis] = side * max(0.0, half_size[axis] - side * target[axis])
    return tuple(shift)


def dodge_offset(paddle, target, velocity, axes, half_size, horizon: float, side):
    """The sideways shift of ``target`` that takes a paddle out of a moving box's path (world
    3-sequences, both relative to the box centre; ``velocity`` the box's, nonzero).

    ``axes``: the box's x, y, z axes in world (three 3-sequences); ``half_size``: the inflated
    box's half-extents along them.  The path is the box swept along its velocity from now to
    ``horizon`` seconds ahead.  When the paddle lies in it (within the box's support along the
    velocity behind, up to the swept length ahead, and closer to the path's centre line than the
    box's support across it), the target's component across the path, away from the line, is
    held at that support; otherwise no shift.  ``side`` (3) picks the direction for a paddle
    right on the line.  Returns the shift (3).
    """
    speed = math.sqrt(sum(c * c for c in velocity))
    u = [c / speed for c in velocity]
    along = sum(paddle[k] * u[k] for k in range(3))
    support = lambda d: sum(h * abs(sum(a[k] * d[k] for k in range(3))) for h, a in zip(half_size, axes))  # noqa: E731
    if not -support(u) < along < support(u) + speed * horizon:
        return (0.0, 0.0, 0.0)
    across = [paddle[k] - along * u[k] for k in range(3)]
    distance = math.sqrt(sum(c * c for c in across))
    direction, length = across, distance
    if distance < 1e-6:  # on the centre line: the side of ``side``
        along_side = sum(side[k] * u[k] for k in range(3))
        direction = [side[k] - along_side * u[k] for k in range(3)]
        length = math.sqrt(sum(c * c for c in direction))
        if length < 1e-9:
            return (0.0, 0.0, 0.0)
    n = [c / length for c in direction]
    width = support(n)
    if distance >= width:
        return (0.0, 0.0, 0.0)
    target_across = sum(target[k] * n[k] for k in range(3))
    push = max(0.0, width - target_across)
    return tuple(push * n[k] for k in range(3))


class NormalApproach:
    """The along-the-normal approach of both paddles (see the module docstring).

    State (a list of floats, kept by the caller, e.g. in a LeafSystem's discrete state):
    ``[phase, aligned_since, c_L, c_dot_L, c_R, c_dot_R]``; ``aligned_since`` is NaN while not
    aligned.  :meth:`initial_state` makes one; :meth:`step` advances it by one tick.
    """

    STATE_SIZE = 6

    def __init__(self, parameters: NormalApproachParameters, standoff: float):
        parameters.validate()
        self.parameters = parameters
        self.standoff = float(standoff)
        """The final offset the closing goes to [m] (the planner's ``standoff``)."""

    def initial_state(self, offset: float) -> list:
        """Both paddles at ``offset`` (at rest), in ``PREGRASP``."""
        return [PREGRASP, math.nan, float(offset), 0.0, float(offset), 0.0]

    def aligned(self, errors, orientation_error: float, gamma: float) -> bool:
        """The entry condition of ``CLOSE`` at one instant; ``errors`` are both paddles'
        :func:`face_errors`."""
        p = self.parameters
        if gamma < p.coordination_threshold or orientation_error > p.orientation_tolerance:
            return False
        for gap, lx, ly, speed, _ in errors:
            if math.hypot(lx, ly) > p.lateral_tolerance or gap > p.pregrasp_standoff + p.gap_tolerance:
                return False
            if speed > p.speed_tolerance:
                return False
        return True

    def must_back_off(self, errors, orientation_error: float, gamma: float) -> bool:
        """The back-off condition while closing."""
        p = self.parameters
        if gamma < p.backoff_coordination or orientation_error > p.backoff_orientation:
            return True
        return any(math.hypot(lx, ly) > p.backoff_lateral or tangential > p.backoff_speed
                   for _, lx, ly, _, tangential in errors)

    def step(self, state, t: float, h: float, errors, orientation_error: float, gamma: float,
             pregrasp_offset: float, pregrasp_rate: float) -> list:
        """Advance ``state`` (in place) over one tick of length ``h`` at time ``t``.

        ``errors``: both paddles' :func:`face_errors`; ``orientation_error``: virtual vs measured
        box [rad]; ``pregrasp_offset`` / ``pregrasp_rate``: the pre-grasp offset
        ``pregrasp_standoff + opening (1 - gamma)`` and its time derivative.  Returns the
        offsets' accelerations ``[c_ddot_L, c_ddot_R]`` over the tick.
        """
        p = self.parameters
        if state[0] == PREGRASP:
            if self.aligned(errors, orientation_error, gamma):
                if state[1] != state[1]:
                    state[1] = t
                if t - state[1] >= p.align_dwell - 1e-12:
                    state[0] = CLOSE
            else:
                state[1] = math.nan
        elif self.must_back_off(errors, orientation_error, gamma):
            state[0], state[1] = PREGRASP, math.nan
        accelerations = []
        for i in range(2):
            c, c_dot = state[2 + 2 * i], state[3 + 2 * i]
            if state[0] == CLOSE:
                if c > self.standoff:
                    desired = -min(p.closing_speed, p.touch_speed + p.closing_gain * max(0.0, c - p.touch_zone))
                else:  # closed: hold at the standoff
                    desired = p.closing_gain * (self.standoff - c)
            else:
                desired = pregrasp_rate + p.tracking_gain * (pregrasp_offset - c)
                desired = max(-p.retreat_speed, min(p.retreat_speed, desired))
            c_ddot = p.smoothing_gain * (desired - c_dot)
            c_ddot = max(-p.acceleration_limit, min(p.acceleration_limit, c_ddot))
            c_dot += h * c_ddot
            state[2 + 2 * i], state[3 + 2 * i] = c + h * c_dot, c_dot
            accelerations.append(c_ddot)
        return accelerations
