"""Loading the free-space branch's compiled kernels before a simulation needs them.

:func:`compile_ik_kernel` runs one CentralizedIK tick and one eq. (18) evaluation (the IK's
acceleration solve, :mod:`~handover_drake.free_space.ik_kernel`, and the arms' dynamics terms,
:mod:`~handover_drake.scene.arms_dynamics_kernel`), :func:`compile_planner_kernel` a few ticks of
the virtual-object planner (:mod:`~handover_drake.free_space.planner_kernel`), the code paths of a
diagram, so Numba compiles them (or loads them from its cache) now; :func:`ik_reaching_from` is
that IK tick's setup, which the controller benchmark times too.
"""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from handover_drake.free_space.centralized_ik import CentralizedIK
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.joint_impedance_controller import JointImpedanceController
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.free_space.virtual_object_planner import VirtualObjectPlanner
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import SceneConfig

__all__ = ["compile_ik_kernel", "compile_planner_kernel", "ik_reaching_from"]


def ik_reaching_from(arms, q0, acceleration_desired):
    """A 1 kHz CentralizedIK at posture q0 and its Context, its inputs fixed: the paddles'
    targets 1 cm off in x, y and z, upright orientations, zero velocity and the given
    acceleration (12)."""
    ik = CentralizedIK(arms.plant, arms.paddle_frames, q0, FreeSpaceConfig(ik_period=0.001))
    context = ik.CreateDefaultContext()
    p0 = ik.GetOutputPort("end_effector_position").Eval(context).copy()
    ik.GetInputPort("grasp_position_desired").FixValue(context, p0 + 0.01)
    ik.GetInputPort("grasp_orientation_desired").FixValue(context, np.tile([1.0, 0.0, 0.0, 0.0], 2))
    ik.GetInputPort("grasp_velocity_desired").FixValue(context, np.zeros(12))
    ik.GetInputPort("grasp_acceleration_desired").FixValue(context, acceleration_desired)
    return ik, context


def compile_ik_kernel() -> None:
    """Compile, or load from Numba's cache, the free-space branch's compiled kernels (the IK's
    acceleration solve and the arms' dynamics terms; eq. (18)) by running one IK tick and one
    eq. (18) evaluation (the same code paths as in a diagram; ``handover-drake compile``)."""
    scene_config = SceneConfig()
    q0 = np.asarray(scene_config.left_arm_q0 + scene_config.right_arm_q0)
    arms = make_arms_plant(scene_config)
    ik, context = ik_reaching_from(arms, q0, np.zeros(12))
    ik.EvalUniquePeriodicDiscreteUpdate(context)
    config = FreeSpaceConfig()
    controller = JointImpedanceController(arms.plant, np.tile(config.joint_stiffness, 2),
                                          np.tile(config.joint_damping, 2), arms_dynamics_model_of(arms))
    context = controller.CreateDefaultContext()
    x = np.concatenate((q0, np.zeros(14)))
    for name, value in (("arm_state", x), ("desired_state", x), ("desired_acceleration", np.zeros(14))):
        controller.GetInputPort(name).FixValue(context, value)
    controller.GetOutputPort("tau").Eval(context)


def compile_planner_kernel() -> None:
    """Compile, or load from Numba's cache, the virtual-object planner's kernels (its filter
    sample and its tick, with the along-the-normal approach) by simulating three of its ticks
    with a box in view."""
    config = FreeSpaceConfig(intercept_point=[0.55, 0.0, 0.45], approach=NormalApproachParameters())
    planner = VirtualObjectPlanner(config.planner_parameters(None), (RigidTransform(), RigidTransform()))
    context = planner.CreateDefaultContext()
    planner.GetInputPort("box_pose_measured").FixValue(context, [1.0, 0.0, 0.0, 0.0, 0.9, 0.05, 0.5])
    for name, value in (("end_effector_position", [0.55, 0.3, 0.45, 0.55, -0.3, 0.45]),
                        ("end_effector_velocity", np.zeros(6)), ("end_effector_acceleration", np.zeros(6))):
        planner.GetInputPort(name).FixValue(context, value)
    Simulator(planner, context).AdvanceTo(2.5 * config.planner_period)
