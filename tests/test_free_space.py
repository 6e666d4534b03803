"""Tests of the free-space branch u2 (paper Appendix A): eq. (18) against Drake's C++
InverseDynamicsController, the planner's filter and coordination parameter, the virtual object
converging to the real one, the IK's limits, and both paddles reaching the moving box on the
plant, without and with motion-capture noise."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    LinearSystem,
    LogVectorOutput,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from handover_drake.scene import iiwa_facts
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.reach_bench import simulate_free_space_reach
from handover_drake.scene.plant import SceneConfig
from handover_drake.free_space.box_path_follower import ScriptedBoxPath
from handover_drake.free_space.centralized_ik import CentralizedIK
from handover_drake.free_space.joint_impedance_controller import (
    JointImpedanceController,
    make_inverse_dynamics_joint_impedance,
)
from handover_drake.free_space.virtual_object_planner import (
    AlphaBetaGammaFilter,
    PlannerParameters,
    VirtualObjectPlanner,
    coordination,
)

GRASP_OFFSETS = (
    RigidTransform(RollPitchYaw(math.pi / 2, 0, 0), [0.0, 0.1825, 0.0]),  # models/box.sdf
    RigidTransform(RollPitchYaw(-math.pi / 2, 0, 0), [0.0, -0.1825, 0.0]),
)


def planner_parameters(**fields) -> PlannerParameters:
    """The planner's numbers as the branch makes them, from a FreeSpaceConfig (where their
    defaults are), the intercept point the default scene's hand-over zone centre; the open-loop
    planner tests use a faster filter and a softer virtual object than the hand-over (bandwidth
    12 rad/s, g = 5 1/s) unless ``fields`` (FreeSpaceConfig's) say otherwise."""
    return FreeSpaceConfig(**{"filter_bandwidth": 12.0, "object_gain": 5.0, **fields}).planner_parameters(SceneConfig())


@pytest.fixture(scope="module")
def arms():
    return make_arms_plant()


# ---------------------------------------------------------------------------------------------
# Eq. (18)


@pytest.mark.parametrize("dynamics", ["plant", "compiled"])
def test_joint_impedance_equals_inverse_dynamics_controller(arms, dynamics):
    """Both of our eq. (18) paths (the plant's inverse dynamics; the compiled arms dynamics
    terms, as the builders use it) against Drake's C++ InverseDynamicsController."""
    plant = arms.plant
    n = plant.num_velocities()
    rng = np.random.default_rng(18)
    kp = rng.uniform(50.0, 900.0, n)
    kd = rng.uniform(5.0, 60.0, n)
    model = arms_dynamics_model_of(arms) if dynamics == "compiled" else None
    ours = JointImpedanceController(plant, kp, kd, model)
    ref = InverseDynamicsController(plant, kp, np.zeros(n), kd, True)
    composite = make_inverse_dynamics_joint_impedance(plant, kp, kd)  # the C++-only eq. (18)
    c_ours, c_ref, c_composite = ours.CreateDefaultContext(), ref.CreateDefaultContext(), composite.CreateDefaultContext()
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    vmax = plant.GetVelocityUpperLimits()
    worst = 0.0
    for _ in range(100):
        x = np.concatenate([rng.uniform(lower, upper), rng.uniform(-vmax, vmax)])
        x_d = np.concatenate([rng.uniform(lower, upper), rng.uniform(-vmax, vmax)])
        a_d = rng.uniform(-10.0, 10.0, n)
        for port, value in zip(("arm_state", "desired_state", "desired_acceleration"), (x, x_d, a_d)):
            ours.GetInputPort(port).FixValue(c_ours, value)
            composite.GetInputPort(port).FixValue(c_composite, value)
        ref.get_input_port_estimated_state().FixValue(c_ref, x)
        ref.get_input_port_desired_state().FixValue(c_ref, x_d)
        ref.get_input_port_desired_acceleration().FixValue(c_ref, a_d)
        tau = ours.get_output_port().Eval(c_ours)
        tau_ref = ref.get_output_port_generalized_force().Eval(c_ref)
        # Independent check of the formula: M (qdd_d - D e_v - K e_q) + C v - tau_g.
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        H = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        tau_formula = M @ (a_d - kd * (x[n:] - x_d[n:]) - kp * (x[:n] - x_d[:n])) + H
        scale = np.abs(tau_ref).max()
        worst = max(worst, np.abs(tau - tau_ref).max() / scale)
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(tau, tau_formula, rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(composite.GetOutputPort("tau").Eval(c_composite), tau_formula,
                                   rtol=0, atol=1e-8 * scale)
    assert composite.CreateDefaultContext().num_continuous_states() == 0  # no integrator
    print(f"eq. (18) vs InverseDynamicsController: worst relative difference {worst:.2e}")


def test_joint_impedance_rejects_non_positive_gains(arms):
    with pytest.raises(ValueError):
        JointImpedanceController(arms.plant, 0.0, 10.0)
    with pytest.raises(ValueError, match="kp and kd must be > 0"):
        make_inverse_dynamics_joint_impedance(arms.plant, 100.0, -1.0)


# ---------------------------------------------------------------------------------------------
# Planner pieces


def test_alpha_beta_gamma_filter_poles_and_zero_lag():
    f = AlphaBetaGammaFilter(1.0 / 240.0, 12.0)
    # Triple pole at exp(-bandwidth T): the characteristic polynomial is (z - theta)^3.
    np.testing.assert_allclose(np.poly(f.closed_loop), np.poly([f.theta] * 3), atol=1e-12)
    # A constant-acceleration motion is followed with no steady-state error.
    T = f.period
    p0, v0, a0 = np.array([1.0, -0.5, 0.2]), np.array([-0.2, 0.1, 0.0]), np.array([0.3, 0.0, -0.1])
    state = np.zeros((3, 3))
    state[0] = p0 + 0.05  # start wrong
    for k in range(1, 2000):
        t = k * T
        f.step(state, p0 + v0 * t + 0.5 * a0 * t * t)
    np.testing.assert_allclose(state[0], p0 + v0 * t + 0.5 * a0 * t * t, atol=1e-9)
    np.testing.assert_allclose(state[1], v0 + a0 * t, atol=1e-8)
    np.testing.assert_allclose(state[2], a0, atol=1e-7)
    # A lost sample only predicts.
    before = f.F @ state
    f.step(state, np.full(3, np.nan))
    np.testing.assert_array_equal(state, before)


def test_coordination_is_c1_and_its_derivatives_match_finite_differences():
    r, c = 0.25, 20.0
    assert coordination(np.array([0.1, 0.1, 0.0]), np.ones(3), np.ones(3), r, c) == (1.0, 0.0, 0.0)
    g_far = coordination(np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3), r, c)[0]
    assert g_far == pytest.approx(math.exp(-c * 0.75**2))
    # Along a curved path, gammadot / gammaddot agree with central differences of gamma.
    def path(t):
        return (np.array([0.8 - 0.2 * t, 0.1 * math.sin(t), 0.05 * t * t]),
                np.array([-0.2, 0.1 * math.cos(t), 0.1 * t]),
                np.array([0.0, -0.1 * math.sin(t), 0.1]))
    h = 1e-4
    for t in (0.3, 1.0, 1.7):
        g, gd, gdd = coordination(*path(t), r, c)
        gp, gm = coordination(*path(t + h), r, c)[0], coordination(*path(t - h), r, c)[0]
        assert gd == pytest.approx((gp - gm) / (2 * h), rel=1e-5)
        assert gdd == pytest.approx((gp - 2 * g + gm) / h**2, rel=1e-4)
    # C^1 across the sphere ||x|| = r: gamma and its gradient are continuous (both -> 1, 0).
    u = np.array([0.6, 0.8, 0.0])
    g_out, gd_out, _ = coordination((r + 1e-7) * u, u, np.zeros(3), r, c)
    assert g_out == pytest.approx(1.0, abs=1e-12) and abs(gd_out) < 1e-5


def _open_loop_planner(path_positions, duration, parameters=None):
    """Planner driven by a box trajectory, with ideal arms: double integrators whose acceleration
    is exactly the planner's eq. (16) output."""
    parameters = parameters or planner_parameters()
    builder = DiagramBuilder()
    planner = builder.AddSystem(VirtualObjectPlanner(parameters, GRASP_OFFSETS))
    source = builder.AddSystem(TrajectorySource(path_positions))
    builder.Connect(source.get_output_port(), planner.GetInputPort("box_pose_measured"))
    S = np.zeros((6, 12))
    S[0:3, 3:6] = np.eye(3)
    S[3:6, 9:12] = np.eye(3)
    Z, I = np.zeros((6, 6)), np.eye(6)
    arms = builder.AddSystem(
        LinearSystem(
            np.block([[Z, I], [Z, Z]]),
            np.vstack([Z, I]) @ S,
            np.vstack([np.hstack([I, Z]), np.hstack([Z, I]), np.zeros((6, 12))]),
            np.vstack([Z, Z, I]) @ S,
        )
    )
    builder.Connect(planner.GetOutputPort("grasp_acceleration_desired"), arms.get_input_port())
    demux = builder.AddSystem(Demultiplexer([6, 6, 6]))
    builder.Connect(arms.get_output_port(), demux.get_input_port())
    for k, name in enumerate(("position", "velocity", "acceleration")):
        builder.Connect(demux.get_output_port(k), planner.GetInputPort(f"end_effector_{name}"))
    logs = {
        name: LogVectorOutput(planner.GetOutputPort(name), builder, 0.01)
        for name in ("virtual_object_state", "coordination", "grasp_position_desired")
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    ee0 = np.array([0.55, 0.30, 0.45, 0.55, -0.30, 0.45])  # the paddles at q0
    arms.GetMyMutableContextFromRoot(context).SetContinuousState(np.concatenate([ee0, np.zeros(6)]))
    simulator.AdvanceTo(duration)
    return {name: (log.FindLog(context).sample_times(), log.FindLog(context).data()) for name, log in logs.items()}


def test_virtual_object_converges_to_the_moving_object():
    parameters = planner_parameters()
    x_i = np.array(parameters.intercept_point)
    start = x_i + np.array([0.6, 0.1, 0.1])
    direction = (x_i - start) / np.linalg.norm(x_i - start)
    T = 4.0
    ends = np.column_stack([start, start + 0.2 * T * direction])  # 0.2 m/s towards the arms
    pose = np.vstack([np.tile([[1.0], [0.0], [0.0], [0.0]], (1, 2)), ends])  # [qw qx qy qz x y z]
    logs = _open_loop_planner(PiecewisePolynomial.FirstOrderHold([0.0, T], pose), T, parameters)
    t, vo = logs["virtual_object_state"]
    gamma = logs["coordination"][1][0]
    x_e = start[:, None] + 0.2 * t[None, :] * direction[:, None]
    err = np.linalg.norm(vo[:3] - x_e, axis=0)
    reached = np.nonzero(gamma >= 1.0)[0]
    assert len(reached) and t[reached[0]] < 2.5, "gamma never reached 1"
    assert np.all(gamma[reached[0] :] == 1.0)
    assert err[0] > 0.5  # it started at the end-effectors' midpoint, far from the box
    print(f"gamma = 1 at {t[reached[0]]:.2f} s; max ||x_v - x_e|| after: {err[reached[0]:].max() * 1e3:.2f} mm")
    assert err[reached[0] :].max() < 0.01
    # The grasp points sit on the object's faces (closed: opening 0 at gamma = 1).
    gp = logs["grasp_position_desired"][1][:, reached[0] :]
    np.testing.assert_allclose(np.linalg.norm(gp[0:3] - gp[3:6], axis=0), 0.365, atol=1e-9)


def test_planner_waits_at_intercept_point_before_any_measurement():
    nan_pose = PiecewisePolynomial(np.full((7, 1), np.nan))
    logs = _open_loop_planner(nan_pose, 0.5)
    _, vo = logs["virtual_object_state"]
    _, gamma = logs["coordination"]
    assert np.all(gamma[0] == 0.0) and np.all(np.isfinite(vo))
    np.testing.assert_allclose(vo[:3, -1], planner_parameters().intercept_point, atol=1e-3)


# ---------------------------------------------------------------------------------------------
# IK


def test_centralized_ik_respects_joint_limits_for_an_unreachable_target(arms):
    plant = arms.plant
    q0 = np.asarray(SceneConfig().left_arm_q0 + SceneConfig().right_arm_q0)
    builder = DiagramBuilder()
    # The IK's own translational gains default to 0 (eq. 16 closes that loop in u2); give it some.
    ik = builder.AddSystem(CentralizedIK(plant, arms.paddle_frames, q0, FreeSpaceConfig(
        ik_period=0.001, ik_accel_limit=40.0, ik_position_gains=[100.0, 20.0])))
    far = np.array([1.6, 1.0, 1.2, 1.6, -1.0, -0.4])  # out of reach for both arms
    for name, value in (
        ("grasp_position_desired", far),
        ("grasp_orientation_desired", np.tile([0.5, 0.5, -0.5, 0.5], 2)),
        ("grasp_velocity_desired", np.zeros(12)),
        ("grasp_acceleration_desired", np.zeros(12)),
    ):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), ik.GetInputPort(name))
    log = LogVectorOutput(ik.GetOutputPort("desired_state"), builder, 0.001)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.0)
    x = log.FindLog(simulator.get_context()).data()
    n = plant.num_positions()
    q, v = x[:n], x[n:]
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    vmax = plant.GetVelocityUpperLimits()
    assert np.all(np.isfinite(x))
    assert np.all(q >= lower[:, None] + 0.05 - 1e-9) and np.all(q <= upper[:, None] - 0.05 + 1e-9)
    assert np.all(np.abs(v) <= 0.9 * vmax[:, None] + 1e-9)
    # The acceleration bound holds wherever no joint is in its braking zone (within
    # v^2 / (2 a_max) of its margin, where the braking bound sqrt(2 a d) is discretized and the
    # position bound wins, by design).
    accel = np.abs(np.diff(v, axis=1) / 0.001)
    zone = (0.05 + (0.9 * vmax) ** 2 / (2 * 40.0) + 0.01)[:, None]
    clear = np.all((q[:, 1:] - lower[:, None] > zone) & (upper[:, None] - q[:, 1:] > zone), axis=0)
    assert clear.sum() > 100 and accel[:, clear].max() <= 40.0 + 1e-6
    # It did try: some joint came to its position margin or the arm stretched out.
    p_end = ik.GetOutputPort("end_effector_position").Eval(ik.GetMyContextFromRoot(simulator.get_context()))
    p_start = np.array([0.55, 0.30, 0.45, 0.55, -0.30, 0.45])
    assert np.linalg.norm(p_end - far) < np.linalg.norm(p_start - far) - 0.3


