"""VirtualObjectPlanner: the virtual-object motion generator of the paper's Appendix A, eqs. (14)-(16).

The alpha-beta-gamma filter and the coordination parameter sit next to the LeafSystem so they can
be tested and reused without a Diagram; their arithmetic, and the whole tick's, is the compiled
:mod:`~handover_drake.free_space.planner_kernel` (one call per tick).
"""

# No ``from __future__ import annotations``: PlannerParameters' field types stay real types (as
# in the configs that yaml_load_typed reads).
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform

from handover_drake.free_space import planner_kernel
from handover_drake.free_space.normal_approach import NormalApproach, NormalApproachParameters
from handover_drake.rotations import quaternion_multiply
from handover_drake.leaf_system import LeafSystem

__all__ = [
    "AlphaBetaGammaFilter",
    "coordination",
    "PlannerParameters",
    "NormalApproachParameters",
    "VirtualObjectPlanner",
]


# ---------------------------------------------------------------------------------------------
# Motion-capture filter


class AlphaBetaGammaFilter:
    """Constant-acceleration alpha-beta-gamma filter for a sampled, noisy 3-D position.

    Per sample (period T): predict p, v, a with the constant-acceleration model, then correct by
    the innovation r = y - p_predicted with gains K = (alpha, beta / T, 2 gamma / T^2).  The gains
    are chosen (at construction, by matching characteristic polynomials) so that the estimation
    error e_{k+1} = (I - K H) F e_k has a triple pole at theta = exp(-bandwidth * T): the discrete
    counterpart of a continuous observer with poles (s + bandwidth)^3.  This is the "fading
    memory" polynomial filter; it follows a constant-acceleration motion with zero steady-state
    error and its velocity / acceleration estimates are low-passed at about ``bandwidth``.

    A NaN sample (a lost marker) is skipped: the filter only predicts.  The first valid sample
    initializes p (v = a = 0).
    """

    def __init__(self, period: float, bandwidth: float):
        if not (period > 0 and bandwidth > 0):
            raise ValueError("AlphaBetaGammaFilter: period and bandwidth must be > 0")
        T = float(period)
        self.period = T
        self.bandwidth = float(bandwidth)
        self.F = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
        theta = math.exp(-bandwidth * T)
        self.theta = theta
        target = np.poly([theta, theta, theta])
        # The characteristic polynomial of (I - K H) F is affine in K: solve for K.
        H = np.array([[1.0, 0.0, 0.0]])

        def charpoly(K):
            return np.poly((np.eye(3) - np.outer(K, H)) @ self.F)

        c0 = charpoly(np.zeros(3))
        A = np.column_stack([charpoly(e) - c0 for e in np.eye(3)])
        self.K = np.linalg.solve(A[1:], (target - c0)[1:])
        self._gains = tuple(float(k) for k in self.K)
        self.closed_loop = (np.eye(3) - np.outer(self.K, H)) @ self.F

    def step(self, state: np.ndarray, y: np.ndarray) -> None:
        """Advance ``state`` (3 x 3 array, rows p, v, a; columns x, y, z) in place by one sample
        ``y`` (3,); NaN entries of ``y`` mean no measurement."""
        f = np.array(state, dtype=float).ravel()
        y = np.asarray(y, dtype=float)
        k0, k1, k2 = self._gains
        planner_kernel.filter_step(self.period, k0, k1, k2, f, float(y[0]), float(y[1]), float(y[2]),
                                   not np.any(np.isnan(y)))
        state.flat[:] = f


# ---------------------------------------------------------------------------------------------
# Coordination parameter


def coordination(x_rel: np.ndarray, v: np.ndarray, a: np.ndarray, radius: float, sharpness: float):
    """gamma and its time derivatives for the object at x_rel (relative to the intercept point)
    moving with velocity v and acceleration a:

        gamma = exp(-c s^2),   s = max(0, ||x_rel|| - r)

    gamma = 1 within ``radius`` r of the intercept point and falls off like a Gaussian of
    ``sharpness`` c [1/m^2] outside.  It is C^1 in x_rel (its gradient is 0 at the sphere
    ||x_rel|| = r from both sides); gamma_ddot jumps there by -2 c (u . v)^2, which the paper's
    "class C^1" allows.  Returns (gamma, gamma_dot, gamma_ddot).
    """
    as_tuple = lambda a: tuple(float(c) for c in np.asarray(a, dtype=float))  # noqa: E731
    return planner_kernel.coordination(as_tuple(x_rel), as_tuple(v), as_tuple(a), float(radius), float(sharpness))


