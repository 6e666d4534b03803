"""HumanTaker: the person who takes the box from the robots (paper Fig. 4 h)."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce

from handover_drake.handover.config import TakerConfig
from handover_drake.handover.human_carrier import check_hand_arguments, minimum_jerk
from handover_drake.rotations import (
    quaternion_conjugate,
    quaternion_multiply,
    quaternion_to_rotation,
    quaternion_to_rotation_vector,
)
from handover_drake.leaf_system import LeafSystem

_RECORDED_HEADING_WINDOW = 0.3
"""A recorded pull is turned so that its first this-many seconds head along pull_direction [s]."""

# The state's layout: [t_present, t_grip, reach target (3), box pose at the grip (7), the grip
# point (world) at the grip (3): the pull's origin, computed once]
_T_PRESENT, _T_GRIP, _TARGET, _GRIP_POSE, _ORIGIN = 0, 1, slice(2, 5), slice(5, 12), slice(12, 15)


class HumanTaker(LeafSystem):
    """A second person's hand that reaches the box the robots present, grips it and takes it.

    What the hand does is the config's (:class:`~handover_drake.handover.config.TakerConfig`):
    ``start_delay`` s after ``presenting`` first turns 1 it reaches from ``start_position`` to
    the box's ``grip_point`` (where that point was when the reach began) over
    ``reach_duration``; on arrival, by ``action``, it grips and pulls (``take``), grips and lets
    go (``grip_and_let_go``) or pushes (``push``).

    The grip is an impedance on the box's grip point, towards the hand's target: the grip
    point where it was at the grip, plus the pull (minimum jerk of ``pull_distance`` along
    ``pull_direction``, or the recorded path: with ``path.align`` ``auto`` its motion from its
    first sample, turned about the vertical so that its first 0.3 s head along
    ``pull_direction``; with ``none`` the recorded positions themselves), critically damped with the box mass, with the
    pull's acceleration and, as the pull progresses, the box's weight as feed-forward; a
    rotational impedance holds the box's orientation at the grip.  The weight is taken over
    ``pull_duration`` for a recorded pull too.  Its gain ramps in over
    ``grip_duration`` (and out again at a let-go).  The force acts at the box's centre (two
    hands that carry the weight without tilting the box).  Before the grip and after a let-go
    or a push the hand exerts nothing; the push is a constant force.

    Parameters:
        config: the taker (checked by its ``validate()``).
        box_body_index, box_mass: the box's body in the plant and its mass [kg].
        gravity: [m/s^2]; update_period: how often the taker looks at ``presenting`` [s].
        recorded_path: the pull's path when ``config.path.file`` is set (required then, and
            only then; built with ``align: none``: this system moves and turns it).

    Input ports:
        ``box_state`` (13): [qw qx qy qz x y z, w (3), v (3)] of the box.
        ``presenting`` (1): 1 once the robots present the box (hold it still for the taker).
    Output ports:
        ``spatial_forces`` (abstract list of ExternallyAppliedSpatialForce): the hand's wrench.
        ``hand_position`` (3): where the hand is (what markers on it see): its reach and
            withdrawal paths, and while it holds the box the box's grip point [m].
        ``hand_target`` (3): where the hand is headed: as ``hand_position`` but, while holding,
            the target of the grip (where the arm moves the box to) [m].
        ``gripping`` (1): the grip's gain in [0, 1] (0: not holding the box).
        ``pulling`` (1): 1 from the pull's onset on (a take only).
        ``hand_force`` (3): the hand's force on the box [N].
    """

    def __init__(self, config: TakerConfig, box_body_index, box_mass: float, *, gravity: float = 9.81,
                 update_period: float = 1e-3, recorded_path=None):
        super().__init__()
        self._k, self._d, self._kr, self._dr = check_hand_arguments(
            "HumanTaker", config, box_mass, update_period, recorded_path)
        c = config
        self._config = c
        self._action = c.action
        self._mass, self._g = float(box_mass), float(gravity)
        self._start = [float(v) for v in c.start_position]
        self._grip_point = [float(v) for v in c.grip_point]
        direction = np.asarray(c.pull_direction, dtype=float)
        self._direction = (direction / np.linalg.norm(direction)).tolist()
        self._recorded = recorded_path
        self._yaw = self._heading_yaw(recorded_path) if recorded_path is not None else 0.0
        self._body = box_body_index
        self._box_state = self.DeclareVectorInputPort("box_state", 13)
        self._presenting = self.DeclareVectorInputPort("presenting", 1)
        self._state = self.DeclareDiscreteState(np.full(15, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(update_period, 0.0, self._update)
        deps = {self.time_ticket(), self.discrete_state_ticket(self._state), self._box_state.ticket()}
        self._applied = ExternallyAppliedSpatialForce()
        self._applied.body_index = self._body
        self._applied.p_BoBq_B = np.zeros(3)  # at the box's centre: a two-handed grip carries the weight without a tilt
        idle = ExternallyAppliedSpatialForce()  # the output while the hand exerts nothing (most of a run)
        idle.body_index = self._body
        idle.p_BoBq_B = np.zeros(3)
        idle.F_Bq_W = SpatialForce(np.zeros(6))
        self._idle_forces = [idle]
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc_forces,
            prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("hand_position", 3, self._calc_hand_position, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("hand_target", 3, self._calc_hand_target,
                                     prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort("gripping", 1, lambda c, o: o.SetAtIndex(0, self.grip(c)),
                                     prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort("pulling", 1, lambda c, o: o.SetAtIndex(0, float(self.pulling(c))),
                                     prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort("hand_force", 3, lambda c, o: o.SetFromVector(self._wrench(c)[3:]),
                                     prerequisites_of_calc=deps)

    # ----------------------------------------------------------------------------------------
    # Timeline

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        t = context.get_time()
        if s[_T_PRESENT] != s[_T_PRESENT]:
            if self._presenting.Eval(context)[0] >= 0.5:
                s[_T_PRESENT] = t
            return
        reach_start = s[_T_PRESENT] + self._config.start_delay
        if t < reach_start:
            return
        box = self._box_state.Eval(context)
        if s[2] != s[2]:  # the reach sets off towards where the grip point is now
            s[_TARGET] = self._grip_point_world(box)
        if s[_T_GRIP] != s[_T_GRIP] and t >= reach_start + self._config.reach_duration:
            s[_T_GRIP] = t
            s[_GRIP_POSE] = box[:7]
            s[_ORIGIN] = self._grip_point_world(box)

    def grip_time(self, context) -> float:
        """When the hand arrived at the box (NaN: not yet)."""
        return float(context.get_discrete_state(self._state).GetAtIndex(_T_GRIP))

    def pull_onset(self, context) -> float:
        """When the pull starts (NaN: not a take, or no grip yet)."""
        if self._action != "take":
            return math.nan
        c = self._config
        return self.grip_time(context) + c.grip_duration + c.hesitation

    def pulling(self, context) -> bool:
        """Whether the pull has begun."""
        onset = self.pull_onset(context)
        return onset == onset and context.get_time() >= onset

    def grip(self, context) -> float:
        """The grip's gain in [0, 1] at the context time."""
        if self._action == "push":
            return 0.0
        t_grip = self.grip_time(context)
        if t_grip != t_grip:
            return 0.0
        c = self._config
        elapsed = context.get_time() - t_grip
        gain = min(1.0, max(0.0, elapsed / c.grip_duration))
        if self._action == "grip_and_let_go":
            gain = min(gain, max(0.0, 1.0 - (elapsed - c.grip_duration - c.let_go_after) / c.grip_duration))
        return gain

    def _pull(self, context, t: float):
        """(offset, velocity, acceleration, progress in [0, 1]) of the pull at time t."""
        onset = self.pull_onset(context)
        if not (onset == onset and t >= onset):
            return [0.0] * 3, [0.0] * 3, [0.0] * 3, 0.0
        c = self._config
        elapsed = t - onset
        progress = minimum_jerk(elapsed / c.pull_duration)[0]
        if self._recorded is None:
            s, ds, dds = minimum_jerk(elapsed / c.pull_duration)
            L, T = c.pull_distance, c.pull_duration
            u = self._direction
            return ([L * s * e for e in u], [L * ds / T * e for e in u], [L * dds / T**2 * e for e in u], progress)
        p, v, a = self._recorded.at(elapsed)
        if self._config.path.align == "none":  # as recorded, in the world: the offset from the pull's origin
            origin = context.get_discrete_state(self._state).get_value()[_ORIGIN]
            return [float(p[k] - origin[k]) for k in range(3)], v.tolist(), a.tolist(), progress
        p = p - self._recorded.start_position
        cy, sy = math.cos(self._yaw), math.sin(self._yaw)
        turn = lambda w: [cy * w[0] - sy * w[1], sy * w[0] + cy * w[1], float(w[2])]  # noqa: E731
        return turn(p), turn(v), turn(a), progress

    def _heading_yaw(self, path) -> float:
        """The turn about the vertical that makes the recorded pull's first moves head along
        ``pull_direction`` (horizontally)."""
        early = path.at(min(_RECORDED_HEADING_WINDOW, path.duration))[0] - path.start_position
        if math.hypot(early[0], early[1]) < 1e-6 or math.hypot(*self._direction[:2]) < 1e-9:
            return 0.0  # a vertical start or a vertical pull: nothing to turn by
        return math.atan2(self._direction[1], self._direction[0]) - math.atan2(early[1], early[0])

    # ----------------------------------------------------------------------------------------
    # The hand

    def _grip_point_world(self, box) -> list:
        R = quaternion_to_rotation(box[:4].tolist())
        g = self._grip_point
        return [float(box[4 + r]) + R[3 * r] * g[0] + R[3 * r + 1] * g[1] + R[3 * r + 2] * g[2] for r in range(3)]

    def _reach_path(self, s, t: float) -> list:
        """The hand's position before the grip and after it has ended (withdrawal)."""
        c = self._config
        start = self._start
        if s[_T_PRESENT] != s[_T_PRESENT] or s[2] != s[2]:
            return list(start)
        target = s[_TARGET].tolist()
        reach_start = s[_T_PRESENT] + c.start_delay
        if s[_T_GRIP] != s[_T_GRIP]:
            x = minimum_jerk((t - reach_start) / c.reach_duration)[0]
            return [a + x * (b - a) for a, b in zip(start, target)]
        # Withdraw after a let-go or a push, from the grip point back to the start.
        end = c.grip_duration * 2 + c.let_go_after if self._action == "grip_and_let_go" else c.push_duration
        x = minimum_jerk((t - s[_T_GRIP] - end) / c.reach_duration)[0]
        return [b + x * (a - b) for a, b in zip(start, target)]

    def _target(self, context, t: float):
        """The grip point's target (position, velocity, acceleration) and the pull's progress."""
        s = context.get_discrete_state(self._state).get_value()
        origin = s[_ORIGIN].tolist()
        offset, velocity, acceleration, progress = self._pull(context, t)
        return [o + d for o, d in zip(origin, offset)], velocity, acceleration, progress

    def _wrench(self, context) -> list:
        """[torque (3), force (3)] on the box at its centre, world [N m, N]."""
        s = context.get_discrete_state(self._state).get_value()
        t = context.get_time()
        if self._action == "push":
            if s[_T_GRIP] == s[_T_GRIP] and s[_T_GRIP] <= t < s[_T_GRIP] + self._config.push_duration:
                return [0.0] * 3 + [float(f) for f in self._config.push_force]
            return [0.0] * 6
        grip = self.grip(context)
        if grip == 0.0:
            return [0.0] * 6
        x = self._box_state.Eval(context)
        p_d, v_d, a_d, progress = self._target(context, t)
        R = quaternion_to_rotation(x[:4].tolist())
        g = self._grip_point
        r = [R[3 * k] * g[0] + R[3 * k + 1] * g[1] + R[3 * k + 2] * g[2] for k in range(3)]
        w, v = x[7:10].tolist(), x[10:13].tolist()
        point = [float(x[4 + k]) + r[k] for k in range(3)]
        velocity = [v[0] + w[1] * r[2] - w[2] * r[1], v[1] + w[2] * r[0] - w[0] * r[2], v[2] + w[0] * r[1] - w[1] * r[0]]
        k, d, m = self._k, self._d, self._mass
        weight = (0.0, 0.0, self._g * progress)  # the hand takes the weight as it pulls
        force = [k * (p_d[i] - point[i]) + d * (v_d[i] - velocity[i]) + m * (a_d[i] + weight[i]) for i in range(3)]
        # Hold the orientation the box had at the grip: torque along the rotation vector back to it.
        q_grip = s[_GRIP_POSE][:4].tolist()
        error = quaternion_to_rotation_vector(quaternion_multiply(x[:4].tolist(), quaternion_conjugate(q_grip)))
        torque = [-self._kr * error[i] - self._dr * w[i] for i in range(3)]
        return [grip * c for c in torque + force]

    def _calc_forces(self, context, output):
        wrench = self._wrench(context)
        if not any(wrench):
            output.set_value(self._idle_forces)  # prebuilt: no SpatialForce made at every step
            return
        self._applied.F_Bq_W = SpatialForce(np.array(wrench))
        output.set_value([self._applied])

    def _holding(self, context, s) -> bool:
        """Whether the hand is on the box: from the grip on (a take: to the end; a let-go: while
        the grip lasts); a push never holds."""
        return (self._action != "push" and s[_T_GRIP] == s[_T_GRIP]
                and (self._action == "take" or self.grip(context) > 0.0))

    def _calc_hand_position(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        if self._holding(context, s):  # the hand is where it holds the box
            output.SetFromVector(self._grip_point_world(self._box_state.Eval(context)))
        else:
            output.SetFromVector(self._reach_path(s, context.get_time()))

    def _calc_hand_target(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        t = context.get_time()
        output.SetFromVector(self._target(context, t)[0] if self._holding(context, s) else self._reach_path(s, t))
