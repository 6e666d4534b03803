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

import numpy as np

from handover_drake import scenario_file as sf
from handover_drake.errors import InputError
from handover_drake.kernel_mode import kernel

__all__ = ["NormalApproachParameters", "NormalApproach", "PREGRASP", "CLOSE", "face_errors", "keep_out_offset",
           "dodge_offset", "smooth_relative_velocity", "relative_velocity_step", "pack_approach_constants",
           "approach_step"]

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


@kernel
def face_errors(p, v, face, normal_in, axis_x, axis_y, v_box):
    """A paddle point against a box face, on 3-sequences of floats (world).

    ``face``: the face centre; ``normal_in``: its unit normal into the box; ``axis_x``,
    ``axis_y``: the face's in-plane unit axes; ``v_box``: the box's velocity.  Returns
    ``(gap, lateral_x, lateral_y, relative_speed, tangential_speed)``: the normal gap (positive
    outside the face), the lateral offsets along the face axes, and the paddle's speed relative
    to the box (all of it, and its in-plane part) [m, m/s].
    """
    d0, d1, d2 = p[0] - face[0], p[1] - face[1], p[2] - face[2]
    gap = -(d0 * normal_in[0] + d1 * normal_in[1] + d2 * normal_in[2])
    lx = d0 * axis_x[0] + d1 * axis_x[1] + d2 * axis_x[2]
    ly = d0 * axis_y[0] + d1 * axis_y[1] + d2 * axis_y[2]
    w0, w1, w2 = v[0] - v_box[0], v[1] - v_box[1], v[2] - v_box[2]
    wn = w0 * normal_in[0] + w1 * normal_in[1] + w2 * normal_in[2]
    speed2 = w0 * w0 + w1 * w1 + w2 * w2
    return gap, lx, ly, math.sqrt(speed2), math.sqrt(max(0.0, speed2 - wn * wn))


@kernel
def relative_velocity_step(w_filtered, w, h, time_constant):
    """One tick of the first-order low-pass on a relative velocity (3-tuples of floats, world),
    once started: ``w_filtered`` its value after the last tick, ``w`` this tick's input, ``h`` the
    tick [s], ``time_constant`` [s] (0: no filtering, the result is ``w``).  Exact
    discretization of w_f' = (w - w_f) / time_constant for ``w`` held over the tick, so it is
    stable at any tick.  Returns the new value (3-tuple)."""
    if time_constant <= 0.0:
        return (w[0], w[1], w[2])
    k = 1.0 - math.exp(-h / time_constant)
    return (w_filtered[0] + k * (w[0] - w_filtered[0]), w_filtered[1] + k * (w[1] - w_filtered[1]),
            w_filtered[2] + k * (w[2] - w_filtered[2]))


def smooth_relative_velocity(w_filtered, w, h: float, time_constant: float):
    """:func:`relative_velocity_step` on any 3-sequences; ``w_filtered`` None: none yet, the
    filter starts at ``w``.  Returns the new value (a list of 3)."""
    w = tuple(float(c) for c in w)
    if w_filtered is None:
        return list(w)
    return list(relative_velocity_step(tuple(float(c) for c in w_filtered), w, float(h), float(time_constant)))


@kernel
def keep_out_offset(paddle, target, half_size):
    """The shift of ``target`` that keeps a paddle at ``paddle`` out of a box (box frame, 3-sequences).

    ``half_size``: the inflated box's half-extents.  While the paddle is inside it, the target's
    coordinate along the axis of the paddle's shallowest penetration is held outside the face
    the paddle is nearest to (the paddle may still slide along the other two axes); otherwise,
    and when the target is already outside along that axis, no shift.  Returns the shift (3).
    """
    axis, depth = 0, half_size[0] - abs(paddle[0])
    for k in (1, 2):
        d = half_size[k] - abs(paddle[k])
        if d < depth:  # the first of equal depths, as min() picks it
            axis, depth = k, d
    if depth <= 0.0:
        return (0.0, 0.0, 0.0)
    side = 1.0 if paddle[axis] >= 0.0 else -1.0
    shift = side * max(0.0, half_size[axis] - side * target[axis])
    if axis == 0:
        return (shift, 0.0, 0.0)
    if axis == 1:
        return (0.0, shift, 0.0)
    return (0.0, 0.0, shift)


@kernel
def _support(half_size, axes, d):
    """The half-width of a box (half-extents ``half_size`` along its world ``axes``) along the
    unit direction ``d``."""
    s = 0.0
    for j in range(3):
        a = axes[j]
        s += half_size[j] * abs(a[0] * d[0] + a[1] * d[1] + a[2] * d[2])
    return s