# ---------------------------------------------------------------------------------------------
# Closed loop on the plant


def _arrival(result, position_tol, velocity_tol):
    """Per paddle: the first logged time from which, until the box stops, the paddle stays within
    ``position_tol`` of its grasp point and ``velocity_tol`` of its velocity."""
    e = np.linalg.norm(result.paddle_position - result.grasp_position, axis=2)
    ev = np.linalg.norm(result.paddle_velocity - result.grasp_velocity, axis=2)
    moving = result.t <= result.box_stop_time
    times = []
    for i in range(2):
        bad = np.nonzero(moving & ((e[:, i] >= position_tol) | (ev[:, i] >= velocity_tol)))[0]
        times.append(float(result.t[bad[-1] + 1]) if len(bad) else 0.0)
    return times, e, ev


def _check_safety(result):
    lower, upper = iiwa_facts.position_limits()
    lower, upper = np.tile(lower, 2), np.tile(upper, 2)
    assert np.all(result.arm_q > lower) and np.all(result.arm_q < upper)
    # Arms never touch each other (pairs with the box are ignored by construction).
    assert np.all(result.arm_arm_distance > 0.0)


@pytest.fixture(scope="module")
def clean_reach():
    # Along the normals (the hand-over's default): on the paper's straight approach the left
    # paddle's corner pads brush the moving box at about 1.0 s (the flaw of issue 11), and with
    # the compliant pads that brush drags the box for ~0.2 s, so "reached together" would time a
    # contact, not the tracking.
    return simulate_free_space_reach(FreeSpaceConfig(standoff=0.004, approach=NormalApproachParameters()),
                                     noise_std=0.0)


