"""The hand-over of the paper's Section IV as one Drake Diagram, built from a scenario file.

A person brings the box; two paddle arms reach it with the virtual-object planner and the joint
impedance controller (u2), detect contact from noisy 240 Hz motion capture alone (the paper's
criterion over d = 6: both paddle contact points against both markers), take it over with the
projected inverse dynamics controller (u1), carry it, put it on the table, open, and - once the
criterion confirms that contact is broken - go home::

    HumanCarrier ──spatial force──▶ MultibodyPlant ──state──▶ PaddlePositions ──▶ estimator
         ▲ mode                       ▲ actuation  └──box state──▶ MocapSensor ──markers──▶ estimator
         │                            │                                 │ box pose
     selector ◀── probabilities ── ContactProbabilityEstimator            ▼
         │ mode                       │                        HoldLastValid ──▶ supervisor, u1
         ▼                            │
    ModeSwitch ◀── u2: VirtualObjectPlanner → GraspReleasePlanner → CentralizedIK → JointImpedance
         ▲    ◀── release switch ◀── u1: ProjectedInverseDynamics ◀── supervisor (box pose desired)

Each named slot (:data:`SLOTS`) can be swapped: by a YAML tag where the scenario has a Union
(``selector``), or in Python with ``replace={"slot": system}``; a replacement is checked for the
slot's ports.  :func:`simulate_handover` runs it and returns logs and the metrics of
:func:`~handover_drake.handover.metrics.handover_metrics`.

Each branch wires itself: :func:`~handover_drake.sensing.builder.add_motion_capture`,
:func:`~handover_drake.criterion.builder.add_criterion`,
:func:`~handover_drake.free_space.builder.add_free_space_branch` and
:func:`~handover_drake.contact.builder.add_contact_branch`; this module adds the person, the task
supervisor, the two mode switches, the contact monitor and the loggers.
"""

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, PortDataType
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, MatrixGain, Multiplexer

from handover_drake.contact.builder import add_contact_branch
from handover_drake.criterion.builder import add_criterion
from handover_drake.criterion.confidence_selector import ConfidenceSelector
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.criterion.mode_switch import ModeSwitch
from handover_drake.criterion.point_to_geometry_distance import PointToGeometryDistance, Shape
from handover_drake.free_space.builder import add_free_space_branch
from handover_drake.handover.grasp_monitor import GraspMonitor
from handover_drake.handover.grasp_release_planner import GraspReleasePlanner
from handover_drake.handover.handover_supervisor import HandoverSupervisor
from handover_drake.criterion.stats import CriterionParameters
from handover_drake.handover.human_carrier import HumanCarrier, recorded_path, start_position
from handover_drake.handover.human_taker import HumanTaker
from handover_drake.handover.recorded_path import RecordedPath
from handover_drake.handover.take_detector import TakeDetector
from handover_drake.sensing.noisy_sensor import NoisySensor
from handover_drake.handover.meshcat_view import MeshcatPause, add_meshcat_view
from handover_drake.handover.metrics import run_metrics
from handover_drake.handover.config import HoldConfig
from handover_drake.handover.scenario import CarrierConfig, HandoverScenario, TaskConfig
from handover_drake.progress import Progress
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.paddle_contact_monitor import PaddleContactMonitor
from handover_drake.scene.paddle_positions import PaddlePositions
from handover_drake.scene.plant import PoseConfig, arm_actuation_matrix, arm_state_selector, build_scene
from handover_drake.sensing.body_points import BodyPoints
from handover_drake.sensing.builder import add_motion_capture
from handover_drake.slots import check_slot_names, pick, ports, require_ports
from handover_drake.handover.kernels import load_compiled_kernels

SLOTS = ("mocap", "estimator", "selector", "carrier", "free_space", "contact", "supervisor")
"""Replaceable components of the hand-over diagram."""


