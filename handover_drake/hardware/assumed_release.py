"""AssumedRelease: when the person has let go, by the hand-over protocol, for a controller without
a sensor on the person."""

import numpy as np

from handover_drake.handover.human_carrier import advance_release_timers
from handover_drake.leaf_system import LeafSystem


class AssumedRelease(LeafSystem):
    """``carrier_released`` from the controller's own mode, by the person's protocol.

    The protocol (the simulated person, :class:`~handover_drake.handover.human_carrier.HumanCarrier`,
    follows it): once the robots have held the box in contact mode for ``release_delay`` s without
    interruption, the person lets go over ``release_duration`` s.  On the robot side nothing
    measures the person's hand, so the controller assumes the protocol: ``carrier_released``
    turns 1 at the time the person is done letting go, and stays 1.  The task supervisor then
    waits its load delay before the carry.

    Input ports:
        ``mode`` (1): the selector's mode (0 free, 1 contact).
    Output ports:
        ``carrier_released`` (1): 1 once the person has let go.
    """

    def __init__(self, release_delay: float, release_duration: float, period: float = 1e-3):
        super().__init__()
        if not (release_delay >= 0 and release_duration > 0 and period > 0):
            raise ValueError("AssumedRelease: release_delay >= 0, release_duration > 0 and period > 0 needed")
        self._delay, self._duration = float(release_delay), float(release_duration)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        # [time contact mode began (NaN), time the release began (NaN)]: as HumanCarrier's timers.
        self._timers = self.DeclareDiscreteState(np.array([np.nan, np.nan]))
        self.DeclareVectorOutputPort("carrier_released", 1, self._calc,
                                     {self.time_ticket(), self.discrete_state_ticket(self._timers)})
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        advance_release_timers(discrete_state.get_mutable_value(self._timers), context.get_time(),
                               lambda: self._mode.Eval(context)[0] >= 0.5, self._delay)

    def _calc(self, context, output):
        start = context.get_discrete_state(self._timers).GetAtIndex(1)
        output.SetAtIndex(0, 1.0 if start == start and context.get_time() >= start + self._duration else 0.0)