@pytest.fixture(scope="module")
def noisy_reach():
    return simulate_free_space_reach(FreeSpaceConfig(standoff=0.004), noise_std=0.005, seed=3)


def test_compiled_ik_tick_matches_the_numpy_statement(arms):
    """CentralizedIK.solve_compiled (the periodic tick's path, ik_kernel) gives solve's joint
    acceleration to 1e-9 on random states near the joint limits and at speed, so that the
    acceleration, velocity and position bounds are active on many joints in many of them.
    (Both share the quaternion conversions and the orientation error of ``rotations``, held to
    Drake's in ``test_rotations``.)"""
    plant = arms.plant
    q0 = np.asarray(SceneConfig().left_arm_q0 + SceneConfig().right_arm_q0)
    ik = CentralizedIK(plant, arms.paddle_frames, q0, FreeSpaceConfig(
        ik_period=0.001, ik_accel_limit=40.0, ik_position_gains=[100.0, 20.0]))
    rng = np.random.default_rng(4)
    q_lo, q_hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    v_max = plant.GetVelocityUpperLimits()
    clipped_states = 0
    for _ in range(200):
        q = np.clip(q0 + rng.uniform(-1.0, 1.0, 14), q_lo + 0.01, q_hi - 0.01)
        v = rng.uniform(-0.9, 0.9, 14) * v_max
        p_d = rng.uniform(-1.0, 1.0, 6)
        quat_d = rng.standard_normal(8)
        V_d, A_d = rng.standard_normal(12), 10.0 * rng.standard_normal(12)
        expected = ik.solve(q, v, p_d, quat_d, V_d, A_d)
        got = ik.solve_compiled(q, v, p_d, quat_d, V_d, A_d)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max()))
        clipped_states += int(np.sum(np.isclose(np.abs(expected), 40.0)) >= 2)
    assert clipped_states >= 50, clipped_states


