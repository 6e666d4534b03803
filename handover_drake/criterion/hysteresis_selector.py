"""HysteresisSelector: two thresholds on the measured distance, the classic engineering fix."""

from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class HysteresisSelector(TransitionSelector):
    """Enter contact when r <= ``enter_distance``; leave it when r > ``exit_distance``.

    With enter < exit, noise smaller than the gap cannot make it chatter.  A missing sample (NaN)
    keeps the current mode.

    Input ports:
        ``distance_measured`` (1): the latest r.
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        enter_distance: threshold to make contact [m] (> 0).
        exit_distance: threshold to break contact [m] (> enter_distance).
        period: tick [s].
    """

    def __init__(self, enter_distance: float, exit_distance: float, period: float):
        if not enter_distance > 0:
            raise ValueError(f"HysteresisSelector: enter_distance must be > 0, got {enter_distance!r}")
        if not exit_distance > enter_distance:
            raise ValueError(
                f"HysteresisSelector: exit_distance ({exit_distance!r}) must exceed enter_distance ({enter_distance!r})"
            )
        super().__init__(period)
        self._enter = float(enter_distance)
        self._exit = float(exit_distance)
        self._distance = self.DeclareVectorInputPort("distance_measured", 1)

    def next_mode(self, context, mode, discrete_state):
        r = self._distance.Eval(context)[0]
        if r != r:
            return mode
        if mode == FREE and r <= self._enter:
            return CONTACT
        if mode == CONTACT and r > self._exit:
            return FREE
        return mode