@dataclass
class HandoverDiagram:
    """The built diagram and what a caller needs from it.

    One built diagram serves many runs: everything a run changes lives in its Context.  Each
    random system keeps its seed as a numeric parameter (``set_seed``), and the state that
    follows from the seed (the box starts in the person's hand) is set with it
    (:meth:`set_seed`); the diagram's default Context is the run ``scenario.seed``.
    :meth:`run` simulates one seed from a fresh Context.

    Drake's ``SetRandomContext`` does not reach these seeds: pydrake lets a Python system
    override neither ``SetRandomState`` nor ``SetRandomParameters``, whose defaults reset its
    state and parameters to their model values, i.e. to the run ``scenario.seed``.
    """

    diagram: object
    scene: object
    systems: dict
    """Systems by slot name, plus "switch", "release_switch", "monitor", "paddles", "box_pose_held",
    "grasp_monitor"."""
    loggers: dict
    """VectorLogSinks by signal name."""
    visualizer: Optional[MeshcatVisualizer]
    scenario: HandoverScenario
    meshcat: Optional[Meshcat] = None
    """Where the scene is drawn (None: headless)."""

    def random_systems(self) -> list:
        """The systems with a seed parameter (a ``set_seed(context, seed)`` method), in every
        subdiagram."""
        found, pending = [], [self.diagram]
        while pending:
            for system in pending.pop().GetSystems():
                if hasattr(system, "set_seed"):
                    found.append(system)
                if hasattr(system, "GetSystems"):
                    pending.append(system)
        return found

    def set_seed(self, context, seed: int) -> None:
        """Make ``context`` (the diagram's) the run ``seed``: every random system's seed, and the
        box's initial pose and the held box pose at the person's start position."""
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        for system in self.random_systems():
            system.set_seed(system.GetMyMutableContextFromRoot(context), int(seed))
        carrier = self.systems["carrier"]
        if not hasattr(carrier, "start_position"):
            return  # a replaced person without a start: the scene's default box pose stands
        start = carrier.start_position(carrier.GetMyContextFromRoot(context))
        plant = self.scene.plant
        box = plant.GetBodyByName("box", self.scene.box)
        plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), box, RigidTransform(start))
        held = self.systems["box_pose_held"]
        held.set_initial(held.GetMyMutableContextFromRoot(context), np.concatenate([[1.0, 0.0, 0.0, 0.0], start]))

    def new_context(self, seed: Optional[int] = None):
        """A fresh Context of the diagram for the run ``seed`` (default: the scenario's)."""
        context = self.diagram.CreateDefaultContext()
        self.set_seed(context, self.scenario.seed if seed is None else seed)
        return context

    def run(self, seed: Optional[int] = None, *, show_progress: bool = False, realtime: bool = False,
            record: Optional[str] = None, before_step=None) -> "HandoverResult":
        """Simulate ``scenario.duration`` s of the run ``seed`` (default: the scenario's) from a
        fresh Context; returns its logs and metrics.  ``realtime`` paces it at the wall clock;
        ``record`` saves a Meshcat replay there (needs a diagram built with a Meshcat);
        ``before_step(simulator)`` runs before each 0.1 s chunk (e.g. a pause button)."""
        seed = self.scenario.seed if seed is None else seed
        simulator = Simulator(self.diagram, self.new_context(seed))
        if realtime:
            simulator.set_target_realtime_rate(1.0)
        recording = record and self.visualizer is not None
        if record and not recording:
            raise ValueError("record needs a diagram built with a Meshcat (build_handover(..., meshcat=...))")
        if recording:
            start_recording(self.visualizer, realtime)
        wall = advance_in_steps(simulator, self.scenario.duration, "handover", show_progress, before_step=before_step)
        if recording:
            save_recording(self.visualizer, self.meshcat, record)
        times, logs = read_logs(self.loggers, simulator.get_context())
        scenario = self.scenario if seed == self.scenario.seed else dataclasses.replace(self.scenario, seed=int(seed))
        metrics = run_metrics(times, logs, scenario)
        metrics["sim_time_s"] = float(scenario.duration)
        metrics["wall_time_s"] = float(wall)
        return HandoverResult(times, logs, metrics, scenario)


