"""StatusFaults: the station's arm status with injected faults, for testing the controller's guard."""

import math

import numpy as np

from handover_drake.leaf_system import LeafSystem


class StatusFaults(LeafSystem):
    """Pass an arm's state through to its ``IiwaStatusSender``, with faults in given time windows.

    - During a *blackout* window the time stamp freezes at its value when the window began, so
      the status messages still go out but none is new: to the controller, as if none arrived.
    - During a *NaN* window the position and velocity are NaN (a corrupt status).

    Input ports:
        ``position`` (7), ``velocity`` (7): the arm's true state.
    Output ports:
        ``position`` (7), ``velocity`` (7): as given, NaN in a NaN window.
        ``time_measured`` (1): the Context time, frozen in a blackout [s].
    """

    def __init__(self, blackouts=(), nan_windows=()):
        super().__init__()
        self._blackouts = [(float(a), float(b)) for a, b in blackouts]
        self._nan_windows = [(float(a), float(b)) for a, b in nan_windows]
        self._q = self.DeclareVectorInputPort("position", 7)
        self._v = self.DeclareVectorInputPort("velocity", 7)
        self.DeclareVectorOutputPort("position", 7, lambda c, o: o.SetFromVector(self._maybe_nan(c, self._q)))
        self.DeclareVectorOutputPort("velocity", 7, lambda c, o: o.SetFromVector(self._maybe_nan(c, self._v)))
        self.DeclareVectorOutputPort("time_measured", 1, self._calc_stamp, {self.time_ticket()})

    @staticmethod
    def _inside(t, windows):
        return next((a for a, b in windows if a <= t < b), None)

    def _maybe_nan(self, context, port):
        if self._inside(context.get_time(), self._nan_windows) is not None:
            return np.full(7, math.nan)
        return port.Eval(context)

    def _calc_stamp(self, context, output):
        t = context.get_time()
        frozen = self._inside(t, self._blackouts)
        output.SetAtIndex(0, t if frozen is None else frozen)
