"""The dual-arm hand-over scene: two iiwa-style paddle arms, the box and the table.

:func:`build_scene` adds a ``MultibodyPlant`` + ``SceneGraph`` to a ``DiagramBuilder`` and returns a
:class:`Scene` holding the plant, its model instances and the frames the controllers need.  All
models are parsed through ``models/package.xml`` (package ``handover_drake_models``), so nothing is
fetched over the network.

World layout (defaults of :class:`~handover_drake.scene.config.SceneConfig`, the settings, in
``config.py``): the arms stand on the table top (world z = 0)
0.9 m apart in y, both bases facing +x; the *left* arm is at +y, the *right* arm at -y.  The
hand-over zone is in front of them, centred at (0.55, 0, 0.45) m.  In the default configuration
``q0`` the paddles face each other across the zone (left paddle's contact normal along -y, right
along +y), 0.6 m apart, so a box of 0.365 m fits between them with 0.12 m to spare on each side.
The box starts resting on the table under the hand-over zone, clear of the arms.

Grasp convention (see ``models/box.sdf``): a paddle grasps a box face when its ``paddle_contact``
frame coincides with the face's ``grasp_left`` / ``grasp_right`` frame with the z axes ALIGNED
(both point into the box); rotation about z is free.  ``marker_left`` / ``marker_right`` are 0.17 m
further along that z axis (the paper's markers inside the box).

State ordering: the plant orders generalized positions/velocities by its own topology, which puts
the box's floating joint (7 q, 6 v) somewhere in the vectors; never assume offsets.  Use
:func:`arm_position_indices` / :func:`arm_velocity_indices` (order: left joints 1..7, then right
joints 1..7, the same order as :mod:`handover_drake.scene.controller_plant`'s arms-only plant) or
``plant.GetPositions(context, instance)``.
"""

import functools
import os
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import MeshcatVisualizer, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import Frame, ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder

from handover_drake.scene import iiwa_facts
from handover_drake.scene.config import PREGRASP_HALF_GAP, PoseConfig, SceneConfig
from handover_drake.paths import MODELS_DIR

__all__ = [
    "PACKAGE_NAME",
    "ARM_URL",
    "BOX_URL",
    "TABLE_URL",
    "PREGRASP_HALF_GAP",
    "PoseConfig",
    "SceneConfig",
    "Scene",
    "make_parser",
    "add_arm",
    "build_scene",
    "make_scene_diagram",
    "arm_position_indices",
    "arm_velocity_indices",
    "arm_state_selector",
    "arm_actuation_matrix",
]

PACKAGE_NAME = "handover_drake_models"
ARM_URL = f"package://{PACKAGE_NAME}/iiwa_style_arm.sdf"
BOX_URL = f"package://{PACKAGE_NAME}/box.sdf"
TABLE_URL = f"package://{PACKAGE_NAME}/table.sdf"

@dataclass
class Scene:
    """What :func:`build_scene` made.  The plant is finalized; its default context holds ``q0``
    for the arms and ``config.box_pose`` for the box."""

    plant: MultibodyPlant
    """The finalized plant (arms, box, table)."""
    scene_graph: SceneGraph
    """The SceneGraph the plant registered its geometry with."""
    left_arm: ModelInstanceIndex
    """Model instance "left_arm" (at +y)."""
    right_arm: ModelInstanceIndex
    """Model instance "right_arm" (at -y)."""
    box: ModelInstanceIndex
    """Model instance "box" (one free body named "box")."""
    table: ModelInstanceIndex
    """Model instance "table" (welded to the world)."""
    left_paddle_contact: Frame
    """Left paddle's contact frame: pad-face centre, +z out of the face."""
    right_paddle_contact: Frame
    """Right paddle's contact frame: pad-face centre, +z out of the face."""
    box_frame: Frame
    """The box body frame (geometric centre = centre of mass)."""
    grasp_left: Frame
    """Box +y face centre, z into the box: the left paddle's target."""
    grasp_right: Frame
    """Box -y face centre, z into the box: the right paddle's target."""
    marker_left: Frame
    """Paper marker 0.17 m inside the box from grasp_left (same orientation)."""
    marker_right: Frame
    """Paper marker 0.17 m inside the box from grasp_right (same orientation)."""
    q0: np.ndarray
    """Default arm configuration, 14 values: left joints 1..7 then right joints 1..7 [rad]."""
    handover_zone_centre: np.ndarray
    """World position of the hand-over zone centre [m] (3,)."""
    config: SceneConfig
    """The configuration the scene was built from."""

    @property
    def arm_instances(self) -> tuple[ModelInstanceIndex, ModelInstanceIndex]:
        """(left_arm, right_arm), the order used for every 14-vector."""
        return (self.left_arm, self.right_arm)

    @property
    def paddle_frames(self) -> tuple[Frame, Frame]:
        """(left_paddle_contact, right_paddle_contact)."""
        return (self.left_paddle_contact, self.right_paddle_contact)

    @property
    def box_size(self) -> tuple[float, float, float]:
        """The box's sizes along its x, y, z [m] (:func:`box_size`)."""
        return box_size()