def build_handover(scenario: HandoverScenario, replace: Optional[dict] = None, meshcat: Optional[Meshcat] = None,
                   meshcat_controls: bool = False) -> HandoverDiagram:
    """Build the hand-over Diagram (see the module docstring).

    ``replace`` maps slot names of :data:`SLOTS` to systems used instead of the configured ones;
    each is checked for the ports it is wired through.  With ``meshcat`` the scene is drawn there
    (illustration geometry), framed by the work-cell camera, with the overlay of
    :mod:`~handover_drake.handover.meshcat_view` (the person, the measured markers, the mode as
    the pads' colour, P(contact) as a bar); ``meshcat_controls`` adds the push button (for a
    live run: a click changes the run).
    """
    check_slot_names(replace, SLOTS)
    scenario.validate()
    s = scenario
    load_compiled_kernels()  # now, not at the first IK and contact ticks (handover_drake.handover.kernels)
    # The default Context is the run s.seed: the plant's default box pose is that run's start
    # (HandoverDiagram.set_seed moves it for another seed).
    # A recorded giver's path (None without one) is read once, here, for the start and the person.
    path = recorded_path(s.carrier, s.scene.handover_zone_centre)
    start = start_position(s.carrier, s.seed, path)
    scene_config = dataclasses.replace(s.scene, box_pose=PoseConfig(xyz=[float(v) for v in start], rpy=[0.0, 0.0, 0.0]))

    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    arms = make_arms_plant(scene_config)
    period = 1.0 / s.mocap.rate
    box_state = plant.get_state_output_port(scene.box)
    plant_state = plant.get_state_output_port()

    arm_state = builder.AddNamedSystem("arm_state", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    builder.Connect(plant_state, arm_state.get_input_port())
    paddles = builder.AddNamedSystem("paddle_positions", PaddlePositions(arms.plant, arms.paddle_frames))
    builder.Connect(arm_state.get_output_port(), paddles.GetInputPort("arm_state"))
    paddle_positions = paddles.GetOutputPort("paddle_positions")

    mocap, held_pose = add_motion_capture(builder, scene, box_state, paddle_positions, s.mocap, s.seed, start, replace)
    estimator, selector = add_criterion(
        builder, s.estimator, s.selector, dimension=6, default_noise_std=s.mocap.noise_std, period=period,
        system_position=paddle_positions, agent_position=mocap.GetOutputPort("marker_positions_measured"),
        replace=replace, object_pose=mocap.GetOutputPort("box_pose_measured"), object_size=scene.box_size)
    mode = selector.GetOutputPort("mode")
    # The person and the supervisor watch the mode (and the supervisor the held pose) at the
    # motion capture's rate, at which both change.
    carrier = add_carrier(builder, scene, s.carrier, s.seed, box_state, mode, replace, period=period, path=path,
                          connect_forces=s.taker is None)
    supervisor = add_supervisor(builder, s.task, mode, carrier.GetOutputPort("released"),
                                held_pose.GetOutputPort("held"), replace, period=period,
                                reach_centre=scene.handover_zone_centre, hold=s.hold)
    grasp_monitor = add_grasp_monitor(builder, scene, s.hold, supervisor, held_pose.GetOutputPort("held"),
                                      paddle_positions, ports(estimator, "output").get("distance_mean"), mode,
                                      period=period)
    take = None
    if s.taker is not None:
        take = add_take_away(builder, scene, s, box_state, mocap.GetOutputPort("box_pose_measured"), supervisor,
                             carrier.GetOutputPort("spatial_forces"), period=period)
    touchdown = None
    if s.touchdown.detect and s.task.finish == "place":
        touchdown = add_touchdown_detection(builder, s, scene, mocap.GetOutputPort("box_pose_measured"), supervisor,
                                            period=period)

    release_planner = make_release_planner(scene, s.task, s.free_space.ik_period)
    free = add_free_space_branch(builder, scene, arms, s.free_space, release_planner, plant_state,
                                 mocap.GetOutputPort("box_pose_measured"), supervisor, replace)
    contact = add_contact_branch(builder, scene, arms, s.contact, plant_state, held_pose.GetOutputPort("held"),
                                 supervisor, replace)
    switch, release_switch = add_mode_switches(builder, free, contact, supervisor, mode)
    actuation = builder.AddNamedSystem("actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(switch.GetOutputPort("u"), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())

    monitor = add_contact_monitor(builder, scene, mode, period)

    systems = {"paddles": paddles, "mocap": mocap, "estimator": estimator, "selector": selector,
               "carrier": carrier, "supervisor": supervisor, "free_space": free, "contact": contact,
               "switch": switch, "release_switch": release_switch, "monitor": monitor,
               "box_pose_held": held_pose, "grasp_monitor": grasp_monitor}
    if take is not None:
        systems.update(take)
    if touchdown is not None:
        systems.update(touchdown)
    # The monitor's four ground-truth signals from its one summary port, split in C++.
    summary = builder.AddNamedSystem("contact_summary_split", Demultiplexer([2, 2, 1, 1]))
    builder.Connect(monitor.GetOutputPort("contact_summary"), summary.get_input_port())
    signals = {
        "box_state": box_state,
        "paddle_positions": paddle_positions,
        "markers_measured": mocap.GetOutputPort("marker_positions_measured"),
        "mode": mode,
        "phase": supervisor.GetOutputPort("phase") if "phase" in ports(supervisor, "output") else None,
        "paddle_in_contact": summary.get_output_port(0),
        "paddle_normal_force": summary.get_output_port(1),
        "paddle_normal_force_peak": monitor.GetOutputPort("paddle_normal_force_peak"),
        "box_on_support": summary.get_output_port(2),
        "support_normal_force": summary.get_output_port(3),
        "carrier_released": carrier.GetOutputPort("released"),
        "grasp_slip": grasp_monitor.GetOutputPort("slip"),
        "grasp_stable": grasp_monitor.GetOutputPort("grasp_stable"),
        "grasp_measures": grasp_monitor.GetOutputPort("grasp_measures"),
    }
    if touchdown is not None:
        signals["touchdown_mode"] = touchdown["touchdown_selector"].GetOutputPort("mode")
        signals["touchdown_probability"] = touchdown["touchdown_estimator"].GetOutputPort("contact_probability")
    if take is not None:
        signals.update({
            "gripping": take["taker"].GetOutputPort("gripping"), "pulling": take["taker"].GetOutputPort("pulling"),
            "hand_position": take["taker"].GetOutputPort("hand_position"),
            "hand_target": take["taker"].GetOutputPort("hand_target"),
            "take": take["take_detector"].GetOutputPort("take"),
            "paddle_force_on_box": monitor.GetOutputPort("paddle_force_on_box"),
        })
    logged = ("contact_probability", "separation_probability", "distance_measured", "distance_mean")
    names = ContactProbabilityEstimator.OUTPUTS  # an "estimate" port stacks these, in this order
    estimate = ports(estimator, "output").get("estimate")
    if estimate is not None and estimate.size() == len(names):
        # The estimator's outputs in one port, split in C++: one call into Python per log sample.
        split = builder.AddNamedSystem("estimate_split", Demultiplexer([1] * len(names)))
        builder.Connect(estimate, split.get_input_port())
        signals.update({name: split.get_output_port(names.index(name)) for name in logged})
    else:
        signals.update({name: ports(estimator, "output").get(name) for name in logged})
    loggers = {}
    for name, port in signals.items():
        if port is not None:
            loggers[name] = LogVectorOutput(port, builder, period)
            loggers[name].set_name(f"log_{name}")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene.scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
        )
        view = add_meshcat_view(
            builder, scene, meshcat, markers=signals["markers_measured"], mode=mode,
            contact_probability=signals["contact_probability"], carrier=carrier,
            confidence=getattr(s.selector, "confidence", None), controls=meshcat_controls,
            taker=None if take is None else take["taker"],
            applied_forces=None if take is None else take["people_forces"].get_output_port())
        systems["meshcat_overlay"] = view.overlay
        if view.push_button is not None:
            systems["meshcat_push_button"] = view.push_button
    diagram = builder.Build()
    diagram.set_name("handover")
    return HandoverDiagram(diagram, scene, systems, loggers, visualizer, scenario, meshcat)


def add_contact_monitor(builder, scene, mode, period: float) -> PaddleContactMonitor:
    """The ground truth (``PaddleContactMonitor``) of the scene's plant: read at every plant step
    (the pad-force peak over each ``period``, skipped while ``mode`` says contact, and when both
    arms' generalized contact forces, stacked here in C++, are exactly zero), its contact
    outputs held at the steps of the multiples of ``period`` (the logs' instants)."""
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)
    paddle_bodies = [frame.body().index() for frame in scene.paddle_frames]
    arm_forces = [plant.get_generalized_contact_forces_output_port(arm) for arm in scene.arm_instances]
    monitor = builder.AddNamedSystem("contact_monitor", PaddleContactMonitor(
        box_body.index(), paddle_bodies, time_step=plant.time_step(), peak_window=period,
        arm_contact_force_size=sum(port.size() for port in arm_forces), summary_period=period))
    builder.Connect(plant.get_contact_results_output_port(), monitor.GetInputPort("contact_results"))
    builder.Connect(mode, monitor.GetInputPort("mode"))
    stacked = builder.AddNamedSystem("arm_contact_forces", Multiplexer([port.size() for port in arm_forces]))
    for index, port in enumerate(arm_forces):
        builder.Connect(port, stacked.get_input_port(index))
    builder.Connect(stacked.get_output_port(), monitor.GetInputPort("arm_contact_forces"))
    return monitor