def test_paddles_reach_the_moving_box_together(clean_reach):
    r = clean_reach
    (t_left, t_right), e, ev = _arrival(r, 0.01, 0.02)
    print(
        f"clean: arrival {t_left:.2f} / {t_right:.2f} s (box stops {r.box_stop_time:.2f} s); "
        f"after arrival max |e| {e[r.t >= max(t_left, t_right)].max() * 1e3:.1f} mm, "
        f"max |e_v| {ev[(r.t >= max(t_left, t_right)) & (r.t <= r.box_stop_time)].max() * 1e3:.1f} mm/s; "
        f"min arm-arm distance {r.arm_arm_distance.min():.3f} m; sim {r.wall_time:.1f} s"
    )
    assert 0.0 < t_left < r.box_stop_time - 0.3 and 0.0 < t_right < r.box_stop_time - 0.3
    # The box is still moving at arrival (so the paddles matched a moving box).
    assert np.linalg.norm(r.grasp_velocity[r.t == t_left][0, 0]) > 0.05
    assert abs(t_left - t_right) < 0.1
    after = r.t >= max(t_left, t_right)
    assert np.all(r.paddle_z_error[after] < 0.02)  # paddles face the faces
    assert np.all(e[after] < 0.01)  # and stay there after the box stops
    _check_safety(r)


