"""GraspReleasePlanner: opens the paddles after placing, then takes the arms home."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.free_space.virtual_object_planner import quat_to_matrix


class GraspReleasePlanner(LeafSystem):
    """Sits between the virtual-object planner and the IK: passes its targets through until
    ``release_command``, then moves the paddles straight back from the box faces by ``opening``
    (minimum jerk over ``opening_duration``), and once ``retreat_command`` arrives (contact
    confirmed broken) moves them to ``home_positions`` over ``retreat_duration``.  Orientations
    are held at their values when the release began.

    Like the planner's eq. (16), the acceleration it sends is the path's plus a critically
    damped feedback (``gain``) on the IK's commanded end-effector state, because the IK only
    integrates accelerations (damping and limits would otherwise make the paddles drift).  The
    release starts from that commanded state, which equals the measured arms when the IK was
    following them (``track_measured``) while u1 held the box.

    Input ports:
        the planner's outputs, same names and layouts: ``grasp_position_desired`` (6),
        ``grasp_orientation_desired`` (8), ``grasp_velocity_desired`` (12),
        ``grasp_acceleration_desired`` (12);
        ``end_effector_position`` (6), ``end_effector_velocity`` (6): the IK's commanded paddle
        points and their velocities;
        ``release_command`` (1), ``retreat_command`` (1).
    Output ports: the same four ``grasp_*_desired`` ports, for the IK.
    """

    def __init__(self, home_positions, opening: float = 0.06, opening_duration: float = 1.0,
                 retreat_duration: float = 2.0, gain: float = 10.0, period: float = 1e-3):
        super().__init__()
        for name, value in dict(opening=opening, opening_duration=opening_duration,
                                retreat_duration=retreat_duration, gain=gain, period=period).items():
            if not value > 0:
                raise ValueError(f"GraspReleasePlanner: {name} must be > 0, got {value!r}")
        self._home = np.asarray(home_positions, dtype=float).reshape(6)
        self._opening = float(opening)
        self._durations = (float(opening_duration), float(retreat_duration))
        self._kp, self._kd = float(gain) ** 2, 2.0 * float(gain)
        sizes = {"grasp_position_desired": 6, "grasp_orientation_desired": 8,
                 "grasp_velocity_desired": 12, "grasp_acceleration_desired": 12}
        self._in = {name: self.DeclareVectorInputPort(name, size) for name, size in sizes.items()}
        self._ee_position = self.DeclareVectorInputPort("end_effector_position", 6)
        self._ee_velocity = self.DeclareVectorInputPort("end_effector_velocity", 6)
        self._release = self.DeclareVectorInputPort("release_command", 1)
        self._retreat = self.DeclareVectorInputPort("retreat_command", 1)
        # [stage (0 pass, 1 opening, 2 retreat), stage start time, start positions (6),
        #  end positions (6), held orientations (8)]
        self._state = self.DeclareDiscreteState(np.zeros(2 + 6 + 6 + 8))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name, size in sizes.items():
            self.DeclareVectorOutputPort(name, size, lambda c, o, name=name: o.SetFromVector(self._output(c, name)))

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        t = context.get_time()
        if s[0] == 0 and self._release.Eval(context)[0] >= 0.5:
            start = self._ee_position.Eval(context)
            quats = self._in["grasp_orientation_desired"].Eval(context)
            # Paddle z points into the box: back off along -z.
            away = np.concatenate([-quat_to_matrix(quats[4 * i : 4 * i + 4])[:, 2] for i in range(2)])
            s[:2] = (1.0, t)
            s[2:8], s[8:14], s[14:22] = start, start + self._opening * away, quats
        elif s[0] == 1 and self._retreat.Eval(context)[0] >= 0.5:
            current = self._trajectory(context, s)[0]
            s[:2] = (2.0, t)
            s[2:8], s[8:14] = current, self._home

    def _trajectory(self, context, s):
        duration = self._durations[int(s[0]) - 1]
        x, dx, ddx = minimum_jerk((context.get_time() - s[1]) / duration)
        step = s[8:14] - s[2:8]
        return s[2:8] + x * step, dx / duration * step, ddx / duration**2 * step

    def _output(self, context, name):
        s = context.get_discrete_state(self._state).get_value()
        if s[0] == 0:
            return self._in[name].Eval(context)
        if name == "grasp_orientation_desired":
            return s[14:22]
        p, v, a = self._trajectory(context, s)
        if name == "grasp_position_desired":
            return p
        if name == "grasp_acceleration_desired":
            a = a + self._kd * (v - self._ee_velocity.Eval(context)) + self._kp * (p - self._ee_position.Eval(context))
        spatial = np.zeros(12)  # [angular (3), translational (3)] per paddle; no rotation
        spatial[3:6], spatial[9:12] = (v[:3], v[3:]) if name == "grasp_velocity_desired" else (a[:3], a[3:])
        return spatial