def add_carrier(builder, scene, c: CarrierConfig, seed: int, box_state, mode, replace=None, *, period: float,
                path=None, connect_forces: bool = True):
    """Add the ``carrier`` slot: the person's hand (a :class:`HumanCarrier` unless replaced),
    pushing the box through the plant's applied forces.  ``seed`` is its default run (it draws
    the start offset); ``box_state`` (13) and ``mode`` (1) are the output ports it reads;
    ``period`` is how often the person looks at the mode (the hand's force itself is computed at
    every step).  With ``c.path.file`` set the person replays that recorded path, ending at the
    scene's hand-over zone centre: ``path`` if the caller has built it already
    (:func:`~handover_drake.handover.human_carrier.recorded_path`), else built here.  Without
    ``connect_forces`` the caller connects its ``spatial_forces`` (with another person's)."""
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)

    def make():
        recorded = path if path is not None else recorded_path(c, scene.handover_zone_centre)
        return HumanCarrier(c, box_body.index(), box_body.default_mass(), scene.handover_zone_centre,
                            update_period=period, seed=seed, recorded_path=recorded)

    carrier = pick("carrier", replace, make)
    builder.AddNamedSystem("carrier", carrier)
    require_ports("carrier", carrier, inputs={"box_state": 13, "mode": 1}, outputs={"released": 1})
    forces = ports(carrier, "output").get("spatial_forces")
    if forces is None or forces.get_data_type() != PortDataType.kAbstractValued:
        raise ValueError("slot 'carrier': needs an abstract output port 'spatial_forces' (ExternallyAppliedSpatialForce list)")
    builder.Connect(box_state, carrier.GetInputPort("box_state"))
    builder.Connect(mode, carrier.GetInputPort("mode"))
    if connect_forces:
        builder.Connect(forces, plant.get_applied_spatial_force_input_port())
    return carrier