# ---------------------------------------------------------------------------------------------


@dataclass(kw_only=True)
class PlannerParameters:
    """Numbers of the virtual-object planner (see :class:`VirtualObjectPlanner`).

    Made by :meth:`~handover_drake.free_space.config.FreeSpaceConfig.planner_parameters` from the
    branch's settings, where their defaults are (the scenario's ``free_space:`` entry): each field
    but ``intercept_orientation`` must be given.
    """

    period: float
    """Planner tick [s] (the authors' code: 2 ms).  Give the IK's period: the one-tick
    publication delay the planner compensates is then exactly one IK tick.  Equal to
    ``measurement_period`` (FreeSpaceConfig's default: its input changes only then), the filter
    update and the tick are one event, and the tick uses the sample of that instant."""
    measurement_period: float
    """Motion-capture sample period [s]: the filter's tick (paper: 240 Hz)."""
    measurement_delay: Optional[float]
    """Age of the sample the filter reads at its tick [s]; None: one ``measurement_period``.
    A sampler on the same grid (the motion capture's, a state output updated at the same
    instants) shows, when read in the instant it updates, the sample it took one period before
    (simultaneous discrete updates read the state before the update).  The filter stamps each
    sample with its capture time and the planner extrapolates the estimate from there (at
    constant acceleration), so the box estimate is not a sample late: 4.2 ms at 240 Hz, which
    at the planner's 240 Hz made the reach of a moving box miss by cm."""
    filter_bandwidth: float
    """Alpha-beta-gamma filter bandwidth [rad/s] (triple error pole at exp(-bandwidth T))."""
    object_gain: float
    """g of the virtual object's critically damped gains: A1 = -g^2 I, A2 = -2 g I [1/s]."""
    end_effector_gain: float
    """g_R of the end-effector tracking gains (eqs. 15-16): A1R = -g_R^2 I, A2R = -2 g_R I [1/s]."""
    intercept_point: list[float]
    """x_I, the origin of eq. (14): where the arms wait and meet the object, world [m]."""
    intercept_orientation: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    """Box orientation (w, x, y, z) the virtual object has while gamma = 0."""
    coordination_radius: float
    """gamma = 1 within this distance of x_I [m]."""
    coordination_sharpness: float
    """c in gamma = exp(-c (d - r)^2) outside the radius [1/m^2]."""
    standoff: float
    """Distance kept between each paddle and its face when gamma = 1, along the face normal [m];
    0 grasps; a few mm stops just short of contact (free-space demonstrations)."""
    pregrasp_opening: float
    """Extra opening of each paddle along the face normal at gamma = 0, closing linearly in gamma
    [m].  Negative: taken at the first tick from the end-effectors' actual gap, so the paddles
    start where they are."""
    approach: Optional[NormalApproachParameters]
    """None: the paper's approach, the offset along the normal is ``standoff + opening (1 -
    gamma)``, the same for both paddles.  Given: the along-the-normal approach of
    :mod:`~handover_drake.free_space.normal_approach` (pre-grasp ``pregrasp_standoff + opening
    (1 - gamma)`` outside the faces, close to ``standoff`` only once aligned, back off when the
    box moves away)."""