def test_paddles_reach_the_box_through_noisy_motion_capture(noisy_reach):
    r = noisy_reach
    # Position within 2 cm; the velocity tolerance doubles with it (4 cm/s): with 5 mm noise at
    # 240 Hz the filtered velocity still carries ~1 cm/s of noise, so single 10 ms samples pass
    # 2 cm/s.  Without filtering (finite differences of 5 mm noise at 240 Hz) it would be ~2 m/s.
    (t_left, t_right), e, ev = _arrival(r, 0.02, 0.04)
    after = (r.t >= max(t_left, t_right)) & (r.t <= r.box_stop_time)
    rms_v = np.sqrt(np.mean(ev[after] ** 2))
    print(
        f"noisy: arrival {t_left:.2f} / {t_right:.2f} s; max |e| {e[after].max() * 1e3:.1f} mm, "
        f"max |e_v| {ev[after].max() * 1e3:.1f} mm/s, rms |e_v| {rms_v * 1e3:.1f} mm/s"
    )
    assert 0.0 < t_left < r.box_stop_time - 0.3 and 0.0 < t_right < r.box_stop_time - 0.3
    assert abs(t_left - t_right) < 0.1
    # The planner's filter: its box velocity error (rms, while the box moves, after the start-up
    # transient) is below 2 cm/s, against ~1.7 m/s for finite differences of the raw samples.
    path = ScriptedBoxPath()
    moving = (r.t > 1.0) & (r.t <= r.box_stop_time)
    v_true = np.array([path.velocity(t) for t in r.t[moving]])
    v_err = np.linalg.norm(r.box_state_estimated[moving, 3:6] - v_true, axis=1)
    v_rms = np.sqrt(np.mean(v_err**2))
    print(f"noisy: filtered box velocity error rms {v_rms * 1e3:.1f} mm/s, max {v_err.max() * 1e3:.1f} mm/s")
    assert v_rms < 0.02
    _check_safety(r)


def test_free_space_config_loads_from_yaml():
    config = yaml_load_typed(
        schema=FreeSpaceConfig,
        data=textwrap.dedent(
            """
            filter_bandwidth: 9.0
            intercept_point: [0.6, 0.0, 0.5]
            joint_stiffness: [100, 100, 100, 100, 50, 50, 50]
            """
        ),
    )
    assert config.filter_bandwidth == 9.0 and config.intercept_point == [0.6, 0.0, 0.5]
    assert config.joint_stiffness[4] == 50 and config.object_gain == FreeSpaceConfig().object_gain


def test_scripted_path_is_continuous():
    path = ScriptedBoxPath()
    h = 1e-6
    for t in (0.5, path.brake_time, path.brake_time + 0.7, path.end_time - 1e-3):
        np.testing.assert_allclose((path.position(t + h) - path.position(t - h)) / (2 * h), path.velocity(t), atol=1e-6)
        np.testing.assert_allclose((path.velocity(t + h) - path.velocity(t - h)) / (2 * h), path.acceleration(t), atol=1e-5)
    np.testing.assert_allclose(path.position(path.end_time + 1.0), path.stop, atol=1e-12)


