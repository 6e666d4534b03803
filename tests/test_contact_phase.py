"""Contact phase u1 (paper Appendix B): projection identities, and a friction-only hold of the
box that squeezes no more than needed, gives way to pushes and carries it (SAP, 1 ms step).

The long simulations share one run (module fixture): hold 0-5 s, 20 N pushes along +x, +y, -z
at 5, 7 and 9 s (0.3 s each), then a 0.3 m minimum-jerk carry from 11 s to 13.5 s, 1 s settle.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator

from handover_drake.contact import grasp
from handover_drake.scene import iiwa_facts
from handover_drake.contact.grasp_ik import grasp_configuration
from handover_drake.contact.hold_bench import build_contact_simulation
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import PoseConfig, SceneConfig
from handover_drake.contact.min_jerk_pose_trajectory import pose_to_vector
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController
from handover_drake.contact.spatial_force_pulses import ForcePulse
from pydrake.multibody.tree import JacobianWrtVariable

from conftest import contact_truth

BOX_MASS = 2.5
MU_DYNAMIC = 0.6
WEIGHT = BOX_MASS * 9.81
F_MIN = WEIGHT / (2 * MU_DYNAMIC)  # friction minimum per paddle, 20.4 N

HOLD_END = 5.0
PUSHES = [  # (start, direction)
    (5.0, np.array([1.0, 0.0, 0.0])),
    (7.0, np.array([0.0, 1.0, 0.0])),
    (9.0, np.array([0.0, 0.0, -1.0])),
]
PUSH_FORCE, PUSH_DURATION, RECOVERY = 20.0, 0.3, 2.0
CARRY_START, CARRY_DURATION, END = 11.0, 2.5, 14.5
CARRY_OFFSET = np.array([0.18, 0.0, -0.24])  # 0.30 m forward and down, towards the table
SAMPLE = 0.01


def _zone_scene_config() -> SceneConfig:
    config = SceneConfig()
    config.box_pose = PoseConfig(xyz=list(config.handover_zone_centre))
    return config


# ---------------------------------------------------------------------------------------------
# Identities


def test_projection_identities_at_random_configurations():
    """Eqs. (19), (22), (24) at 100 random arm configurations (joint limits, random box centre):
    P symmetric and idempotent, J_c P = 0, M_c full rank, the fast relative-Jacobian P equals the
    eq. (24) pseudo-inverse P, and internal wrenches map into range(I - P) = range(J_c^T)."""
    arms = make_arms_plant()
    plant, frames = arms.plant, arms.paddle_frames
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    lower, upper = (np.tile(x, 2) for x in iiwa_facts.position_limits())
    rng = np.random.default_rng(5)
    worst = dict.fromkeys(["sym", "idem", "JcP", "P_vs_rel", "PJtN", "Mc_cond"], 0.0)
    for _ in range(100):
        plant.SetPositions(context, rng.uniform(lower, upper))
        J_1, J_2 = (
            plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, f, np.zeros(3), world, world
            )
            for f in frames
        )
        p_1, p_2 = (f.CalcPoseInWorld(context).translation() for f in frames)
        p_O = 0.5 * (p_1 + p_2) + rng.uniform(-0.05, 0.05, 3)
        G = grasp.grasp_matrix((p_1, p_2), p_O)
        J = np.vstack((J_1, J_2))
        J_c = grasp.constraint_jacobian(G, J)
        assert np.linalg.matrix_rank(J_c, tol=1e-9) == 6
        P = grasp.projection_from_constraint(J_c)
        P_rel, _ = grasp.projection_from_relative(grasp.relative_jacobian(J_1, J_2, p_1, p_2))
        M = plant.CalcMassMatrix(context)
        M_c = grasp.constrained_inertia(P, M)
        N = grasp.internal_wrench_basis(p_1, p_2)
        assert np.abs(G @ N).max() < 1e-12
        worst["sym"] = max(worst["sym"], np.abs(P - P.T).max())
        worst["idem"] = max(worst["idem"], np.abs(P @ P - P).max())
        worst["JcP"] = max(worst["JcP"], np.abs(J_c @ P).max())
        worst["P_vs_rel"] = max(worst["P_vs_rel"], np.abs(P - P_rel).max())
        worst["PJtN"] = max(worst["PJtN"], np.abs(P @ J.T @ N).max())
        assert np.linalg.matrix_rank(M_c) == 14
        worst["Mc_cond"] = max(worst["Mc_cond"], np.linalg.cond(M_c))
        # P has rank 14 - 6 = 8: six box motions plus one elbow self-motion per arm.
        assert np.linalg.matrix_rank(P, tol=1e-9) == 8
    print(f"identity residuals (worst of 100): {worst}")
    for key in ("sym", "idem", "JcP", "P_vs_rel", "PJtN"):
        assert worst[key] < 1e-9, key
    assert worst["Mc_cond"] < 1e8


@pytest.mark.parametrize("solver", ["dedicated", "clarabel", "osqp"])
def test_controller_torque_decomposes_per_eq_25(solver):
    """At 100 seeded states near the grasp: tau = P u^u + (I - P) u^c with P u^u in the
    unconstrained space and (I - P) u^c in range(J_c^T) (eq. 24's J_c, by least squares), the
    planned wrenches produce the box wrench the model needs, and they satisfy every limit of
    eq. (27) with the safety factor, the friction cone being active (minimal squeeze)."""
    scene_config = _zone_scene_config()
    q_grasp = grasp_configuration(scene_config, 0.0015)
    # Unbounded: each state is a jump the 1 kHz bound would answer ticks later ("pending").
    config = ContactControllerConfig(solver=solver, solver_steps_per_tick=0)
    controller = ProjectedInverseDynamicsController(config, scene_config)
    box = pose_to_vector(scene_config.box_pose.to_rigid_transform())
    rng = np.random.default_rng(11)
    mu_eff = config.mu / config.friction_safety_factor
    d_x, d_y = config.cop_half_sizes
    reserve = 0.5 * config.disturbance_reserve
    worst_range, worst_sum, ratios = 0.0, 0.0, []
    for _ in range(100):
        x = np.concatenate((q_grasp + 0.05 * rng.standard_normal(14), 0.2 * rng.standard_normal(14)))
        measured = box.copy()
        measured[4:] += 0.005 * rng.standard_normal(3)
        desired = box.copy()
        desired[4:] += 0.01 * rng.standard_normal(3)
        terms = controller.evaluate(x, measured, desired, 0.05 * rng.standard_normal(6),
                                    0.1 * rng.standard_normal(6))
        assert terms.solver_ok
        I_P = np.eye(14) - terms.P
        np.testing.assert_allclose(terms.tau, terms.tau_unconstrained + terms.tau_constrained)
        scale = np.abs(terms.tau).max()
        assert np.abs(I_P @ terms.tau_unconstrained).max() < 1e-9 * scale
        J_c = grasp.constraint_jacobian(terms.G, terms.J)
        y, *_ = np.linalg.lstsq(J_c.T, terms.tau_constrained, rcond=None)
        worst_range = max(worst_range, np.abs(J_c.T @ y - terms.tau_constrained).max() / scale)
        # (I - P) tau is the constrained part, P tau the unconstrained one.
        np.testing.assert_allclose(I_P @ terms.tau, terms.tau_constrained, atol=1e-9 * scale)
        # The planned contact wrenches add up to what the box model needs.
        worst_sum = max(worst_sum, np.abs(terms.G @ terms.wrenches_world - terms.F_box).max())
        usage = []  # how much of each eq. (27) limit is used (1 = active)
        for k in range(2):
            m = terms.wrenches_contact[6 * k : 6 * k + 3]
            f = terms.wrenches_contact[6 * k + 3 : 6 * k + 6]
            tol = 1e-5 * max(1.0, f[2])
            assert f[2] >= config.min_normal_force - tol
            assert np.hypot(f[0], f[1]) <= mu_eff * f[2] - reserve + tol
            assert abs(m[2]) <= config.torsional_coefficient * f[2] + tol
            assert abs(m[0]) <= d_y * f[2] + tol and abs(m[1]) <= d_x * f[2] + tol
            usage += [
                config.min_normal_force / f[2],
                _pyramid_use(f, mu_eff, reserve, config.pyramid_facets) if solver == "osqp"
                else (np.hypot(f[0], f[1]) + reserve) / (mu_eff * f[2]),
                abs(m[2]) / (config.torsional_coefficient * f[2]),
                abs(m[0]) / (d_y * f[2]),
                abs(m[1]) / (d_x * f[2]),
            ]
        ratios.append(max(usage))
    print(f"{solver}: range(J_c^T) residual {worst_range:.2e}, G lambda - F_box {worst_sum:.2e} N, "
          f"most used limit: min {min(ratios):.5f}")
    assert worst_range < 1e-9
    assert worst_sum < 1e-8
    # Minimal internal wrench: on every tick some limit is active, so less squeeze would break
    # a constraint of eq. (27).
    assert min(ratios) > 0.999 - 1e-3 * (solver == "osqp")  # OSQP stops at eps 1e-6


def _pyramid_use(f, mu_eff, reserve, n):
    """Largest use of the inscribed-pyramid facets (1 = on a facet)."""
    c = np.cos(np.pi / n)
    uses = [
        (np.cos(th) * f[0] + np.sin(th) * f[1] + reserve * c) / (mu_eff * c * f[2])
        for th in 2 * np.pi * np.arange(n) / n
    ]
    return max(uses)


def test_contact_branch_ports():
    """The u1 branch diagram: documented ports, and it gives the same tau as the bare
    controller fed the arm part of the full plant state."""
    scene_config = _zone_scene_config()
    from pydrake.systems.framework import DiagramBuilder

    from handover_drake.contact.builder import make_contact_branch
    from handover_drake.scene.plant import arm_state_selector, build_scene

    scene = build_scene(DiagramBuilder(), scene_config)
    branch = make_contact_branch(scene)
    inputs = [branch.get_input_port(i).get_name() for i in range(branch.num_input_ports())]
    outputs = [branch.get_output_port(i).get_name() for i in range(branch.num_output_ports())]
    assert inputs == ["plant_state", "box_pose_measured", "box_pose_desired",
                      "box_velocity_desired", "box_acceleration_desired", "active", "impedance_scale"]
    assert outputs == ["tau", "contact_wrenches_planned", "solver_ok"]
    assert branch.GetOutputPort("tau").size() == 14
    context = branch.CreateDefaultContext()
    plant_context = scene.plant.CreateDefaultContext()
    x = scene.plant.GetPositionsAndVelocities(plant_context)
    box = pose_to_vector(scene_config.box_pose.to_rigid_transform())
    branch.GetInputPort("plant_state").FixValue(context, x)
    branch.GetInputPort("box_pose_measured").FixValue(context, box)
    branch.GetInputPort("box_pose_desired").FixValue(context, box)
    tau = branch.GetOutputPort("tau").Eval(context)
    bare = ProjectedInverseDynamicsController(ContactControllerConfig(), scene_config)
    x_arms = arm_state_selector(scene.plant, scene.arm_instances) @ x
    expected = bare.evaluate(x_arms, box, box, np.zeros(6), np.zeros(6)).tau
    np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9)
    assert np.abs(tau).max() > 1.0  # it does hold the arms up


def test_config_loads_from_yaml():
    data = textwrap.dedent(
        """
        translational_stiffness: 500.0
        solver: osqp
        cop_half_sizes: [0.05, 0.04]
        """
    )
    config = yaml_load_typed(schema=ContactControllerConfig, data=data)
    assert config.solver == "osqp" and config.cop_half_sizes == [0.05, 0.04]
    assert config.mu == ContactControllerConfig().mu
    ProjectedInverseDynamicsController(config)  # builds
    with pytest.raises(ValueError):
        ProjectedInverseDynamicsController(ContactControllerConfig(solver="mosek"))


# ---------------------------------------------------------------------------------------------
# The shared simulation


def _run(config: ContactControllerConfig, pushes, carry_offset, end: float):
    sim = build_contact_simulation(
        config, pushes=pushes, carry_offset=carry_offset, carry_start=CARRY_START,
        carry_duration=CARRY_DURATION,
    )
    scene, plant = sim.scene, sim.scene.plant
    simulator = Simulator(sim.diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    box_body = plant.GetBodyByName("box", scene.box)
    paddles = [plant.GetBodyByName("paddle", arm).index() for arm in scene.arm_instances]
    command_context = sim.trajectory.CreateDefaultContext()
    log = {k: [] for k in ("t", "p_paddle_box", "box_xyz", "box_R", "cmd_xyz", "normal", "other")}
    for t in np.arange(SAMPLE, end + 1e-9, SAMPLE):
        simulator.AdvanceTo(t)
        X_WB = box_body.EvalPoseInWorld(plant_context)
        command_context.SetTime(t)
        truth = contact_truth(plant, plant_context, box_body.index(), paddles)
        normal, other = truth[2:4], truth[4] > 0.0
        log["t"].append(t)
        log["p_paddle_box"].append(
            [f.CalcPose(plant_context, scene.box_frame).translation() for f in scene.paddle_frames]
        )
        log["box_xyz"].append(X_WB.translation())
        log["box_R"].append(X_WB.rotation().matrix())
        log["cmd_xyz"].append(sim.trajectory.GetOutputPort("pose").Eval(command_context)[4:])
        log["normal"].append(normal)
        log["other"].append(other)
    log = {k: np.array(v) for k, v in log.items()}
    log["p0_paddle_box"] = np.array(
        [f.CalcPose(plant.GetMyContextFromRoot(sim.diagram.CreateDefaultContext()),
                    scene.box_frame).translation() for f in scene.paddle_frames]
    )
    log["box_R0"] = scene.config.box_pose.to_rigid_transform().rotation().matrix()
    return log


@pytest.fixture(scope="module")
def run():
    pushes = [ForcePulse(start, PUSH_DURATION, tuple(PUSH_FORCE * d)) for start, d in PUSHES]
    return _run(ContactControllerConfig(), pushes, CARRY_OFFSET, END)


def _slip(log, mask):
    """Largest displacement [mm] of each paddle contact point in the box frame since t = 0."""
    d = np.linalg.norm(log["p_paddle_box"][mask] - log["p0_paddle_box"], axis=2)
    return 1e3 * d.max(axis=0)


def _angle_deg(log, mask):
    R0 = log["box_R0"]
    angles = [
        np.degrees(np.arccos(np.clip((np.trace(R0.T @ R) - 1) / 2, -1.0, 1.0)))
        for R in log["box_R"][mask]
    ]
    return max(angles)


def _held(log, i):
    return all(n > 0.5 * F_MIN for n in log["normal"][i])


def test_static_hold_by_friction(run):
    hold = run["t"] <= HOLD_END + 1e-9
    slip = _slip(run, hold)
    drift = _angle_deg(run, hold)
    # In the face plane (box x, z): the part that is sliding, not the pads settling into the box.
    tangential = 1e3 * np.linalg.norm(
        (run["p_paddle_box"][hold] - run["p0_paddle_box"])[:, :, [0, 2]], axis=2).max(axis=0)
    print(f"hold 5 s: slip left/right {slip.round(3)} mm (in the face plane "
          f"{tangential.round(3)} mm), orientation drift {drift:.4f} deg, "
          f"box height change {1e3 * (run['box_xyz'][hold][-1, 2] - run['box_xyz'][0, 2]):.3f} mm")
    assert np.all(slip < 5.0)
    assert drift < 2.0
    # Nothing but the paddles touches the box (the table is 0.325 m below it), every 10 ms.
    assert not run["other"][hold].any()
    assert all(_held(run, i) for i in np.flatnonzero(hold))


def test_squeeze_is_minimal(run):
    """Per-paddle normal force from Drake's contact results within [1, 2.5] x the friction
    minimum W / (2 mu) throughout the hold (after the first 0.2 s), and on the planned value:
    the cone of mu / safety with the disturbance reserve, (W/2 + reserve/2) / (mu / safety)."""
    config = ContactControllerConfig()
    planned = (WEIGHT / 2 + config.disturbance_reserve / 2) / (
        config.mu / config.friction_safety_factor
    )
    hold = (run["t"] >= 0.2) & (run["t"] <= HOLD_END + 1e-9)
    ratio = run["normal"][hold] / F_MIN
    print(f"squeeze / friction minimum during hold: min {ratio.min():.3f} max {ratio.max():.3f} "
          f"mean {ratio.mean():.3f} (planned {planned / F_MIN:.3f})")
    assert ratio.min() >= 1.0 and ratio.max() <= 2.5
    assert abs(ratio.mean() - planned / F_MIN) < 0.02 * planned / F_MIN


@pytest.mark.parametrize("index", range(len(PUSHES)))
def test_compliant_to_pushes_and_still_held(run, index):
    start, direction = PUSHES[index]
    during = (run["t"] >= start) & (run["t"] < start + PUSH_DURATION)
    error = np.linalg.norm(run["box_xyz"] - run["cmd_xyz"], axis=1)
    along = (run["box_xyz"][during] - run["cmd_xyz"][during]) @ direction
    i_after = int(np.argmin(np.abs(run["t"] - (start + RECOVERY))))
    window = run["t"] <= start + RECOVERY + 1e-9
    print(f"push {direction}: max give {1e3 * along.max():.1f} mm, error after "
          f"{RECOVERY} s {1e3 * error[i_after]:.2f} mm, slip {_slip(run, window).round(2)} mm, "
          f"squeeze ratios {np.round(run['normal'][during].min(axis=0) / F_MIN, 2)}..."
          f"{np.round(run['normal'][during].max(axis=0) / F_MIN, 2)}")
    # Compliant: the box gives way along the push (a stiff position hold would not)...
    assert along.max() > 0.005
    # ...and comes back to its commanded pose, still held by friction.
    assert error[i_after] < 0.02
    assert np.all(_slip(run, window) < 5.0)
    assert all(_held(run, i) for i in np.flatnonzero(window))


def test_carry_to_target(run):
    end = run["t"] >= END - 1e-9
    travelled = np.linalg.norm(run["box_xyz"][end][-1] - run["box_xyz"][0])
    target = run["box_xyz"][0] + CARRY_OFFSET
    final_error = np.linalg.norm(run["box_xyz"][end][-1] - target)
    carrying = (run["t"] >= CARRY_START) & (run["t"] <= CARRY_START + CARRY_DURATION)
    tracking = np.linalg.norm(run["box_xyz"][carrying] - run["cmd_xyz"][carrying], axis=1).max()
    print(f"carry {travelled:.3f} m: final error {1e3 * final_error:.2f} mm, worst tracking "
          f"{1e3 * tracking:.2f} mm, slip {_slip(run, run['t'] > 0).round(2)} mm")
    assert abs(np.linalg.norm(CARRY_OFFSET) - 0.30) < 1e-3
    assert final_error < 0.01
    assert travelled > 0.29
    assert np.all(_slip(run, run["t"] > 0) < 5.0)
    assert _held(run, len(run["t"]) - 1)


# ---------------------------------------------------------------------------------------------
# Control: the hold really is friction


def test_box_slides_when_the_controller_overtrusts_friction():
    """Told mu = 2.0 with no safety factor, reserve or push estimate, the controller plans
    a third of the squeeze the real mu = 0.6 needs, and the box slides out between the paddles: nothing
    else holds it."""
    config = ContactControllerConfig(
        mu=2.0, friction_safety_factor=1.0, disturbance_reserve=0.0,
        estimate_external_wrench=False,
    )
    log = _run(config, [], np.zeros(3), 0.6)
    slip = _slip(log, log["t"] > 0)
    # The squeeze while the box first slides (later the impedance chases the falling box).
    early = (log["t"] >= 0.02) & (log["t"] <= 0.1)
    ratio = log["normal"][early].mean() / F_MIN
    print(f"over-trusting controller: squeeze ratio {ratio:.2f} (first 0.1 s), slip after 0.6 s "
          f"{slip.round(1)} mm")
    assert ratio < 1.0  # below the friction minimum...
    assert np.all(slip > 20.0)


@pytest.mark.parametrize("estimate_external_wrench", [True, False])
def test_ports_path_matches_the_terms(estimate_external_wrench):
    """The ports' path (``evaluate_outputs``, the compiled kernel) gives the terms' tau and planned
    wrenches (to the warm-started solver's rounding), and so does the tau port, for tilted
    measured and desired poses.  (The orientation error both take, ``rotations.rotation_error``,
    is held to Drake's AngleAxis in ``test_rotations``.)"""
    scene_config = _zone_scene_config()
    q_grasp = grasp_configuration(scene_config, 0.0015)
    # Unbounded solver: the 20 states are jumps, which the 1 kHz bound answers ticks later.
    controller = ProjectedInverseDynamicsController(
        ContactControllerConfig(estimate_external_wrench=estimate_external_wrench, solver_steps_per_tick=0),
        scene_config)
    context = controller.CreateDefaultContext()
    box = pose_to_vector(scene_config.box_pose.to_rigid_transform())
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = np.concatenate((q_grasp + 0.02 * rng.standard_normal(14), 0.1 * rng.standard_normal(14)))
        measured, desired = box.copy(), box.copy()
        measured[:4] += 0.05 * rng.standard_normal(4)
        desired[:4] += 0.05 * rng.standard_normal(4)
        measured[4:] += 0.005 * rng.standard_normal(3)
        velocity, acceleration = 0.05 * rng.standard_normal(6), 0.1 * rng.standard_normal(6)
        # The port path starts from the Context's solver memory: give it the one these calls start from.
        context.SetDiscreteState(controller.program_solver.memory())
        terms = controller.evaluate(x, measured, desired, velocity, acceleration)
        tau, wrenches, ok = controller.evaluate_outputs(x, measured, desired, velocity, acceleration)
        # The solver is warm-started by the previous call, so compare with the converged terms.
        np.testing.assert_allclose(tau, terms.tau, rtol=0, atol=1e-9 * np.abs(terms.tau).max())
        np.testing.assert_allclose(wrenches, terms.wrenches_contact, rtol=0, atol=1e-9 * np.abs(wrenches).max())
        assert ok == terms.solver_ok
        for port, value in (("arm_state", x), ("box_pose_measured", measured), ("box_pose_desired", desired),
                            ("box_velocity_desired", velocity), ("box_acceleration_desired", acceleration)):
            controller.GetInputPort(port).FixValue(context, value)
        np.testing.assert_allclose(controller.GetOutputPort("tau").Eval(context), tau,
                                   rtol=0, atol=1e-9 * np.abs(tau).max())
