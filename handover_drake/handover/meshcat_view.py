"""The hand-over's Meshcat view: the camera, the overlay, and the live controls (push, pause).

:func:`add_meshcat_view` is what :func:`~handover_drake.handover.builder.build_handover` adds when
it is given a Meshcat: a :class:`~handover_drake.handover.meshcat_overlay.MeshcatHandoverOverlay`
(person, measured markers, mode, P(contact)) and a camera that frames the work cell; with
``controls`` also a :class:`~handover_drake.handover.meshcat_push_button.MeshcatPushButton`,
whose force joins the person's through an ``ExternallyAppliedSpatialForceMultiplexer``.
:class:`MeshcatPause` is the pause button, used by ``simulate_handover`` between its steps.

Without a Meshcat none of this is built, so such runs are unchanged.  With one but without
``controls`` (a recording) the plant's inputs are unchanged too: the overlay only reads.
"""

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from pydrake.geometry import Box, Role
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer

from handover_drake.handover.meshcat_overlay import MeshcatHandoverOverlay
from handover_drake.handover.meshcat_push_button import MeshcatPushButton

CAMERA_POSITION = (1.45, -0.7, 0.8)
"""Default camera [m, world]: in front of the arms and to the right arm's side, above the table,
so both arms, the box, the person and the bar are seen apart."""
CAMERA_TARGET = (0.4, 0.0, 0.35)
"""The point the default camera looks at [m, world]: the table under the hand-over zone."""
BAR_POSITION = (0.75, 0.8, 0.0)
"""Foot of the P(contact) bar [m, world]: beside the right arm, clear of the box's path."""
PAUSE_BUTTON = "Pause / resume"
BOX_OPACITY = 0.5


@dataclass
class MeshcatView:
    """What :func:`add_meshcat_view` added."""

    overlay: MeshcatHandoverOverlay
    push_button: Optional[MeshcatPushButton]
    """None unless ``controls``."""


def set_work_cell_camera(meshcat, position=CAMERA_POSITION, target=CAMERA_TARGET) -> None:
    """Point Meshcat's camera at the work cell (and hide the world-origin axes, which would sit
    between the arms' bases)."""
    meshcat.SetCameraPose(np.asarray(position, dtype=float), np.asarray(target, dtype=float))
    meshcat.SetProperty("/Axes", "visible", False)


def _collision_box(scene, body, name: str):
    """(size, pose in the body frame) of the body's collision Box whose name ends with ``name``."""
    inspector = scene.scene_graph.model_inspector()
    for geometry in scene.plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry)
        if isinstance(shape, Box) and inspector.GetName(geometry).split("::")[-1] == name:
            size = np.array([shape.width(), shape.depth(), shape.height()])
            return size, inspector.GetPoseInFrame(geometry)
    raise ValueError(f"body {body.name()!r} has no collision box named {name!r}")


def _visualizer_path(scene, body, name: str, prefix: str) -> str:
    """The MeshcatVisualizer's path of the body's illustration geometry named ``name``: the
    visualizer names a geometry <prefix>/<frame name>/<geometry name>, with "::" as "/"."""
    inspector = scene.scene_graph.model_inspector()
    frame = scene.plant.GetBodyFrameIdOrThrow(body.index())
    for geometry in inspector.GetGeometries(frame, Role.kIllustration):
        if inspector.GetName(geometry).split("::")[-1] == name:
            return "/".join([prefix, inspector.GetName(frame).replace("::", "/"),
                             inspector.GetName(geometry).replace("::", "/")])
    raise ValueError(f"body {body.name()!r} has no illustration geometry named {name!r}")


def add_meshcat_view(builder, scene, meshcat, *, markers, mode, contact_probability, carrier,
                     confidence: Optional[float] = None, controls: bool = False,
                     visualizer_prefix: str = "/drake/visualizer", taker=None, applied_forces=None) -> MeshcatView:
    """Add the overlay (and with ``controls`` the push button) for ``meshcat``; set the camera.

    ``markers``, ``mode`` and ``contact_probability`` are output ports (the motion capture's
    ``marker_positions_measured``, the selector's ``mode``, the estimator's
    ``contact_probability``); ``carrier`` is the person (its ``released`` output, and with
    ``controls`` its ``spatial_forces``, which must be connected to the plant already: the push
    is merged with them; ``applied_forces``: the port connected to the plant's applied forces
    if not the carrier's, e.g. both people's).  ``confidence`` marks delta_p on the bar.  The box
    (drawn by the MeshcatVisualizer at ``visualizer_prefix``) is made see-through, for the
    markers inside it.  With a ``taker`` (its ``hand_position`` output) its hand is drawn too.
    """
    plant = scene.plant
    box = plant.GetBodyByName("box", scene.box)
    paddles = [frame.body() for frame in scene.paddle_frames]
    box_size, _ = _collision_box(scene, box, "box")
    pad_size, X_PaddlePlate = _collision_box(scene, paddles[0], "plate")
    overlay = builder.AddNamedSystem("meshcat_overlay", MeshcatHandoverOverlay(
        meshcat, box.index(), [body.index() for body in paddles], box_size=box_size, pad_size=pad_size,
        pad_offset=X_PaddlePlate.translation(), bar_position=BAR_POSITION, confidence=confidence,
        see_through={_visualizer_path(scene, box, "box", visualizer_prefix): BOX_OPACITY}, taker=taker is not None))
    if taker is not None:
        builder.Connect(taker.GetOutputPort("hand_position"), overlay.GetInputPort("taker_hand_position"))
    builder.Connect(plant.get_body_poses_output_port(), overlay.GetInputPort("body_poses"))
    builder.Connect(markers, overlay.GetInputPort("marker_positions_measured"))
    builder.Connect(mode, overlay.GetInputPort("mode"))
    builder.Connect(contact_probability, overlay.GetInputPort("contact_probability"))
    builder.Connect(carrier.GetOutputPort("released"), overlay.GetInputPort("released"))
    set_work_cell_camera(meshcat)

    push = None
    if controls:
        push = builder.AddNamedSystem("meshcat_push_button", MeshcatPushButton(meshcat, box.index()))
        forces = carrier.GetOutputPort("spatial_forces") if applied_forces is None else applied_forces
        applied = plant.get_applied_spatial_force_input_port()
        builder.Disconnect(forces, applied)
        both = builder.AddNamedSystem("applied_forces", ExternallyAppliedSpatialForceMultiplexer(2))
        builder.Connect(forces, both.get_input_port(0))
        builder.Connect(push.GetOutputPort("spatial_forces"), both.get_input_port(1))
        builder.Connect(both.get_output_port(), applied)
    return MeshcatView(overlay, push)


class MeshcatPause:
    """The live run's pause button: an odd number of clicks pauses, an even one resumes.

    Call :meth:`wait` between simulation steps.
    """

    def __init__(self, meshcat, button: str = PAUSE_BUTTON, poll_interval: float = 0.05):
        self._meshcat = meshcat
        self._button = button
        self._poll = float(poll_interval)
        meshcat.AddButton(button)

    def paused(self) -> bool:
        """Whether the button says "paused" now."""
        return self._meshcat.GetButtonClicks(self._button) % 2 == 1

    def wait(self, simulator) -> bool:
        """Block while paused; returns whether it did.  After a pause the simulator's real-time
        pacing restarts from now (``ResetStatistics``), so it does not race to catch up."""
        if not self.paused():
            return False
        while self.paused():
            time.sleep(self._poll)
        simulator.ResetStatistics()
        return True
