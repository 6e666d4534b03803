"""HandoverSupervisor: the task sequence around the transition rule (hold, carry, place, let go)."""

import math
from enum import IntEnum

import numpy as np

from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.handover.config import HoldConfig, TaskConfig
from handover_drake.rotations import (
    quaternion_conjugate,
    quaternion_multiply,
    quaternion_to_rotation_vector,
    rotation_vector_to_quaternion,
)
from handover_drake.leaf_system import LeafSystem


class Phase(IntEnum):
    """Task phases, in order; the ``phase`` output carries the value."""

    APPROACH = 0  # free mode: the arms reach for the moving box
    HOLD = 1  # contact mode, the person still holds: a compliant hold, then hold still until the carry
    CARRY = 2  # the person has let go: carry the box above the place pose
    LOWER = 3  # put it down
    SETTLE = 4  # let the table take the weight
    RELEASE = 5  # open the paddles (until the selector reports free mode)
    RETREAT = 6  # contact is confidently broken: return the arms home
    GAVE_UP = 7  # no contact within approach_timeout of the box entering reach: back off, go home
    PRESENT = 8  # task.finish "present": hold the box at the present pose until a person takes it


# The phases as plain ints for the per-tick code: reading an IntEnum member through its class
# costs about a microsecond here, and a tick reads several.
_APPROACH, _HOLD, _CARRY, _LOWER, _SETTLE, _RELEASE, _RETREAT, _GAVE_UP, _PRESENT = (int(p) for p in Phase)


