"""The compiled arms dynamics terms against Drake's MultibodyPlant (the oracle), term by term."""

import dataclasses

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, RevoluteJoint, SpatialInertia, UnitInertia

from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model, arms_terms
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import PoseConfig, SceneConfig


def drake_terms(plant, context, frames):
    """M, C v - tau_g, the frames' Jacobians [w; v], Jdot v and poses [R | p] from Drake."""
    world, kV, origin = plant.world_frame(), JacobianWrtVariable.kV, np.zeros(3)
    M = plant.CalcMassMatrix(context)
    h = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
    J = np.vstack([plant.CalcJacobianSpatialVelocity(context, kV, f, origin, world, world) for f in frames])
    bias = np.concatenate([plant.CalcBiasSpatialAcceleration(context, kV, f, origin, world, world).get_coeffs()
                           for f in frames])
    X = np.stack([f.CalcPoseInWorld(context).GetAsMatrix34() for f in frames])
    return M, h, J, bias, X


def kernel_terms(model, q, v):
    M, h, J, bias, X = np.full((14, 14), np.nan), np.full(14, np.nan), np.full((12, 14), np.nan), \
        np.full(12, np.nan), np.full((2, 3, 4), np.nan)
    arms_terms(model, q, v, M, h, J, bias, X)
    return M, h, J, bias, X


@pytest.mark.parametrize("bases", ["default", "tilted"])
def test_terms_equal_drakes_on_random_states(bases):
    """Every term to 1e-12 (relative to its largest entry) at 200 random states, also with the
    arms' bases rotated off the scene's (so no axis is world-aligned by construction), with
    gravity off (h is then C v alone) and at rest (h is then -tau_g alone)."""
    config = SceneConfig()
    if bases == "tilted":
        config = SceneConfig(left_arm_base=PoseConfig(xyz=[0.1, 0.5, 0.2], rpy=[0.3, -0.2, 1.1]),
                             right_arm_base=PoseConfig(xyz=[-0.2, -0.4, 0.0], rpy=[-0.5, 0.4, -2.0]))
    rng = np.random.default_rng(7)
    for gravity in (True, False):
        arms = make_arms_plant(dataclasses.replace(config, gravity=gravity))
        model = arms_dynamics_model(arms.plant, arms.paddle_frames).packed()
        context = arms.plant.CreateDefaultContext()
        for k in range(100):
            q = rng.uniform(-2.9, 2.9, 14)
            v = np.zeros(14) if k < 5 else rng.uniform(-3.0, 3.0, 14)
            arms.plant.SetPositions(context, q)
            arms.plant.SetVelocities(context, v)
            expected = drake_terms(arms.plant, context, arms.paddle_frames)
            got = kernel_terms(model, q, v)
            for name, a, b in zip(("M", "h", "J", "bias", "X"), got, expected):
                scale = max(1.0, np.max(np.abs(b)))
                assert np.max(np.abs(a - b)) <= 1e-12 * scale, (name, gravity, k)


def test_model_includes_the_welded_paddle():
    """The paddle's mass (welded to link 7) is part of the last moving body: with it removed from
    the model, M no longer matches (so the comparison above can tell)."""
    arms = make_arms_plant()
    model = arms_dynamics_model(arms.plant, arms.paddle_frames)
    paddle_mass = sum(arms.plant.GetBodyByName("paddle", i).default_mass() for i in arms.arm_instances)
    assert paddle_mass > 0
    assert model.mass[0, -1] > arms.plant.GetBodyByName("iiwa_link_7", arms.arm_instances[0]).default_mass()
    lighter = model._replace(mass=model.mass.copy())
    lighter.mass[:, -1] -= paddle_mass / 2
    context = arms.plant.CreateDefaultContext()
    q = np.linspace(-1, 1, 14)
    arms.plant.SetPositions(context, q)
    M_drake = arms.plant.CalcMassMatrix(context)
    assert np.allclose(kernel_terms(model.packed(), q, np.zeros(14))[0], M_drake, atol=1e-12)
    assert not np.allclose(kernel_terms(lighter.packed(), q, np.zeros(14))[0], M_drake, atol=1e-6)


