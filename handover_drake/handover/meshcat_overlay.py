"""MeshcatHandoverOverlay: what the criterion sees and the person, drawn into Meshcat.

Illustration only: these are Meshcat shapes set directly under one path (``/handover`` by
default), not plant geometry, so they take no part in contact or dynamics.  Every change is sent
with ``time_in_recording``, so a recording (``MeshcatVisualizer.StartRecording`` or
``Meshcat.StartRecording``) keeps it as animation tracks of the replay:

- ``<prefix>/person``: the person's hand (palm under the box, at the side facing the person) and
  forearm.  It follows the box pose while the person holds it; once ``released`` turns 1 it
  withdraws (minimum-jerk, ``withdraw_duration``) along ``withdraw_offset``.  Track: the group's
  position and quaternion.
- ``<prefix>/taker``, with a taker (``taker=True``): the taker's hand (palm against the box's
  +x face) and forearm at ``taker_hand_position``.  Track: the group's position.
- ``<prefix>/markers/{left,right}``: the measured marker positions (``marker_positions_measured``).
  A dropped sample (NaN) hides its sphere.  Tracks: position, quaternion, ``visible``.
- ``<prefix>/pads/{left,right}/{free,contact}``: a cover over each paddle plate, in the free
  colour or in the contact colour by the selector's ``mode``.  Tracks: the pad group's pose and
  the ``visible`` flag of its two covers (Meshcat animates ``visible`` reliably; a material colour
  cannot be keyframed through Drake's API).
- ``<prefix>/probability``: P(contact) as a vertical bar beside the scene, with a mark at the
  switching confidence.  Track: the fill's position and scale.

Poses and the bar are sent at every publish: the replay interpolates between keyframes, so a
skipped unchanged pose would smear a later motion back over the pause.  ``visible`` flags are
sent only when they change (boolean tracks are stepwise).
"""

import math
from typing import Optional

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus

from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.leaf_system import LeafSystem

FREE_COLOUR = Rgba(0.15, 0.35, 0.95, 1.0)
"""Pad colour in free mode (blue)."""
CONTACT_COLOUR = Rgba(0.95, 0.12, 0.1, 1.0)
"""Pad colour in contact mode (red: apart from the box's green grasp patches)."""
SKIN_COLOUR = Rgba(0.9, 0.7, 0.56, 1.0)
MARKER_COLOUR = Rgba(0.95, 0.1, 0.85, 1.0)
BAR_COLOUR = Rgba(0.55, 0.2, 0.85, 1.0)
"""P(contact) bar colour (violet: apart from the orange arms)."""

# A bar of zero height would be a degenerate scale; the fill keeps this much instead.
_MIN_FILL = 1e-3


