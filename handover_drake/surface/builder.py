"""The surface-contact diagram (paper Fig. 1): one arm's paddle onto the table, along it, off it.

::

    scene/ MultibodyPlant ──arm state──▶ PaddleMarker ──true marker──▶ NoisySensor (240 Hz)
        ▲ actuation                          │ pad (encoders)                │ measured marker
        │                                    ▼                               ▼
    ModeSwitch ◀── u1: HybridForceImpedance  SurfaceTaskPlanner   PointToGeometryDistance (half-space:
        ▲       ◀── u2: HybridForceImpedance   (mode → phases)      the table top, known or measured)
        │ mode                                                               │ signed distance
        └──────────────────────── selector ◀── ContactProbabilityEstimator ◀─┘

The builder only wires; every piece is its own system.  The true contact (Drake's contact
results) goes to a ``BodyContactMonitor`` for the metrics only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, MatrixGain

from handover_drake.criterion.builder import add_criterion
from handover_drake.criterion.mode_switch import ModeSwitch
from handover_drake.errors import InputError
from handover_drake.handover.builder import advance_in_steps, read_logs, save_recording, start_recording
from handover_drake.handover.kernels import load_compiled_kernels
from handover_drake.scene.body_contact_monitor import BodyContactMonitor
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import arm_actuation_matrix, arm_state_selector, build_scene
from handover_drake.sensing.noisy_sensor import NoisySensor
from handover_drake.surface.config import SurfaceScenario
from handover_drake.surface.hybrid_force_impedance_controller import HybridForceImpedanceController
from handover_drake.surface.metrics import surface_metrics
from handover_drake.surface.paddle_marker import PaddleMarker
from handover_drake.surface.surface_task_planner import SurfaceTaskPlanner

ARM = 0
"""The working arm: the left one (the right stays home)."""


@dataclass
class SurfaceResult:
    """Logs of one run (sampled at the plant's step) and its metrics."""

    t: np.ndarray
    logs: dict
    metrics: dict
    scenario: SurfaceScenario


@dataclass
class SurfaceDiagram:
    """The built diagram; one built diagram runs many seeds (:meth:`run`)."""

    diagram: object
    scene: object
    systems: dict
    loggers: dict
    scenario: SurfaceScenario
    visualizer: Optional[MeshcatVisualizer] = None
    meshcat: Optional[Meshcat] = None

    def new_context(self, seed: Optional[int] = None):
        """A fresh Context for the run ``seed`` (default: the scenario's): the sensors' seeds."""
        seed = self.scenario.seed if seed is None else seed
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        context = self.diagram.CreateDefaultContext()
        for system in self.systems["sensors"]:
            system.set_seed(system.GetMyMutableContextFromRoot(context), int(seed))
        return context

    def run(self, seed: Optional[int] = None, *, show_progress: bool = False, record: Optional[str] = None,
            realtime: bool = False) -> SurfaceResult:
        """Simulate ``scenario.duration`` s of the run ``seed``; ``record``: save a Meshcat replay."""
        seed = self.scenario.seed if seed is None else seed
        simulator = Simulator(self.diagram, self.new_context(seed))
        if realtime:
            simulator.set_target_realtime_rate(1.0)
        if record and self.visualizer is None:
            raise ValueError("record needs a diagram built with a Meshcat (build_surface_contact(..., meshcat=...))")
        if record:
            start_recording(self.visualizer, realtime)
        wall = advance_in_steps(simulator, self.scenario.duration, "surface contact", show_progress)
        if record:
            save_recording(self.visualizer, self.meshcat, record)
        t, logs = read_logs(self.loggers, simulator.get_context())
        scenario = self.scenario if seed == self.scenario.seed else dataclasses.replace(self.scenario, seed=int(seed))
        metrics = surface_metrics(t, logs, scenario)
        metrics.update(sim_time_s=float(scenario.duration), wall_time_s=float(wall))
        return SurfaceResult(t, logs, metrics, scenario)


def build_surface_contact(scenario: SurfaceScenario, meshcat: Optional[Meshcat] = None) -> SurfaceDiagram:
    """Build the surface-contact diagram of ``scenario`` (module docstring)."""
    scenario.validate()
    s = scenario
    load_compiled_kernels()
    builder = DiagramBuilder()
    scene = build_scene(builder, s.scene)
    plant = scene.plant
    arms = make_arms_plant(s.scene)
    period = 1.0 / s.mocap.rate
    step = plant.time_step()

    arm_state = builder.AddNamedSystem("arm_state", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    builder.Connect(plant.get_state_output_port(), arm_state.get_input_port())
    arm_state = arm_state.get_output_port()

    # The table top, where it is and where the controller believes it (known: off by
    # surface_error along its normal; measured: as the motion capture sees its markers).
    table = s.scene.table_pose.to_rigid_transform()
    believed = table.multiply(RigidTransform([0.0, 0.0, s.mocap.surface_error]))
    marker = builder.AddNamedSystem("paddle_marker", PaddleMarker(arms.plant, arms.paddle_frames[ARM],
                                                                  s.mocap.marker_offset))
    builder.Connect(arm_state, marker.GetInputPort("arm_state"))
    marker_sensor = builder.AddNamedSystem("marker_sensor", NoisySensor(
        3, period, s.mocap.noise_std, s.mocap.dropout_probability, seed=s.seed, forced_dropouts=s.mocap.forced_dropouts))
    builder.Connect(marker.GetOutputPort("marker_position"), marker_sensor.get_input_port())
    sensors = [marker_sensor]
    entry = s.estimator
    measurement = dataclasses.replace(
        entry.measurement, normal=believed.rotation().col(2).tolist(), point=believed.translation().tolist(),
        measured=s.mocap.surface_pose == "measured", offset=s.mocap.marker_offset, reduce="any")
    surface_pose = None
    if s.mocap.surface_pose == "measured":
        q = table.rotation().ToQuaternion()
        truth = builder.AddNamedSystem("table_pose", ConstantVectorSource(
            np.array([q.w(), q.x(), q.y(), q.z(), *table.translation()])))
        table_sensor = builder.AddNamedSystem("table_sensor", NoisySensor(
            7, period, [0.0] * 4 + [s.mocap.noise_std] * 3, 0.0, seed=s.seed + 1))
        builder.Connect(truth.get_output_port(), table_sensor.get_input_port())
        sensors.append(table_sensor)
        surface_pose = table_sensor.GetOutputPort("measured")
    estimator, selector = add_criterion(
        builder, dataclasses.replace(entry, measurement=measurement), s.selector, dimension=3,
        default_noise_std=s.mocap.noise_std, period=period,
        system_position=marker_sensor.GetOutputPort("measured"), agent_position=None, object_pose=surface_pose)
    mode = selector.GetOutputPort("mode")

    home_pose = _pad_home_pose(arms, scene.q0)
    planner = builder.AddNamedSystem("planner", SurfaceTaskPlanner(s.task, believed, home_pose, period=step))
    posture = working_posture(arms, scene.q0, planner.wipe_middle_pose())
    builder.Connect(mode, planner.GetInputPort("mode"))
    builder.Connect(marker.GetOutputPort("pad_position"), planner.GetInputPort("pad_position"))
    controllers = {}
    for name, force_controlled in (("u1", True), ("u2", False)):
        controller = builder.AddNamedSystem(name, HybridForceImpedanceController(
            arms.plant, arms.paddle_frames[ARM], ARM, s.controller, posture, planner.normal, force_controlled))
        builder.Connect(arm_state, controller.GetInputPort("arm_state"))
        for port in ("pose_desired", "velocity_desired", "normal_force"):
            builder.Connect(planner.GetOutputPort(port), controller.GetInputPort(port))
        controllers[name] = controller
    switch = builder.AddNamedSystem("mode_switch", ModeSwitch(14))
    builder.Connect(controllers["u1"].get_output_port(), switch.GetInputPort("u_contact"))
    builder.Connect(controllers["u2"].get_output_port(), switch.GetInputPort("u_free"))
    builder.Connect(mode, switch.GetInputPort("mode"))
    actuation = builder.AddNamedSystem("actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(switch.GetOutputPort("u"), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())

    paddle = plant.GetBodyByName("paddle", scene.arm_instances[ARM])
    table_bodies = [plant.get_body(index).index() for index in plant.GetBodyIndices(scene.table)]
    monitor = builder.AddNamedSystem("contact_monitor", BodyContactMonitor(paddle.index(), table_bodies))
    builder.Connect(plant.get_contact_results_output_port(), monitor.GetInputPort("contact_results"))

    signals = {
        "mode": mode, "phase": planner.GetOutputPort("phase"), "contact": monitor.get_output_port(),
        "pad_position": marker.GetOutputPort("pad_position"), "pose_desired": planner.GetOutputPort("pose_desired"),
        "normal_force_command": planner.GetOutputPort("normal_force"),
        "distance_measured": estimator.GetOutputPort("distance_measured"),
        "contact_probability": estimator.GetOutputPort("contact_probability"),
        "separation_probability": estimator.GetOutputPort("separation_probability"),
    }
    loggers = {}
    for name, port in signals.items():
        loggers[name] = LogVectorOutput(port, builder, step)
        loggers[name].set_name(f"log_{name}")
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat,
                                                    MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("surface_contact")
    systems = {"planner": planner, "estimator": estimator, "selector": selector, "monitor": monitor,
               "sensors": sensors, **controllers}
    return SurfaceDiagram(diagram, scene, systems, loggers, s, visualizer, meshcat)


def working_posture(arms, q0, pad_pose: RigidTransform) -> np.ndarray:
    """The 14 joint angles the controllers keep the arms near (their null-space posture): the
    working arm at an IK solution of ``pad_pose`` (the pad face down halfway along the wipe)
    nearest home, inside the joint limits by a margin, the other arm at home.  Without it the posture
    of home drifts the wrist onto a joint limit as the pad turns face down."""
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    plant = arms.plant
    ik = InverseKinematics(plant, with_joint_limits=False)
    frame = arms.paddle_frames[ARM]
    p = pad_pose.translation()
    ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p - 1e-4, p + 1e-4)
    ik.AddOrientationConstraint(frame, RotationMatrix(), plant.world_frame(), pad_pose.rotation(), 1e-3)
    q = ik.q()
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    margin = 0.4  # [rad] from each limit
    prog = ik.get_mutable_prog()
    arm, other = slice(7 * ARM, 7 * ARM + 7), slice(7 * (1 - ARM), 7 * (2 - ARM))
    prog.AddBoundingBoxConstraint(lower[arm] + margin, upper[arm] - margin, q[arm])
    prog.AddBoundingBoxConstraint(q0[other], q0[other], q[other])
    prog.AddQuadraticErrorCost(np.eye(14), q0, q)
    result = Solve(prog, q0)
    if not result.is_success():
        raise InputError("task.contact_point: the working arm cannot reach the pad face down there "
                         f"(inside its joint limits), at {np.round(p, 3).tolist()}")
    return result.GetSolution(q)


def _pad_home_pose(arms, q0) -> RigidTransform:
    """The working arm's pad frame in world at the home joint angles."""
    context = arms.plant.CreateDefaultContext()
    arms.plant.SetPositions(context, q0)
    return arms.paddle_frames[ARM].CalcPoseInWorld(context)


def simulate_surface_contact(scenario: SurfaceScenario, seed: Optional[int] = None, **run_options) -> SurfaceResult:
    """Build and run in one call (``run_options``: :meth:`SurfaceDiagram.run`'s)."""
    return build_surface_contact(scenario).run(seed, **run_options)
