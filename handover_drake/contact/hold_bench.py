"""The contact-phase test bench: the box held in the air by the paddles, u1 alone.

:func:`build_contact_simulation` makes a runnable diagram (scene with the arms in the grasp, the
u1 branch of :mod:`~handover_drake.contact.builder` fed the true box pose, a minimum-jerk box
command and pushes on the box); :class:`ContactSimulation` is what it returns.  It exercises u1
without the rest of the hand-over, so it sits next to the branch
(``tests/test_contact_phase.py`` and ``examples/contact_hold.py`` both run it).

The box is held only by contact and friction: nothing here welds, joints or attaches it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from handover_drake.contact.builder import box_pose_selector, make_contact_branch
from handover_drake.contact.grasp_ik import grasp_configuration
from handover_drake.contact.min_jerk_pose_trajectory import MinimumJerkPoseTrajectory
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController
from handover_drake.contact.spatial_force_pulses import ForcePulse, SpatialForcePulses
from handover_drake.scene.plant import PoseConfig, Scene, SceneConfig, arm_actuation_matrix, build_scene

__all__ = ["ContactSimulation", "build_contact_simulation"]


class ContactSimulation(NamedTuple):
    """What :func:`build_contact_simulation` made."""

    diagram: Diagram
    """Plant + contact branch + box command + pushes (+ Meshcat, if asked)."""
    scene: Scene
    """The scene (box starts at ``scene.config.box_pose``, in the air between the paddles)."""
    controller: ProjectedInverseDynamicsController
    """The controller inside the branch."""
    branch: Diagram
    """The contact branch (:func:`make_contact_branch`)."""
    trajectory: MinimumJerkPoseTrajectory
    """The desired box pose source."""
    pushes: SpatialForcePulses
    """The disturbance source (pushes on the box)."""
    q_grasp: np.ndarray
    """Initial arm configuration (14)."""


def build_contact_simulation(
    config: ContactControllerConfig | None = None,
    box_xyz=None,
    penetration: float = 0.0015,
    carry_offset=(0.0, 0.0, 0.0),
    carry_start: float = 1e9,
    carry_duration: float = 1.0,
    pushes: list[ForcePulse] | None = None,
    meshcat=None,
    q_grasp: np.ndarray | None = None,
) -> ContactSimulation:
    """A runnable diagram: the box at ``box_xyz`` (default: the hand-over zone centre) squeezed
    between the paddles (arms from :func:`grasp_configuration` with ``penetration``), the u1
    branch fed the TRUE box pose, the command holding the start pose and then moving it by
    ``carry_offset`` [m] (minimum jerk, from ``carry_start`` for ``carry_duration`` s), and
    ``pushes`` on the box.  ``q_grasp`` (14) overrides the IK start; either way the scene's
    default arm positions are set to it, so a fresh Context starts in the grasp.

    The u1 branch is fed the true pose here; a motion-capture model plugs into the same
    ``box_pose_measured`` port (it must deliver finite poses: see the controller)."""
    scene_config = SceneConfig()
    xyz = list(scene_config.handover_zone_centre) if box_xyz is None else list(box_xyz)
    scene_config.box_pose = PoseConfig(xyz=xyz, rpy=[0.0, 0.0, 0.0])
    if q_grasp is None:
        q_grasp = grasp_configuration(scene_config, penetration)
    scene_config.left_arm_q0 = list(q_grasp[:7])
    scene_config.right_arm_q0 = list(q_grasp[7:])

    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    branch = builder.AddSystem(make_contact_branch(scene, config))
    to_u = builder.AddNamedSystem(
        "arm_actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances))
    )
    box_pose = builder.AddNamedSystem("box_pose_true", MatrixGain(box_pose_selector(scene)))
    X_start = scene_config.box_pose.to_rigid_transform()
    X_end = RigidTransform(X_start.rotation(), X_start.translation() + np.asarray(carry_offset))
    trajectory = builder.AddNamedSystem(
        "box_command", MinimumJerkPoseTrajectory(X_start, X_end, carry_start, carry_duration)
    )
    push_source = builder.AddNamedSystem(
        "box_pushes",
        SpatialForcePulses(plant.GetBodyByName("box", scene.box).index(), pushes or []),
    )
    builder.Connect(plant.get_state_output_port(), branch.GetInputPort("plant_state"))
    builder.Connect(plant.get_state_output_port(), box_pose.get_input_port())
    builder.Connect(box_pose.get_output_port(), branch.GetInputPort("box_pose_measured"))
    builder.Connect(trajectory.GetOutputPort("pose"), branch.GetInputPort("box_pose_desired"))
    builder.Connect(trajectory.GetOutputPort("velocity"),
                    branch.GetInputPort("box_velocity_desired"))
    builder.Connect(trajectory.GetOutputPort("acceleration"),
                    branch.GetInputPort("box_acceleration_desired"))
    builder.Connect(branch.GetOutputPort("tau"), to_u.get_input_port())
    builder.Connect(to_u.get_output_port(), plant.get_actuation_input_port())
    builder.Connect(push_source.get_output_port(), plant.get_applied_spatial_force_input_port())
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("contact_phase_simulation")
    controller = branch.GetSubsystemByName("projected_inverse_dynamics")
    return ContactSimulation(diagram, scene, controller, branch, trajectory, push_source,
                             np.asarray(q_grasp))
