"""TransitionSelector: the common shape of every rule that picks free (u2) or contact (u1)."""

from __future__ import annotations

import numpy as np

from handover_drake.leaf_system import LeafSystem

FREE = 0
"""Mode value: free-space controller u2 active."""
CONTACT = 1
"""Mode value: contact controller u1 active."""


class TransitionSelector(LeafSystem):
    """Base class of the selectors: a held ``mode`` output updated every ``period`` seconds.

    Output ports:
        ``mode`` (1): 0 = free (u2), 1 = contact (u1).

    A subclass declares its input ports (named after the estimator outputs it reads, e.g.
    ``distance_measured`` or ``contact_probability``, so a builder can wire any selector by
    name) and implements :meth:`next_mode`.  The mode is discrete state, so it can carry memory
    (latching, hysteresis, counters live in extra state declared by the subclass).
    """

    def __init__(self, period: float, initial_mode: int = FREE):
        super().__init__()
        if not period > 0:
            raise ValueError(f"{type(self).__name__}: period must be > 0, got {period!r}")
        if initial_mode not in (FREE, CONTACT):
            raise ValueError(f"{type(self).__name__}: initial_mode must be 0 or 1, got {initial_mode!r}")
        self._mode = self.DeclareDiscreteState(np.array([float(initial_mode)]))
        self.DeclareStateOutputPort("mode", self._mode)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def next_mode(self, context, mode: int, discrete_state) -> int:
        """Return the new mode given the current one; may also update extra state."""
        raise NotImplementedError

    def _update(self, context, discrete_state):
        value = discrete_state.get_mutable_value(self._mode)
        value[0] = float(self.next_mode(context, int(value[0]), discrete_state))
