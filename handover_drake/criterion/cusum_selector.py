"""CusumSelector: Page's cumulative-sum change detector on the measured distance."""

import numpy as np

from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class CusumSelector(TransitionSelector):
    """Page's CUSUM on r, with one statistic g per mode (a two-sided change detector).

    In free mode g <- max(0, g + (delta - r) - drift) gathers evidence that r sits below delta;
    when g > ``threshold`` (h) the mode turns to contact and g restarts at 0.  In contact mode
    g <- max(0, g + (r - delta) - drift), and g > h breaks contact.  A missing sample (NaN)
    leaves g and the mode unchanged.  Batch twin: :func:`handover_drake.criterion.batch.cusum_modes`.

    Both parameters are distances.  With sigma the noise of r (per-axis sigma~ when far away),
    the usual design is drift = half the shift to be detected and h of 4-5 sigma; the scenario
    entry (:class:`handover_drake.criterion.config.CusumSelector`) defaults to drift = 0.5 sigma and
    h = 5 sigma.  A point sitting exactly at delta then needs about h / (|delta - r| - drift)
    samples to trip the alarm: the deeper inside, the faster.

    Input ports:
        ``distance_measured`` (1): the latest r.
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        contact_distance: delta [m] (> 0).
        period: tick [s].
        drift: nu [m] (>= 0), subtracted from each increment.
        threshold: h [m] (> 0), the alarm level.
    """

    def __init__(self, contact_distance: float, period: float, drift: float, threshold: float):
        if not contact_distance > 0:
            raise ValueError(f"CusumSelector: contact_distance (delta) must be > 0, got {contact_distance!r}")
        if not drift >= 0:
            raise ValueError(f"CusumSelector: drift must be >= 0, got {drift!r}")
        if not threshold > 0:
            raise ValueError(f"CusumSelector: threshold (h) must be > 0, got {threshold!r}")
        super().__init__(period)
        self._delta = float(contact_distance)
        self._drift = float(drift)
        self._h = float(threshold)
        self._g = self.DeclareDiscreteState(np.zeros(1))
        self._distance = self.DeclareVectorInputPort("distance_measured", 1)

    def next_mode(self, context, mode, discrete_state):
        r = self._distance.Eval(context)[0]
        if r != r:
            return mode
        g = discrete_state.get_mutable_value(self._g)
        step = (self._delta - r) if mode == FREE else (r - self._delta)
        g[0] = max(0.0, g[0] + step - self._drift)
        if g[0] > self._h:
            g[0] = 0.0
            return CONTACT if mode == FREE else FREE
        return mode
