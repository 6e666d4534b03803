"""OptitrackHandReceiver: a tracked person's hand, one OptiTrack rigid body's position, NaN while lost."""

import math

import numpy as np
from pydrake.common.value import AbstractValue

from handover_drake.hardware.lcm_messages import optitrack
from handover_drake.leaf_system import LeafSystem


class OptitrackHandReceiver(LeafSystem):
    """Reads the position of rigid body ``rigid_body_id`` (e.g. the taker's hand markers) out of
    the latest ``optitrack_frame_t``, once per ``1 / rate`` s.

    A sample is valid when the frame is new (its ``utime`` changed), holds the body with its
    tracking-valid flag (bit 0 of ``params``) set and a finite position; otherwise the tick is
    a missing sample (NaN), as :class:`~handover_drake.hardware.optitrack_box_receiver.OptitrackBoxReceiver`
    treats the box.

    Input ports:
        ``optitrack_frame`` (abstract ``optitrack_frame_t``): an ``LcmSubscriberSystem``'s output.
    Output ports:
        ``position_measured`` (3): the body's position, world [m] (NaN when missing).
    """

    def __init__(self, rigid_body_id: int, rate: float):
        super().__init__()
        if not rate > 0:
            raise ValueError(f"OptitrackHandReceiver: rate must be > 0, got {rate!r}")
        self._id = int(rigid_body_id)
        self._frame = self.DeclareAbstractInputPort("optitrack_frame", AbstractValue.Make(optitrack().optitrack_frame_t()))
        self._state = self.DeclareDiscreteState(np.array([math.nan, math.nan, math.nan, -1.0]))  # [position, last utime]
        self.DeclareVectorOutputPort(
            "position_measured", 3, lambda c, o: o.SetFromVector(c.get_discrete_state(self._state).get_value()[:3]),
            {self.discrete_state_ticket(self._state)})
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / rate, 0.0, self._update)

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        frame = self._frame.Eval(context)
        s[:3] = math.nan
        if frame.utime == s[3]:
            return  # not replaced: old news
        s[3] = frame.utime
        for body in frame.rigid_bodies:
            if body.id == self._id and body.params & 1 and all(math.isfinite(v) for v in body.xyz):
                s[:3] = body.xyz
                return
