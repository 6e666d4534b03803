"""DebounceSelector: the threshold rule, believed only after k consecutive agreeing samples."""

import numpy as np

from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class DebounceSelector(TransitionSelector):
    """Make contact after ``samples`` (k) consecutive valid samples with r <= delta; break it after
    k consecutive valid samples with r > delta.

    Two counters (consecutive samples inside and outside delta) live in the discrete state; a
    sample inside resets the outside counter and vice versa.  A missing sample (NaN) neither
    counts nor interrupts a run, and holds the mode.  k = 1 is the threshold rule.  Batch twin:
    :func:`handover_drake.criterion.batch.debounce_modes`.

    Input ports:
        ``distance_measured`` (1): the latest r.
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        contact_distance: delta [m] (> 0).
        samples: k >= 1 (default 5: about 20 ms at 240 Hz).
        period: tick [s].
    """

    def __init__(self, contact_distance: float, period: float, samples: int = 5):
        if not contact_distance > 0:
            raise ValueError(f"DebounceSelector: contact_distance (delta) must be > 0, got {contact_distance!r}")
        if int(samples) != samples or samples < 1:
            raise ValueError(f"DebounceSelector: samples (k) must be an integer >= 1, got {samples!r}")
        super().__init__(period)
        self._delta = float(contact_distance)
        self._k = int(samples)
        self._counts = self.DeclareDiscreteState(np.zeros(2))  # [inside, outside]
        self._distance = self.DeclareVectorInputPort("distance_measured", 1)

    def next_mode(self, context, mode, discrete_state):
        r = self._distance.Eval(context)[0]
        if r != r:
            return mode
        counts = discrete_state.get_mutable_value(self._counts)
        if r <= self._delta:
            counts[0] = min(counts[0] + 1.0, self._k)
            counts[1] = 0.0
        else:
            counts[0] = 0.0
            counts[1] = min(counts[1] + 1.0, self._k)
        if mode == FREE and counts[0] >= self._k:
            return CONTACT
        if mode == CONTACT and counts[1] >= self._k:
            return FREE
        return mode