def test_centralized_ik_tracks_the_measured_state_and_resumes_without_a_jump(arms):
    """``track_measured``: unconnected (or low) is the plain IK; high makes the desired state the
    measured one (qdd_d = 0, end effectors at the measured state); when it drops the IK goes on
    from there, so q_d and v_d stay continuous."""
    plant = arms.plant
    n = plant.num_positions()
    q0 = np.asarray(SceneConfig().left_arm_q0 + SceneConfig().right_arm_q0)
    dt, t_switch, t_end = 0.001, 0.2, 0.4
    # The "real arms": a smooth motion away from q0, as [q; v].
    times = np.linspace(0.0, t_end + 0.1, 51)
    amplitude = 0.05 * np.linspace(1.0, -1.0, n)
    samples = q0[:, None] + amplitude[:, None] * np.sin(2 * np.pi * 2.0 * times)[None, :]
    slope = amplitude * 4 * np.pi  # d/dt at t = 0 and at the last sample (a whole number of periods)
    measured_q = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(times, samples, slope, slope)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    home_p = np.concatenate([f.CalcPoseInWorld(context).translation() for f in arms.paddle_frames])
    home_quat = np.concatenate([f.CalcPoseInWorld(context).rotation().ToQuaternion().wxyz() for f in arms.paddle_frames])

    def run(track):
        builder = DiagramBuilder()
        ik = builder.AddSystem(CentralizedIK(plant, arms.paddle_frames, q0, FreeSpaceConfig(ik_period=dt)))
        for name, value in (("grasp_position_desired", home_p), ("grasp_orientation_desired", home_quat),
                            ("grasp_velocity_desired", np.zeros(12)), ("grasp_acceleration_desired", np.zeros(12))):
            builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), ik.GetInputPort(name))
        arm = builder.AddSystem(TrajectorySource(measured_q, output_derivative_order=1))
        builder.Connect(arm.get_output_port(), ik.GetInputPort("arm_state"))
        if track is not None:
            flag = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0.0, t_switch, 10.0], np.array([track]))))
            builder.Connect(flag.get_output_port(), ik.GetInputPort("track_measured"))
        logs = {name: LogVectorOutput(ik.GetOutputPort(name), builder, dt)
                for name in ("desired_state", "desired_acceleration", "end_effector_position")}
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(t_end)
        found = {name: log.FindLog(simulator.get_context()) for name, log in logs.items()}
        return found["desired_state"].sample_times(), {name: log.data() for name, log in found.items()}

    t, plain = run(None)
    _, low = run([0.0, 0.0, 0.0])
    for name in plain:  # unconnected == connected and low: the IK without the port
        np.testing.assert_array_equal(plain[name], low[name])

    _, tracked = run([1.0, 0.0, 0.0])
    x_d, qdd_d, p_ee = tracked["desired_state"], tracked["desired_acceleration"], tracked["end_effector_position"]
    # A log at t shows the state of the tick at t - dt (publishes precede that step's updates).
    measured = np.array([np.concatenate([measured_q.value(s - dt).ravel(), measured_q.EvalDerivative(s - dt, 1).ravel()])
                         for s in t]).T
    hold = (t > 0.5 * dt) & (t < t_switch + 0.5 * dt)
    assert hold.sum() > 150
    np.testing.assert_allclose(x_d[:, hold], measured[:, hold], atol=1e-12)
    assert np.all(qdd_d[:, hold] == 0.0)
    k = np.nonzero(hold)[0][-1]
    plant.SetPositions(context, measured[:n, k])
    fk = np.concatenate([f.CalcPoseInWorld(context).translation() for f in arms.paddle_frames])
    np.testing.assert_allclose(p_ee[:, k], fk, atol=1e-12)
    # The plain IK stays near q0 instead (arm_state is only its start).
    assert np.abs(plain["desired_state"][:n, k] - measured[:n, k]).max() > 0.01
    # After the switch: the IK solves again, from the measured state, without a jump.
    after = t > t_switch + 0.5 * dt
    assert np.abs(qdd_d[:, after]).max() > 0.0
    dq, dv = np.abs(np.diff(x_d[:n], axis=1)), np.abs(np.diff(x_d[n:], axis=1))
    v_max = np.abs(x_d[n:]).max()
    assert dq.max() <= dt * v_max + 20.0 * dt**2  # q_d moves by about one tick of v_d
    assert dv[:, k:].max() <= 20.0 * dt + 1e-9  # v_d by at most accel_limit * dt (no jump)


# ---------------------------------------------------------------------------------------------
# Rates: the IK and planner at the motion capture's 240 Hz, the torque at 1 kHz


