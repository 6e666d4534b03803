"""The simulated robot station over LCM: plant, person and motion capture, as a real cell would be.

It stands in for the hardware: it publishes each arm's status (``IIWA_STATUS_<SUFFIX>``:
measured position, velocity and torque) and OptiTrack frames of the box (``OPTITRACK_FRAMES``),
and applies the torque commands it receives (``IIWA_COMMAND_<SUFFIX>``) as the iiwa's torque
mode does, adding the arm's gravity compensation (:class:`GravityTorques`).  Before the first
command arrives an arm gets zero torque on top of its gravity compensation.  The person
(:class:`~handover_drake.handover.human_carrier.HumanCarrier`) reads the mode the robots signal
on ``HANDOVER_MODE``; a taker (``taker:``) watches ``HANDOVER_PRESENTING`` and, with
``take.hand_markers``, its hand is a second rigid body in the frames.  The station also holds the ground truth for the metrics: Drake's contact
results (:class:`PaddleContactMonitor`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_scope
from pydrake.manipulation import IiwaCommandReceiver, IiwaControlMode, IiwaStatusSender
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, MatrixGain, Multiplexer

from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.gravity_torques import GravityTorques
from handover_drake.hardware.lcm_messages import optitrack
from handover_drake.hardware.message_age import MessageAge
from handover_drake.hardware.optitrack_frame_sender import OptitrackFrameSender
from handover_drake.hardware.scope_receiver import ScopeReceiver
from handover_drake.hardware.status_faults import StatusFaults
from handover_drake.handover.builder import add_carrier, add_contact_monitor, add_taker
from handover_drake.handover.scenario import HandoverScenario
from handover_drake.handover.human_carrier import recorded_path, start_position
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.paddle_positions import PaddlePositions
from handover_drake.scene.plant import PoseConfig, arm_actuation_matrix, arm_state_selector, build_scene
from handover_drake.sensing.builder import add_motion_capture


@dataclass
class StationDiagram:
    """The station and what a caller may want to read."""

    diagram: Diagram
    start: np.ndarray
    """Where the person picked the box up (the seeded start), world [m]."""


def build_station(scenario: HandoverScenario, lcm, config: LcmBoundaryConfig | None = None,
                  add_lcm_interface: bool = True) -> StationDiagram:
    """The station diagram on the LCM service ``lcm`` (see :func:`build_controller` for
    ``add_lcm_interface``).  Exported outputs, for logging: ``box_state`` (13),
    ``paddle_positions`` (6), ``markers_measured`` (6), ``paddle_in_contact`` (2),
    ``paddle_normal_force`` (2), ``paddle_normal_force_peak`` (2: the per-step peak while the
    robots' mode is free, as in the in-process hand-over), ``box_on_support`` (1),
    ``carrier_released`` (1), ``command_latency`` (1: how old the latest left-arm command is
    when applied [s]); with a ``taker:`` also ``gripping``, ``pulling``, ``hand_position``, ``hand_target`` (the
    taker's) and ``paddle_force_on_box`` (3)."""
    config = config or LcmBoundaryConfig()
    config.validate()
    scenario.validate()
    s = scenario
    left_suffix, right_suffix = config.suffixes()
    # The same seeded start as the in-process hand-over (handover.builder.build_handover).
    path = recorded_path(s.carrier, s.scene.handover_zone_centre)  # None without a recorded giver
    start = start_position(s.carrier, s.seed, path)
    scene_config = dataclasses.replace(s.scene, box_pose=PoseConfig(xyz=[float(v) for v in start], rpy=[0.0, 0.0, 0.0]))
    builder = DiagramBuilder()
    if add_lcm_interface:
        builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    arms = make_arms_plant(scene_config)
    box_state = plant.get_state_output_port(scene.box)
    arm_state = builder.AddNamedSystem("arm_state", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    builder.Connect(plant.get_state_output_port(), arm_state.get_input_port())
    arm_state = arm_state.get_output_port()
    per_arm = builder.AddNamedSystem("arm_state_split", Demultiplexer([7, 7, 7, 7]))
    builder.Connect(arm_state, per_arm.get_input_port())

    # --- commands in (torque mode: the robot adds gravity compensation), status out.
    commands = builder.AddNamedSystem("command_stack", Multiplexer([7, 7]))
    latency = None
    for index, (side, suffix) in enumerate((("left", left_suffix), ("right", right_suffix))):
        subscriber = builder.AddNamedSystem(f"command_subscriber_{side}", LcmSubscriberSystem.Make(
            f"IIWA_COMMAND_{suffix}", lcmt_iiwa_command, lcm, use_cpp_serializer=True))
        receiver = builder.AddNamedSystem(f"command_receiver_{side}", IiwaCommandReceiver(7, IiwaControlMode.kTorqueOnly))
        builder.Connect(subscriber.get_output_port(), receiver.GetInputPort("lcmt_iiwa_command"))
        builder.Connect(per_arm.get_output_port(index), receiver.GetInputPort("position_measured"))
        builder.Connect(receiver.GetOutputPort("torque"), commands.get_input_port(index))
        if latency is None:
            latency = builder.AddNamedSystem("command_latency", MessageAge())
            builder.Connect(receiver.GetOutputPort("time"), latency.get_input_port())
        faults = builder.AddNamedSystem(f"status_faults_{side}", StatusFaults(
            config.station_status_blackouts, config.station_status_nan_windows))
        builder.Connect(per_arm.get_output_port(index), faults.GetInputPort("position"))
        builder.Connect(per_arm.get_output_port(2 + index), faults.GetInputPort("velocity"))
        sender = builder.AddNamedSystem(f"status_sender_{side}", IiwaStatusSender(7))
        builder.Connect(faults.GetOutputPort("position"), sender.GetInputPort("position_commanded"))
        builder.Connect(faults.GetOutputPort("position"), sender.GetInputPort("position_measured"))
        builder.Connect(faults.GetOutputPort("velocity"), sender.GetInputPort("velocity_estimated"))
        builder.Connect(faults.GetOutputPort("time_measured"), sender.GetInputPort("time_measured"))
        builder.Connect(receiver.GetOutputPort("torque"), sender.GetInputPort("torque_commanded"))
        builder.Connect(receiver.GetOutputPort("torque"), sender.GetInputPort("torque_measured"))
        zero = builder.AddNamedSystem(f"torque_external_{side}", ConstantVectorSource(np.zeros(7)))
        builder.Connect(zero.get_output_port(), sender.GetInputPort("torque_external"))
        publisher = builder.AddNamedSystem(f"status_publisher_{side}", LcmPublisherSystem.Make(
            f"IIWA_STATUS_{suffix}", lcmt_iiwa_status, lcm, publish_period=config.status_period,
            use_cpp_serializer=True))
        builder.Connect(sender.get_output_port(), publisher.get_input_port())
    with_gravity = builder.AddNamedSystem("add_gravity", GravityTorques(arms, +1.0))
    builder.Connect(commands.get_output_port(), with_gravity.GetInputPort("tau"))
    builder.Connect(arm_state, with_gravity.GetInputPort("arm_state"))
    actuation = builder.AddNamedSystem("actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(with_gravity.get_output_port(), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())

    # --- motion capture of the box, as OptiTrack frames.
    paddles = builder.AddNamedSystem("paddle_positions", PaddlePositions(arms.plant, arms.paddle_frames))
    builder.Connect(arm_state, paddles.GetInputPort("arm_state"))
    mocap, _ = add_motion_capture(builder, scene, box_state, paddles.GetOutputPort("paddle_positions"),
                                  s.mocap, s.seed, start)
    hand_seen = s.taker is not None and s.take.hand_markers
    frame = builder.AddNamedSystem("optitrack_sender", OptitrackFrameSender(
        config.box_rigid_body_id, s.mocap.rate, config.hand_rigid_body_id if hand_seen else None))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), frame.GetInputPort("box_pose_measured"))
    builder.Connect(mocap.GetOutputPort("marker_positions_measured"), frame.GetInputPort("marker_positions_measured"))
    frames = builder.AddNamedSystem("optitrack_publisher", LcmPublisherSystem.Make(
        config.optitrack_channel, optitrack().optitrack_frame_t, lcm, publish_period=1.0 / s.mocap.rate))
    builder.Connect(frame.get_output_port(), frames.get_input_port())

    # --- the person, who lets go once the robots signal that they hold the box.
    mode_subscriber = builder.AddNamedSystem("mode_subscriber", LcmSubscriberSystem.Make(config.mode_channel, lcmt_scope, lcm))
    mode = builder.AddNamedSystem("mode_receiver", ScopeReceiver(1))
    builder.Connect(mode_subscriber.get_output_port(), mode.get_input_port())
    carrier = add_carrier(builder, scene, s.carrier, s.seed, box_state, mode.get_output_port(),
                          period=1.0 / s.mocap.rate, path=path, connect_forces=s.taker is None)  # as in process
    monitor = add_contact_monitor(builder, scene, mode.get_output_port(), 1.0 / s.mocap.rate)
    # --- the person who takes the box once the robots signal that they present it.
    taker = None
    if s.taker is not None:
        presenting_subscriber = builder.AddNamedSystem("presenting_subscriber", LcmSubscriberSystem.Make(
            config.presenting_channel, lcmt_scope, lcm))
        presenting = builder.AddNamedSystem("presenting_receiver", ScopeReceiver(1))
        builder.Connect(presenting_subscriber.get_output_port(), presenting.get_input_port())
        people = add_taker(builder, scene, s, box_state, presenting.get_output_port(),
                           carrier.GetOutputPort("spatial_forces"), period=1.0 / s.mocap.rate)
        taker = people["taker"]
        if hand_seen:
            builder.Connect(people["hand_markers"].GetOutputPort("measured"), frame.GetInputPort("hand_position_measured"))
    builder.ExportOutput(box_state, "box_state")
    builder.ExportOutput(paddles.GetOutputPort("paddle_positions"), "paddle_positions")
    builder.ExportOutput(mocap.GetOutputPort("marker_positions_measured"), "markers_measured")
    for name in ("paddle_in_contact", "paddle_normal_force", "paddle_normal_force_peak", "box_on_support"):
        builder.ExportOutput(monitor.GetOutputPort(name), name)
    builder.ExportOutput(carrier.GetOutputPort("released"), "carrier_released")
    builder.ExportOutput(latency.get_output_port(), "command_latency")
    if taker is not None:
        for name in ("gripping", "pulling", "hand_position", "hand_target"):
            builder.ExportOutput(taker.GetOutputPort(name), name)
        builder.ExportOutput(monitor.GetOutputPort("paddle_force_on_box"), "paddle_force_on_box")
    diagram = builder.Build()
    diagram.set_name("station")
    return StationDiagram(diagram, start)

