"""DwellSelector: the threshold rule with a minimum dwell time in each mode."""

import numpy as np

from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class DwellSelector(TransitionSelector):
    """Threshold rule (contact iff r <= delta), but a mode once entered is held >= ``min_dwell``.

    The dwell is m = round(min_dwell / period) ticks (at least 1; m = 1 is the threshold rule).
    State: h, ticks since the last switch, clamped at m and starting at m (the first switch is
    free).  Each tick: h <- min(h + 1, m); if the threshold rule wants the other mode and h >= m,
    switch and set h = 0; so after a switch at tick j the next one can come at tick j + m.  A
    missing sample (NaN) wants no change; h still advances (the dwell is time).  Batch twin:
    :func:`handover_drake.criterion.batch.dwell_modes`.

    Input ports:
        ``distance_measured`` (1): the latest r.
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        contact_distance: delta [m] (> 0).
        period: tick [s].
        min_dwell: minimum time in a mode [s] (>= 0; default 0.05).
    """

    def __init__(self, contact_distance: float, period: float, min_dwell: float = 0.05):
        if not contact_distance > 0:
            raise ValueError(f"DwellSelector: contact_distance (delta) must be > 0, got {contact_distance!r}")
        if not min_dwell >= 0:
            raise ValueError(f"DwellSelector: min_dwell must be >= 0, got {min_dwell!r}")
        super().__init__(period)
        self._delta = float(contact_distance)
        self._m = max(1, int(round(min_dwell / period)))
        self._held = self.DeclareDiscreteState(np.array([float(self._m)]))
        self._distance = self.DeclareVectorInputPort("distance_measured", 1)

    @property
    def dwell_ticks(self) -> int:
        """m, the minimum dwell in ticks."""
        return self._m

    def next_mode(self, context, mode, discrete_state):
        held = discrete_state.get_mutable_value(self._held)
        held[0] = min(held[0] + 1.0, self._m)
        r = self._distance.Eval(context)[0]
        if r != r or held[0] < self._m:
            return mode
        want = CONTACT if r <= self._delta else FREE
        if want != mode:
            held[0] = 0.0
        return want
