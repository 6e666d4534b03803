"""Tests of the models, the dual-arm scene plant, the arms-only controller plant and show-scene."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain

from handover_drake.contact.grasp_ik import grasp_configuration
from handover_drake.scene import iiwa_facts
from handover_drake.cli import show_scene
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.paths import MODELS_DIR
from handover_drake.scene.plant import (
    PREGRASP_HALF_GAP,
    PoseConfig,
    SceneConfig,
    arm_actuation_matrix,
    arm_position_indices,
    arm_state_selector,
    arm_velocity_indices,
    build_scene,
    make_scene_diagram,
)

SDF_FILES = ["iiwa_style_arm.sdf", "box.sdf", "table.sdf"]
MARKER_DEPTH = 0.17  # paper Fig. 5: markers 17 cm inside the grasp surfaces


@pytest.fixture(scope="module")
def scene_and_context():
    diagram, scene = make_scene_diagram()
    context = diagram.CreateDefaultContext()
    return diagram, scene, context, scene.plant.GetMyContextFromRoot(context)


@pytest.fixture(scope="module")
def arms():
    return make_arms_plant()


def _z_angle(R_a, R_b) -> float:
    """Angle [rad] between the z axes of two rotation matrices."""
    c = float(np.clip(R_a.matrix()[:, 2] @ R_b.matrix()[:, 2], -1.0, 1.0))
    return float(np.arccos(c))


# ---------------------------------------------------------------------------------------------
# Models and loading


def test_models_are_local_primitive_files():
    package = ET.parse(MODELS_DIR / "package.xml").getroot()
    assert package.findtext("name") == "handover_drake_models"
    for name in SDF_FILES:
        text = (MODELS_DIR / name).read_text()
        root = ET.fromstring(text)  # well-formed XML
        shapes = {g.tag for geom in root.iter("geometry") for g in geom}
        assert shapes <= {"box", "cylinder", "sphere"}, (name, shapes)
        assert "drake_models" not in text and "<uri>" not in text, name


_LOAD_SCRIPT = textwrap.dedent(
    """
    import json, os, time
    t0 = time.perf_counter()
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.multibody.tree import JointActuatorIndex
    from handover_drake.scene.plant import SceneConfig, build_scene, make_parser
    from handover_drake.scene.controller_plant import make_arms_plant
    builder = DiagramBuilder()
    scene = build_scene(builder, SceneConfig())
    arms = make_arms_plant()
    load_s = time.perf_counter() - t0
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)
    table_body = plant.GetBodyByName("table_top", scene.table)
    actuated = []
    for i in range(plant.num_actuators()):
        joint = plant.get_joint_actuator(JointActuatorIndex(i)).joint()
        actuated.append([plant.GetModelInstanceName(joint.model_instance()), joint.name(),
                         joint.type_name()])
    # Any drake_models reference must fail at once (unknown package), never download.
    t1 = time.perf_counter()
    try:
        # Deliberately a URL of Drake's remote package: it must be refused, not fetched.
        remote_package = "drake_models"
        make_parser(plant.__class__(0.0)).AddModelsFromUrl(
            f"package://{remote_package}/iiwa_description/sdf/iiwa14_no_collision.sdf")
        remote = "loaded?!"
    except RuntimeError as e:
        remote = str(e)
    print(json.dumps(dict(
        env=os.environ.get("DRAKE_ALLOW_NETWORK"),
        nq=plant.num_positions(), nv=plant.num_velocities(), nu=plant.num_actuators(),
        box_floating=box_body.is_floating_base_body(),
        box_nq=plant.num_positions(scene.box), box_nv=plant.num_velocities(scene.box),
        table_anchored=plant.IsAnchored(table_body),
        table_nv=plant.num_velocities(scene.table),
        actuated=actuated, arms_nq=arms.plant.num_positions(), arms_nu=arms.plant.num_actuators(),
        remote=remote, remote_s=time.perf_counter() - t1, load_s=load_s)))
    """
)


def test_loads_with_network_disabled():
    env = dict(os.environ, DRAKE_ALLOW_NETWORK="none")
    out = subprocess.run(
        [sys.executable, "-c", _LOAD_SCRIPT], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["env"] == "none"
    n = 2 * iiwa_facts.NUM_ARM_JOINTS
    assert (info["nq"], info["nv"], info["nu"]) == (n + 7, n + 6, n)
    assert info["box_floating"] and (info["box_nq"], info["box_nv"]) == (7, 6)
    assert info["table_anchored"] and info["table_nv"] == 0
    expected = [
        [arm, iiwa_facts.joint_name(i), "revolute"]
        for arm in ("left_arm", "right_arm")
        for i in range(1, iiwa_facts.NUM_ARM_JOINTS + 1)
    ]
    assert info["actuated"] == expected
    assert (info["arms_nq"], info["arms_nu"]) == (n, n)
    assert "unknown package 'drake_models'" in info["remote"]
    assert info["remote_s"] < 1.0


def test_scene_config_loads_from_yaml():
    data = textwrap.dedent(
        """
        time_step: 0.002
        gravity: false
        left_arm_base: {xyz: [0.1, 0.5, 0.0], rpy: [0.0, 0.0, 0.2]}
        box_pose: {xyz: [0.55, 0.0, 0.45]}
        use_sampled_output_ports: true
        """
    )
    config = yaml_load_typed(schema=SceneConfig, data=data)
    assert config.time_step == 0.002 and config.gravity is False
    assert config.right_arm_base.xyz == SceneConfig().right_arm_base.xyz  # default kept
    scene = build_scene(DiagramBuilder(), config)
    plant = scene.plant
    context = plant.CreateDefaultContext()
    assert plant.time_step() == 0.002
    assert plant.has_sampled_output_ports()  # Drake's default, on request
    assert not build_scene(DiagramBuilder()).plant.has_sampled_output_ports()  # ours
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), np.zeros(3))
    X = plant.GetFrameByName("iiwa_link_0", scene.left_arm).CalcPoseInWorld(context)
    assert X.IsNearlyEqualTo(RigidTransform(RollPitchYaw(0, 0, 0.2), [0.1, 0.5, 0.0]), 1e-12)
    np.testing.assert_allclose(
        scene.box_frame.CalcPoseInWorld(context).translation(), [0.55, 0.0, 0.45], atol=1e-12
    )


# ---------------------------------------------------------------------------------------------
# The parsed SDF against the public iiwa 14 facts


def test_parsed_arms_match_iiwa_facts(scene_and_context):
    _, scene, _, _ = scene_and_context
    plant = scene.plant
    context = plant.CreateDefaultContext()
    lower, upper = iiwa_facts.position_limits()
    for instance in scene.arm_instances:
        plant.SetPositions(context, instance, np.zeros(iiwa_facts.NUM_ARM_JOINTS))
        joints = [plant.GetJointByName(iiwa_facts.joint_name(i), instance) for i in range(1, 8)]
        np.testing.assert_array_equal([j.position_lower_limits()[0] for j in joints], lower)
        np.testing.assert_array_equal([j.position_upper_limits()[0] for j in joints], upper)
        np.testing.assert_array_equal(
            [j.velocity_upper_limits()[0] for j in joints], iiwa_facts.velocity_limits()
        )
        np.testing.assert_array_equal(
            [-j.velocity_lower_limits()[0] for j in joints], iiwa_facts.velocity_limits()
        )
        efforts = []
        for index in plant.GetJointActuatorIndices(instance):
            actuator = plant.get_joint_actuator(index)
            efforts.append((actuator.joint().name(), actuator.effort_limit()))
        assert efforts == [(j.name(), e) for j, e in zip(joints, iiwa_facts.effort_limits())]

        for i, (joint, facts) in enumerate(zip(joints, iiwa_facts.JOINTS), start=1):
            # At q = 0 the child link frame sits at the table's origin/rpy in the parent frame,
            # and the joint turns about the child's z axis.
            X_PC = plant.CalcRelativeTransform(
                context,
                plant.GetFrameByName(iiwa_facts.link_name(i - 1), instance),
                plant.GetFrameByName(iiwa_facts.link_name(i), instance),
            )
            assert X_PC.IsNearlyEqualTo(
                RigidTransform(RollPitchYaw(facts.rpy), facts.xyz), 1e-12
            ), joint.name()
            assert joint.frame_on_child().body().name() == iiwa_facts.link_name(i)
            assert joint.frame_on_child().GetFixedPoseInBodyFrame().IsNearlyIdentity(1e-15)
            np.testing.assert_allclose(joint.revolute_axis(), [0.0, 0.0, 1.0], atol=1e-15)

        link_mass = 0.0
        for i, facts in enumerate(iiwa_facts.LINKS):
            body = plant.GetBodyByName(iiwa_facts.link_name(i), instance)
            M_BBo = body.CalcSpatialInertiaInBodyFrame(context)
            assert M_BBo.get_mass() == facts.mass
            np.testing.assert_allclose(M_BBo.get_com(), facts.com, atol=1e-15)
            I_Bcm = M_BBo.Shift(M_BBo.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
            np.testing.assert_allclose(I_Bcm, np.diag(facts.inertia_diag), atol=1e-12)
            link_mass += M_BBo.get_mass()
        # Links 0..7 sum to the table's total; the instance adds only the paddle.
        assert link_mass == pytest.approx(iiwa_facts.total_link_mass(), abs=1e-12)
        assert iiwa_facts.total_link_mass() == pytest.approx(30.61, abs=1e-12)
        paddle_mass = plant.GetBodyByName("paddle", instance).default_mass()
        assert 0.0 < paddle_mass <= 0.5
        assert plant.CalcTotalMass(context, [instance]) == pytest.approx(
            link_mass + paddle_mass, abs=1e-12
        )


def test_mass_matrix_spd_and_arms_plant_matches_full_plant(scene_and_context, arms):
    _, scene, _, _ = scene_and_context
    plant = scene.plant
    context = plant.CreateDefaultContext()
    arms_plant = arms.plant
    arms_context = arms_plant.CreateDefaultContext()
    iq = arm_position_indices(plant, scene.arm_instances)
    iv = arm_velocity_indices(plant, scene.arm_instances)
    lower, upper = (np.tile(x, 2) for x in iiwa_facts.position_limits())
    vmax = np.tile(iiwa_facts.velocity_limits(), 2)
    rng = np.random.default_rng(20240611)
    q = plant.GetPositions(context).copy()
    v = np.zeros(plant.num_velocities())
    for _ in range(100):
        q_arms = rng.uniform(lower, upper)
        v_arms = rng.uniform(-vmax, vmax)
        q[iq], v[iv] = q_arms, v_arms
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        M = plant.CalcMassMatrix(context)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0.0
        np.linalg.cholesky(M)

        # The arms plant sees the same arm dynamics, in the documented order.
        arms_plant.SetPositions(arms_context, q_arms)
        arms_plant.SetVelocities(arms_context, v_arms)
        M_arms = arms_plant.CalcMassMatrix(arms_context)
        np.testing.assert_allclose(M_arms, M[np.ix_(iv, iv)], atol=1e-12)
        assert np.linalg.eigvalsh(M_arms).min() > 0.0
        np.testing.assert_allclose(
            arms_plant.CalcBiasTerm(arms_context), plant.CalcBiasTerm(context)[iv], atol=1e-9
        )
        np.testing.assert_allclose(
            arms_plant.CalcGravityGeneralizedForces(arms_context),
            plant.CalcGravityGeneralizedForces(context)[iv],
            atol=1e-9,
        )
        # The arm block is decoupled from the box's floating joint.
        box_v = np.setdiff1d(np.arange(plant.num_velocities()), iv)
        np.testing.assert_array_equal(M[np.ix_(iv, box_v)], 0.0)

    for k in range(2):
        X_full = arms.paddle_frames[k].CalcPoseInWorld(arms_context)
        X_scene = scene.paddle_frames[k].CalcPoseInWorld(context)
        assert X_full.IsNearlyEqualTo(X_scene, 1e-12)


def test_state_selector_and_actuation_matrix(scene_and_context):
    _, scene, _, plant_context = scene_and_context
    plant = scene.plant
    S = arm_state_selector(plant, scene.arm_instances)
    x = plant.GetPositionsAndVelocities(plant_context)
    x_arms = S @ x
    np.testing.assert_array_equal(x_arms[:14], scene.q0)
    np.testing.assert_array_equal(
        x_arms[:7], plant.GetPositions(plant_context, scene.left_arm)
    )
    np.testing.assert_array_equal(
        x_arms[7:14], plant.GetPositions(plant_context, scene.right_arm)
    )
    A = arm_actuation_matrix(plant, scene.arm_instances)
    # u = A tau applies tau_k to arm joint k: B A = the selection of the arm velocities.
    B = plant.MakeActuationMatrix()
    iv = arm_velocity_indices(plant, scene.arm_instances)
    expected = np.zeros((plant.num_velocities(), 14))
    expected[iv, np.arange(14)] = 1.0
    np.testing.assert_array_equal(B @ A, expected)


# ---------------------------------------------------------------------------------------------
# Default configuration and frames


def test_default_configuration_and_frames(scene_and_context):
    _, scene, _, plant_context = scene_and_context
    lower, upper = (np.tile(x, 2) for x in iiwa_facts.position_limits())
    assert np.all(scene.q0 > lower) and np.all(scene.q0 < upper)
    zone = scene.handover_zone_centre
    for frame, grasp, sign in [
        (scene.left_paddle_contact, scene.grasp_left, +1.0),
        (scene.right_paddle_contact, scene.grasp_right, -1.0),
    ]:
        X_WP = frame.CalcPoseInWorld(plant_context)
        # q0 is stored to 6 decimals, hence micrometre-level residuals.
        np.testing.assert_allclose(
            X_WP.translation(), zone + [0.0, sign * PREGRASP_HALF_GAP, 0.0], atol=2e-5
        )
        # Paddles face each other and are oriented like their grasp frames.
        R_WG = grasp.CalcPoseInWorld(plant_context).rotation()
        np.testing.assert_allclose(X_WP.rotation().matrix(), R_WG.matrix(), atol=1e-4)
        np.testing.assert_allclose(R_WG.matrix()[:, 2], [0.0, -sign, 0.0], atol=1e-12)

    # Box frames: grasp frames on the face centres (z into the box), markers 0.17 m inside.
    inspector = scene.scene_graph.model_inspector()
    box_shape = next(
        inspector.GetShape(g)
        for g in inspector.GetAllGeometryIds()
        if inspector.GetName(g) == "box::box" and inspector.GetProximityProperties(g) is not None
    )
    half = np.array([box_shape.width(), box_shape.depth(), box_shape.height()]) / 2
    assert 2 * half[1] >= 2 * MARKER_DEPTH
    for grasp, marker, sign in [
        (scene.grasp_left, scene.marker_left, +1.0),
        (scene.grasp_right, scene.marker_right, -1.0),
    ]:
        X_BG = grasp.CalcPose(plant_context, scene.box_frame)
        np.testing.assert_allclose(X_BG.translation(), [0.0, sign * half[1], 0.0], atol=1e-15)
        np.testing.assert_allclose(X_BG.rotation().matrix()[:, 2], [0, -sign, 0], atol=1e-15)
        X_GM = marker.CalcPose(plant_context, grasp)
        assert X_GM.IsNearlyEqualTo(RigidTransform([0.0, 0.0, MARKER_DEPTH]), 1e-15)

    # In the default state the arms are clear of everything (themselves included) and the box
    # sits exactly on the table.
    distances = _min_distances(scene, plant_context)
    for key, d in distances.items():
        if "box" in key and "table" in key:
            assert abs(d) < 1e-12
        else:
            assert d > 0.01, (key, d)
    assert ("box", "table") in distances


# ---------------------------------------------------------------------------------------------
# Gravity hold with Drake's InverseDynamicsController on the arms-only plant


def _gravity_hold_diagram(use_controller: bool):
    builder = DiagramBuilder()
    scene = build_scene(builder, SceneConfig())
    plant = scene.plant
    n = 2 * iiwa_facts.NUM_ARM_JOINTS
    A = builder.AddSystem(MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(A.get_output_port(), plant.get_actuation_input_port())
    if use_controller:
        arms = make_arms_plant()
        kp = np.full(n, 100.0)
        controller = builder.AddSystem(
            InverseDynamicsController(
                arms.plant, kp=kp, ki=np.full(n, 1.0), kd=2.0 * np.sqrt(kp),
                has_reference_acceleration=False,
            )
        )
        select = builder.AddSystem(MatrixGain(arm_state_selector(plant, scene.arm_instances)))
        desired = builder.AddSystem(ConstantVectorSource(np.concatenate([scene.q0, np.zeros(n)])))
        builder.Connect(plant.get_state_output_port(), select.get_input_port())
        builder.Connect(select.get_output_port(), controller.get_input_port_estimated_state())
        builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
        builder.Connect(controller.get_output_port_control(), A.get_input_port())
    else:
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        builder.Connect(zero.get_output_port(), A.get_input_port())
    return builder.Build(), scene


def _max_drift(use_controller: bool, duration: float) -> tuple[float, np.ndarray]:
    diagram, scene = _gravity_hold_diagram(use_controller)
    plant = scene.plant
    simulator = Simulator(diagram)
    plant_context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    iq = arm_position_indices(plant, scene.arm_instances)
    drift = 0.0
    for t in np.linspace(0.05, duration, int(round(duration / 0.05))):
        simulator.AdvanceTo(t)
        drift = max(drift, np.abs(plant.GetPositions(plant_context)[iq] - scene.q0).max())
    return drift, plant.GetPositions(plant_context, scene.box)


def test_gravity_hold_with_inverse_dynamics_controller():
    drift, box_q = _max_drift(use_controller=True, duration=2.0)
    print(f"gravity hold: max joint drift over 2 s = {drift:.3e} rad")
    assert drift < 1e-3
    # The box stayed resting on the table where it started.
    np.testing.assert_allclose(box_q[4:], SceneConfig().box_pose.xyz, atol=1e-3)


def test_unactuated_arms_fall():
    # Control for the hold test: without torques gravity visibly moves the arms.
    drift, _ = _max_drift(use_controller=False, duration=0.2)
    assert drift > 1e-2


# ---------------------------------------------------------------------------------------------
# Reach: both paddles on the box grasp frames in the hand-over zone


def _min_distances(scene, plant_context, max_distance=1.0):
    """Smallest signed distance per unordered pair of model-instance names (unfiltered pairs)."""
    plant = scene.plant
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    best = {}
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance):
        names = []
        for gid in (pair.id_A, pair.id_B):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            names.append(plant.GetModelInstanceName(body.model_instance()))
        key = tuple(sorted(names))
        best[key] = min(best.get(key, np.inf), pair.distance)
    return best


def test_both_paddles_reach_the_box_in_the_handover_zone():
    config = SceneConfig()
    config.box_pose = PoseConfig(xyz=list(config.handover_zone_centre), rpy=[0.0, 0.0, 0.0])
    diagram, scene = make_scene_diagram(config)
    plant = scene.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)

    # Acceptance: paddle on the grasp point within 0.1 mm, normals within 1 mrad.  IK is asked
    # for half of that so solver feasibility tolerances cannot decide the test.
    position_tol, angle_tol = 1e-4, 1e-3
    q_sol = _grasp_positions(config, scene, plant_context, position_tol / 2, angle_tol / 2)
    iq = arm_position_indices(plant, scene.arm_instances)
    pairs = [
        (scene.left_paddle_contact, scene.grasp_left),
        (scene.right_paddle_contact, scene.grasp_right),
    ]
    print(f"reach IK: arm q = {np.round(q_sol[iq], 4)}")

    plant.SetPositions(plant_context, q_sol)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all(q_sol[iq] >= lower[iq]) and np.all(q_sol[iq] <= upper[iq])
    for paddle, grasp in pairs:
        X_GP = plant.CalcRelativeTransform(plant_context, grasp, paddle)
        assert np.abs(X_GP.translation()).max() <= position_tol
        assert _z_angle(X_GP.rotation(), X_GP.rotation().Identity()) <= angle_tol

    distances = _min_distances(scene, plant_context)
    print(f"reach IK: minimum distances {distances}")
    # Arm-arm, arm-self (non-adjacent links) and arm-table clear; paddle-box contact expected.
    for key in [("left_arm", "right_arm"), ("left_arm", "left_arm"),
                ("right_arm", "right_arm"), ("left_arm", "table"), ("right_arm", "table")]:
        assert distances.get(key, np.inf) > 0.0, key
    for arm in ("left_arm", "right_arm"):
        assert abs(distances[tuple(sorted((arm, "box")))]) <= 2 * position_tol


def _grasp_positions(config, scene, plant_context, position_tol, angle_tol):
    """The plant's positions with the arms at the grasp IK's solution (``grasp_configuration``:
    both paddle contact frames on their grasp frames, closest to q0) and the box where it is."""
    q = scene.plant.GetPositions(plant_context)
    q[arm_position_indices(scene.plant, scene.arm_instances)] = grasp_configuration(
        config, 0.0, tolerance=position_tol, angle_tolerance=angle_tol)
    return q


def _box_height_under_squeeze(squeeze: float, duration: float) -> np.ndarray:
    """Box centre height [m] every 0.25 s with both paddles pushing ``squeeze`` newtons into
    the box (constant J^T F on top of an InverseDynamicsController holding the touching pose)."""
    config = SceneConfig()
    config.box_pose = PoseConfig(xyz=list(config.handover_zone_centre))
    diagram, scene = make_scene_diagram(config)
    plant_context = scene.plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    q_touch = _grasp_positions(config, scene, plant_context, 1e-6, 1e-5)

    builder = DiagramBuilder()
    scene = build_scene(builder, config)
    plant = scene.plant
    iq = arm_position_indices(plant, scene.arm_instances)
    iv = arm_velocity_indices(plant, scene.arm_instances)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_touch)
    tau = np.zeros(plant.num_velocities())
    for paddle in scene.paddle_frames:
        J = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, paddle, [0, 0, 0], plant.world_frame(),
            plant.world_frame(),
        )
        tau += J.T @ (squeeze * paddle.CalcPoseInWorld(context).rotation().matrix()[:, 2])
    n = 2 * iiwa_facts.NUM_ARM_JOINTS
    arms = make_arms_plant()
    kp = np.full(n, 100.0)
    controller = builder.AddSystem(
        InverseDynamicsController(arms.plant, kp, np.zeros(n), 2.0 * np.sqrt(kp), False)
    )
    select = builder.AddSystem(MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    desired = builder.AddSystem(
        ConstantVectorSource(np.concatenate([q_touch[iq], np.zeros(n)]))
    )
    push = builder.AddSystem(ConstantVectorSource(tau[iv]))
    total = builder.AddSystem(Adder(2, n))
    to_u = builder.AddSystem(MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(plant.get_state_output_port(), select.get_input_port())
    builder.Connect(select.get_output_port(), controller.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(controller.get_output_port_control(), total.get_input_port(0))
    builder.Connect(push.get_output_port(), total.get_input_port(1))
    builder.Connect(total.get_output_port(), to_u.get_input_port())
    builder.Connect(to_u.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    sim_plant_context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(sim_plant_context, q_touch)
    heights = []
    for t in np.arange(0.25, duration + 1e-9, 0.25):
        simulator.AdvanceTo(t)
        heights.append(plant.GetPositions(sim_plant_context, scene.box)[6])
    return np.array(heights)


def test_paddles_hold_the_box_by_friction_only_with_enough_squeeze():
    # Friction minimum per paddle: m g / (2 mu) with the box's 2.5 kg and the pair's mu 0.6.
    box_mass = 2.5
    f_min = box_mass * 9.81 / (2 * 0.6)
    zone_z = SceneConfig().handover_zone_centre[2]
    held = _box_height_under_squeeze(2.0 * f_min, duration=1.5)
    print(f"squeeze {2 * f_min:.1f} N: box height {np.round(held, 4)}")
    # Settles a little while the position-controlled arms give under the load, then stays.
    assert held[-1] > zone_z - 0.05
    assert abs(held[-1] - held[-3]) < 1e-3
    dropped = _box_height_under_squeeze(0.7 * f_min, duration=1.0)
    assert dropped[-1] < zone_z - 0.25  # fell onto the table (box centre 0.125 m above it)


# ---------------------------------------------------------------------------------------------
# show-scene


def _count_sdf_geometries(name: str) -> int:
    root = ET.parse(MODELS_DIR / name).getroot()
    return len(list(root.iter("visual"))) + len(list(root.iter("collision")))


def test_show_scene_headless(capsys):
    meshcat = Meshcat()
    diagram, scene = make_scene_diagram(meshcat=meshcat)
    context = diagram.CreateDefaultContext()
    diagram.ForcedPublish(context)
    expected = (
        2 * _count_sdf_geometries("iiwa_style_arm.sdf")
        + _count_sdf_geometries("box.sdf")
        + _count_sdf_geometries("table.sdf")
    )
    assert scene.scene_graph.model_inspector().num_geometries() == expected
    for path in ["left_arm/paddle", "right_arm/iiwa_link_4", "box/box", "table/table_top"]:
        assert meshcat.HasPath(f"/drake/visualizer/{path}"), path

    parser = argparse.ArgumentParser()
    show_scene.register(parser.add_subparsers())
    args = parser.parse_args(["show-scene"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "positions: 21  velocities: 20  actuators: 14" in out
    assert "marker_left" in out and "left_arm" in out

    args = parser.parse_args(["show-scene", "--meshcat", "--duration", "0"])
    assert args.func(args) == 0
    assert "Meshcat: http://" in capsys.readouterr().out


def test_arms_generalized_contact_forces_are_exactly_zero_when_only_the_box_touches():
    """The premise of PaddleContactMonitor's shortcut (``arm_contact_forces``): while the box
    rests on the table and neither arm touches anything, the plant has contacts but each arm's
    generalized contact forces are exactly 0.0 (so the monitor may record a zero without reading
    the contacts one by one); the box's own are not."""
    diagram, scene = _gravity_hold_diagram(use_controller=True)
    plant = scene.plant
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    context = plant.GetMyContextFromRoot(simulator.get_context())
    assert plant.get_contact_results_output_port().Eval(context).num_point_pair_contacts() > 0
    for arm in scene.arm_instances:
        forces = plant.get_generalized_contact_forces_output_port(arm).Eval(context)
        assert forces.size == 7 and not forces.any()
    assert plant.get_generalized_contact_forces_output_port(scene.box).Eval(context).any()
