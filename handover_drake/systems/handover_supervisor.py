"""HandoverSupervisor: the task sequence around the transition rule (hold, carry, place, let go)."""

import math
from enum import IntEnum

import numpy as np
from pydrake.systems.framework import LeafSystem

from handover_drake.systems.human_carrier import minimum_jerk
from handover_drake.systems.virtual_object_planner import quat_multiply


class Phase(IntEnum):
    """Task phases, in order; the ``phase`` output carries the value."""

    APPROACH = 0  # free mode: the arms reach for the moving box
    HOLD = 1  # contact mode, the person still holds: keep the box where contact was detected
    CARRY = 2  # the person has let go: carry the box above the place pose
    LOWER = 3  # put it down
    SETTLE = 4  # let the table take the weight
    RELEASE = 5  # open the paddles (until the selector reports free mode)
    RETREAT = 6  # contact is confidently broken: return the arms home


class HandoverSupervisor(LeafSystem):
    """Sequences the hand-over; the transition itself stays with the selector.

    It never decides contact: it reads the selector's ``mode``.  APPROACH turns into HOLD when
    the mode becomes 1; CARRY starts ``load_delay`` s after the person has let go
    (``carrier_released``); CARRY, LOWER and SETTLE follow their durations; RELEASE commands the
    opening of the paddles; RETREAT starts when the selector reports free mode again, i.e. when
    the break of contact is confirmed by the criterion, not by the clock.

    The desired box motion is a minimum-jerk path in position and a slerp in orientation from
    the held pose to upright (yaw kept) above the place pose, then straight down to
    ``press_depth`` below the resting height, so the table takes the weight before the release.

    Input ports:
        ``mode`` (1): the selector's mode.
        ``carrier_released`` (1): 1 once the person has let go.
        ``box_pose_measured`` (7): [qw qx qy qz x y z], finite (hold the last valid sample).
    Output ports:
        ``box_pose_desired`` (7): [qw qx qy qz x y z].
        ``box_velocity_desired`` (6): [omega; v] in world.
        ``box_acceleration_desired`` (6): [alpha; a] in world.
        ``release_command`` (1): 1 from RELEASE on.
        ``retreat_command`` (1): 1 in RETREAT.
        ``phase`` (1): the :class:`Phase`.
    """

    def __init__(
        self,
        place_position,
        period: float = 1e-3,
        lift_clearance: float = 0.08,
        load_delay: float = 0.3,
        carry_duration: float = 2.5,
        lower_duration: float = 1.5,
        settle_duration: float = 0.5,
        press_depth: float = 0.004,
    ):
        super().__init__()
        for name, value in dict(period=period, carry_duration=carry_duration, lower_duration=lower_duration).items():
            if not value > 0:
                raise ValueError(f"HandoverSupervisor: {name} must be > 0, got {value!r}")
        self._place = np.asarray(place_position, dtype=float)
        self._above = self._place + np.array([0.0, 0.0, lift_clearance])
        self._down = self._place - np.array([0.0, 0.0, press_depth])
        self._load_delay = float(load_delay)
        self._durations = {Phase.CARRY: float(carry_duration), Phase.LOWER: float(lower_duration),
                           Phase.SETTLE: float(settle_duration)}
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._released = self.DeclareVectorInputPort("carrier_released", 1)
        self._pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        # [phase, phase start time, time the person let go (NaN), segment start pose (7), segment end pose (7)]
        self._state = self.DeclareDiscreteState(np.concatenate([[0.0, 0.0, np.nan], np.zeros(14)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        deps = {self.time_ticket(), self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("box_pose_desired", 7, lambda c, o: o.SetFromVector(self._reference(c)[0]), deps)
        self.DeclareVectorOutputPort("box_velocity_desired", 6, lambda c, o: o.SetFromVector(self._reference(c)[1]), deps)
        self.DeclareVectorOutputPort("box_acceleration_desired", 6, lambda c, o: o.SetFromVector(self._reference(c)[2]), deps)
        self.DeclareVectorOutputPort("release_command", 1, lambda c, o: o.SetAtIndex(0, float(self.phase(c) >= Phase.RELEASE)), deps)
        self.DeclareVectorOutputPort("retreat_command", 1, lambda c, o: o.SetAtIndex(0, float(self.phase(c) == Phase.RETREAT)), deps)
        self.DeclareVectorOutputPort("phase", 1, lambda c, o: o.SetAtIndex(0, float(self.phase(c))), deps)

    def phase(self, context) -> Phase:
        """The current phase."""
        return Phase(int(context.get_discrete_state(self._state).GetAtIndex(0)))

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        phase, start = Phase(int(s[0])), s[1]
        t = context.get_time()
        contact = self._mode.Eval(context)[0] >= 0.5

        if phase == Phase.APPROACH and contact:
            s[0], s[1] = float(Phase.HOLD), t
            s[3:10] = s[10:17] = self._pose.Eval(context)
        elif phase == Phase.HOLD:
            if s[2] != s[2] and self._released.Eval(context)[0] >= 0.5:
                s[2] = t
            if s[2] == s[2] and t - s[2] >= self._load_delay:
                s[0], s[1] = float(Phase.CARRY), t
                s[10:17] = np.concatenate([_upright(s[3:7]), self._above])
        elif phase in self._durations and t - start >= self._durations[phase]:
            following = Phase(phase + 1)
            s[0], s[1] = float(following), t
            s[3:10] = s[10:17]
            if following == Phase.LOWER:
                s[14:17] = self._down
        elif phase == Phase.RELEASE and not contact:
            s[0], s[1] = float(Phase.RETREAT), t

    def _segment(self, context, s):
        """Pose, velocity, acceleration on the current segment at the context time."""
        phase = Phase(int(s[0]))
        start_pose, end_pose = s[3:10], s[10:17]
        duration = self._durations.get(phase)
        if duration is None or phase == Phase.SETTLE:
            return end_pose.copy(), np.zeros(6), np.zeros(6)
        tau = (context.get_time() - s[1]) / duration
        x, dx, ddx = minimum_jerk(tau)
        step = end_pose[4:] - start_pose[4:]
        p = start_pose[4:] + x * step
        v = dx / duration * step
        a = ddx / duration**2 * step
        q, axis_angle = _slerp(start_pose[:4], end_pose[:4], x)
        w = axis_angle * dx / duration
        alpha = axis_angle * ddx / duration**2
        return np.concatenate([q, p]), np.concatenate([w, v]), np.concatenate([alpha, a])

    def _reference(self, context):
        s = context.get_discrete_state(self._state).get_value()
        if Phase(int(s[0])) == Phase.APPROACH:
            return self._pose.Eval(context).copy(), np.zeros(6), np.zeros(6)
        return self._segment(context, s)


def _upright(q):
    """The quaternion with the same yaw as q and no roll or pitch."""
    w, x, y, z = q
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _slerp(q0, q1, s):
    """Spherical interpolation q0 -> q1 at fraction s; also the world rotation vector q0 -> q1."""
    q0 = np.asarray(q0) / np.linalg.norm(q0)
    q1 = np.asarray(q1) / np.linalg.norm(q1)
    if np.dot(q0, q1) < 0:
        q1 = -q1
    # Relative rotation in world axes: q1 = dq * q0.
    dq = quat_multiply(q1, np.array([q0[0], -q0[1], -q0[2], -q0[3]]))
    angle = 2.0 * math.atan2(np.linalg.norm(dq[1:]), dq[0])
    axis = dq[1:] / np.linalg.norm(dq[1:]) if angle > 1e-12 else np.zeros(3)
    step = np.concatenate([[math.cos(s * angle / 2)], math.sin(s * angle / 2) * axis])
    return quat_multiply(step, q0), axis * angle
