"""OptitrackFrameSender: the box as an OptiTrack rigid body, in an ``optitrack_frame_t`` message."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from handover_drake.hardware.lcm_messages import optitrack


class OptitrackFrameSender(LeafSystem):
    """Packs the measured box pose and its two markers as one OptiTrack frame.

    The frame holds one rigid body (``rigid_body_id``) with ``xyz`` the box centre, ``quat`` its
    orientation in OptiTrack's (x, y, z, w) order, and the two grasp markers as its
    ``marker_xyz`` (left, right).  A dropped sample (NaN, as :class:`MocapSensor` reports it)
    is sent with the tracking-valid flag (bit 0 of ``params``) cleared and zeros, as a real
    system that lost the body.  ``utime`` is the Context time in microseconds.

    Input ports:
        ``box_pose_measured`` (7): [qw, qx, qy, qz, x, y, z] (NaN when lost).
        ``marker_positions_measured`` (6): left then right marker, world [m] (NaN when lost).
    Output ports:
        ``optitrack_frame`` (abstract ``optitrack_frame_t``): for an ``LcmPublisherSystem``
        (Python serializer).
    """

    def __init__(self, rigid_body_id: int, rate: float):
        super().__init__()
        self._id = int(rigid_body_id)
        self._rate = float(rate)
        self._messages = optitrack()
        self._pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._markers = self.DeclareVectorInputPort("marker_positions_measured", 6)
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
        frame.num_rigid_bodies = 1
        frame.rigid_bodies = [body]
        output.set_value(frame)