def test_ik_desired_state_between_ticks_moves_along_the_ticks_acceleration(arms):
    """At 240 Hz, read every 1 ms: ``desired_state`` at t is the last tick's state [q+; v+] (which
    holds at the tick's end t_e) moved by dt = t - t_e along the held qdd_d, by hand
    q+ + v+ dt + qdd dt^2 / 2, v+ + qdd dt; at t_e it is the state bit for bit; across a tick v_d
    is continuous and q_d steps by qdd_d period^2 / 2 (semi-implicit Euler), so the torque does
    not step at 240 Hz."""
    plant = arms.plant
    n = plant.num_positions()
    q0 = np.asarray(SceneConfig().left_arm_q0 + SceneConfig().right_arm_q0)
    period = 1.0 / 240.0
    ik = CentralizedIK(plant, arms.paddle_frames, q0, FreeSpaceConfig(ik_period=period))
    context = ik.CreateDefaultContext()
    p0 = ik.GetOutputPort("end_effector_position").Eval(context).copy()
    ik.GetInputPort("grasp_position_desired").FixValue(context, p0 + np.array([0.05, 0.02, -0.03, 0.05, -0.02, -0.03]))
    ik.GetInputPort("grasp_orientation_desired").FixValue(context, ik.GetOutputPort("end_effector_orientation").Eval(context).copy())
    ik.GetInputPort("grasp_velocity_desired").FixValue(context, np.zeros(12))
    ik.GetInputPort("grasp_acceleration_desired").FixValue(context, np.tile([0.0, 0.0, 0.0, 1.0, 0.5, -0.5], 2))
    simulator = Simulator(ik, context)
    simulator.Initialize()
    port = ik.GetOutputPort("desired_state")

    def raw():
        return (context.get_discrete_state(ik._x_idx).get_value().copy(), context.get_discrete_state(ik._a_idx).get_value().copy(),
                context.get_discrete_state(ik._stamp_idx).get_value()[0])

    between = at_end = 0
    for k in range(1, 200):
        t = k * 1e-3
        simulator.AdvanceTo(t)
        x, a, stamp = raw()
        dt = t - stamp
        assert -period < dt <= 1e-12
        if abs(dt) <= 1e-12:
            np.testing.assert_array_equal(port.Eval(context), x)
            at_end += 1
            continue
        q, v = x[:n], x[n:]
        expected = np.concatenate([q + v * dt + 0.5 * a * dt * dt, v + a * dt])
        np.testing.assert_allclose(port.Eval(context), expected, rtol=0, atol=1e-13)
        between += 1
    assert between > 100
    assert np.abs(raw()[1]).max() > 0.1  # the IK is accelerating (the test is not trivial)
    # Across ticks: just before the update at T (the previous tick's end state) and just after.
    worst_v = worst_q = 0.0
    for j in range(50, 60):
        T = j * period
        simulator.AdvanceTo(T)
        before = port.Eval(context).copy()
        simulator.AdvanceTo(T + 1e-9)
        after = port.Eval(context).copy()
        a = raw()[1]
        worst_v = max(worst_v, np.abs(after[n:] - before[n:]).max())
        np.testing.assert_allclose(after[:n] - before[:n], 0.5 * a * period**2, rtol=0, atol=1e-9)
        worst_q = max(worst_q, np.abs(after[:n] - before[:n]).max())
    assert worst_v < 1e-7  # |qdd_d| 1e-9 s plus rounding
    print(f"desired state across a 240 Hz tick: |dv_d| <= {worst_v:.1e} rad/s, |dq_d| <= {worst_q:.1e} rad")


def _fixed_planner_inputs(planner, context, ee_p, ee_v):
    box = np.concatenate([[1.0, 0.0, 0.0, 0.0], np.array(planner_parameters().intercept_point) + [0.3, 0.0, 0.0]])
    planner.GetInputPort("box_pose_measured").FixValue(context, box)
    planner.GetInputPort("end_effector_position").FixValue(context, ee_p)
    planner.GetInputPort("end_effector_velocity").FixValue(context, ee_v)
    planner.GetInputPort("end_effector_acceleration").FixValue(context, np.zeros(6))


