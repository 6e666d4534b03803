"""The free-space branch u2 of the hybrid controller (paper Appendix A) as one reusable Diagram.

    plant state ──▶ [arm selector] ──▶ JointImpedanceController (eq. 18) ──▶ tau (14)
                          │                     ▲ desired_state, desired_acceleration
                          └─(init)─▶ CentralizedIK ◀── grasp pose / velocity / acceleration
                                        │ commanded end-effector state      ▲
                                        └───────────────▶ VirtualObjectPlanner (eqs. 14-16)
    box_pose_measured (mocap) ─────────────────────────────────▶┘

Rates: the planner (and the hand-over's GraspReleasePlanner between it and the IK) and the IK
tick at the motion capture's 240 Hz, the rate of their only measured input; the joint
impedance runs at the plant's 1 kHz on the IK's desired state moved along its acceleration to
the current time (no 240 Hz steps in the torque).  While ``track_measured`` is high (u1 holds
the box) the IK follows the measured arms and the planner idles.

Only the wiring: :func:`make_free_space_controller` builds the branch from a
:class:`~handover_drake.free_space.config.FreeSpaceConfig`, and :func:`add_free_space_branch`
adds it to the hand-over diagram, wired to the task supervisor.  The reach test bench is in
:mod:`~handover_drake.free_space.reach_bench`, the kernels' warm-up in
:mod:`~handover_drake.free_space.ik_kernel_warmup`.
"""

from typing import Optional

import numpy as np
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import MatrixGain

from handover_drake.scene.controller_plant import ArmsPlant, make_arms_plant
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of
from handover_drake.scene.plant import Scene, arm_state_selector
from handover_drake.free_space.centralized_ik import CentralizedIK
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.joint_impedance_controller import (
    JointImpedanceController,
    make_inverse_dynamics_joint_impedance,
)
from handover_drake.free_space.virtual_object_planner import VirtualObjectPlanner
from handover_drake.slots import pick, ports, require_ports

__all__ = ["make_free_space_controller", "add_free_space_branch"]