@functools.cache
def box_size() -> tuple[float, float, float]:
    """The box model's sizes along its x, y, z [m], read off its collision geometry named "box"
    (``models/box.sdf``; parsed once per process)."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (box,) = make_parser(plant).AddModels(url=BOX_URL)
    inspector = scene_graph.model_inspector()
    for geometry in plant.GetCollisionGeometriesForBody(plant.GetBodyByName("box", box)):
        if inspector.GetName(geometry).endswith("box"):
            shape = inspector.GetShape(geometry)
            return (shape.width(), shape.depth(), shape.height())
    raise RuntimeError("the box model has no collision geometry named 'box'")


def make_parser(plant: MultibodyPlant) -> Parser:
    """A Parser for ``plant`` that knows only the local ``drake`` and ``handover_drake_models``
    packages; the remote ``drake_models`` package is unknown to it, so nothing can be downloaded.

    Works under any ``DRAKE_ALLOW_NETWORK`` setting (see the comment inside for why that needs
    care).  Not thread-safe: it briefly changes the process environment.
    """
    # Parser() builds a default PackageMap, which registers the remote package ``drake_models``.
    # With DRAKE_ALLOW_NETWORK set to anything without "package_map" (e.g. "meshcat" or "none"),
    # that registration itself throws, although nothing is downloaded until a package:// URL of
    # drake_models is resolved.  So allow it only while the Parser is constructed, then remove
    # drake_models from the map: a reference to it then fails at once as "unknown package",
    # whatever the environment says, instead of starting a download.
    key = "DRAKE_ALLOW_NETWORK"
    saved = os.environ.get(key)
    if saved is not None:
        os.environ[key] = "package_map"
    try:
        parser = Parser(plant)
    finally:
        if saved is not None:
            os.environ[key] = saved
    package_map = parser.package_map()
    if package_map.Contains("drake_models"):
        package_map.Remove("drake_models")
    # AddPackageXml refuses duplicates, and another caller may have added it already.
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(MODELS_DIR / "package.xml"))
    return parser


def add_arm(
    parser: Parser, plant: MultibodyPlant, name: str, X_WBase: RigidTransform
) -> ModelInstanceIndex:
    """Parse one paddle arm as model instance ``name`` and weld its base at ``X_WBase``."""
    (instance,) = parser.AddModelsFromUrl(ARM_URL)
    # Rename at once: a second parse of the same file would otherwise clash on the model name.
    plant.RenameModelInstance(instance, name)
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName(iiwa_facts.link_name(0), instance),
        X_WBase,
    )
    return instance


def _check_q0(name: str, q: list[float]) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (iiwa_facts.NUM_ARM_JOINTS,):
        raise ValueError(f"{name} must have {iiwa_facts.NUM_ARM_JOINTS} values, got {q.shape}")
    return q


def build_scene(builder: DiagramBuilder, config: SceneConfig | None = None) -> Scene:
    """Add the plant + SceneGraph for the hand-over scene to ``builder``; returns the finalized
    :class:`Scene`.  The plant's actuation input is left unconnected (14 values, actuator order
    = left joints 1..7 then right joints 1..7; see :func:`arm_actuation_matrix`)."""
    config = config if config is not None else SceneConfig()
    q0_left = _check_q0("left_arm_q0", config.left_arm_q0)
    q0_right = _check_q0("right_arm_q0", config.right_arm_q0)

    plant_config = MultibodyPlantConfig(
        time_step=config.time_step,
        discrete_contact_approximation=config.discrete_contact_approximation,
        contact_model=config.contact_model,
        use_sampled_output_ports=config.use_sampled_output_ports,
    )
    plant, scene_graph = AddMultibodyPlant(plant_config, builder)
    if not config.gravity:
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])

    parser = make_parser(plant)
    # The left arm is added first so its joints, actuators and velocities come first.
    left = add_arm(parser, plant, "left_arm", config.left_arm_base.to_rigid_transform())
    right = add_arm(parser, plant, "right_arm", config.right_arm_base.to_rigid_transform())

    (table,) = parser.AddModelsFromUrl(TABLE_URL)
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("table_top", table),
        config.table_pose.to_rigid_transform(),
    )

    (box,) = parser.AddModelsFromUrl(BOX_URL)
    box_body = plant.GetBodyByName("box", box)
    plant.SetDefaultFloatingBaseBodyPose(box_body, config.box_pose.to_rigid_transform())

    plant.Finalize()
    plant.SetDefaultPositions(left, q0_left)
    plant.SetDefaultPositions(right, q0_right)

    return Scene(
        plant=plant,
        scene_graph=scene_graph,
        left_arm=left,
        right_arm=right,
        box=box,
        table=table,
        left_paddle_contact=plant.GetFrameByName("paddle_contact", left),
        right_paddle_contact=plant.GetFrameByName("paddle_contact", right),
        box_frame=box_body.body_frame(),
        grasp_left=plant.GetFrameByName("grasp_left", box),
        grasp_right=plant.GetFrameByName("grasp_right", box),
        marker_left=plant.GetFrameByName("marker_left", box),
        marker_right=plant.GetFrameByName("marker_right", box),
        q0=np.concatenate([q0_left, q0_right]),
        handover_zone_centre=np.asarray(config.handover_zone_centre, dtype=float),
        config=config,
    )


def make_scene_diagram(config: SceneConfig | None = None, meshcat=None) -> tuple[Diagram, Scene]:
    """Build a Diagram holding only the scene, for inspection, IK and drawing.  The plant's
    actuation input stays unconnected (so it cannot be simulated as is: use :func:`build_scene`
    in your own builder for that).  If ``meshcat`` (a ``pydrake.geometry.Meshcat``) is given, a
    ``MeshcatVisualizer`` drawing the illustration geometry is added."""
    builder = DiagramBuilder()
    scene = build_scene(builder, config)
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("handover_scene")
    return diagram, scene


def _arm_joints(plant: MultibodyPlant, arm_instances):
    """The 7 revolute joints of each arm, left then right, joint 1..7."""
    return [
        plant.GetJointByName(iiwa_facts.joint_name(i), instance)
        for instance in arm_instances
        for i in range(1, iiwa_facts.NUM_ARM_JOINTS + 1)
    ]


def arm_position_indices(plant: MultibodyPlant, arm_instances) -> np.ndarray:
    """Indices into ``plant``'s q of the arm joints: left 1..7 then right 1..7 (14 ints)."""
    return np.array([j.position_start() for j in _arm_joints(plant, arm_instances)], dtype=int)


