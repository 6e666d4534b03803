"""The arms-only MultibodyPlant that controllers use for M(q), h(q, v) and Jacobians.

:func:`make_arms_plant` parses the same ``iiwa_style_arm.sdf`` twice, welded at the same base poses
as :func:`handover_drake.scene.plant.build_scene`, with no box and no table, and finalizes it without a
SceneGraph (controllers need no geometry).  Paddles are included, so the arms plant's mass matrix
and gravity terms are those of the simulated arms exactly.

Ordering: the arms plant's generalized positions, velocities and actuators are all
``[left joints 1..7, right joints 1..7]`` (checked when the plant is built), so its state is
``x_arms = [q_left, q_right, v_left, v_right]`` (28).  The full scene plant also contains the box's
floating joint (7 q, 6 v); get the arm part of its state with
``handover_drake.scene.plant.arm_state_selector(scene.plant, scene.arm_instances) @ x_full`` (or
``arm_position_indices`` / ``arm_velocity_indices``), and map an arms-plant generalized force
``tau`` (14 values) to the full plant's actuation input with
``arm_actuation_matrix(scene.plant, scene.arm_instances) @ tau``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from handover_drake.scene.plant import (
    SceneConfig,
    add_arm,
    arm_actuation_matrix,
    arm_position_indices,
    arm_velocity_indices,
    make_parser,
)

__all__ = ["ArmsPlant", "make_arms_plant"]


class ArmsPlant(NamedTuple):
    """Result of :func:`make_arms_plant`; unpacks as ``plant, arm_instances, paddle_frames``."""

    plant: MultibodyPlant
    """Finalized arms-only plant (14 positions, 14 velocities, 14 actuators)."""
    arm_instances: tuple[ModelInstanceIndex, ModelInstanceIndex]
    """(left_arm, right_arm) model instances."""
    paddle_frames: tuple[Frame, Frame]
    """(left, right) ``paddle_contact`` frames of this plant."""


def make_arms_plant(config: SceneConfig | None = None, time_step: float = 0.0) -> ArmsPlant:
    """Build and finalize the two-arm plant for ``config``'s base poses and gravity setting.

    ``time_step`` defaults to 0 (continuous): the plant is only evaluated for dynamics terms, never
    stepped, and ``InverseDynamicsController`` accepts either kind.
    """
    config = config if config is not None else SceneConfig()
    plant = MultibodyPlant(time_step)
    if not config.gravity:
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    parser = make_parser(plant)
    left = add_arm(parser, plant, "left_arm", config.left_arm_base.to_rigid_transform())
    right = add_arm(parser, plant, "right_arm", config.right_arm_base.to_rigid_transform())
    plant.Finalize()
    plant.SetDefaultPositions(left, np.asarray(config.left_arm_q0, dtype=float))
    plant.SetDefaultPositions(right, np.asarray(config.right_arm_q0, dtype=float))

    instances = (left, right)
    identity = np.arange(plant.num_positions())
    # Controllers treat the arms plant's vectors as [left 1..7, right 1..7]; make that a fact.
    if not (
        np.array_equal(arm_position_indices(plant, instances), identity)
        and np.array_equal(arm_velocity_indices(plant, instances), identity)
        and np.array_equal(arm_actuation_matrix(plant, instances), np.eye(len(identity)))
    ):
        raise RuntimeError("arms plant ordering is not [left joints 1..7, right joints 1..7]")
    frames = (
        plant.GetFrameByName("paddle_contact", left),
        plant.GetFrameByName("paddle_contact", right),
    )
    return ArmsPlant(plant, instances, frames)
