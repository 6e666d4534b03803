"""CentralizedIK: one differential-IK problem for both arms (paper Appendix A, after eq. 16)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from scipy.linalg import lapack as _lapack

from handover_drake.free_space import ik_kernel
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.rotations import quaternion_to_rotation, rotation_error
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model, paddle_kinematics
from handover_drake.leaf_system import LeafSystem

__all__ = ["CentralizedIK"]


class CentralizedIK(LeafSystem):
    """Desired end-effector motion of both arms -> q_d, qd_d, qdd_d of all n joints at once.

    Every ``period`` seconds it solves ONE acceleration-level differential-IK problem over the
    stacked task Jacobian J = [J_1; J_2] (12 x n, both paddle ``paddle_contact`` frames,
    spatial velocity in the world frame, rows [w_1, v_1, w_2, v_2]):

        minimize_x  || W (J x + Jdot v_d - a_task) ||^2 + lambda^2 || x - x_posture ||^2
        subject to  lo <= x <= hi                                  (joint limits, see below)

        a_task   = A_d + K_d (V_d - J v_d) + K_p e(X_d, X(q_d))       (per arm, 6-D)
        x_posture = k_null (q_posture - q_d) - d_null v_d

    then integrates (semi-implicit Euler) v_d += x dt, q_d += v_d dt and holds qdd_d = x.  So
    q_d, v_d live in this system's discrete state and are consistent (v_d is the derivative of
    q_d, x of v_d, to the integrator's order), which is what the joint impedance controller
    (eq. 18) needs.  Between ticks, ``desired_state`` moves that state along qdd_d to the
    context time (see the output ports), so a controller stepping faster than this IK (1 kHz
    torque, 240 Hz IK) reads a v_d that is continuous across the IK's ticks and a q_d whose only
    step is qdd_d dt^2 / 2 per tick (9e-6 rad at 1 rad/s^2 and 240 Hz), instead of a staircase
    that would step the torque at the IK's rate by K_d v_d dt.  (Integrating exactly at constant
    acceleration, q_d += (v_d + v_d+) dt / 2, would remove that step too, but it loosened the
    planner-IK loop: the paddles of the free-space reach then missed a moving box by cm.)

    - e(X_d, X) = [rotation vector of R_d R^T; p_d - p].  In the u2 branch the planner's A_d
      already contains the translational feedback of eq. (16) on this system's own commanded
      end-effector state, so the translational gains default to 0 there and only the
      orientation (which the virtual object does not handle) is servoed here.
    - Damping: the lambda^2 term is damped least squares.  Near a singularity (a singular value
      of W J comparable to lambda) the solution stops following the task along the singular
      direction and follows x_posture instead, so joint accelerations stay bounded; away from
      singularities the task error it leaves (relative size lambda^2 / sigma^2) is removed by the
      feedback terms.  In the null space of J (the two redundant joints per arm) the solution is
      x_posture: a critically dampable posture servo towards q_posture that keeps the
      acceleration-level IK from drifting in self-motion.
    - Limits, as bounds on x per tick: |x| <= accel_limit; v_d + x dt within
      +-velocity_limit * velocity_scale; and within the braking velocity
      sqrt(2 accel_limit * distance to the position limit minus ``position_margin``) (and that
      distance / dt), so q_d can always stop before its limit and never steps past it.  If those cannot all hold (only when a limit is already
      violated) the velocity bound wins.  The bounded least squares is solved by clamping:
      solve, clamp the violating joints at their bounds, re-solve for the others, repeat
      (at most n passes; usually 1).  This never exceeds a bound; it is not the exact QP optimum
      when a clamp should later be released, which does not matter at 1 kHz.

    Input ports:
        ``grasp_position_desired`` (6): p_d of the left, right paddle contact point, world [m].
        ``grasp_orientation_desired`` (8): R_d of the left, right paddle frame as quaternions
            (w, x, y, z), world.
        ``grasp_velocity_desired`` (12): V_d = [w_L, v_L, w_R, v_R] world [rad/s, m/s].
        ``grasp_acceleration_desired`` (12): A_d = [alpha_L, a_L, alpha_R, a_R] [rad/s^2, m/s^2].
        ``arm_state`` (2n): the measured [q; v]; read by the initialization event, which
            starts q_d, v_d there (if unconnected, the defaults below are kept), and by the
            ticks while ``track_measured`` is high.
        ``track_measured`` (1), optional: while connected and >= 0.5, a tick skips the solve
            and resynchronises to the measured arms: q_d = q, v_d = v, qdd_d = 0, and the
            end-effector outputs are those of the measured state (p(q), J v, Jdot v; not
            predicted).  Costs one kinematics pass instead of the IK problem.  When it drops
            below 0.5 the next tick solves from that measured state, so a joint impedance
            controller fed by this IK takes over without a jump (e.g. driven by "another
            controller has the arms": the desired state stays on the real arms meanwhile).
            Unconnected: never tracks (the behaviour without this port).  Needs ``arm_state``.
    Output ports (discrete state or functions of it and the time, so no direct feedthrough):
        ``desired_state`` (2n): [q_d; v_d] [rad, rad/s] at the context time: the state of the
            last tick, valid at the end of that tick (t_k + period), moved along the tick's
            constant acceleration by dt = t - (t_k + period): q_d + v_d dt + qdd_d dt^2 / 2,
            v_d + qdd_d dt.  dt lies in (-period, 0]: at dt = -period v_d is exactly the
            previous tick's, q_d differs from it by qdd_d period^2 / 2 (see above).  A reader at
            the end of the tick (dt = 0: one that steps at the IK's period, or at the IK's ticks)
            gets the state unchanged, bit for bit.
        ``desired_acceleration`` (n): qdd_d [rad/s^2], held over the tick.
        ``end_effector_orientation`` (8): commanded paddle frame orientations (w, x, y, z), left
            then right, predicted to the end of the tick (first order in dt), as the positions;
            in tracking, those of the measured state (e.g. what a release holds).
        ``end_effector_position`` (6): commanded paddle contact points p(q_d), left then right.
        ``end_effector_velocity`` (6): their translational velocities J v_d.
        ``end_effector_acceleration`` (6): their realized translational accelerations
            J x + Jdot v_d (what the task got after damping and clamping).
        The end-effector outputs are predicted to the end of the tick (first order in dt), so
        they describe the same instant as ``desired_state``.

    Parameters:
        plant: finalized arms-only plant (nq == nv == n); its joint limits are used.
        frames: (left, right) end-effector frames of ``plant`` (the paddle contact frames).
        q_default: initial q_d (and the default posture), n values [rad].
        config: the branch's :class:`~handover_drake.free_space.config.FreeSpaceConfig`
            (default: its defaults); this system reads its ``ik_*`` fields: the tick
            ``ik_period`` [s], lambda = ``ik_damping`` (>= 0, unitless: rows are scaled by W),
            (K_p, K_d) of the translational rows = ``ik_position_gains`` and of the rotational
            rows = ``ik_orientation_gains`` [1/s^2, 1/s], W of the rotational rows =
            ``ik_rotation_weight`` (translational rows have weight 1) [m/rad], (k_null, d_null)
            of the posture servo = ``ik_null_gains`` [1/s^2, 1/s], the per-joint |qdd_d| bound
            ``ik_accel_limit`` [rad/s^2], the fraction ``ik_velocity_scale`` of the plant's
            velocity limits used, and the distance ``ik_position_margin`` kept from its
            position limits [rad].
        q_posture: posture target (default ``q_default``).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frames: tuple[Frame, Frame],
        q_default,
        config: FreeSpaceConfig | None = None,
        q_posture=None,
    ):
        super().__init__()
        config = config if config is not None else FreeSpaceConfig()
        config.validate()
        n = plant.num_velocities()
        if plant.num_positions() != n:
            raise ValueError("CentralizedIK: plant must have nq == nv")
        period = config.ik_period
        self._n = n
        self._dt = float(period)
        self._plant = plant
        self._frames = tuple(frames)
        q_default = np.asarray(q_default, dtype=float).reshape(n)
        self._q_posture = q_default.copy() if q_posture is None else np.asarray(q_posture, float).reshape(n)
        self._lambda2 = float(config.ik_damping) ** 2
        self._kp_pos, self._kd_pos = map(float, config.ik_position_gains)
        self._kp_rot, self._kd_rot = map(float, config.ik_orientation_gains)
        w = np.ones(12)
        w[0:3] = w[6:9] = config.ik_rotation_weight
        self._w2 = w**2
        self._k_null, self._d_null = map(float, config.ik_null_gains)
        self._a_max = float(config.ik_accel_limit)
        self._v_max = np.abs(plant.GetVelocityUpperLimits()) * float(config.ik_velocity_scale)
        self._q_lo = plant.GetPositionLowerLimits() + config.ik_position_margin
        self._q_hi = plant.GetPositionUpperLimits() - config.ik_position_margin
        self._eye_l2 = self._lambda2 * np.eye(n)
        self._two_a_max = 2.0 * self._a_max
        self._neg_v_max = -self._v_max
        self._zeros3 = np.zeros(3)
        self._zeros_n = np.zeros(n)
        self._J = np.zeros((12, n))
        self._jdotv = np.zeros(12)
        self._R = np.stack((np.eye(3), np.eye(3)))  # (2, 3, 3), as the compiled tick reads them
        self._p = np.zeros((2, 3))
        self._kernel_constants = ik_kernel.pack_constants(
            self._kp_rot, self._kd_rot, self._kp_pos, self._kd_pos, self._k_null, self._d_null,
            self._lambda2, self._a_max, self._dt, self._w2, self._q_posture, self._q_lo, self._q_hi,
            self._v_max)
        self._quat = np.array([[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])  # (2, 4), w >= 0
        self._dynamics_model = arms_dynamics_model(plant, tuple(frames)).packed()
        self._tick_outputs = (np.empty(2 * n), np.empty(6), np.empty(6), np.empty(6), np.empty(8))

        self._pos_d = self.DeclareVectorInputPort("grasp_position_desired", 6)
        self._quat_d = self.DeclareVectorInputPort("grasp_orientation_desired", 8)
        self._vel_d = self.DeclareVectorInputPort("grasp_velocity_desired", 12)
        self._acc_d = self.DeclareVectorInputPort("grasp_acceleration_desired", 12)
        self._arm_state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self._track = self.DeclareVectorInputPort("track_measured", 1)

        self._x_idx = self.DeclareDiscreteState(np.concatenate([q_default, np.zeros(n)]))
        self._a_idx = self.DeclareDiscreteState(n)
        # The time at which [q_d; v_d] holds: the end of the tick that computed it.
        self._stamp_idx = self.DeclareDiscreteState(1)
        ee = self._ee_state(q_default, np.zeros(n), np.zeros(n))
        self._eep_idx = self.DeclareDiscreteState(ee[0])
        self._eev_idx = self.DeclareDiscreteState(ee[1])
        self._eea_idx = self.DeclareDiscreteState(ee[2])
        self._eeq_idx = self.DeclareDiscreteState(self._quat.ravel())
        # Read every plant step by the joint impedance controller: a function of the state and
        # the time only (narrow prerequisites, so it is not recomputed for an input change).
        self.DeclareVectorOutputPort(
            "desired_state",
            2 * n,
            self._calc_desired_state,
            prerequisites_of_calc={
                self.time_ticket(),
                self.discrete_state_ticket(self._x_idx),
                self.discrete_state_ticket(self._a_idx),
                self.discrete_state_ticket(self._stamp_idx),
            },
        )
        self.DeclareStateOutputPort("desired_acceleration", self._a_idx)
        self.DeclareStateOutputPort("end_effector_orientation", self._eeq_idx)
        self.DeclareStateOutputPort("end_effector_position", self._eep_idx)
        self.DeclareStateOutputPort("end_effector_velocity", self._eev_idx)
        self.DeclareStateOutputPort("end_effector_acceleration", self._eea_idx)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)

    # -- kinematics -----------------------------------------------------------------------------

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        """Fill self._J, self._jdotv, self._R, self._quat, self._p at (q, v): the paddle frames'
        terms from one compiled call (:mod:`~handover_drake.scene.arms_dynamics_kernel`, equal
        to the plant's queries and Drake's quaternions to rounding)."""
        paddle_kinematics(self._dynamics_model, q, v, self._J, self._jdotv, self._R, self._p, self._quat)

    def _ee_state(self, q, v, a):
        self._kinematics(q, v)
        V = self._J @ v
        A = self._J @ a + self._jdotv
        return (
            np.concatenate(self._p),
            np.concatenate([V[3:6], V[9:12]]),
            np.concatenate([A[3:6], A[9:12]]),
        )

    # -- events ---------------------------------------------------------------------------------

    def _initialize(self, context, discrete_state):
        if not self._arm_state.HasValue(context):
            return
        x = self._arm_state.Eval(context)
        n = self._n
        discrete_state.get_mutable_vector(self._x_idx).SetFromVector(x)
        discrete_state.get_mutable_vector(self._a_idx).SetZero()
        p, v, a = self._ee_state(x[:n], x[n:], np.zeros(n))
        discrete_state.get_mutable_vector(self._eep_idx).SetFromVector(p)
        discrete_state.get_mutable_vector(self._eev_idx).SetFromVector(v)
        discrete_state.get_mutable_vector(self._eea_idx).SetFromVector(a)
        discrete_state.get_mutable_vector(self._eeq_idx).SetFromVector(self._quat.ravel())
        discrete_state.get_mutable_value(self._stamp_idx)[0] = context.get_time()

    def _calc_desired_state(self, context, output):
        # Read every plant step: one state access, no temporaries beyond the arithmetic.
        values = context.get_discrete_state()
        x = values.get_value(self._x_idx)
        dt = context.get_time() - values.get_value(self._stamp_idx)[0]
        if abs(dt) <= 1e-12:  # read at the end of the tick: the state itself
            output.SetFromVector(x)
            return
        n = self._n
        a = values.get_value(self._a_idx)
        out = output.get_mutable_value()
        out[n:] = x[n:] + dt * a
        out[:n] = x[:n] + dt * x[n:] + (0.5 * dt * dt) * a

    def solve(self, q, v, p_d, quat_d, V_d, A_d) -> np.ndarray:
        """The joint acceleration x of one tick at (q_d, v_d) = (q, v); also leaves the
        kinematics at (q, v) in self._J, self._jdotv, self._p.  The readable statement of the
        tick; the periodic update runs the same through :meth:`solve_compiled`."""
        n, dt = self._n, self._dt
        self._kinematics(q, v)
        J = self._J
        V = (J @ v).tolist()
        # a_task on floats (numpy on 3-vectors costs more than the arithmetic).
        a_task = A_d.tolist()
        V_d, p_d, quat_d = V_d.tolist(), p_d.tolist(), quat_d.tolist()
        kp_rot, kd_rot, kp_pos, kd_pos = self._kp_rot, self._kd_rot, self._kp_pos, self._kd_pos
        for i in range(2):
            r = 6 * i
            e = rotation_error(quaternion_to_rotation(quat_d[4 * i : 4 * i + 4]), self._R[i].ravel().tolist())
            for k in range(3):
                a_task[r + k] += kd_rot * (V_d[r + k] - V[r + k]) + kp_rot * e[k]
            if kp_pos or kd_pos:
                p = self._p[i].tolist()
                for k in range(3):
                    t = r + 3 + k
                    a_task[t] += kd_pos * (V_d[t] - V[t]) + kp_pos * (p_d[3 * i + k] - p[k])
        b = np.array(a_task) - self._jdotv
        x_post = self._k_null * (self._q_posture - q) - self._d_null * v

        # Bounds on x for this tick.
        a_max = self._a_max
        # Braking bound sqrt(2 a d), and d / dt so that one tick never steps past the limit.
        d_hi = np.maximum(self._q_hi - q, 0.0)
        d_lo = np.maximum(q - self._q_lo, 0.0)
        v_hi = np.minimum(np.minimum(self._v_max, np.sqrt(self._two_a_max * d_hi)), d_hi / dt)
        v_lo = np.maximum(np.maximum(self._neg_v_max, -np.sqrt(self._two_a_max * d_lo)), -d_lo / dt)
        hi = np.minimum(a_max, (v_hi - v) / dt)
        lo = np.maximum(-a_max, (v_lo - v) / dt)
        bad = lo > hi
        if bad.any():  # only when a limit is already violated: the velocity bound wins
            lo[bad] = hi[bad] = np.clip(0.0, (v_lo[bad] - v[bad]) / dt, (v_hi[bad] - v[bad]) / dt)

        JtW = J.T * self._w2
        H = JtW @ J + self._eye_l2
        g = JtW @ b + self._lambda2 * x_post
        # H = J^T W^2 J + lambda^2 I is symmetric positive definite (lambda > 0): Cholesky,
        # straight to LAPACK (np.linalg.solve spends more in its checks than in the solve).
        x = _solve_spd(H, g)
        if not ((x > hi) | (x < lo)).any():
            return x  # the usual case: no bound active
        free = np.ones(n, dtype=bool)
        for _ in range(n):
            over = free & ((x > hi) | (x < lo))
            if not over.any():
                break
            x[over] = np.clip(x[over], lo[over], hi[over])
            free &= ~over
            if not free.any():
                break
            fixed = ~free
            x[free] = _solve_spd(H[np.ix_(free, free)], g[free] - H[np.ix_(free, fixed)] @ x[fixed])
        return x

    def solve_compiled(self, q, v, p_d, quat_d, V_d, A_d) -> np.ndarray:
        """:meth:`solve` with the algebra after Drake's kinematics in the compiled
        :func:`~handover_drake.free_space.ik_kernel.ik_acceleration` (the tests hold the two to
        1e-9)."""
        self._kinematics(q, v)
        return ik_kernel.ik_acceleration(self._J, self._jdotv, self._R, self._p, q, v, p_d, quat_d,
                                         V_d, A_d, self._kernel_constants)

    def _tracking(self, context) -> bool:
        return self._track.HasValue(context) and self._track.Eval(context)[0] >= 0.5

    def _track_measured(self, context, discrete_state) -> None:
        """q_d, v_d = the measured arm state, qdd_d = 0, end-effector outputs at that state."""
        if not self._arm_state.HasValue(context):
            raise RuntimeError("CentralizedIK: track_measured is high but arm_state is not connected")
        x = self._arm_state.Eval(context)
        n = self._n
        discrete_state.get_mutable_vector(self._x_idx).SetFromVector(x)
        discrete_state.get_mutable_vector(self._a_idx).SetZero()
        self._kinematics(x[:n], x[n:])
        V = self._J @ x[n:]
        jdotv = self._jdotv
        discrete_state.get_mutable_vector(self._eep_idx).SetFromVector(np.concatenate(self._p))
        discrete_state.get_mutable_vector(self._eev_idx).SetFromVector(np.concatenate([V[3:6], V[9:12]]))
        discrete_state.get_mutable_vector(self._eea_idx).SetFromVector(np.concatenate([jdotv[3:6], jdotv[9:12]]))
        discrete_state.get_mutable_vector(self._eeq_idx).SetFromVector(self._quat.ravel())
        # As before this port existed: q_d = q is taken to hold at the end of the tick.
        discrete_state.get_mutable_value(self._stamp_idx)[0] = context.get_time() + self._dt

    def _tick(self, context, discrete_state):
        if self._tracking(context):
            self._track_measured(context, discrete_state)
            return
        n, dt = self._n, self._dt
        xs = context.get_discrete_state(self._x_idx).get_value()
        q, v = xs[:n], xs[n:]
        a = self.solve_compiled(
            q,
            v,
            self._pos_d.Eval(context),
            self._quat_d.Eval(context),
            self._vel_d.Eval(context),
            self._acc_d.Eval(context),
        )
        # The new state and the commanded end-effector state at the end of the tick, in one
        # compiled call (ik_kernel.tick_outputs says how).
        x_new, eep, eev, eea, eeq = self._tick_outputs
        ik_kernel.tick_outputs(q, v, a, self._J, self._jdotv, self._p, self._quat, dt, x_new, eep, eev, eea, eeq)
        discrete_state.get_mutable_vector(self._x_idx).SetFromVector(x_new)
        discrete_state.get_mutable_vector(self._a_idx).SetFromVector(a)
        discrete_state.get_mutable_value(self._stamp_idx)[0] = context.get_time() + dt
        discrete_state.get_mutable_vector(self._eep_idx).SetFromVector(eep)
        discrete_state.get_mutable_vector(self._eev_idx).SetFromVector(eev)
        discrete_state.get_mutable_vector(self._eea_idx).SetFromVector(eea)
        discrete_state.get_mutable_vector(self._eeq_idx).SetFromVector(eeq)


def _solve_spd(H: np.ndarray, g: np.ndarray) -> np.ndarray:
    """H^{-1} g for symmetric positive definite H (Cholesky; LU if H is not numerically PD)."""
    _, x, info = _lapack.dposv(H, g)
    if info == 0:
        return x
    return np.linalg.solve(H, g)