def add_take_away(builder, scene, s: HandoverScenario, box_state, box_pose_measured, supervisor, carrier_forces, *,
                  period: float) -> dict:
    """The take-away (paper Fig. 4 h) in process: the taker and its markers
    (:func:`add_taker`) and the robots' take detection (:func:`add_take_detection`), wired to the
    supervisor (``presenting`` to both, ``take`` back).  Returns the systems by name ("taker",
    "people_forces", "hand_markers" (if any), "take_estimator", "take_detector")."""
    systems = add_taker(builder, scene, s, box_state, supervisor.GetOutputPort("presenting"), carrier_forces,
                        period=period)
    hand = systems["hand_markers"].GetOutputPort("measured") if "hand_markers" in systems else None
    estimator, detector = add_take_detection(builder, s, box_pose_measured, supervisor, hand, period=period)
    systems.update(take_estimator=estimator, take_detector=detector)
    return systems


def add_taker(builder, scene, s: HandoverScenario, box_state, presenting, carrier_forces, *, period: float) -> dict:
    """The person who takes the box (:class:`HumanTaker`, ``s.taker``), watching ``presenting``
    (1); the two people's forces go to the plant together; with ``s.take.hand_markers`` the
    hand is seen by a :class:`NoisySensor` at the motion capture's rate and noise (its output
    ``measured``: what the robots may read).  Returns the systems by name ("taker",
    "people_forces", "hand_markers" (if any))."""
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)
    recorded = (RecordedPath.from_config(dataclasses.replace(s.taker.path, align="none"), prefix="taker.path.")
                if s.taker.has_recorded_path() else None)
    taker = builder.AddNamedSystem("taker", HumanTaker(s.taker, box_body.index(), box_body.default_mass(),
                                                        update_period=period, recorded_path=recorded))
    builder.Connect(box_state, taker.GetInputPort("box_state"))
    builder.Connect(presenting, taker.GetInputPort("presenting"))
    both = builder.AddNamedSystem("people_forces", ExternallyAppliedSpatialForceMultiplexer(2))
    builder.Connect(carrier_forces, both.get_input_port(0))
    builder.Connect(taker.GetOutputPort("spatial_forces"), both.get_input_port(1))
    builder.Connect(both.get_output_port(), plant.get_applied_spatial_force_input_port())
    systems = {"taker": taker, "people_forces": both}
    if s.take.hand_markers:
        markers = builder.AddNamedSystem("hand_markers", NoisySensor(
            3, period, s.mocap.noise_std, s.mocap.dropout_probability, seed=s.seed))
        builder.Connect(taker.GetOutputPort("hand_position"), markers.GetInputPort("value"))
        systems["hand_markers"] = markers
    return systems