def _one_link_plant(**joint_kwargs):
    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidBox(0.1, 0.1, 0.1))
    body = plant.AddRigidBody("link", inertia)
    joint = plant.AddJoint(RevoluteJoint("joint", plant.world_frame(), body.body_frame(), [0, 0, 1],
                                         **joint_kwargs))
    plant.AddJointActuator("motor", joint)
    return plant, body


def test_refuses_what_it_does_not_model():
    """Joint damping and reflected rotor inertia change M or h; the model refuses them by name."""
    arms = make_arms_plant()
    actuator = arms.plant.GetJointActuatorByName("iiwa_joint_1", arms.arm_instances[0])
    plant, body = _one_link_plant(damping=0.5)
    plant.Finalize()
    with pytest.raises(ValueError, match="damping"):
        arms_dynamics_model(plant, (body.body_frame(), body.body_frame()))
    with pytest.raises(ValueError, match="revolute joints"):
        plant, body = _one_link_plant()
        plant.Finalize()
        arms_dynamics_model(plant, (body.body_frame(), body.body_frame()))
    assert actuator.default_reflected_inertia() == 0.0  # the shipped arms have none


def _arms_plant_with(change):
    """A two-arm plant as make_arms_plant builds it, with ``change(plant, (left, right))`` applied
    before Finalize; returns (plant, paddle frames)."""
    from handover_drake.scene.plant import add_arm, make_parser

    config = SceneConfig()
    plant = MultibodyPlant(0.0)
    parser = make_parser(plant)
    arms = (add_arm(parser, plant, "left_arm", config.left_arm_base.to_rigid_transform()),
            add_arm(parser, plant, "right_arm", config.right_arm_base.to_rigid_transform()))
    change(plant, arms)
    plant.Finalize()
    return plant, tuple(plant.GetFrameByName("paddle_contact", arm) for arm in arms)


def _spring(plant, arms):
    from pydrake.multibody.tree import RevoluteSpring

    plant.AddForceElement(RevoluteSpring(plant.GetJointByName("iiwa_joint_2", arms[0]), 0.0, 100.0))


def _camera_on_link_7(plant, arms):
    camera = plant.AddModelInstance("camera")
    body = plant.AddRigidBody("camera", camera, SpatialInertia(0.5, np.zeros(3), UnitInertia.SolidBox(0.1, 0.1, 0.1)))
    plant.WeldFrames(plant.GetFrameByName("iiwa_link_7", arms[0]), body.body_frame())


def _no_gravity_on_the_left_arm(plant, arms):
    plant.mutable_gravity_field().set_enabled(arms[0], False)


def _fixture_welded_to_the_world(plant, arms):
    fixture = plant.AddModelInstance("fixture")
    body = plant.AddRigidBody("fixture", fixture, SpatialInertia(2.0, np.zeros(3), UnitInertia.SolidBox(0.1, 0.1, 0.1)))
    plant.WeldFrames(plant.world_frame(), body.body_frame())


def _rotor_on_joint_4(plant, arms):
    actuator = plant.GetJointActuatorByName("iiwa_joint_4", arms[1])
    actuator.set_default_rotor_inertia(1e-4)
    actuator.set_default_gear_ratio(100.0)


@pytest.mark.parametrize("change, message", [(_spring, "force elements"), (_camera_on_link_7, "camera moves"),
                                             (_no_gravity_on_the_left_arm, "gravity switched off"),
                                             (_rotor_on_joint_4, "reflected rotor inertia")])
def test_refuses_plants_whose_dynamics_it_would_get_wrong(change, message):
    """Each of these changes M or h in Drake (checked here), and the model refuses the plant by
    name rather than compute something else: a joint spring, a body of another model instance
    welded to a link, gravity off for one arm, a motor's reflected inertia."""
    plant, frames = _arms_plant_with(change)
    reference, _ = _arms_plant_with(lambda plant, arms: None)
    q = np.linspace(-1.0, 1.0, 14) + 0.4
    terms = []
    for p in (plant, reference):
        context = p.CreateDefaultContext()
        p.SetPositions(context, q)
        terms.append(np.concatenate([p.CalcMassMatrix(context).ravel(), p.CalcGravityGeneralizedForces(context)
                                     + p.CalcGeneralizedForces(context, _force_element_forces(p, context))]))
    assert not np.allclose(terms[0], terms[1])
    with pytest.raises(ValueError, match=message):
        arms_dynamics_model(plant, frames)


