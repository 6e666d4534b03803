"""ThresholdSelector: the paper's eq. (2), a plain threshold on the measured distance."""

from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class ThresholdSelector(TransitionSelector):
    """Contact iff the latest measured distance r <= delta (paper eq. 2).

    It leaves contact by the same rule, so noise near delta makes it chatter (the behaviour the
    paper's criterion removes).  A missing sample (NaN) keeps the current mode.

    Input ports:
        ``distance_measured`` (1): the latest r (from the estimator).
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        contact_distance: delta [m] (> 0).
        period: tick [s].
    """

    def __init__(self, contact_distance: float, period: float):
        if not contact_distance > 0:
            raise ValueError(f"ThresholdSelector: contact_distance (delta) must be > 0, got {contact_distance!r}")
        super().__init__(period)
        self._delta = float(contact_distance)
        self._distance = self.DeclareVectorInputPort("distance_measured", 1)

    def next_mode(self, context, mode, discrete_state):
        r = self._distance.Eval(context)[0]
        if r != r:
            return mode
        return CONTACT if r <= self._delta else FREE