def arm_velocity_indices(plant: MultibodyPlant, arm_instances) -> np.ndarray:
    """Indices into ``plant``'s v of the arm joints: left 1..7 then right 1..7 (14 ints)."""
    return np.array([j.velocity_start() for j in _arm_joints(plant, arm_instances)], dtype=int)


def arm_state_selector(plant: MultibodyPlant, arm_instances) -> np.ndarray:
    """Matrix S (28 x nx) with [q_arms; v_arms] = S @ x for the plant state x = [q; v], q_arms and
    v_arms in the arms-plant order (left 1..7, right 1..7).  Use it in a ``MatrixGain`` between
    the full plant's state output and an arms-only controller's state input."""
    iq = arm_position_indices(plant, arm_instances)
    iv = arm_velocity_indices(plant, arm_instances)
    n = len(iq)
    S = np.zeros((2 * n, plant.num_multibody_states()))
    S[np.arange(n), iq] = 1.0
    S[n + np.arange(n), plant.num_positions() + iv] = 1.0
    return S


def arm_actuation_matrix(plant: MultibodyPlant, arm_instances) -> np.ndarray:
    """Matrix A (num_actuators x 14) with u = A @ tau_arms, mapping arm joint torques (left 1..7,
    right 1..7, e.g. an arms-only controller's output) to ``plant``'s actuation input vector."""
    joints = _arm_joints(plant, arm_instances)
    A = np.zeros((plant.num_actuators(), len(joints)))
    by_joint = {}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        by_joint[actuator.joint().index()] = actuator
    for k, joint in enumerate(joints):
        actuator = by_joint[joint.index()]
        A[actuator.input_start(), k] = 1.0
    return A
