"""The scene's settings (the scenario's ``scene:`` entry), with their defaults and checks.

:class:`SceneConfig` is what :func:`~handover_drake.scene.plant.build_scene` builds the plant
from (:class:`PoseConfig`: a pose as plain lists); its :meth:`~SceneConfig.validate` is the one
place the ranges of its fields are checked.  The world layout is described in
:mod:`~handover_drake.scene.plant`.
"""

# No ``from __future__ import annotations`` here: yaml_load_typed reads the dataclass field types
# at run time and cannot resolve string annotations.
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from handover_drake import scenario_file as sf

__all__ = ["PoseConfig", "SceneConfig", "PREGRASP_HALF_GAP"]

# Pre-grasp posture for the default base poses: paddle_contact at (0.55, +-0.30, 0.45) m, z axis
# towards the other paddle (-y for the left arm), paddle y axis vertical (up for the left arm,
# down for the right one, matching grasp_left / grasp_right), elbow up, every joint at least
# 0.44 rad inside its limits.  Found once with InverseKinematics (closest solution to a bent-elbow
# guess); the right arm is the mirror image through the x-z plane, which for this chain negates
# joints 1, 3, 5, 7.  tests/test_plant.py checks the resulting paddle poses.
_DEFAULT_LEFT_Q0 = [0.064058, 0.612292, -0.073332, -1.647549, 1.60588, -1.547185, 0.6873]
_DEFAULT_RIGHT_Q0 = [-0.064058, 0.612292, 0.073332, -1.647549, -1.60588, -1.547185, -0.6873]
PREGRASP_HALF_GAP = 0.30
"""|y| of the paddle contact points at the default q0, in the default layout [m]."""


@dataclass
class PoseConfig:
    """A rigid pose as plain lists, so it can be read by ``yaml_load_typed``."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Translation [m]."""
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Roll-pitch-yaw (extrinsic x-y-z, Drake's RollPitchYaw) [rad]."""

    def to_rigid_transform(self) -> RigidTransform:
        """The pose as a Drake ``RigidTransform``."""
        return RigidTransform(RollPitchYaw(self.rpy), np.asarray(self.xyz, dtype=float))


@dataclass
class SceneConfig:
    """Everything :func:`~handover_drake.scene.plant.build_scene` needs; every field has a default (YAML may override any)."""

    time_step: float = 1e-3
    """Plant discrete time step [s]; 0 makes a continuous plant (no SAP, slow with contact)."""
    discrete_contact_approximation: str = "sap"
    """MultibodyPlantConfig.discrete_contact_approximation: "sap" holds stiction best
    (docs/design.md, 'Holding a box by friction');
    "tamsi", "similar", "lagged" are the alternatives."""
    contact_model: str = "point"
    """MultibodyPlantConfig.contact_model; the paddles' sphere pads are designed for "point"."""
    use_sampled_output_ports: bool = False
    """MultibodyPlantConfig.use_sampled_output_ports.  False (Drake's behaviour before v1.31, and
    ours): the plant steps by a discrete update, and an output port such as the contact results is
    computed from the current state only when something reads it, sharing the next step's
    contact solve.  True (Drake's default) computes every contact-dependent output (reaction
    forces, contact results, ...) at every step as an unrestricted update, whether or not it is
    read: the hand-over took ~8 % more wall time.  The difference a user can see: a system that
    samples the plant at the same instant as a plant step (the 240 Hz motion capture every
    25 ms) reads the state before that step (True: after it), a sub-step timing that moves the
    hand-over's events by at most one 240 Hz sample."""
    gravity: bool = True
    """If False the gravity vector is set to zero."""
    left_arm_base: PoseConfig = field(
        default_factory=lambda: PoseConfig(xyz=[0.0, 0.45, 0.0], rpy=[0.0, 0.0, 0.0])
    )
    """World pose of the left arm's iiwa_link_0 (the left arm stands at +y)."""
    right_arm_base: PoseConfig = field(
        default_factory=lambda: PoseConfig(xyz=[0.0, -0.45, 0.0], rpy=[0.0, 0.0, 0.0])
    )
    """World pose of the right arm's iiwa_link_0 (the right arm stands at -y)."""
    table_pose: PoseConfig = field(
        default_factory=lambda: PoseConfig(xyz=[0.375, 0.0, 0.0], rpy=[0.0, 0.0, 0.0])
    )
    """World pose of the table's top-surface centre frame (the surface is at its z)."""
    box_pose: PoseConfig = field(
        default_factory=lambda: PoseConfig(xyz=[0.55, 0.0, 0.125], rpy=[0.0, 0.0, 0.0])
    )
    """Initial (default-context) world pose of the box centre; the default rests it on the table
    (box half-height 0.125 m) below the hand-over zone, so it neither falls nor touches the arms."""
    handover_zone_centre: list[float] = field(default_factory=lambda: [0.55, 0.0, 0.45])
    """World position [m] where the box is handed over (the box centre when grasped)."""
    left_arm_q0: list[float] = field(default_factory=lambda: list(_DEFAULT_LEFT_Q0))
    """Default joint angles of the left arm (joints 1..7) [rad]: pre-grasp, paddle facing -y."""
    right_arm_q0: list[float] = field(default_factory=lambda: list(_DEFAULT_RIGHT_Q0))
    """Default joint angles of the right arm (joints 1..7) [rad]: pre-grasp, paddle facing +y."""

    LIMITS: ClassVar[dict] = {
        "time_step": sf.at_least(0),
        "discrete_contact_approximation": sf.one_of("sap", "tamsi", "similar", "lagged"),
        "contact_model": sf.one_of("point", "hydroelastic", "hydroelastic_with_fallback"),
        **{f"{pose}.{part}": sf.vector(3) for pose in ("left_arm_base", "right_arm_base", "table_pose", "box_pose")
           for part in ("xyz", "rpy")},
        "handover_zone_centre": sf.vector(3),
        "left_arm_q0": sf.vector(7), "right_arm_q0": sf.vector(7),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "scene") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path``: ``scene.time_step must be >= 0, got -1.0``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
