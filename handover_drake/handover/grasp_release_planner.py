"""GraspReleasePlanner: opens the paddles after placing, then takes the arms home."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, ValueProducer

from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.handover.config import TaskConfig
from handover_drake.rotations import rotation_matrix
from handover_drake.leaf_system import LeafSystem

_TARGETS = (("grasp_position_desired", 6), ("grasp_orientation_desired", 8),
            ("grasp_velocity_desired", 12), ("grasp_acceleration_desired", 12))


class GraspReleasePlanner(LeafSystem):
    """Sits between the virtual-object planner and the IK: passes its targets through until
    ``release_command``, then moves the paddles straight back from the box faces by ``opening``
    (minimum jerk over ``opening_duration``), and once ``retreat_command`` arrives (contact
    confirmed broken) moves them to ``home_positions`` over ``retreat_duration``: the three
    fields of the task's :class:`~handover_drake.handover.config.TaskConfig`.  After a take
    (``finish: present``) the opening also draws back by ``present_withdrawal`` and the retreat
    waits for it to complete: the taker's pull may carry the box across a paddle's place.  Orientations
    are held at their values when the release began: the IK's commanded paddle orientations
    (``end_effector_orientation``, which are the measured paddles' when the IK was following
    them), or, if that port is unconnected, the planner's targets.

    Like the planner's eq. (16), the acceleration it sends is the path's plus a critically
    damped feedback (``gain``) on the IK's commanded end-effector state, because the IK only
    integrates accelerations (damping and limits would otherwise make the paddles drift).  The
    release starts from that commanded state, which equals the measured arms when the IK was
    following them (``track_measured``) while u1 held the box.

    The release starts in the tick where ``release_command`` is first seen, in the outputs too:
    the stage is latched by the periodic update, which the IK's simultaneous tick does not see
    yet, so until then the outputs are those the latched release would give (the start of the
    opening: hold the commanded positions, zero velocity, the feedback as acceleration).  The
    IK's first tick after the contact branch held the box so never gets the planner's targets,
    which are stale or idle then (the planner idles while u1 holds the box).

    Input ports:
        the planner's outputs, same names and layouts: ``grasp_position_desired`` (6),
        ``grasp_orientation_desired`` (8), ``grasp_velocity_desired`` (12),
        ``grasp_acceleration_desired`` (12);
        ``end_effector_position`` (6), ``end_effector_velocity`` (6): the IK's commanded paddle
        points and their velocities;
        ``end_effector_orientation`` (8), optional: the IK's commanded paddle orientations;
        ``release_command`` (1), ``retreat_command`` (1);
        ``track_measured`` (1), optional: high while the IK follows the measured arms.
    Output ports: the same four ``grasp_*_desired`` ports, for the IK.  They are computed
    together, once per change of time, state or input (one cache entry), when the IK reads them.
    ``planner_idle`` (1): 1 while nothing reads the planner's targets: from the release on (the
    release path replaces them for good) and while ``track_measured`` is high (the IK does not
    read targets then); for the planner's ``idle`` input (make_free_space_controller connects
    it), so the planner costs only its filter for the rest of the hand-over.

    ``period``: the update tick [s]; give the IK's (both read the same release command).
    """

    def __init__(self, home_positions, config: TaskConfig, period: float, gain: float = 10.0):
        super().__init__()
        config.validate()
        for name, value in dict(gain=gain, period=period).items():
            if not value > 0:
                raise ValueError(f"GraspReleasePlanner: {name} must be > 0, got {value!r}")
        self._home = np.asarray(home_positions, dtype=float).reshape(6)
        self._opening = float(config.opening)
        # A take (finish: present): the opening also draws back, and is completed before the retreat.
        presenting = config.finish == "present"
        self._withdrawal = np.tile(np.asarray(config.present_withdrawal, dtype=float), 2) if presenting else np.zeros(6)
        self._complete_opening = presenting
        self._durations = (float(config.opening_duration), float(config.retreat_duration))
        self._kp, self._kd = float(gain) ** 2, 2.0 * float(gain)
        self._in = {name: self.DeclareVectorInputPort(name, size) for name, size in _TARGETS}
        self._ee_position = self.DeclareVectorInputPort("end_effector_position", 6)
        self._ee_velocity = self.DeclareVectorInputPort("end_effector_velocity", 6)
        self._ee_orientation = self.DeclareVectorInputPort("end_effector_orientation", 8)
        self._release = self.DeclareVectorInputPort("release_command", 1)
        self._retreat = self.DeclareVectorInputPort("retreat_command", 1)
        self._track = self.DeclareVectorInputPort("track_measured", 1)
        # [stage (0 pass, 1 opening, 2 retreat), stage start time, start positions (6),
        #  end positions (6), held orientations (8)]
        self._state = self.DeclareDiscreteState(np.zeros(2 + 6 + 6 + 8))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # All four outputs in one vector [p (6) | quats (8) | V (12) | A (12)], computed once.
        self._targets = self.DeclareCacheEntry(
            "targets", ValueProducer(allocate=lambda: AbstractValue.Make(BasicVector(38)), calc=self._calc_targets),
            {self.all_sources_ticket()})
        offset = 0
        for name, size in _TARGETS:
            self.DeclareVectorOutputPort(
                name, size,
                lambda c, o, a=offset, b=offset + size: o.SetFromVector(self._targets.Eval(c).get_value()[a:b]),
                {self._targets.ticket()})
            offset += size
        self.DeclareVectorOutputPort(
            "planner_idle", 1, lambda c, o: o.SetAtIndex(0, float(self._planner_idle(c))),
            {self.discrete_state_ticket(self._state), self._release.ticket(), self._track.ticket()})

    def _planner_idle(self, context) -> bool:
        if context.get_discrete_state(self._state).get_value()[0] != 0 or self._release.Eval(context)[0] >= 0.5:
            return True
        return self._track.HasValue(context) and self._track.Eval(context)[0] >= 0.5

    def _opening_stage(self, context, t) -> np.ndarray:
        """The state of a release that starts at ``t`` from the commanded paddles."""
        start = self._ee_position.Eval(context)
        if self._ee_orientation.HasValue(context):
            quats = self._ee_orientation.Eval(context)
        else:
            quats = self._in["grasp_orientation_desired"].Eval(context)
        # Paddle z points into the box: back off along -z.
        away = np.concatenate([-rotation_matrix(quats[4 * i : 4 * i + 4])[:, 2] for i in range(2)])
        return np.concatenate([[1.0, t], start, start + self._opening * away + self._withdrawal, quats])

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        t = context.get_time()
        if s[0] == 0 and self._release.Eval(context)[0] >= 0.5:
            s[:] = self._opening_stage(context, t)
        elif (s[0] == 1 and self._retreat.Eval(context)[0] >= 0.5
              and not (self._complete_opening and t - s[1] < self._durations[0] - 1e-9)):
            current = self._trajectory(t, s)[0]
            s[:2] = (2.0, t)
            s[2:8], s[8:14] = current, self._home

    def _trajectory(self, t, s):
        duration = self._durations[int(s[0]) - 1]
        x, dx, ddx = minimum_jerk((t - s[1]) / duration)
        step = s[8:14] - s[2:8]
        return s[2:8] + x * step, dx / duration * step, ddx / duration**2 * step

    def _calc_targets(self, context, value):
        out = value.get_mutable_value()
        s = context.get_discrete_state(self._state).get_value()
        t = context.get_time()
        if s[0] == 0:
            if self._release.Eval(context)[0] < 0.5:
                out.SetFromVector(np.concatenate([self._in[name].Eval(context) for name, _ in _TARGETS]))
                return
            s = self._opening_stage(context, t)  # what the update latches in this tick
        p, v, a = self._trajectory(t, s)
        a = a + self._kd * (v - self._ee_velocity.Eval(context)) + self._kp * (p - self._ee_position.Eval(context))
        spatial = np.zeros(24)  # V then A: [angular (3), translational (3)] per paddle; no rotation
        spatial[3:6], spatial[9:12], spatial[15:18], spatial[21:24] = v[:3], v[3:], a[:3], a[3:]
        out.SetFromVector(np.concatenate([p, s[14:22], spatial]))