def add_take_detection(builder, s: HandoverScenario, box_pose_measured, supervisor, hand_position_measured=None, *,
                       period: float):
    """The robots' side of the take-away: the box's departure from the pose u1 holds (the
    criterion over the 3-D distance between the supervisor's desired and the measured box
    centre, ``s.take``) and the :class:`TakeDetector`, armed by the supervisor's
    ``presenting`` and feeding its ``take``; ``hand_position_measured`` (3, or None) is the
    taker's hand as motion capture sees it.  Returns ``(estimator, detector)``."""
    t = s.take
    noise = s.mocap.noise_std / math.sqrt(2.0) if t.noise_std is None else t.noise_std
    criterion = CriterionParameters(dimension=3, window_size=t.window_size, contact_distance=t.displacement,
                                    noise_std=noise, mode=t.mode)
    estimator = builder.AddNamedSystem("take_estimator", ContactProbabilityEstimator(criterion, period))
    measured = builder.AddNamedSystem("take_box_measured", Demultiplexer([4, 3]))
    desired = builder.AddNamedSystem("take_box_desired", Demultiplexer([4, 3]))
    builder.Connect(box_pose_measured, measured.get_input_port())
    builder.Connect(supervisor.GetOutputPort("box_pose_desired"), desired.get_input_port())
    builder.Connect(desired.get_output_port(1), estimator.GetInputPort("system_position"))
    builder.Connect(measured.get_output_port(1), estimator.GetInputPort("agent_position"))
    detector = builder.AddNamedSystem("take_detector", TakeDetector(t.detector, period))
    builder.Connect(estimator.GetOutputPort("separation_probability"), detector.GetInputPort("separation_probability"))
    builder.Connect(measured.get_output_port(1), detector.GetInputPort("box_position_measured"))
    builder.Connect(desired.get_output_port(1), detector.GetInputPort("box_position_desired"))
    builder.Connect(supervisor.GetOutputPort("presenting"), detector.GetInputPort("armed"))
    if hand_position_measured is not None:
        builder.Connect(hand_position_measured, detector.GetInputPort("hand_position_measured"))
    builder.Connect(detector.GetOutputPort("take"), supervisor.GetInputPort("take"))
    return estimator, detector


def add_touchdown_detection(builder, s: HandoverScenario, scene, box_pose_measured, supervisor, *, period: float):
    """The box put down, detected (``s.touchdown``): the signed distance of the measured box's
    bottom-face centre to the table's top plane (:class:`BodyPoints`, a half-space
    :class:`PointToGeometryDistance`), the criterion on it (``noise_model="signed"``) and a
    :class:`ConfidenceSelector` with release, whose mode is the supervisor's ``touchdown``: it
    turns 0 when the box is lifted off the table and 1 when it is down again.  Returns the
    systems by name."""
    t = s.touchdown
    plane = s.scene.table_pose.to_rigid_transform()  # its z = 0 plane is the table top
    bottom = builder.AddNamedSystem("touchdown_points", BodyPoints([[0.0, 0.0, -0.5 * scene.box_size[2]]]))
    builder.Connect(box_pose_measured, bottom.GetInputPort("pose"))
    distance = builder.AddNamedSystem("touchdown_distance", PointToGeometryDistance(Shape("half_space"), 1, plane))
    builder.Connect(bottom.GetOutputPort("points"), distance.GetInputPort("points"))
    noise = s.mocap.noise_std / math.sqrt(2.0) if t.noise_std is None else t.noise_std
    criterion = CriterionParameters(dimension=1, window_size=t.window_size, contact_distance=t.contact_distance,
                                    noise_std=noise, mode=t.mode, noise_model="signed")
    estimator = builder.AddNamedSystem("touchdown_estimator",
                                       ContactProbabilityEstimator(criterion, period, inputs="distance"))
    builder.Connect(distance.GetOutputPort("distance"), estimator.GetInputPort("distance"))
    selector = builder.AddNamedSystem("touchdown_selector", ConfidenceSelector(t.confidence, period, release=True))
    for name in ("contact_probability", "separation_probability"):
        builder.Connect(estimator.GetOutputPort(name), selector.GetInputPort(name))
    builder.Connect(selector.GetOutputPort("mode"), supervisor.GetInputPort("touchdown"))
    return {"touchdown_estimator": estimator, "touchdown_selector": selector}