class MeshcatHandoverOverlay(LeafSystem):
    """Draws the person, the measured markers, the mode and P(contact) into Meshcat, live and recorded.

    Constructor arguments:
        meshcat: the Meshcat to draw into (shapes are set here, in the constructor).
        box_body_index, paddle_body_indices: bodies of the box and of the two paddles (left,
            right), for reading ``body_poses``.
        box_size: the box's (x, y, z) extent [m] (the hand sits under its +x half).
        pad_size, pad_offset: the paddle plate's (x, y, z) extent and its centre in the paddle
            body frame [m] (each cover is 4 mm larger).
        bar_position: world position of the bar's foot [m]; ``bar_height`` its full-scale height.
        confidence: where the bar's threshold mark is drawn (delta_p), or None for no mark.
        withdraw_offset, withdraw_duration: how far [m, world] and how long [s] the hand withdraws.
        publish_period: drawing period [s] (the MeshcatVisualizer's default 1/64 s keeps the pad
            covers on the paddles in every recorded frame).
        prefix: Meshcat path of everything drawn here.
        see_through: {Meshcat path: opacity} of other objects (the visualizer's box, so that the
            markers inside it show), set at initialization, after the visualizer has drawn them.

    Input ports:
        ``body_poses`` (abstract list of RigidTransform): the plant's ``body_poses`` output.
        ``marker_positions_measured`` (6): the two measured marker positions [m]; NaN = dropped.
        ``mode`` (1): the selector's mode (0 free, 1 contact).
        ``contact_probability`` (1): P(contact) in [0, 1].
        ``released`` (1): the person's ``released`` flag (1 once the person has let go).
        ``taker_hand_position`` (3), with ``taker=True``: where the taker's hand is [m].

    State: [time the withdrawal began (NaN: still holding), the box pose then (x y z qw qx qy qz)],
    updated at ``publish_period``; no outputs.
    """

    def __init__(self, meshcat, box_body_index, paddle_body_indices, box_size=(0.265, 0.365, 0.25),
                 pad_size=(0.15, 0.15, 0.02), pad_offset=(0.0, 0.0, 0.01), bar_position=(0.55, -0.85, 0.25),
                 bar_height: float = 0.5, confidence=0.99, withdraw_offset=(0.35, 0.0, -0.2),
                 withdraw_duration: float = 1.0, publish_period: float = 1.0 / 64, prefix: str = "/handover",
                 see_through: Optional[dict] = None, taker: bool = False):
        super().__init__()
        if not publish_period > 0:
            raise ValueError(f"MeshcatHandoverOverlay: publish_period must be > 0, got {publish_period!r}")
        if not withdraw_duration > 0:
            raise ValueError(f"MeshcatHandoverOverlay: withdraw_duration must be > 0, got {withdraw_duration!r}")
        self._meshcat = meshcat
        self._box = box_body_index
        self._paddles = tuple(paddle_body_indices)
        self._prefix = prefix.rstrip("/")
        self._box_size = np.asarray(box_size, dtype=float)
        self._bar_position = np.asarray(bar_position, dtype=float)
        self._bar_height = float(bar_height)
        self._withdraw_offset = np.asarray(withdraw_offset, dtype=float)
        self._withdraw_duration = float(withdraw_duration)
        self._X_PadCover = RigidTransform(np.asarray(pad_offset, dtype=float))
        self._see_through = dict(see_through or {})

        self._body_poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._markers = self.DeclareVectorInputPort("marker_positions_measured", 6)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._probability = self.DeclareVectorInputPort("contact_probability", 1)
        self._released = self.DeclareVectorInputPort("released", 1)
        self._taker = self.DeclareVectorInputPort("taker_hand_position", 3) if taker else None
        self._withdrawal = self.DeclareDiscreteState(np.full(8, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(publish_period, 0.0, self._watch_release)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclareInitializationPublishEvent(self._draw_first)
        # Last visible flag sent per path: send only changes.
        self._sent = {}
        self._make_shapes(np.asarray(pad_size, dtype=float), confidence)

    # --- geometry ------------------------------------------------------------------------

    def _path(self, *parts) -> str:
        return "/".join((self._prefix,) + parts)

    def _make_shapes(self, pad_size, confidence):
        m = self._meshcat
        m.Delete(self._prefix)
        # The hand in the box frame B: palm under the box's +x half, fingers towards -x; the
        # forearm leaves the wrist towards the person (+x) and slightly down.
        half = self._box_size / 2
        palm = (0.17, 0.09, 0.025)
        m.SetObject(self._path("person", "palm"), Box(*palm), SKIN_COLOUR)
        m.SetTransform(self._path("person", "palm"),
                       RigidTransform([half[0] - palm[0] / 2 + 0.02, 0.0, -half[2] - palm[2] / 2 - 0.002]))
        m.SetObject(self._path("person", "thumb"), Box(0.07, 0.025, 0.06), SKIN_COLOUR)
        m.SetTransform(self._path("person", "thumb"),
                       RigidTransform([half[0] - 0.03, palm[1] / 2 + 0.012, -half[2] + 0.02]))
        forearm_length, tilt = 0.3, math.radians(20.0)
        direction = np.array([math.cos(tilt), 0.0, -math.sin(tilt)])
        wrist = np.array([half[0] + 0.03, 0.0, -half[2] - palm[2] / 2 - 0.01])
        # A Cylinder's axis is its z axis: rotate z onto the forearm's direction.
        R = RotationMatrix.MakeFromOneVector(direction, 2)
        m.SetObject(self._path("person", "forearm"), Cylinder(0.035, forearm_length), SKIN_COLOUR)
        m.SetTransform(self._path("person", "forearm"), RigidTransform(R, wrist + direction * forearm_length / 2))

        if self._taker is not None:
            # The taker's hand at its grip point: the palm flat against the box's +x face, the
            # forearm towards the taker (+x) and down.
            m.SetObject(self._path("taker", "palm"), Box(0.025, 0.09, 0.17), SKIN_COLOUR)
            m.SetTransform(self._path("taker", "palm"), RigidTransform([0.0125, 0.0, 0.0]))
            direction = np.array([math.cos(tilt), 0.0, -math.sin(tilt)])
            m.SetObject(self._path("taker", "forearm"), Cylinder(0.035, forearm_length), SKIN_COLOUR)
            m.SetTransform(self._path("taker", "forearm"), RigidTransform(
                RotationMatrix.MakeFromOneVector(direction, 2), [0.025, 0.0, 0.0] + direction * forearm_length / 2))

        for side in ("left", "right"):
            m.SetObject(self._path("markers", side), Sphere(0.016), MARKER_COLOUR)
            cover = Box(*(pad_size + 0.004))
            m.SetObject(self._path("pads", side, "free"), cover, FREE_COLOUR)
            m.SetObject(self._path("pads", side, "contact"), cover, CONTACT_COLOUR)
            m.SetProperty(self._path("pads", side, "contact"), "visible", False)

        # The bar: a translucent full-scale case, the fill (unit height, scaled in z from its
        # foot: the fill's <object> sits 0.5 above its group's origin) and the threshold mark.
        width = 0.06
        X_WBar = RigidTransform(self._bar_position)
        m.SetObject(self._path("probability", "case"), Box(width + 0.01, width + 0.01, self._bar_height),
                    Rgba(0.2, 0.2, 0.2, 0.25))
        m.SetTransform(self._path("probability", "case"),
                       X_WBar @ RigidTransform([0.0, 0.0, self._bar_height / 2]))
        m.SetObject(self._path("probability", "fill", "unit"), Box(width, width, 1.0), BAR_COLOUR)
        m.SetTransform(self._path("probability", "fill", "unit"), RigidTransform([0.0, 0.0, 0.5]))
        m.SetTransform(self._path("probability", "fill"), X_WBar)
        if confidence is not None:
            m.SetObject(self._path("probability", "threshold"), Box(width + 0.03, width + 0.03, 0.006),
                        Rgba(0.1, 0.1, 0.1, 1.0))
            m.SetTransform(self._path("probability", "threshold"),
                           X_WBar @ RigidTransform([0.0, 0.0, float(confidence) * self._bar_height]))

    # --- events --------------------------------------------------------------------------

    def _watch_release(self, context, discrete_state):
        state = discrete_state.get_mutable_value(self._withdrawal)
        if state[0] == state[0] or self._released.Eval(context)[0] < 0.5:
            return
        X_WB = self._body_poses.Eval(context)[int(self._box)]
        q = X_WB.rotation().ToQuaternion()
        state[0] = context.get_time()
        state[1:4] = X_WB.translation()
        state[4:] = [q.w(), q.x(), q.y(), q.z()]

    def _hand_pose(self, context, X_WB) -> RigidTransform:
        """The person group's pose: on the box while holding, then withdrawing from where it let go."""
        state = context.get_discrete_state(self._withdrawal).get_value()
        if state[0] != state[0]:
            return X_WB
        s, _, _ = minimum_jerk((context.get_time() - state[0]) / self._withdraw_duration)
        X_WRelease = RigidTransform(Quaternion(state[4:] / np.linalg.norm(state[4:])), state[1:4])
        return RigidTransform(s * self._withdraw_offset) @ X_WRelease

    def _send_visible(self, path, visible: bool, t):
        if self._sent.get(path) is visible:
            return
        self._sent[path] = visible
        self._meshcat.SetProperty(path, "visible", visible, t)

    def _draw_first(self, context):
        # A new simulation (or a new recording): send every flag again.
        self._sent.clear()
        # The visualizer (added to the diagram before this system) has just (re)drawn its
        # geometry with full opacity; "modulated_opacity" scales the material's own alpha.
        for path, opacity in self._see_through.items():
            self._meshcat.SetProperty(path, "modulated_opacity", float(opacity))
        return self._draw(context)

    def _draw(self, context):
        t = context.get_time()
        m = self._meshcat
        poses = self._body_poses.Eval(context)
        X_WB = poses[int(self._box)]
        m.SetTransform(self._path("person"), self._hand_pose(context, X_WB), t)
        if self._taker is not None:
            m.SetTransform(self._path("taker"), RigidTransform(self._taker.Eval(context)), t)

        markers = self._markers.Eval(context)
        for i, side in enumerate(("left", "right")):
            p = markers[3 * i:3 * i + 3]
            seen = bool(np.all(np.isfinite(p)))
            if seen:
                m.SetTransform(self._path("markers", side), RigidTransform(p), t)
            self._send_visible(self._path("markers", side), seen, t)

        contact = bool(self._mode.Eval(context)[0] >= 0.5)
        for body, side in zip(self._paddles, ("left", "right")):
            m.SetTransform(self._path("pads", side), poses[int(body)] @ self._X_PadCover, t)
            self._send_visible(self._path("pads", side, "free"), not contact, t)
            self._send_visible(self._path("pads", side, "contact"), contact, t)

        p = float(self._probability.Eval(context)[0])
        p = min(max(p, 0.0), 1.0) if p == p else 0.0
        m.SetProperty(self._path("probability", "fill"), "scale", [1.0, 1.0, max(p, _MIN_FILL) * self._bar_height], t)
        return EventStatus.Succeeded()
