"""The free-space reach test bench: both paddles reach a scripted moving box with u2 alone.

:func:`simulate_free_space_reach` builds and runs the closed loop (scene plant, a box pushed along
a :class:`~handover_drake.free_space.box_path_follower.ScriptedBoxPath`, its motion capture from
:func:`add_box_mocap`, and the branch of :mod:`~handover_drake.free_space.builder`) and returns
its logs as a :class:`ReachResult`.  It exercises u2 without the rest of the hand-over, so it sits
next to the branch (``tests/test_free_space.py`` and ``examples/free_space_reach.py`` both run it).
"""

import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, MatrixGain

from handover_drake.free_space.box_path_follower import BoxPathFollower, ScriptedBoxPath
from handover_drake.free_space.builder import make_free_space_controller
from handover_drake.free_space.config import MOCAP_PERIOD, FreeSpaceConfig
from handover_drake.scene.plant import Scene, SceneConfig, arm_actuation_matrix, build_scene
from handover_drake.sensing.noisy_sensor import NoisySensor

__all__ = ["add_box_mocap", "ReachResult", "simulate_free_space_reach"]


def add_box_mocap(
    builder: DiagramBuilder, scene: Scene, noise_std: float = 0.0, period: float = MOCAP_PERIOD, seed: int = 0
) -> tuple[OutputPort, NoisySensor]:
    """Motion capture of the box: the 7-vector [qw, qx, qy, qz, x, y, z] of the box pose,
    sampled every ``period`` with Gaussian noise ``noise_std`` [m] on the position (orientation
    exact).  Returns (the ``measured`` port, the NoisySensor, for its seed)."""
    plant = scene.plant
    S = np.zeros((7, 13))
    S[:, :7] = np.eye(7)  # plant box state: [qw qx qy qz x y z w v]
    reorder = builder.AddNamedSystem("box_pose_from_state", MatrixGain(S))
    builder.Connect(plant.get_state_output_port(scene.box), reorder.get_input_port())
    sensor = builder.AddNamedSystem(
        "box_mocap", NoisySensor(7, period, noise_std=[0.0] * 4 + [noise_std] * 3, seed=seed)
    )
    builder.Connect(reorder.get_output_port(), sensor.get_input_port())
    return sensor.GetOutputPort("measured"), sensor


@dataclass
class ReachResult:
    """Logs of :func:`simulate_free_space_reach` (times at the log period)."""

    t: np.ndarray
    """Sample times (N,) [s]."""
    paddle_position: np.ndarray
    """Actual paddle contact points (N, 2, 3) [m] (left, right)."""
    paddle_velocity: np.ndarray
    """Their translational velocities (N, 2, 3) [m/s]."""
    grasp_position: np.ndarray
    """The box's actual grasp points (N, 2, 3) [m]."""
    grasp_velocity: np.ndarray
    """Their velocities (N, 2, 3) [m/s]."""
    paddle_z_error: np.ndarray
    """Angle between each paddle's z axis and its grasp frame's z axis (N, 2) [rad]."""
    arm_q: np.ndarray
    """Arm joint positions (N, 14) [rad]."""
    coordination: np.ndarray
    """gamma, gammadot, gammaddot (N, 3)."""
    arm_arm_distance: np.ndarray
    """Smallest signed distance between a left-arm and a right-arm geometry (N,) [m]."""
    virtual_grasp_position: np.ndarray
    """The planner's desired grasp points x_v^i (N, 2, 3) [m]."""
    virtual_object_state: np.ndarray
    """The planner's [x_v, xdot_v] (N, 6)."""
    box_state_estimated: np.ndarray
    """The planner's filtered box [x_e, xdot_e, xddot_e] (N, 9)."""
    commanded_paddle_position: np.ndarray
    """The IK's commanded paddle contact points p(q_d) (N, 2, 3) [m]."""
    box_stop_time: float
    """When the scripted box comes to rest [s]."""
    wall_time: float
    """Wall-clock simulation time [s]."""


def _arm_arm_distance(scene: Scene, query, inspector) -> float:
    """Smallest signed distance over geometry pairs with one geometry on each arm."""
    plant = scene.plant
    left = set(plant.GetBodyIndices(scene.left_arm))
    right = set(plant.GetBodyIndices(scene.right_arm))
    best = math.inf
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.5):
        a = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A)).index()
        b = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B)).index()
        if (a in left and b in right) or (a in right and b in left):
            best = min(best, pair.distance)
    return best