def add_supervisor(builder, t: TaskConfig, mode, carrier_released, box_pose_held, replace=None, *, period: float,
                   reach_centre, hold: Optional[HoldConfig] = None):
    """Add the ``supervisor`` slot: the task's phases and the box pose the robots should hold (a
    :class:`HandoverSupervisor` unless replaced), reading the output ports ``mode`` (1),
    ``carrier_released`` (1) and ``box_pose_held`` (7); ``period`` is its phase logic's tick (the
    reference it outputs is a function of time, read at every step); ``reach_centre`` is where
    the box counts as in reach (the approach timeout's clock); ``hold`` its HOLD phase's
    compliance (default ``HoldConfig()``)."""
    supervisor = pick("supervisor", replace, lambda: HandoverSupervisor(t, reach_centre, period=period, hold=hold))
    builder.AddNamedSystem("supervisor", supervisor)
    require_ports("supervisor", supervisor, inputs={"mode": 1, "carrier_released": 1, "box_pose_measured": 7},
                  outputs={"box_pose_desired": 7, "box_velocity_desired": 6, "box_acceleration_desired": 6,
                           "release_command": 1, "retreat_command": 1})
    builder.Connect(mode, supervisor.GetInputPort("mode"))
    builder.Connect(carrier_released, supervisor.GetInputPort("carrier_released"))
    builder.Connect(box_pose_held, supervisor.GetInputPort("box_pose_measured"))
    return supervisor


def add_grasp_monitor(builder, scene, hold: HoldConfig, supervisor, box_pose_held, paddle_positions,
                      distance_mean, mode, *, period: float) -> GraspMonitor:
    """Add the :class:`GraspMonitor` (``hold.monitor``) on the measured box pose, the paddle
    points and the estimator's ``distance_mean`` (None: not checked), ticking at ``period`` (the
    motion capture's), the box's grasp faces from the scene; its ``grasp_stable`` gates the
    supervisor's carry where the supervisor has that input."""
    plant = scene.plant
    context = plant.CreateDefaultContext()
    faces = [frame.CalcPoseInBodyFrame(context) for frame in (scene.grasp_left, scene.grasp_right)]
    centres = [X.translation() for X in faces]
    normals = [-X.rotation().matrix()[:, 2] for X in faces]  # the grasp frames' z points into the box
    monitor = builder.AddNamedSystem("grasp_monitor", GraspMonitor(hold.monitor, centres, normals, period))
    builder.Connect(box_pose_held, monitor.GetInputPort("box_pose_measured"))
    builder.Connect(paddle_positions, monitor.GetInputPort("paddle_positions"))
    if distance_mean is not None:
        builder.Connect(distance_mean, monitor.GetInputPort("distance_mean"))
    builder.Connect(mode, monitor.GetInputPort("mode"))
    if "grasp_stable" in ports(supervisor, "input"):
        builder.Connect(monitor.GetOutputPort("grasp_stable"), supervisor.GetInputPort("grasp_stable"))
    return monitor


def make_release_planner(scene, t: TaskConfig, ik_period: float) -> GraspReleasePlanner:
    """The :class:`GraspReleasePlanner` of the task ``t``, sending the paddles home to where the
    scene's default context has them, ticking at the IK's period (the IK only reads its targets
    there)."""
    home = np.concatenate([frame.CalcPoseInWorld(scene.plant.CreateDefaultContext()).translation()
                           for frame in scene.paddle_frames])
    return GraspReleasePlanner(home, t, period=ik_period)