class HandoverSupervisor(LeafSystem):
    """Sequences the hand-over; the transition itself stays with the selector.

    It never decides contact: it reads the selector's ``mode``.  APPROACH turns into HOLD when
    the mode becomes 1; CARRY starts ``load_delay`` s after the person has let go
    (``carrier_released``), and not before the grasp is stable (``grasp_stable``, from the
    :class:`~handover_drake.handover.grasp_monitor.GraspMonitor`: a slipping or off-centre
    grasp is held longer, never carried); CARRY, LOWER and SETTLE follow their durations; RELEASE commands the
    opening of the paddles; RETREAT starts when the selector reports free mode again, i.e. when
    the break of contact is confirmed by the criterion, not by the clock.

    A person who never lets the robots take the box is not waited for: APPROACH turns into
    GAVE_UP when no contact has come ``approach_timeout`` s after the measured box first came
    within ``reach_radius`` of ``reach_centre`` (the hand-over zone's centre).  GAVE_UP commands
    the release (the paddles back off along their normals by ``opening``, over
    ``opening_duration``), then the retreat (home); it is final: a contact mode after it is not
    a grasp, and the person keeps the box.

    With ``finish: present`` (paper Fig. 4 g-h) the carry goes to ``present_position`` (default:
    the hand-over zone's centre, ``reach_centre``) instead of above the place pose, and PRESENT
    holds the box there until ``take`` turns 1 (a person has it,
    :class:`~handover_drake.handover.take_detector.TakeDetector`): then RELEASE opens the
    paddles and RETREAT follows as after placing.  While presenting, u1's translational
    stiffness and damping are scaled by ``present_compliance`` (``impedance_scale``), so the box
    yields to a pull: it leaves the held pose sooner, against less resistance.

    The desired box motion is a minimum-jerk path in position and a slerp in orientation from
    the held pose to upright (yaw kept) above the place pose, then straight down to
    ``press_depth`` below the resting height, so the table takes the weight before the release.
    The place pose, the delay and the durations are the task's
    :class:`~handover_drake.handover.config.TaskConfig`; ``period`` is the phase logic's tick [s].

    HOLD while the person still holds is a compliant hold (``hold``,
    :class:`~handover_drake.handover.config.HoldConfig`): ``impedance_scale`` lowers u1's box
    stiffness and damping (ramped over ``compliance_ramp`` s from the switch, and back to stiff
    from the let-go), so the arms carry the box's weight and squeeze it but follow the
    person's hand instead of fighting it (a stiff hold at the pose of detection must resist a
    sway along the grasp axis with unequal pad forces, which tilts the paddles onto their edges
    until the box is squeezed out, issue 23).  When the person has let go the reference is
    re-anchored where the box is (measured) and the hold turns stiff again.

    Input ports:
        ``mode`` (1): the selector's mode.
        ``carrier_released`` (1): 1 once the person has let go.
        ``box_pose_measured`` (7): [qw qx qy qz x y z], finite (hold the last valid sample).
        ``take`` (1), optional: >= 0.5 once a person takes the presented box (unconnected: never).
        ``grasp_stable`` (1): 1 when the grasp may be carried.  Optional: unconnected = 1.
        ``touchdown`` (1), optional: >= 0.5 when the box is detected down on the table; it
            ends LOWER early (unconnected: LOWER runs its duration).
    Output ports:
        ``box_pose_desired`` (7): [qw qx qy qz x y z].
        ``box_velocity_desired`` (6): [omega; v] in world.
        ``box_acceleration_desired`` (6): [alpha; a] in world.
        ``box_reference`` (19): the three above in one vector [pose | velocity | acceleration]
            (what the hand-over wires to u1: one call a step instead of three).
        ``release_command`` (1): 1 from RELEASE on.
        ``retreat_command`` (1): 1 in RETREAT.
        ``phase`` (1): the :class:`Phase`.
        ``presenting`` (1): 1 in PRESENT (what the taker watches for).
        ``impedance_scale`` (6): factors on u1's box K and D, [rotation; translation] (world
            axes): the hold's compliance in HOLD until the person has let go, else ones.
        ``free_space_idle`` (1): 1 while u1 holds the box (contact mode before the release), when
            the free-space branch is not in control and its IK should follow the measured arms.
    """

    def __init__(self, config: TaskConfig, reach_centre, period: float = 1e-3, hold: HoldConfig | None = None):
        super().__init__()
        config.validate()
        hold = hold if hold is not None else HoldConfig()
        hold.validate()
        # The scales as tuples of floats: compared and blended every tick (numpy costs more here).
        self._compliant, self._stiff = tuple(float(f) for f in hold.impedance_scale()), (1.0,) * 6
        self._ramp = float(hold.compliance_ramp)
        # Re-anchor the orientation at the let-go only if it was compliant too (else it was held).
        self._reanchor_rotation = any(f < 1.0 for f in self._compliant[:3])
        if not period > 0:
            raise ValueError(f"HandoverSupervisor: period must be > 0, got {period!r}")
        self._reach_centre = [float(v) for v in np.asarray(reach_centre, dtype=float).reshape(3)]
        self._reach_radius = float(config.reach_radius)
        self._timeout = float(config.approach_timeout)
        self._opening_duration = float(config.opening_duration)
        self._finish = config.finish
        present = self._reach_centre if config.present_position is None else config.present_position
        self._present = np.asarray(present, dtype=float)
        self._presenting_scale = (1.0,) * 3 + (float(config.present_compliance),) * 3
        self._place = np.asarray(config.place_position, dtype=float)
        self._above = self._place + np.array([0.0, 0.0, config.lift_clearance])
        self._down = self._place - np.array([0.0, 0.0, config.press_depth])
        self._load_delay = float(config.load_delay)
        self._durations = {Phase.CARRY: float(config.carry_duration), Phase.LOWER: float(config.lower_duration),
                           Phase.SETTLE: float(config.settle_duration)}
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._released = self.DeclareVectorInputPort("carrier_released", 1)
        self._pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._take = self.DeclareVectorInputPort("take", 1)
        self._stable = self.DeclareVectorInputPort("grasp_stable", 1)
        self._touchdown = self.DeclareVectorInputPort("touchdown", 1)
        # [phase, phase start time, time the person let go (NaN), segment start pose (7), segment
        #  end pose (7), time the box first came within reach (NaN)]
        self._state = self.DeclareDiscreteState(np.concatenate([[0.0, 0.0, np.nan], np.zeros(14), [np.nan]]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # The desired pose, velocity and acceleration are computed together, once per change of
        # time, state or (in APPROACH, where the measured pose is passed through) the pose input,
        # as one port [pose (7) | velocity (6) | acceleration (6)] (Drake caches its value); the
        # hand-over reads it at every step of the hold, split into the three in C++, and the three
        # outputs of those names read slices of it.
        self._reference_port = self.DeclareVectorOutputPort(
            "box_reference", 19, self._calc_reference,
            {self.time_ticket(), self.discrete_state_ticket(self._state), self._pose.ticket()})
        ref = {self._reference_port.cache_entry().ticket()}
        self.DeclareVectorOutputPort("box_pose_desired", 7, lambda c, o: o.SetFromVector(self._reference_vector(c)[:7]), ref)
        self.DeclareVectorOutputPort("box_velocity_desired", 6, lambda c, o: o.SetFromVector(self._reference_vector(c)[7:13]), ref)
        self.DeclareVectorOutputPort("box_acceleration_desired", 6, lambda c, o: o.SetFromVector(self._reference_vector(c)[13:]), ref)
        # The phase and its two flags are state output ports: each has its own one-value group,
        # written by the update only when the phase changes, so Drake serves them from the
        # Context without calling back into Python (release_command is read every tick by the
        # release switch, retreat_command by the grasp-release planner, phase by its logger).
        self._phase_state = self.DeclareDiscreteState(np.zeros(1))
        self._release_state = self.DeclareDiscreteState(np.zeros(1))
        self._retreat_state = self.DeclareDiscreteState(np.zeros(1))
        # Its own group too, written only when it changes (u1 reads it at every plant step).
        self._scale_state = self.DeclareDiscreteState(np.ones(6))
        self.DeclareStateOutputPort("impedance_scale", self._scale_state)
        self.DeclareStateOutputPort("release_command", self._release_state)
        self.DeclareStateOutputPort("retreat_command", self._retreat_state)
        self.DeclareStateOutputPort("phase", self._phase_state)
        self._presenting_state = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("presenting", self._presenting_state)
        self.DeclareVectorOutputPort(
            "free_space_idle",
            1,
            self._calc_free_space_idle,
            {self.discrete_state_ticket(self._state), self._mode.ticket()},
        )

    def phase(self, context) -> Phase:
        """The current phase."""
        return Phase(int(context.get_discrete_state(self._state).GetAtIndex(0)))

    def _calc_free_space_idle(self, context, output) -> None:
        phase = context.get_discrete_state(self._state).GetAtIndex(0)
        output.SetAtIndex(0, float(self._mode.Eval(context)[0] >= 0.5 and not _released(phase)))

    def gave_up(self, context) -> bool:
        """Whether the robots gave up waiting for contact in ``context``'s run."""
        return self.phase(context) == Phase.GAVE_UP

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        before = s[0]
        self._advance(context, s)
        wanted = self._stiff
        if s[0] == _PRESENT:
            wanted = self._presenting_scale  # yield to a taker's pull (the box is at rest: no ramp)
        if s[0] == _HOLD:
            # Compliant while the person holds, ramping in from the switch and back out from the
            # let-go (a step of the damping with the box still moving bumps the squeeze).
            t, ramp = context.get_time(), self._ramp
            if s[2] != s[2]:
                softened = 1.0 if ramp <= 0 else min(1.0, (t - s[1]) / ramp)
            else:
                softened = 0.0 if ramp <= 0 else max(0.0, 1.0 - (t - s[2]) / ramp)
            if softened > 0.0:
                wanted = self._compliant if softened >= 1.0 else tuple(1.0 + softened * (f - 1.0) for f in self._compliant)
        scale = discrete_state.get_mutable_value(self._scale_state)
        if scale.tolist() != list(wanted):
            scale[:] = wanted
        phase = s[0]
        if phase != before:
            # The phase's own output groups follow the phase (written only on a change).
            discrete_state.get_mutable_value(self._phase_state)[0] = phase
            discrete_state.get_mutable_value(self._release_state)[0] = float(_released(phase))
            discrete_state.get_mutable_value(self._retreat_state)[0] = float(phase == _RETREAT)
            discrete_state.get_mutable_value(self._presenting_state)[0] = float(phase == _PRESENT)
        if phase == _GAVE_UP and context.get_time() - s[1] >= self._opening_duration:
            discrete_state.get_mutable_value(self._retreat_state)[0] = 1.0  # backed off: go home

    def _advance(self, context, s) -> None:
        """One tick of the phase sequence on the main state vector s, in place.  (The header is
        read once as floats, and ``mode`` only in the phases that wait for it: this runs every
        tick.)"""
        phase, start, let_go = s[:3].tolist()
        phase = int(phase)
        t = context.get_time()

        if phase == _APPROACH:
            if self._mode.Eval(context)[0] >= 0.5:
                s[0], s[1] = float(_HOLD), t
                s[3:10] = s[10:17] = self._pose.Eval(context)
                return
            entered = s[17]
            if entered != entered:
                pose = self._pose.Eval(context)
                c = self._reach_centre
                if (pose[4] - c[0]) ** 2 + (pose[5] - c[1]) ** 2 + (pose[6] - c[2]) ** 2 <= self._reach_radius ** 2:
                    s[17] = t
            elif t - entered >= self._timeout:
                s[0], s[1] = float(_GAVE_UP), t
        elif phase == _HOLD:
            if let_go != let_go and self._released.Eval(context)[0] >= 0.5:
                s[2] = let_go = t
                # The hold turns stiff from here: hold the box where it is now, not where
                # the compliant hold let the person take it.
                pose = self._pose.Eval(context)
                first = 3 if self._reanchor_rotation else 7
                s[first:10] = s[first + 7:17] = pose[first - 3:]
            if (let_go == let_go and t - let_go >= self._load_delay
                    and (not self._stable.HasValue(context) or self._stable.Eval(context)[0] >= 0.5)):
                s[0], s[1] = float(_CARRY), t
                s[10:17] = np.concatenate([_upright(s[3:7]), self._above if self._finish == "place" else self._present])
        elif phase == _LOWER and self._touchdown.HasValue(context) and self._touchdown.Eval(context)[0] >= 0.5:
            s[0], s[1] = float(_SETTLE), t  # the box is down (detected): let the table take it
            s[3:10] = s[10:17]
        elif phase in self._durations:
            if t - start >= self._durations[phase]:
                following = _PRESENT if phase == _CARRY and self._finish == "present" else phase + 1
                s[0], s[1] = float(following), t
                s[3:10] = s[10:17]
                if following == _LOWER:
                    s[14:17] = self._down
        elif phase == _RELEASE and not self._mode.Eval(context)[0] >= 0.5:
            s[0], s[1] = float(_RETREAT), t
        elif phase == _PRESENT and self._take.HasValue(context) and self._take.Eval(context)[0] >= 0.5:
            s[0], s[1] = float(_RELEASE), t  # a person has it: let go

    def _segment(self, context, s):
        """Pose, velocity, acceleration on the current segment at the context time."""
        return _split(self._segment_vector(context.get_time(), s))

    def _segment_vector(self, t, s) -> list:
        """[pose (7), velocity (6), acceleration (6)] on the current segment at time t, as one
        list of floats (scalar arithmetic: numpy calls on 3- and 4-vectors cost more than the
        arithmetic)."""
        phase = int(s[0])
        duration = self._durations.get(phase)
        if duration is None or phase == _SETTLE:
            return s[10:17].tolist() + [0.0] * 12
        x, dx, ddx = minimum_jerk((t - s[1]) / duration)
        start, end = s[3:10].tolist(), s[10:17].tolist()
        v_scale, a_scale = dx / duration, ddx / duration**2
        step = [end[k] - start[k] for k in range(4, 7)]
        p = [start[k + 4] + x * step[k] for k in range(3)]
        q, axis_angle = _slerp_floats(start[:4], end[:4], x)
        return (q + p + [c * v_scale for c in axis_angle] + [c * v_scale for c in step]
                + [c * a_scale for c in axis_angle] + [c * a_scale for c in step])

    def _calc_reference(self, context, output) -> None:
        """[pose (7) | velocity (6) | acceleration (6)] desired at the context time."""
        s = context.get_discrete_state(self._state).get_value()
        if int(s[0]) in (_APPROACH, _GAVE_UP):  # nothing held: the measured pose
            ref = np.zeros(19)
            ref[:7] = self._pose.Eval(context)
        else:
            ref = self._segment_vector(context.get_time(), s)
        output.SetFromVector(ref)

    def _reference_vector(self, context) -> np.ndarray:
        return self._reference_port.Eval(context)

    def _reference(self, context):
        """(pose (7), velocity (6), acceleration (6)) desired at the context time (copies)."""
        return _split(self._reference_vector(context))


def _released(phase) -> bool:
    """Whether the paddles are to open in ``phase``: after placing, after a take, at a give-up."""
    return phase in (_RELEASE, _RETREAT, _GAVE_UP)


def _split(ref):
    ref = np.array(ref, dtype=float)
    return ref[:7], ref[7:13], ref[13:]


def _upright(q):
    """The quaternion with the same yaw as q and no roll or pitch."""
    w, x, y, z = q
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _slerp(q0, q1, s):
    """Spherical interpolation q0 -> q1 at fraction s; also the world rotation vector q0 -> q1."""
    q, axis_angle = _slerp_floats(list(map(float, q0)), list(map(float, q1)), s)
    return np.array(q), np.array(axis_angle)


def _slerp_floats(q0, q1, s):
    """:func:`_slerp` on lists of floats (returns two lists)."""
    w, x, y, z = q0
    n0 = math.sqrt(w * w + x * x + y * y + z * z)
    a = [c / n0 for c in q0]
    # The relative rotation in world axes, q1 = dq q0, as a rotation vector of angle <= pi (q1's
    # sign does not matter: the log picks the shorter way); then a fraction s of it from q0.
    axis_angle = quaternion_to_rotation_vector(quaternion_multiply(q1, quaternion_conjugate(a)))
    q = quaternion_multiply(rotation_vector_to_quaternion([s * c for c in axis_angle]), a)
    return list(q), list(axis_angle)
