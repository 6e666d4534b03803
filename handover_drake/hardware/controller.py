"""The hand-over controller as a diagram of its own, talking to the robots over LCM.

It is the same controller as in the in-process hand-over (the same systems, wired by the same
branch builders), with its inputs and outputs moved to LCM, as a lab deploys a Drake controller
against real arms::

    IIWA_STATUS_<SUFFIX> ──▶ IiwaStatusReceiver ──▶ IiwaStatusMonitor ──▶ arm state (28)
    OPTITRACK_FRAMES ──────▶ OptitrackBoxReceiver ──▶ box pose, markers, mocap_ok
         arm state, mocap ──▶ PaddlePositions, estimator, selector, supervisor, u2, u1, switches
    tau ──▶ GravityTorques (-g: torque mode) ──▶ CommandGuard ──▶ IiwaCommandSender ──▶ IIWA_COMMAND_<SUFFIX>
    mode ──▶ LcmScopeSystem ──▶ HANDOVER_MODE (what the robots signal to the person)
    presenting ──▶ LcmScopeSystem ──▶ HANDOVER_PRESENTING (task.finish: present: to the taker)

Conventions at the boundary (iiwa FRI torque mode):

- A command is the joint torque the robot adds *on top of its own gravity compensation* of the
  arm (paddle included), so the controller sends ``tau - g(q)``; see :class:`GravityTorques`.
  The box's weight is not gravity compensation: the contact controller predicts it from the
  box's model and puts it in its command, which goes through unchanged.
- Signs and units as Drake's iiwa driver: joint order 1..7, positive about each joint's axis,
  rad, rad/s, N m; utime in microseconds.
- OptiTrack: one rigid body (the box, id ``box_rigid_body_id``), position in metres in the
  world frame, quaternion (x, y, z, w); its first two markers are the grasp markers, left then
  right.  A lost body is a missing sample.
- The person's release: nothing on the robot side measures the hand, so the task supervisor is
  told by :class:`AssumedRelease` (the hand-over protocol's timing).
- The take-away (``task.finish: present``): the same take detection as in process
  (:func:`~handover_drake.handover.builder.add_take_detection`) on the box's frames and, with
  ``take.hand_markers``, the taker's hand as rigid body ``hand_rigid_body_id``.

Safety: statuses that are non-finite or out of range are rejected (:class:`IiwaStatusMonitor`);
if no valid status or box frame arrives for ``status_timeout`` / ``mocap_timeout`` the
:class:`CommandGuard` holds (in contact the last squeeze and pose, in free space the position)
and logs it; every command is finite and within the iiwa's effort limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.manipulation import IiwaCommandSender, IiwaControlMode, IiwaStatusReceiver
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmScopeSystem, LcmSubscriberSystem
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from handover_drake.contact.builder import add_contact_branch
from handover_drake.criterion.builder import add_criterion
from handover_drake.free_space.builder import add_free_space_branch
from handover_drake.handover.builder import (add_mode_switches, add_supervisor, add_take_detection,
                                             add_touchdown_detection, make_release_planner)
from handover_drake.handover.scenario import HandoverScenario
from handover_drake.hardware.assumed_release import AssumedRelease
from handover_drake.hardware.command_guard import CommandGuard
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.gravity_torques import GravityTorques
from handover_drake.hardware.iiwa_status_monitor import IiwaStatusMonitor
from handover_drake.hardware.lcm_messages import optitrack
from handover_drake.hardware.optitrack_box_receiver import OptitrackBoxReceiver
from handover_drake.hardware.optitrack_hand_receiver import OptitrackHandReceiver
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.paddle_positions import PaddlePositions
from handover_drake.scene.plant import arm_state_selector, make_scene_diagram
from handover_drake.sensing.hold_last_valid import HoldLastValid
from handover_drake.handover.kernels import load_compiled_kernels


@dataclass
class ControllerDiagram:
    """The controller and the systems a caller may want to read."""

    diagram: Diagram
    systems: dict
    """By name: "estimator", "selector", "supervisor", "guard", "monitor_left", "monitor_right", "mocap"."""


def build_controller(scenario: HandoverScenario, lcm, config: LcmBoundaryConfig | None = None,
                     add_lcm_interface: bool = True) -> ControllerDiagram:
    """The controller diagram on the LCM service ``lcm`` (a ``DrakeLcm``).

    With ``add_lcm_interface`` it holds its own ``LcmInterfaceSystem`` (run alone); without, the
    caller adds one for a shared ``lcm`` (the loopback, where both sides share one bus).
    Exported input: ``status_late`` (1, optional: the guard's, set by a status-paced loop).
    Exported outputs: ``mode``, ``phase``, ``holding``, ``contact_probability``,
    ``separation_probability``, ``distance_measured``, ``distance_mean``, ``tau_command`` (14),
    ``status_rejected`` (2: statuses rejected so far, per arm); with ``task.finish: present``
    also ``take`` (1: the take detected).
    """
    config = config or LcmBoundaryConfig()
    config.validate()
    scenario.validate()
    s = scenario
    load_compiled_kernels()  # now, not at the first IK and contact ticks (handover_drake.handover.kernels)
    left_suffix, right_suffix = config.suffixes()
    period = 1.0 / s.mocap.rate
    # The controller's model of the work cell: where the arms stand and the box's grasp frames
    # (never simulated).
    _, scene = make_scene_diagram(s.scene)
    arms = make_arms_plant(s.scene)
    builder = DiagramBuilder()
    if add_lcm_interface:
        builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))

    # --- arm status: one IiwaStatusReceiver per arm, checked by a monitor.
    monitors, states = {}, []
    q0 = {"left": s.scene.left_arm_q0, "right": s.scene.right_arm_q0}
    for side, suffix in (("left", left_suffix), ("right", right_suffix)):
        subscriber = builder.AddNamedSystem(f"status_subscriber_{side}", LcmSubscriberSystem.Make(
            f"IIWA_STATUS_{suffix}", lcmt_iiwa_status, lcm, use_cpp_serializer=True))
        receiver = builder.AddNamedSystem(f"status_receiver_{side}", IiwaStatusReceiver(7))
        builder.Connect(subscriber.get_output_port(), receiver.get_input_port())
        monitor = builder.AddNamedSystem(f"status_monitor_{side}", IiwaStatusMonitor(
            f"IIWA_STATUS_{suffix}", config, s.scene.time_step, q0[side]))
        for name in ("time_measured", "position_measured", "velocity_estimated", "torque_measured"):
            builder.Connect(receiver.GetOutputPort(name), monitor.GetInputPort(name))
        monitors[side] = monitor
        states.append(monitor.GetOutputPort("state"))
    # [q_l, v_l, q_r, v_r] -> the arms-plant order [q_l, q_r, v_l, v_r].
    stack = builder.AddNamedSystem("status_stack", Multiplexer([14, 14]))
    builder.Connect(states[0], stack.get_input_port(0))
    builder.Connect(states[1], stack.get_input_port(1))
    reorder = np.zeros((28, 28))
    for k in range(7):
        reorder[k, k], reorder[7 + k, 14 + k] = 1.0, 1.0
        reorder[14 + k, 7 + k], reorder[21 + k, 21 + k] = 1.0, 1.0
    arm_state = builder.AddNamedSystem("arm_state", MatrixGain(reorder)).get_output_port()
    builder.Connect(stack.get_output_port(), arm_state.get_system().get_input_port())
    status_ok = builder.AddNamedSystem("status_ok", Multiplexer([1, 1]))
    builder.Connect(monitors["left"].GetOutputPort("status_ok"), status_ok.get_input_port(0))
    builder.Connect(monitors["right"].GetOutputPort("status_ok"), status_ok.get_input_port(1))
    # The branches take the scene plant's state; only its arm entries are read (through the same
    # selector), so the box's entries stay zero.
    selector_matrix = arm_state_selector(scene.plant, scene.arm_instances)
    plant_state = builder.AddNamedSystem("plant_state", MatrixGain(selector_matrix.T))
    builder.Connect(arm_state, plant_state.get_input_port())
    plant_state = plant_state.get_output_port()

    # --- motion capture.
    frames = builder.AddNamedSystem("optitrack_subscriber", LcmSubscriberSystem.Make(
        config.optitrack_channel, optitrack().optitrack_frame_t, lcm))
    mocap = builder.AddNamedSystem("optitrack_receiver", OptitrackBoxReceiver(
        config.box_rigid_body_id, s.mocap.rate, config.mocap_timeout))
    builder.Connect(frames.get_output_port(), mocap.get_input_port())
    start = np.asarray(s.carrier.start_position, dtype=float)
    held_pose = builder.AddNamedSystem("box_pose_held", HoldLastValid(7, period, np.concatenate([[1, 0, 0, 0], start])))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), held_pose.GetInputPort("value"))

    # --- the controller itself, as in the in-process hand-over.
    paddles = builder.AddNamedSystem("paddle_positions", PaddlePositions(arms.plant, arms.paddle_frames))
    builder.Connect(arm_state, paddles.GetInputPort("arm_state"))
    estimator, selector = add_criterion(
        builder, s.estimator, s.selector, dimension=6, default_noise_std=s.mocap.noise_std, period=period,
        system_position=paddles.GetOutputPort("paddle_positions"),
        agent_position=mocap.GetOutputPort("marker_positions_measured"),
        object_pose=mocap.GetOutputPort("box_pose_measured"), object_size=scene.box_size)
    mode = selector.GetOutputPort("mode")
    c, t = s.carrier, s.task
    release = builder.AddNamedSystem("assumed_release", AssumedRelease(c.release_delay, c.release_duration))
    builder.Connect(mode, release.GetInputPort("mode"))
    supervisor = add_supervisor(builder, t, mode, release.GetOutputPort("carrier_released"),
                                held_pose.GetOutputPort("held"), period=period,
                                reach_centre=scene.handover_zone_centre)
    free = add_free_space_branch(
        builder, scene, arms, s.free_space, make_release_planner(scene, t, s.free_space.ik_period),
        plant_state, mocap.GetOutputPort("box_pose_measured"), supervisor)
    contact = add_contact_branch(builder, scene, arms, s.contact, plant_state, held_pose.GetOutputPort("held"),
                                 supervisor)
    switch, _ = add_mode_switches(builder, free, contact, supervisor, mode)
    if s.touchdown.detect and t.finish == "place":  # the box put down, detected from its frames
        add_touchdown_detection(builder, s, scene, mocap.GetOutputPort("box_pose_measured"), supervisor,
                                period=period)
    take = None
    if t.finish == "present":  # the take-away: tell the taker, watch the box (and the hand's markers)
        hand = None
        if s.take.hand_markers:
            hand = builder.AddNamedSystem("optitrack_hand_receiver", OptitrackHandReceiver(
                config.hand_rigid_body_id, s.mocap.rate))
            builder.Connect(frames.get_output_port(), hand.get_input_port())
            hand = hand.GetOutputPort("position_measured")
        _, take = add_take_detection(builder, s, mocap.GetOutputPort("box_pose_measured"), supervisor, hand,
                                     period=period)
        LcmScopeSystem.AddToBuilder(builder, lcm, supervisor.GetOutputPort("presenting"), config.presenting_channel,
                                    period)

    # --- commands: torque mode (gravity left to the robot), guarded, one sender per arm.
    without_gravity = builder.AddNamedSystem("remove_gravity", GravityTorques(arms, -1.0))
    builder.Connect(switch.GetOutputPort("u"), without_gravity.GetInputPort("tau"))
    builder.Connect(arm_state, without_gravity.GetInputPort("arm_state"))
    guard = builder.AddNamedSystem("command_guard", CommandGuard(arms.plant, config))
    builder.Connect(without_gravity.get_output_port(), guard.GetInputPort("tau"))
    builder.Connect(mode, guard.GetInputPort("mode"))
    builder.Connect(status_ok.get_output_port(), guard.GetInputPort("status_ok"))
    builder.Connect(mocap.GetOutputPort("mocap_ok"), guard.GetInputPort("mocap_ok"))
    builder.Connect(arm_state, guard.GetInputPort("arm_state"))
    builder.ExportInput(guard.GetInputPort("status_late"), "status_late")
    split = builder.AddNamedSystem("command_split", Demultiplexer([7, 7]))
    builder.Connect(guard.GetOutputPort("tau"), split.get_input_port())
    for index, (side, suffix) in enumerate((("left", left_suffix), ("right", right_suffix))):
        sender = builder.AddNamedSystem(f"command_sender_{side}", IiwaCommandSender(7, IiwaControlMode.kTorqueOnly))
        builder.Connect(split.get_output_port(index), sender.GetInputPort("torque"))
        publisher = builder.AddNamedSystem(f"command_publisher_{side}", LcmPublisherSystem.Make(
            f"IIWA_COMMAND_{suffix}", lcmt_iiwa_command, lcm, publish_period=config.command_period,
            use_cpp_serializer=True))
        builder.Connect(sender.get_output_port(), publisher.get_input_port())
    LcmScopeSystem.AddToBuilder(builder, lcm, mode, config.mode_channel, config.command_period)

    builder.ExportOutput(mode, "mode")
    builder.ExportOutput(supervisor.GetOutputPort("phase"), "phase")
    builder.ExportOutput(guard.GetOutputPort("holding"), "holding")
    builder.ExportOutput(guard.GetOutputPort("tau"), "tau_command")
    rejected = builder.AddNamedSystem("status_rejected", Multiplexer([1, 1]))
    builder.Connect(monitors["left"].GetOutputPort("rejected"), rejected.get_input_port(0))
    builder.Connect(monitors["right"].GetOutputPort("rejected"), rejected.get_input_port(1))
    builder.ExportOutput(rejected.get_output_port(), "status_rejected")
    for name in ("contact_probability", "separation_probability", "distance_measured", "distance_mean"):
        builder.ExportOutput(estimator.GetOutputPort(name), name)
    if take is not None:
        builder.ExportOutput(take.GetOutputPort("take"), "take")
    diagram = builder.Build()
    diagram.set_name("controller")
    systems = {"estimator": estimator, "selector": selector, "supervisor": supervisor, "guard": guard,
               "monitor_left": monitors["left"], "monitor_right": monitors["right"], "mocap": mocap}
    return ControllerDiagram(diagram, systems)