def add_mode_switches(builder, free, contact, supervisor, mode):
    """u1 or u2 by the selector's mode; returns ``(switch, release_switch)``, the command at
    ``switch``'s output ``u`` (14)."""
    # Once the box is down, the contact-mode command is the opening motion, which the free-space
    # machinery (planner -> release planner -> IK -> joint impedance) produces; the selector
    # still decides when contact is over.
    release_switch = builder.AddNamedSystem("release_switch", ModeSwitch(14, input_names=("u_release", "u_hold")))
    builder.Connect(free.GetOutputPort("tau"), release_switch.GetInputPort("u_release"))
    builder.Connect(contact.GetOutputPort("tau"), release_switch.GetInputPort("u_hold"))
    builder.Connect(supervisor.GetOutputPort("release_command"), release_switch.GetInputPort("mode"))
    switch = builder.AddNamedSystem("switch", ModeSwitch(14))
    builder.Connect(release_switch.GetOutputPort("u"), switch.GetInputPort("u_contact"))
    builder.Connect(free.GetOutputPort("tau"), switch.GetInputPort("u_free"))
    builder.Connect(mode, switch.GetInputPort("mode"))
    if "active" in ports(contact, "input"):
        builder.Connect(mode, contact.GetInputPort("active"))  # u1's solver memory advances in contact only
    return switch, release_switch


@dataclass
class HandoverResult:
    """Logs of one run (sampled at the motion-capture rate) and its metrics."""

    t: np.ndarray
    logs: dict
    """Signal name -> array (rows = components, columns = samples)."""
    metrics: dict
    scenario: HandoverScenario


def simulate_handover(
    scenario: HandoverScenario,
    replace: Optional[dict] = None,
    meshcat: Optional[Meshcat] = None,
    record: Optional[str] = None,
    realtime: bool = False,
    show_progress: bool = True,
) -> HandoverResult:
    """Build and simulate ``scenario.duration`` seconds; optionally record a Meshcat replay.

    ``record`` is a path for a self-contained HTML replay (needs ``meshcat``, made here if
    None).  ``realtime`` paces the simulation at the wall clock (for watching live); with a
    ``meshcat`` it also adds the live controls: the push button and a pause button.
    """
    if record and meshcat is None:
        meshcat = Meshcat()
    live = realtime and meshcat is not None
    built = build_handover(scenario, replace, meshcat, meshcat_controls=live)
    pause = MeshcatPause(meshcat) if live else None
    return built.run(scenario.seed, show_progress=show_progress, realtime=realtime, record=record,
                     before_step=None if pause is None else pause.wait)


def advance_in_steps(simulator, duration: float, label: str, show_progress: bool, before_step=None,
                     step: float = 0.1) -> float:
    """Initialize ``simulator`` and advance it to ``duration`` in ``step`` s chunks with a progress
    bar; ``before_step(simulator)`` runs before each chunk (e.g. a pause).  Returns the wall time [s]."""
    bar = Progress(total=duration, label=label, unit="s", quiet=not show_progress)
    wall_start = time.perf_counter()
    simulator.Initialize()
    # Step k ends at min(k * step, duration): a running sum of steps would end an ulp short of
    # the duration, and the last tick's outputs with it.
    steps = int(math.ceil(duration / step - 1e-9))
    for k in range(1, steps + 1):
        if before_step is not None:
            before_step(simulator)
        t = min(k * step, duration)
        simulator.AdvanceTo(t)
        bar.update(t)
    bar.close()
    return time.perf_counter() - wall_start


def start_recording(visualizer, realtime: bool) -> None:
    """Start a fresh Meshcat recording (drawing live too only when someone watches: realtime)."""
    visualizer.DeleteRecording()
    visualizer.StartRecording(set_transforms_while_recording=realtime)


def save_recording(visualizer, meshcat, path) -> None:
    """Stop the recording and save it as a self-contained HTML replay at ``path``."""
    visualizer.StopRecording()
    visualizer.PublishRecording()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(meshcat.StaticHtml())


def read_logs(loggers: dict, context) -> tuple:
    """(sample times, {name: data copy}) of the ``VectorLogSink`` s in ``loggers``, which all share
    one sample period."""
    logs, times = {}, None
    for name, logger in loggers.items():
        log = logger.FindLog(context)
        logs[name] = log.data().copy()
        times = log.sample_times().copy() if times is None else times
    return times, logs