def make_free_space_controller(
    scene: Scene,
    config: Optional[FreeSpaceConfig] = None,
    arms: Optional[ArmsPlant] = None,
    target_filter=None,
) -> Diagram:
    """The u2 branch as a Diagram named ``free_space_controller``.

    ``target_filter``, if given, is a system inserted between the planner and the IK: it has
    input and output ports named ``grasp_{position,orientation,velocity,acceleration}_desired``
    (the planner's layouts); inputs named ``end_effector_{position,velocity,acceleration}`` get
    the IK's commanded end-effector state (as the planner does), and its other input ports are
    exported under their own names (e.g. the hand-over's ``GraspReleasePlanner`` adds
    ``release_command`` and ``retreat_command``), except ``track_measured``, which gets the
    diagram's.  If it has an output ``planner_idle``, that drives the planner's ``idle`` input
    (instead of ``track_measured``).

    Input ports:
        ``plant_state`` (scene plant's nx): the full plant state [q; v] (box included).
        ``track_measured`` (1), optional: high while u2 is not in control: the IK follows the
            measured arms and the planner idles (see CentralizedIK, VirtualObjectPlanner).
        ``box_pose_measured`` (7): quaternion wxyz + box centre xyz [m], world (NaN = lost).
    Output ports:
        ``tau`` (14): arm joint torques, left joints 1..7 then right 1..7 [N m]
            (map to the plant's actuation with ``arm_actuation_matrix``; for the scene plant it is
            the identity).
        ``desired_state`` (28), ``desired_acceleration`` (14): the IK's q_d, v_d, qdd_d.
        ``end_effector_position_commanded`` (6): the paddles' commanded contact points p(q_d).
        ``grasp_position_desired`` (6), ``virtual_object_state`` (6), ``coordination`` (3),
        ``box_state_estimated`` (9): the planner's outputs (see VirtualObjectPlanner).
    The IK starts from the plant's arm state at initialization (Simulator.Initialize).
    """
    config = config if config is not None else FreeSpaceConfig()
    config.validate()
    arms = arms if arms is not None else make_arms_plant(scene.config)
    plant = scene.plant
    builder = DiagramBuilder()

    selector = builder.AddNamedSystem("arm_state_selector", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    grasp_offsets = tuple(frame.GetFixedPoseInBodyFrame() for frame in (scene.grasp_left, scene.grasp_right))
    if not all(f.body().index() == scene.box_frame.body().index() for f in (scene.grasp_left, scene.grasp_right)):
        raise ValueError("grasp frames must be fixed to the box body")
    planner = builder.AddNamedSystem(
        "virtual_object_planner", VirtualObjectPlanner(config.planner_parameters(scene), grasp_offsets)
    )
    ik = builder.AddNamedSystem("centralized_ik", CentralizedIK(arms.plant, arms.paddle_frames, scene.q0, config))
    kp, kd = np.tile(config.joint_stiffness, 2), np.tile(config.joint_damping, 2)
    if config.joint_impedance == "drake":
        controller = builder.AddNamedSystem(
            "joint_impedance_controller",
            InverseDynamicsController(arms.plant, kp, np.zeros_like(kp), kd, True),
        )
        controller_ports = (controller.get_input_port_estimated_state(), controller.get_input_port_desired_state(),
                            controller.get_input_port_desired_acceleration(),
                            controller.get_output_port_generalized_force())
    else:  # "python" or "inverse_dynamics" (config.validate() refuses anything else)
        system = (JointImpedanceController(arms.plant, kp, kd, arms_dynamics_model_of(arms))
                  if config.joint_impedance == "python"
                  else make_inverse_dynamics_joint_impedance(arms.plant, kp, kd))
        controller = builder.AddNamedSystem("joint_impedance_controller", system)
        controller_ports = tuple(controller.GetInputPort(name) for name in
                                 ("arm_state", "desired_state", "desired_acceleration")) + (controller.GetOutputPort("tau"),)
    arm_state_in, desired_state_in, desired_acceleration_in, tau_out = controller_ports
    targets = [f"grasp_{name}_desired" for name in ("position", "orientation", "velocity", "acceleration")]
    if target_filter is None:
        for name in targets:
            builder.Connect(planner.GetOutputPort(name), ik.GetInputPort(name))
    else:
        builder.AddNamedSystem("target_filter", target_filter)
        for name in targets:
            builder.Connect(planner.GetOutputPort(name), target_filter.GetInputPort(name))
            builder.Connect(target_filter.GetOutputPort(name), ik.GetInputPort(name))
        commanded = [f"end_effector_{name}" for name in ("position", "velocity", "acceleration", "orientation")]
        for i in range(target_filter.num_input_ports()):
            port = target_filter.get_input_port(i)
            if port.get_name() in commanded:  # the IK's commanded end-effector state, for feedback
                builder.Connect(ik.GetOutputPort(port.get_name()), port)
            elif port.get_name() not in targets and port.get_name() != "track_measured":
                builder.ExportInput(port, port.get_name())
    for name in ("position", "velocity", "acceleration", "orientation"):
        builder.Connect(ik.GetOutputPort(f"end_effector_{name}"), planner.GetInputPort(f"end_effector_{name}"))
    builder.Connect(selector.get_output_port(), ik.GetInputPort("arm_state"))
    builder.Connect(selector.get_output_port(), arm_state_in)
    builder.Connect(ik.GetOutputPort("desired_state"), desired_state_in)
    builder.Connect(ik.GetOutputPort("desired_acceleration"), desired_acceleration_in)

    builder.ExportInput(selector.get_input_port(), "plant_state")
    builder.ExportInput(planner.GetInputPort("box_pose_measured"), "box_pose_measured")
    # Optional: high while another controller drives the arms, so the IK follows the measured
    # arms (one kinematics pass) and u2 takes over from where the arms are, and the planner
    # idles (filter only; see VirtualObjectPlanner): nothing of u2's output is used meanwhile.
    builder.ExportInput(ik.GetInputPort("track_measured"), "track_measured")
    if target_filter is not None and target_filter.HasInputPort("track_measured"):
        builder.ConnectInput("track_measured", target_filter.GetInputPort("track_measured"))
    if target_filter is not None and target_filter.HasOutputPort("planner_idle"):
        # The filter knows when nothing reads the planner (e.g. the release path replaced it).
        builder.Connect(target_filter.GetOutputPort("planner_idle"), planner.GetInputPort("idle"))
    else:
        builder.ConnectInput("track_measured", planner.GetInputPort("idle"))
    builder.ExportOutput(tau_out, "tau")
    builder.ExportOutput(ik.GetOutputPort("desired_state"), "desired_state")
    builder.ExportOutput(ik.GetOutputPort("desired_acceleration"), "desired_acceleration")
    builder.ExportOutput(ik.GetOutputPort("end_effector_position"), "end_effector_position_commanded")
    for name in ("grasp_position_desired", "virtual_object_state", "coordination", "box_state_estimated"):
        builder.ExportOutput(planner.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("free_space_controller")
    return diagram


def add_free_space_branch(builder, scene: Scene, arms: ArmsPlant, config: FreeSpaceConfig, target_filter,
                          plant_state: OutputPort, box_pose_measured: OutputPort, supervisor, replace=None):
    """Add the ``free_space`` slot (u2) of the hand-over and wire it to the task supervisor.

    The default is :func:`make_free_space_controller` with ``target_filter`` (the hand-over's
    ``GraspReleasePlanner``).  It reads the plant state, the measured box pose, and the
    supervisor's ``release_command``, ``retreat_command`` and, when both sides have it,
    ``free_space_idle`` (into ``track_measured``).  Returns the branch; its output is ``tau`` (14).
    """
    nx = scene.plant.num_multibody_states()
    free = pick("free_space", replace, lambda: make_free_space_controller(scene, config, arms, target_filter=target_filter))
    builder.AddNamedSystem("free_space", free)
    require_ports("free_space", free, inputs={"plant_state": nx, "box_pose_measured": 7, "release_command": 1,
                                              "retreat_command": 1}, outputs={"tau": 14})
    builder.Connect(plant_state, free.GetInputPort("plant_state"))
    builder.Connect(box_pose_measured, free.GetInputPort("box_pose_measured"))
    builder.Connect(supervisor.GetOutputPort("release_command"), free.GetInputPort("release_command"))
    builder.Connect(supervisor.GetOutputPort("retreat_command"), free.GetInputPort("retreat_command"))
    if "track_measured" in ports(free, "input") and "free_space_idle" in ports(supervisor, "output"):
        builder.Connect(supervisor.GetOutputPort("free_space_idle"), free.GetInputPort("track_measured"))
    return free