@kernel
def dodge_offset(paddle, target, velocity, axes, half_size, horizon, side):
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
    speed = math.sqrt(velocity[0] * velocity[0] + velocity[1] * velocity[1] + velocity[2] * velocity[2])
    u = (velocity[0] / speed, velocity[1] / speed, velocity[2] / speed)
    along = paddle[0] * u[0] + paddle[1] * u[1] + paddle[2] * u[2]
    reach = _support(half_size, axes, u)
    if not -reach < along < reach + speed * horizon:
        return (0.0, 0.0, 0.0)
    across = (paddle[0] - along * u[0], paddle[1] - along * u[1], paddle[2] - along * u[2])
    distance = math.sqrt(across[0] * across[0] + across[1] * across[1] + across[2] * across[2])
    direction, length = across, distance
    if distance < 1e-6:  # on the centre line: the side of ``side``
        along_side = side[0] * u[0] + side[1] * u[1] + side[2] * u[2]
        direction = (side[0] - along_side * u[0], side[1] - along_side * u[1], side[2] - along_side * u[2])
        length = math.sqrt(direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2])
        if length < 1e-9:
            return (0.0, 0.0, 0.0)
    n = (direction[0] / length, direction[1] / length, direction[2] / length)
    width = _support(half_size, axes, n)
    if distance >= width:
        return (0.0, 0.0, 0.0)
    push = max(0.0, width - (target[0] * n[0] + target[1] * n[1] + target[2] * n[2]))
    return (push * n[0], push * n[1], push * n[2])


# The approach's numbers as the kernels take them (pack_approach_constants), by index.
PREGRASP_STANDOFF, LATERAL_TOLERANCE, GAP_TOLERANCE, SPEED_TOLERANCE = 0, 1, 2, 3
ORIENTATION_TOLERANCE, COORDINATION_THRESHOLD, ALIGN_DWELL, BACKOFF_LATERAL = 4, 5, 6, 7
BACKOFF_ORIENTATION, BACKOFF_SPEED, BACKOFF_COORDINATION, CLOSING_SPEED = 8, 9, 10, 11
CLOSING_GAIN, TOUCH_ZONE, TOUCH_SPEED, TRACKING_GAIN, RETREAT_SPEED = 12, 13, 14, 15, 16
ACCELERATION_LIMIT, SMOOTHING_GAIN, STANDOFF = 17, 18, 19
_PACKED = ("pregrasp_standoff", "lateral_tolerance", "gap_tolerance", "speed_tolerance", "orientation_tolerance",
           "coordination_threshold", "align_dwell", "backoff_lateral", "backoff_orientation", "backoff_speed",
           "backoff_coordination", "closing_speed", "closing_gain", "touch_zone", "touch_speed", "tracking_gain",
           "retreat_speed", "acceleration_limit", "smoothing_gain")


def pack_approach_constants(parameters: NormalApproachParameters, standoff: float) -> np.ndarray:
    """The ``ap`` argument of the approach's kernels: the fields of ``parameters`` at the
    indices above, then ``standoff`` (the final offset the closing goes to)."""
    return np.array([float(getattr(parameters, name)) for name in _PACKED] + [float(standoff)])


@kernel
def approach_aligned(ap, errors, orientation_error, gamma):
    """The entry condition of ``CLOSE`` at one instant; ``errors`` (2 x 5): both paddles'
    :func:`face_errors`."""
    if gamma < ap[COORDINATION_THRESHOLD] or orientation_error > ap[ORIENTATION_TOLERANCE]:
        return False
    for i in range(2):
        if math.hypot(errors[i, 1], errors[i, 2]) > ap[LATERAL_TOLERANCE]:
            return False
        if errors[i, 0] > ap[PREGRASP_STANDOFF] + ap[GAP_TOLERANCE] or errors[i, 3] > ap[SPEED_TOLERANCE]:
            return False
    return True


@kernel
def approach_must_back_off(ap, errors, orientation_error, gamma):
    """The back-off condition while closing (``errors`` as in :func:`approach_aligned`)."""
    if gamma < ap[BACKOFF_COORDINATION] or orientation_error > ap[BACKOFF_ORIENTATION]:
        return True
    for i in range(2):
        if math.hypot(errors[i, 1], errors[i, 2]) > ap[BACKOFF_LATERAL] or errors[i, 4] > ap[BACKOFF_SPEED]:
            return True
    return False