def simulate_free_space_reach(
    config: Optional[FreeSpaceConfig] = None,
    path: Optional[ScriptedBoxPath] = None,
    noise_std: float = 0.0,
    seed: int = 0,
    duration: Optional[float] = None,
    meshcat: Optional[Meshcat] = None,
    record: bool = False,
    scene_config: Optional[SceneConfig] = None,
    log_period: float = 0.01,
) -> ReachResult:
    """Both paddles reach the scripted moving box: scene plant + BoxPathFollower + mocap + u2.

    The box is a free body pushed along ``path`` by :class:`BoxPathFollower` (so it moves as
    scripted whatever the arms do, unless they push it); the arms start at q0; the controller
    sees only the box's motion-capture pose (240 Hz, ``noise_std`` on the position).  Runs to
    ``duration`` (default: path end + 0.5 s).  If ``meshcat`` is given it is drawn there, and
    ``record`` records the run for ``meshcat.StaticHtml()``.
    """
    config = config if config is not None else FreeSpaceConfig(standoff=0.004)
    path = path if path is not None else ScriptedBoxPath()
    duration = duration if duration is not None else path.end_time + 0.5
    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)

    follower = builder.AddNamedSystem(
        "box_path_follower", BoxPathFollower(plant, box_body, path, np.eye(3))
    )
    builder.Connect(plant.get_state_output_port(scene.box), follower.get_input_port())
    builder.Connect(follower.get_output_port(), plant.get_applied_spatial_force_input_port())
    mocap, sensor = add_box_mocap(builder, scene, noise_std=noise_std, seed=seed)
    controller = builder.AddSystem(make_free_space_controller(scene, config))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("plant_state"))
    builder.Connect(mocap, controller.GetInputPort("box_pose_measured"))
    actuation = builder.AddNamedSystem("arm_actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(controller.GetOutputPort("tau"), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, log_period)
    gamma_log = LogVectorOutput(controller.GetOutputPort("coordination"), builder, log_period)
    virtual_log = LogVectorOutput(controller.GetOutputPort("grasp_position_desired"), builder, log_period)
    object_log = LogVectorOutput(controller.GetOutputPort("virtual_object_state"), builder, log_period)
    estimate_log = LogVectorOutput(controller.GetOutputPort("box_state_estimated"), builder, log_period)
    commanded_log = LogVectorOutput(controller.GetOutputPort("end_effector_position_commanded"), builder, log_period)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, box_body, RigidTransform(path.position(0.0)))
    plant.SetFreeBodySpatialVelocity(plant_context, box_body, SpatialVelocity(np.zeros(3), path.velocity(0.0)))
    sensor.set_seed(sensor.GetMyMutableContextFromRoot(context), seed)
    if visualizer is not None and record:
        visualizer.StartRecording()
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    if visualizer is not None and record:
        visualizer.PublishRecording()

    # Post-process the logged states with a scratch diagram context (FK, geometry queries).
    log = state_log.FindLog(context)
    t = log.sample_times()
    X = log.data().T
    scratch = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(scratch)
    sg_context = scene.scene_graph.GetMyContextFromRoot(scratch)
    query_port = scene.scene_graph.get_query_output_port()
    world = plant.world_frame()
    paddles = scene.paddle_frames
    grasps = (scene.grasp_left, scene.grasp_right)
    n = len(t)
    pp, pv, gp, gv = (np.zeros((n, 2, 3)) for _ in range(4))
    zerr = np.zeros((n, 2))
    dist = np.zeros(n)
    iq = np.array([plant.GetJointByName(f"iiwa_joint_{j}", m).position_start() for m in scene.arm_instances for j in range(1, 8)])
    for k in range(n):
        plant.SetPositionsAndVelocities(pc, X[k])
        v = X[k][plant.num_positions():]
        for i in range(2):
            for frames, P, V in ((paddles, pp, pv), (grasps, gp, gv)):
                P[k, i] = frames[i].CalcPoseInWorld(pc).translation()
                J = plant.CalcJacobianTranslationalVelocity(pc, JacobianWrtVariable.kV, frames[i], np.zeros(3), world, world)
                V[k, i] = J @ v
            z_p = paddles[i].CalcPoseInWorld(pc).rotation().matrix()[:, 2]
            z_g = grasps[i].CalcPoseInWorld(pc).rotation().matrix()[:, 2]
            zerr[k, i] = math.acos(min(1.0, max(-1.0, float(z_p @ z_g))))
        dist[k] = _arm_arm_distance(scene, query_port.Eval(sg_context), query_port.Eval(sg_context).inspector())
    return ReachResult(
        t=t,
        paddle_position=pp,
        paddle_velocity=pv,
        grasp_position=gp,
        grasp_velocity=gv,
        paddle_z_error=zerr,
        arm_q=X[:, iq],
        coordination=gamma_log.FindLog(context).data().T,
        arm_arm_distance=dist,
        virtual_grasp_position=virtual_log.FindLog(context).data().T.reshape(-1, 2, 3),
        virtual_object_state=object_log.FindLog(context).data().T,
        box_state_estimated=estimate_log.FindLog(context).data().T,
        commanded_paddle_position=commanded_log.FindLog(context).data().T.reshape(-1, 2, 3),
        box_stop_time=path.end_time,
        wall_time=wall,
    )