def _force_element_forces(plant, context):
    """The plant's force elements' generalized forces at ``context`` (springs included)."""
    from pydrake.multibody.tree import MultibodyForces

    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return forces


def test_accepts_bodies_welded_to_the_world():
    """A fixed body (welded to the world through welds only) adds nothing to the arms' terms."""
    plant, frames = _arms_plant_with(_fixture_welded_to_the_world)
    model = arms_dynamics_model(plant, frames).packed()
    context = plant.CreateDefaultContext()
    q, v = np.linspace(-1.0, 1.0, 14), np.linspace(0.5, -0.5, 14)
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    expected = drake_terms(plant, context, frames)
    for got, want in zip(kernel_terms(model, q, v), expected):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))


def test_rotated_base_moves_every_term():
    """A sanity check on the test's tilted bases: they change the poses the kernel computes."""
    a = make_arms_plant()
    b = make_arms_plant(SceneConfig(left_arm_base=PoseConfig(xyz=[0.1, 0.5, 0.2], rpy=[0.3, -0.2, 1.1])))
    q = np.full(14, 0.3)
    Xa = kernel_terms(arms_dynamics_model(a.plant, a.paddle_frames).packed(), q, q)[4]
    Xb = kernel_terms(arms_dynamics_model(b.plant, b.paddle_frames).packed(), q, q)[4]
    assert not np.allclose(Xa[0], Xb[0]) and np.allclose(Xa[1], Xb[1])


def test_paddle_kinematics_match_drakes_frames():
    """The IK's view (R, p, quaternion, J, Jdot v of both paddle frames) against Drake's frame
    queries at random states."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from handover_drake.scene.arms_dynamics_kernel import paddle_kinematics

    arms = make_arms_plant()
    model = arms_dynamics_model(arms.plant, arms.paddle_frames).packed()
    context = arms.plant.CreateDefaultContext()
    world, kV = arms.plant.world_frame(), JacobianWrtVariable.kV
    rng = np.random.default_rng(3)
    J, bias, R, p, quat = np.empty((12, 14)), np.empty(12), np.empty((2, 3, 3)), np.empty((2, 3)), np.empty((2, 4))
    for _ in range(50):
        q, v = rng.uniform(-2.9, 2.9, 14), rng.uniform(-2, 2, 14)
        arms.plant.SetPositions(context, q)
        arms.plant.SetVelocities(context, v)
        paddle_kinematics(model, q, v, J, bias, R, p, quat)
        for i, frame in enumerate(arms.paddle_frames):
            pose = frame.CalcPoseInWorld(context)
            np.testing.assert_allclose(R[i], pose.rotation().matrix(), atol=1e-14)
            np.testing.assert_allclose(p[i], pose.translation(), atol=1e-14)
            np.testing.assert_allclose(quat[i], pose.rotation().ToQuaternion().wxyz(), atol=1e-14)
            np.testing.assert_allclose(J[6 * i:6 * i + 6], arms.plant.CalcJacobianSpatialVelocity(
                context, kV, frame, np.zeros(3), world, world), atol=1e-13)
            np.testing.assert_allclose(bias[6 * i:6 * i + 6], arms.plant.CalcBiasSpatialAcceleration(
                context, kV, frame, np.zeros(3), world, world).get_coeffs(), atol=1e-12)


def test_paddle_positions_system_equals_drakes_frame_poses():
    """PaddlePositions (the compiled kinematics) against the plant's frame poses at random arm
    states, velocities ignored."""
    from handover_drake.scene.paddle_positions import PaddlePositions

    arms = make_arms_plant()
    system = PaddlePositions(arms.plant, arms.paddle_frames)
    context, plant_context = system.CreateDefaultContext(), arms.plant.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = rng.uniform(-2.9, 2.9, 28)
        system.get_input_port().FixValue(context, x)
        arms.plant.SetPositions(plant_context, x[:14])
        expected = np.concatenate([f.CalcPoseInWorld(plant_context).translation() for f in arms.paddle_frames])
        np.testing.assert_allclose(system.get_output_port().Eval(context), expected, rtol=0, atol=1e-14)