class VirtualObjectPlanner(LeafSystem):
    """Virtual object of eqs. (14)-(16): both paddles reach the moving box's grasp points together.

    State of the virtual object: x_v, xdot_v (its reference point = the box centre), integrated
    with semi-implicit Euler every ``period``.  Relative to the intercept point x_I (the origin of
    eq. 14), with A1 = -g^2 I, A2 = -2 g I (critically damped, as in the authors' code):

        3 xddot_v = gamma xddot_e + 2 gammadot xdot_e + gammaddot x_e
                    + A2 (xdot_v - gammadot x_e - gamma xdot_e) + A1 (x_v - gamma x_e) + U_1 + U_2  (14)
        U_i = a_i + A2R (xdot_v^i - xdot_i) + A1R (x_v^i - x_i)                                   (15)
        xddot_i^d = xddot_v^i - A2R (xdot_v^i - xdot_i) - A1R (x_v^i - x_i)                        (16)

    - x_e, xdot_e, xddot_e: the box centre as estimated by an :class:`AlphaBetaGammaFilter` from
      the measured pose, run every ``measurement_period``, each sample taken to be
      ``measurement_delay`` old, extrapolated to the planner's tick.
    - x_v^i: the i-th grasp point on the virtual object (the box's grasp_left / grasp_right face
      centres, moved out along the face normal by ``standoff + pregrasp_opening (1 - gamma)``, so
      the paddles approach open and close as the object arrives).
    - x_i, xdot_i, a_i: the arms' end-effector (paddle contact point) states, from the input
      ports.  In the u2 branch these are the CentralizedIK's *commanded* end-effector states
      (forward kinematics of q_d), and a_i is the acceleration the IK actually realized (one
      tick old, which breaks the algebraic loop).  Eq. (15) as printed uses the desired
      acceleration, which would make U_i = xddot_v^i identically; with the realized
      acceleration U_i is what couples the object to arms that cannot follow (limits, damping),
      and reduces to xddot_v^i when they can.  U_i is taken at the object's reference point
      (the grasp point's rigid-offset acceleration is removed), so with perfectly following
      arms eq. (14) is exactly the critically damped tracking of gamma x_e.
    - gamma: :func:`coordination` (C^1, 1 within ``coordination_radius`` of x_I).
    - Orientation (the paper's virtual object is positions only): the virtual box orientation is
      the geodesic blend R_v = exp(gamma phi) R_I between the intercept orientation R_I and the
      measured box orientation R_e = exp(phi) R_I, so w_v = gammadot phi and
      alpha_v = gammaddot phi (exact while the box does not rotate; the box's own angular
      velocity is not estimated, the IK's orientation servo follows it with a lag).  Each
      paddle's desired orientation is its grasp frame's, R_v R_BG_i: paddle z along the face
      normal into the box, and the rotation about z fixed to the grasp frame's (free by the
      grasp convention; the default posture matches it).
    - Before the first valid measurement the object is taken to be at x_I with gamma = 0 (the
      arms wait at the intercept point).  A NaN measurement is a lost sample (prediction only).
    - The virtual object starts (first tick) at the midpoint of the end-effectors, at their mean
      velocity.
    - Idle (``idle`` input high, e.g. while another controller holds the box and nothing reads
      these targets): a tick only runs the filter (so the box estimate stays current) and
      publishes a "stop where you are" target: the commanded end-effector positions, zero
      velocity, the critically damped stop -2 g_R xdot_i as acceleration, and the commanded
      orientations (``end_effector_orientation``, if connected; else the last ones).  A reader
      that resumes one tick before the planner (simultaneous ticks: the IK's first tick after
      the idle reads the planner's last idle tick) gets that calm target, not one from before
      the idle.  The first tick after the idle starts the planner afresh from the end-effectors
      (as the first tick does: virtual object at their midpoint, the approach re-initialized,
      no keep-out shift).  It costs the filter and three port reads.
    - With ``parameters.approach`` set, each grasp point's offset along the normal is not
      ``standoff + opening (1 - gamma)`` but the state of a
      :class:`~handover_drake.free_space.normal_approach.NormalApproach` (pre-grasp, close once
      aligned with the measured box face, back off), fed every tick with the commanded paddle
      points against the *measured* box's faces (x_e, the last measured orientation); while not
      closing, each target is also shifted (smoothly) to keep its paddle out of the inflated
      measured box, so paddles slide around a box that arrives from the side.

    Input ports:
        ``box_pose_measured`` (7): orientation quaternion (w, x, y, z) then box centre position
            (x, y, z) [m], world (Drake's floating-body layout); NaN = lost sample.
        ``end_effector_position`` (6), ``end_effector_velocity`` (6),
        ``end_effector_acceleration`` (6): x_i, xdot_i, a_i of the left then right paddle
            contact point, world [m, m/s, m/s^2].
        ``end_effector_orientation`` (8), optional: the paddles' commanded orientations
            (w, x, y, z) x 2; read only while idle.
        ``idle`` (1), optional: >= 0.5 idles the planner (see above); unconnected: never.
    Output ports (discrete state, updated every ``period``; no direct feedthrough):
        ``grasp_position_desired`` (6): x_v^i, left then right [m].
        ``grasp_orientation_desired`` (8): the paddles' desired orientations (w, x, y, z) x 2.
        ``grasp_velocity_desired`` (12): [w_L, xdot_v^L, w_R, xdot_v^R] [rad/s, m/s].
        ``grasp_acceleration_desired`` (12): [alpha_L, xddot_L^d, alpha_R, xddot_R^d] with the
            translational parts from eq. (16) [rad/s^2, m/s^2].
        ``virtual_object_state`` (6): [x_v, xdot_v] world [m, m/s].
        ``coordination`` (3): [gamma, gammadot, gammaddot].
        ``box_state_estimated`` (9): filtered [x_e, xdot_e, xddot_e] world (NaN before the first
            valid sample) [m, m/s, m/s^2].
        ``approach_state`` (12): [phase (0 pre-grasp, 1 closing; -1 without ``approach``),
            c_L, c_R (offsets along the normals, positive outside) [m], their rates [m/s],
            normal gap L, R, lateral offset L, R of the commanded paddle points from the
            measured faces [m], relative speed L, R (low-passed over the approach's
            ``relative_speed_time``) [m/s], orientation error [rad]]: the
            approach's state and the measures it decided on at the last tick (zeros before).

    Parameters:
        parameters: :class:`PlannerParameters`.
        grasp_offsets: (X_BG_left, X_BG_right), the grasp frames' poses in the box frame.
    """

    def __init__(self, parameters: PlannerParameters, grasp_offsets: tuple[RigidTransform, RigidTransform]):
        super().__init__()
        p = parameters
        self._params = p
        self._h = float(p.period)
        self._filter = AlphaBetaGammaFilter(p.measurement_period, p.filter_bandwidth)
        self._delay = float(p.measurement_period if p.measurement_delay is None else p.measurement_delay)
        if not self._delay >= 0.0:
            raise ValueError(f"PlannerParameters.measurement_delay must be >= 0, got {p.measurement_delay!r}")
        self._a1, self._a2 = -p.object_gain**2, -2.0 * p.object_gain
        self._a1r, self._a2r = -p.end_effector_gain**2, -2.0 * p.end_effector_gain
        self._x_i = np.asarray(p.intercept_point, dtype=float)
        q_i = np.asarray(p.intercept_orientation, dtype=float)
        self._q_i = q_i / np.linalg.norm(q_i)
        # Grasp points and normals in the box frame; grasp frame rotations as quaternions.
        self._p_bg = [np.asarray(X.translation(), dtype=float) for X in grasp_offsets]
        self._z_bg = [X.rotation().matrix()[:, 2].copy() for X in grasp_offsets]
        self._q_bg = [X.rotation().ToQuaternion().wxyz() for X in grasp_offsets]
        self._approach = None if p.approach is None else NormalApproach(p.approach, p.standoff)
        keep_out_half = (0.0, 0.0, 0.0)
        if self._approach is not None:
            # The inflated box the pre-grasping paddles keep out of (box frame): clearance_normal
            # along the grasp axis (the one the grasp normals point along), clearance across it.
            a = p.approach
            grasp_axis = int(np.argmax(np.abs(self._z_bg[0])))
            keep_out_half = tuple(
                h + (a.clearance_normal if k == grasp_axis else a.clearance) for k, h in enumerate(a.box_half_size)
            )
        # The compiled tick's numbers (free_space/planner_kernel.py); the grasp frames' in-plane
        # axes are the approach's lateral offsets.
        grasps = [(p_bg, z_bg, q_bg, X.rotation().matrix()[:, 0], X.rotation().matrix()[:, 1])
                  for p_bg, z_bg, q_bg, X in zip(self._p_bg, self._z_bg, self._q_bg, grasp_offsets)]
        self._constants = planner_kernel.pack_planner_constants(
            self._h, self._a1, self._a2, self._a1r, self._a2r, p.coordination_radius, p.coordination_sharpness,
            p.standoff, self._x_i, self._q_i, grasps, p.approach, keep_out_half, self._filter.period,
            self._filter.K, self._delay)
        self._approach_constants = np.zeros(0) if self._approach is None else self._approach.constants
        self._tick_kernel = planner_kernel.planner_tick

        self._pose_in = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._ee_p = self.DeclareVectorInputPort("end_effector_position", 6)
        self._ee_v = self.DeclareVectorInputPort("end_effector_velocity", 6)
        self._ee_a = self.DeclareVectorInputPort("end_effector_acceleration", 6)
        self._ee_q = self.DeclareVectorInputPort("end_effector_orientation", 8)
        self._idle = self.DeclareVectorInputPort("idle", 1)

        # Filter state: [p, v, a] (9), time of its last update, initialized flag, last quaternion.
        self._filt_idx = self.DeclareDiscreteState(np.full(9, np.nan))
        self._filt_meta_idx = self.DeclareDiscreteState(np.array([0.0, 0.0]))  # [t_update, init]
        self._quat_idx = self.DeclareDiscreteState(self._q_i.copy())
        # Virtual object: [x_v, xdot_v, initialized, opening].
        self._vo_idx = self.DeclareDiscreteState(np.concatenate([self._x_i, np.zeros(3)]))
        self._vo_meta_idx = self.DeclareDiscreteState(np.array([0.0, max(p.pregrasp_opening, 0.0)]))
        # Outputs.
        self._out_p = self.DeclareDiscreteState(6)
        # Before the first tick: the paddle orientations of the virtual box at R_I.
        self._out_q = self.DeclareDiscreteState(
            np.concatenate([quaternion_multiply(self._q_i, q_bg) for q_bg in self._q_bg])
        )
        self._out_v = self.DeclareDiscreteState(12)
        self._out_a = self.DeclareDiscreteState(12)
        self._out_gamma = self.DeclareDiscreteState(3)
        # The approach: the NormalApproach state, then its diagnostics (see approach_state).
        self._approach_idx = self.DeclareDiscreteState(np.zeros(NormalApproach.STATE_SIZE))
        # Keep-out shifts of the two targets and their rates (world): [s_L, s_R, sdot_L, sdot_R].
        self._keep_out_idx = self.DeclareDiscreteState(np.zeros(12))
        # The gate's low-passed paddle-minus-box velocities (world), left then right, and a flag
        # (0: none yet, the next tick starts the filter at its input).
        self._relative_idx = self.DeclareDiscreteState(np.zeros(7))
        self._approach_out = self.DeclareDiscreteState(np.concatenate([[-1.0], np.zeros(11)]))
        self.DeclareStateOutputPort("grasp_position_desired", self._out_p)
        self.DeclareStateOutputPort("grasp_orientation_desired", self._out_q)
        self.DeclareStateOutputPort("grasp_velocity_desired", self._out_v)
        self.DeclareStateOutputPort("grasp_acceleration_desired", self._out_a)
        self.DeclareStateOutputPort("virtual_object_state", self._vo_idx)
        self.DeclareStateOutputPort("coordination", self._out_gamma)
        self.DeclareStateOutputPort("box_state_estimated", self._filt_idx)
        self.DeclareStateOutputPort("approach_state", self._approach_out)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize_outputs)
        # One event when the periods are equal: simultaneous events of one system all read the
        # state before the update, so as two events the tick would see the previous sample.
        self._merged = abs(self._h - p.measurement_period) <= 1e-12 * self._h
        if self._merged:
            self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._measure_and_tick)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(p.measurement_period, 0.0, self._measure)
            self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._tick)

    @property
    def parameters(self) -> PlannerParameters:
        return self._params

    @property
    def filter(self) -> AlphaBetaGammaFilter:
        return self._filter

    # -- motion capture --------------------------------------------------------------------------

    def _measure(self, context, discrete_state):
        planner_kernel.measure(self._constants, self._pose_in.Eval(context), context.get_time(),
                               discrete_state.get_mutable_value(self._filt_idx),
                               discrete_state.get_mutable_value(self._filt_meta_idx),
                               discrete_state.get_mutable_value(self._quat_idx))

    def _measure_and_tick(self, context, discrete_state):
        self._measure(context, discrete_state)
        self._tick(context, discrete_state)

    def _is_idle(self, context) -> bool:
        return self._idle.HasValue(context) and self._idle.Eval(context)[0] >= 0.5

    def _hold(self, context, discrete_state):
        """The idle tick's outputs: stop where the commanded end-effectors are (see the class
        docstring); the next active tick restarts the planner."""
        discrete_state.get_mutable_value(self._vo_meta_idx)[0] = 0.0
        ee_p = self._ee_p.Eval(context)
        ee_v = self._ee_v.Eval(context).tolist()
        discrete_state.get_mutable_value(self._out_p)[:] = ee_p
        if self._ee_q.HasValue(context):
            discrete_state.get_mutable_value(self._out_q)[:] = self._ee_q.Eval(context)
        discrete_state.get_mutable_value(self._out_v)[:] = 0.0
        a2r = self._a2r
        z = (0.0, 0.0, 0.0)
        discrete_state.get_mutable_value(self._out_a)[:] = z + tuple(a2r * c for c in ee_v[0:3]) + z + tuple(
            a2r * c for c in ee_v[3:6])

    # -- planner ----------------------------------------------------------------------------------

    def _initialize_outputs(self, context, discrete_state):
        # Outputs must be meaningful before the first tick: hold the current end-effector
        # poses (if connected) so the IK starts at rest.
        if self._ee_p.HasValue(context):
            discrete_state.get_mutable_value(self._out_p)[:] = self._ee_p.Eval(context)

    def _tick(self, context, discrete_state):
        if self._is_idle(context):
            self._hold(context, discrete_state)
            return
        ee_p_arr = self._ee_p.Eval(context)
        ee_v_arr = self._ee_v.Eval(context)
        vo = discrete_state.get_mutable_value(self._vo_idx)
        vo_meta = discrete_state.get_mutable_value(self._vo_meta_idx)
        if vo_meta[0] == 0.0:
            # Start at the midpoint of the end-effectors (authors' code), at their mean velocity.
            vo[0:3] = 0.5 * (ee_p_arr[0:3] + ee_p_arr[3:6])
            vo[3:6] = 0.5 * (ee_v_arr[0:3] + ee_v_arr[3:6])
            # The offset the paddles close to with gamma: the paper's standoff, or the approach's
            # pre-grasp standoff (it closes the rest only once aligned).
            closed = self._params.standoff if self._approach is None else self._approach.parameters.pregrasp_standoff
            if self._params.pregrasp_opening < 0.0:
                half_gap = 0.5 * np.linalg.norm(ee_p_arr[0:3] - ee_p_arr[3:6])
                rest = 0.5 * np.linalg.norm(self._p_bg[0] - self._p_bg[1]) + closed
                vo_meta[1] = max(0.0, half_gap - rest)
            if self._approach is not None:
                discrete_state.get_mutable_value(self._approach_idx)[:] = self._approach.initial_state(
                    closed + float(vo_meta[1]))
                discrete_state.get_mutable_value(self._keep_out_idx)[:] = 0.0
                discrete_state.get_mutable_value(self._relative_idx)[:] = 0.0
            vo_meta[0] = 1.0
        # In the merged event the filter has just taken this instant's sample: read the state
        # being updated (as two events, the context's, i.e. the last sample before).
        estimate = discrete_state if self._merged else context.get_discrete_state()
        self._tick_kernel(
            self._constants, self._approach_constants, context.get_time(), ee_p_arr, ee_v_arr, self._ee_a.Eval(context),
            estimate.get_value(self._filt_idx), estimate.get_value(self._filt_meta_idx),
            estimate.get_value(self._quat_idx), vo, vo_meta, discrete_state.get_mutable_value(self._approach_idx),
            discrete_state.get_mutable_value(self._keep_out_idx), discrete_state.get_mutable_value(self._relative_idx),
            discrete_state.get_mutable_value(self._approach_out), discrete_state.get_mutable_value(self._out_p),
            discrete_state.get_mutable_value(self._out_q), discrete_state.get_mutable_value(self._out_v),
            discrete_state.get_mutable_value(self._out_a), discrete_state.get_mutable_value(self._out_gamma))