@kernel
def approach_step(ap, state, t, h, errors, orientation_error, gamma, pregrasp_offset, pregrasp_rate):
    """Advance the approach's ``state`` (array of 6, see :class:`NormalApproach`) in place over
    one tick of length ``h`` at time ``t``.

    ``ap``: :func:`pack_approach_constants`; ``errors`` (2 x 5): both paddles'
    :func:`face_errors`; ``orientation_error``: virtual vs measured box [rad];
    ``pregrasp_offset`` / ``pregrasp_rate``: the pre-grasp offset ``pregrasp_standoff + opening
    (1 - gamma)`` and its time derivative.  Returns the offsets' accelerations
    ``(c_ddot_L, c_ddot_R)`` over the tick.
    """
    if state[0] == PREGRASP:
        if approach_aligned(ap, errors, orientation_error, gamma):
            if state[1] != state[1]:
                state[1] = t
            if t - state[1] >= ap[ALIGN_DWELL] - 1e-12:
                state[0] = CLOSE
        else:
            state[1] = math.nan
    elif approach_must_back_off(ap, errors, orientation_error, gamma):
        state[0], state[1] = PREGRASP, math.nan
    standoff = ap[STANDOFF]
    accelerations = np.empty(2)
    for i in range(2):
        c, c_dot = state[2 + 2 * i], state[3 + 2 * i]
        if state[0] == CLOSE:
            if c > standoff:
                desired = -min(ap[CLOSING_SPEED], ap[TOUCH_SPEED] + ap[CLOSING_GAIN] * max(0.0, c - ap[TOUCH_ZONE]))
            else:  # closed: hold at the standoff
                desired = ap[CLOSING_GAIN] * (standoff - c)
        else:
            desired = pregrasp_rate + ap[TRACKING_GAIN] * (pregrasp_offset - c)
            desired = max(-ap[RETREAT_SPEED], min(ap[RETREAT_SPEED], desired))
        c_ddot = ap[SMOOTHING_GAIN] * (desired - c_dot)
        c_ddot = max(-ap[ACCELERATION_LIMIT], min(ap[ACCELERATION_LIMIT], c_ddot))
        c_dot += h * c_ddot
        state[2 + 2 * i], state[3 + 2 * i] = c + h * c_dot, c_dot
        accelerations[i] = c_ddot
    return accelerations[0], accelerations[1]


class NormalApproach:
    """The along-the-normal approach of both paddles (see the module docstring).

    State (floats, kept by the caller, e.g. in a LeafSystem's discrete state):
    ``[phase, aligned_since, c_L, c_dot_L, c_R, c_dot_R]``; ``aligned_since`` is NaN while not
    aligned.  :meth:`initial_state` makes one; :meth:`step` advances it by one tick (the kernel
    :func:`approach_step`, which the planner's compiled tick calls directly).
    """

    STATE_SIZE = 6

    def __init__(self, parameters: NormalApproachParameters, standoff: float):
        parameters.validate()
        self.parameters = parameters
        self.standoff = float(standoff)
        """The final offset the closing goes to [m] (the planner's ``standoff``)."""
        self.constants = pack_approach_constants(parameters, standoff)
        """The kernels' ``ap`` (:func:`pack_approach_constants`)."""

    def initial_state(self, offset: float) -> list:
        """Both paddles at ``offset`` (at rest), in ``PREGRASP``."""
        return [PREGRASP, math.nan, float(offset), 0.0, float(offset), 0.0]

    def aligned(self, errors, orientation_error: float, gamma: float) -> bool:
        """:func:`approach_aligned`; ``errors``: both paddles' :func:`face_errors`."""
        return bool(approach_aligned(self.constants, np.array(errors, dtype=float), float(orientation_error),
                                     float(gamma)))

    def must_back_off(self, errors, orientation_error: float, gamma: float) -> bool:
        """:func:`approach_must_back_off`."""
        return bool(approach_must_back_off(self.constants, np.array(errors, dtype=float), float(orientation_error),
                                           float(gamma)))

    def step(self, state, t: float, h: float, errors, orientation_error: float, gamma: float,
             pregrasp_offset: float, pregrasp_rate: float) -> list:
        """:func:`approach_step` on a list ``state`` (changed in place); returns
        ``[c_ddot_L, c_ddot_R]``."""
        values = np.array(state, dtype=float)
        accelerations = approach_step(self.constants, values, float(t), float(h), np.array(errors, dtype=float),
                                      float(orientation_error), float(gamma), float(pregrasp_offset),
                                      float(pregrasp_rate))
        state[:] = values.tolist()
        return list(accelerations)