def test_idle_planner_only_filters_holds_the_end_effectors_and_restarts_from_them():
    """``idle`` high (u1 holds the box): a tick runs the filter, skips the planner (no grasp
    kinematics, no approach, no virtual object), and publishes a stop at the commanded
    end-effectors; back to low, the planner starts afresh from the end-effectors."""
    parameters = planner_parameters(approach=None)
    planner = VirtualObjectPlanner(parameters, GRASP_OFFSETS)
    context = planner.CreateDefaultContext()
    ee_p = np.array([0.55, 0.30, 0.45, 0.55, -0.30, 0.45])
    ee_v = np.array([0.1, 0.0, -0.05, 0.1, 0.02, 0.0])
    ee_q = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # any unit quaternions
    _fixed_planner_inputs(planner, context, ee_p, ee_v)
    planner.GetInputPort("end_effector_orientation").FixValue(context, ee_q)
    idle = planner.GetInputPort("idle")
    idle.FixValue(context, [0.0])
    simulator = Simulator(planner, context)
    h = parameters.period
    simulator.AdvanceTo(48.5 * h)  # ticks 0..48 (a tick at T runs when the simulator leaves T)
    vo_active = context.get_discrete_state(planner._vo_idx).get_value().copy()

    idle.FixValue(context, [1.0])
    skipped = dict(tick=planner._tick_kernel)

    def must_not_run(*args):
        raise AssertionError("an idle tick ran the planner's tick (grasp kinematics, approach, virtual object)")

    planner._tick_kernel = must_not_run
    simulator.AdvanceTo(96.5 * h)  # ticks 49..96, idle
    planner._tick_kernel = skipped["tick"]
    discrete = context.get_discrete_state()
    # The virtual object did not move; the filter kept taking samples.
    np.testing.assert_array_equal(discrete.get_value(planner._vo_idx), vo_active)
    # (the last sample, read at tick 96, was captured a measurement period before)
    assert discrete.get_value(planner._filt_meta_idx)[0] == pytest.approx(95 * h, abs=1e-12)
    # The stop: at the commanded end-effectors, zero velocity, -2 g_R xdot_i, their orientations.
    g_r = parameters.end_effector_gain
    np.testing.assert_array_equal(planner.GetOutputPort("grasp_position_desired").Eval(context), ee_p)
    np.testing.assert_array_equal(planner.GetOutputPort("grasp_orientation_desired").Eval(context), ee_q)
    np.testing.assert_array_equal(planner.GetOutputPort("grasp_velocity_desired").Eval(context), np.zeros(12))
    a = planner.GetOutputPort("grasp_acceleration_desired").Eval(context)
    np.testing.assert_allclose(np.concatenate([a[3:6], a[9:12]]), -2.0 * g_r * ee_v, rtol=1e-15)
    assert not a[0:3].any() and not a[6:9].any()

    # Resume: the first tick restarts the virtual object at the end-effectors' midpoint, at
    # their mean velocity (then one step of its dynamics).
    idle.FixValue(context, [0.0])
    simulator.AdvanceTo(97.5 * h)  # tick 97, active again
    vo = context.get_discrete_state(planner._vo_idx).get_value()
    mid, mean_v = 0.5 * (ee_p[0:3] + ee_p[3:6]), 0.5 * (ee_v[0:3] + ee_v[3:6])
    assert np.linalg.norm(vo_active[0:3] - mid) > 0.01  # before the idle it had moved away
    # One step of eq. (14) from (mid, mean_v): |x - mid| = h |v + h a|, a of order 10 m/s^2.
    assert np.linalg.norm(vo[0:3] - mid) < 2e-3
    assert np.linalg.norm(vo[3:6] - mean_v) < h * 50.0


def test_planner_merges_its_measurement_and_tick_only_for_equal_periods():
    merged = VirtualObjectPlanner(planner_parameters(), GRASP_OFFSETS)
    split = VirtualObjectPlanner(planner_parameters(planner_period=0.001), GRASP_OFFSETS)
    assert merged._merged and not split._merged
    # One period for the merged planner (its one event); none common to the split one's two.
    assert merged.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == planner_parameters().period
    assert split.GetUniquePeriodicDiscreteUpdateAttribute() is None


def test_ik_tick_outputs_equal_the_numpy_statement():
    """ik_kernel.tick_outputs (the IK tick's state and end-effector outputs, compiled) against
    the same formulas in numpy, on random inputs."""
    from handover_drake.free_space import ik_kernel

    rng = np.random.default_rng(21)
    dt = 1.0 / 240.0
    for _ in range(50):
        q, v, a = rng.uniform(-2, 2, 14), rng.uniform(-1, 1, 14), rng.uniform(-5, 5, 14)
        J, jdotv, p = rng.standard_normal((12, 14)), rng.standard_normal(12), rng.standard_normal((2, 3))
        quat = rng.standard_normal((2, 4))
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        out = [np.empty(28), np.empty(6), np.empty(6), np.empty(6), np.empty(8)]
        ik_kernel.tick_outputs(q, v, a, J, jdotv, p, quat, dt, *out)
        v_new = v + dt * a
        V_new, A = J @ v_new + dt * jdotv, J @ a + jdotv
        v_lin = np.concatenate([V_new[3:6], V_new[9:12]])
        quats = []
        for i in range(2):
            w = 0.5 * dt * V_new[6 * i:6 * i + 3]
            qw, qv = quat[i, 0], quat[i, 1:]
            nq = np.r_[qw - w @ qv, qv + qw * w + np.cross(w, qv)]
            quats.append(nq / np.linalg.norm(nq))
        expected = [np.r_[q + dt * v_new, v_new], p.ravel() + dt * v_lin, v_lin,
                    np.concatenate([A[3:6], A[9:12]]), np.concatenate(quats)]
        for got, want in zip(out, expected):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
