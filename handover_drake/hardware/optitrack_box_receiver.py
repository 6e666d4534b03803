"""OptitrackBoxReceiver: the box pose and its markers from OptiTrack frames, NaN while lost."""

import math

import numpy as np
from pydrake.common.value import AbstractValue

from handover_drake.hardware.lcm_messages import optitrack
from handover_drake.leaf_system import LeafSystem

_NAN7 = [math.nan] * 7


class OptitrackBoxReceiver(LeafSystem):
    """Reads the box's rigid body out of the latest ``optitrack_frame_t``, once per sample.

    Every ``1 / rate`` s it looks at the subscriber's latest frame.  A sample is valid when the
    frame is new (its ``utime`` changed), holds the rigid body ``rigid_body_id`` with at least
    two markers, has the tracking-valid flag (bit 0 of ``params``) set and only finite numbers;
    the outputs then hold that sample until the next tick.  Otherwise the tick is a missing
    sample: NaN outputs, which the estimator and ``HoldLastValid`` already treat as lost (a
    subscriber keeps only the latest message, so a frame that was not replaced is old news).
    OptiTrack's quaternion is (x, y, z, w); ours is (w, x, y, z).

    Input ports:
        ``optitrack_frame`` (abstract ``optitrack_frame_t``): an ``LcmSubscriberSystem``'s output.
    Output ports:
        ``box_pose_measured`` (7): [qw, qx, qy, qz, x, y, z] (NaN when missing).
        ``marker_positions_measured`` (6): the body's first two markers, world [m] (NaN when missing).
        ``mocap_ok`` (1): 1 while the last valid sample is at most ``timeout`` old.
    """

    def __init__(self, rigid_body_id: int, rate: float, timeout: float):
        super().__init__()
        if not (rate > 0 and timeout > 0):
            raise ValueError(f"OptitrackBoxReceiver: rate and timeout must be > 0, got {rate!r}, {timeout!r}")
        self._id = int(rigid_body_id)
        self._timeout = float(timeout)
        self._frame = self.DeclareAbstractInputPort("optitrack_frame", AbstractValue.Make(optitrack().optitrack_frame_t()))
        # [pose (7), markers (6), last utime seen, context time of the last valid sample]
        self._state = self.DeclareDiscreteState(np.concatenate([np.full(13, np.nan), [-1.0, -math.inf]]))
        # Only mocap_ok depends on the time: the samples' readers are not recomputed for a new time.
        state = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("box_pose_measured", 7, lambda c, o: o.SetFromVector(self._s(c)[:7]), state)
        self.DeclareVectorOutputPort("marker_positions_measured", 6, lambda c, o: o.SetFromVector(self._s(c)[7:13]), state)
        self.DeclareVectorOutputPort(
            "mocap_ok", 1, lambda c, o: o.SetAtIndex(0, float(c.get_time() - self._s(c)[14] <= self._timeout)),
            state | {self.time_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / rate, 0.0, self._update)

    def _s(self, context):
        return context.get_discrete_state(self._state).get_value()

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        frame = self._frame.Eval(context)
        sample = None
        if frame.utime != s[13]:
            s[13] = frame.utime
            sample = self._body_sample(frame)
        if sample is None:
            s[:13] = math.nan
            return
        s[:13] = sample
        s[14] = context.get_time()

    def _body_sample(self, frame):
        """[pose (7), markers (6)] of the box's rigid body in ``frame``, or None."""
        for body in frame.rigid_bodies:
            if body.id != self._id:
                continue
            if not (body.params & 1) or body.num_markers < 2:
                return None
            qx, qy, qz, qw = body.quat
            values = [qw, qx, qy, qz, *body.xyz, *body.marker_xyz[0], *body.marker_xyz[1]]
            if not all(math.isfinite(v) for v in values):
                return None
            return values
        return None
