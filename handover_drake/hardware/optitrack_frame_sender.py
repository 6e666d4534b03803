"""OptitrackFrameSender: the box as an OptiTrack rigid body, in an ``optitrack_frame_t`` message."""

import math

import numpy as np
from pydrake.common.value import AbstractValue

from handover_drake.hardware.lcm_messages import optitrack
from handover_drake.leaf_system import LeafSystem


class OptitrackFrameSender(LeafSystem):
    """Packs the measured box pose and its two markers as one OptiTrack frame (and, with
    ``hand_rigid_body_id``, the taker's hand as a second rigid body).

    The frame holds one rigid body (``rigid_body_id``) with ``xyz`` the box centre, ``quat`` its
    orientation in OptiTrack's (x, y, z, w) order, and the two grasp markers as its
    ``marker_xyz`` (left, right).  A dropped sample (NaN, as :class:`MocapSensor` reports it)
    is sent with the tracking-valid flag (bit 0 of ``params``) cleared and zeros, as a real
    system that lost the body.  ``utime`` is the Context time in microseconds.  The hand is a
    body of one marker at its measured position, identity orientation, sent the same way.

    Input ports:
        ``box_pose_measured`` (7): [qw, qx, qy, qz, x, y, z] (NaN when lost).
        ``marker_positions_measured`` (6): left then right marker, world [m] (NaN when lost).
        ``hand_position_measured`` (3), with ``hand_rigid_body_id`` only: world [m] (NaN when lost).
    Output ports:
        ``optitrack_frame`` (abstract ``optitrack_frame_t``): for an ``LcmPublisherSystem``
        (Python serializer).
    """

    def __init__(self, rigid_body_id: int, rate: float, hand_rigid_body_id: int | None = None):
        super().__init__()
        self._id = int(rigid_body_id)
        self._hand_id = None if hand_rigid_body_id is None else int(hand_rigid_body_id)
        if self._hand_id == self._id:
            raise ValueError(f"OptitrackFrameSender: the hand's rigid-body id must differ from the box's ({self._id})")
        self._rate = float(rate)
        self._messages = optitrack()
        self._pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._markers = self.DeclareVectorInputPort("marker_positions_measured", 6)
        self._hand = None if self._hand_id is None else self.DeclareVectorInputPort("hand_position_measured", 3)
        self.DeclareAbstractOutputPort(
            "optitrack_frame", lambda: AbstractValue.Make(self._messages.optitrack_frame_t()), self._calc)

    def _calc(self, context, output):
        m = self._messages
        t = context.get_time()
        pose = self._pose.Eval(context)
        markers = self._markers.Eval(context)
        tracked = bool(np.all(np.isfinite(pose)) and np.all(np.isfinite(markers)))
        body = m.optitrack_rigid_body_t()
        body.id = self._id
        body.num_markers = 2
        body.marker_ids = [1, 2]
        body.marker_sizes = [0.01, 0.01]
        if tracked:
            qw, qx, qy, qz, x, y, z = pose.tolist()
            body.xyz, body.quat = [x, y, z], [qx, qy, qz, qw]
            body.marker_xyz = [markers[:3].tolist(), markers[3:].tolist()]
        else:
            body.xyz, body.quat = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
            body.marker_xyz = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        body.params = 1 if tracked else 0
        frame = m.optitrack_frame_t()
        frame.utime = int(round(t * 1e6))
        frame.frame = int(math.floor(t * self._rate + 1e-6))
        frame.rigid_bodies = [body]
        if self._hand is not None:
            frame.rigid_bodies.append(self._hand_body(self._hand.Eval(context)))
        frame.num_rigid_bodies = len(frame.rigid_bodies)
        output.set_value(frame)

    def _hand_body(self, position):
        body = self._messages.optitrack_rigid_body_t()
        body.id = self._hand_id
        body.num_markers = 1
        body.marker_ids = [1]
        body.marker_sizes = [0.01]
        tracked = bool(np.all(np.isfinite(position)))
        body.xyz = position.tolist() if tracked else [0.0, 0.0, 0.0]
        body.quat = [0.0, 0.0, 0.0, 1.0]
        body.marker_xyz = [list(body.xyz)]
        body.params = 1 if tracked else 0
        return body
