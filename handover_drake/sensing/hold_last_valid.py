"""HoldLastValid: the last sample without NaN, so a lost mocap sample does not reach a controller."""

import math

import numpy as np

from handover_drake.leaf_system import LeafSystem


class HoldLastValid(LeafSystem):
    """Samples its input every ``period`` seconds and holds the last one that had no NaN.

    Input ports:
        ``value`` (size n): a signal that may carry NaN (a lost sample).
    Output ports:
        ``held`` (size n): the last finite sample (``initial`` until the first one).
        ``age`` (1): seconds since that sample (so a consumer can tell a stale estimate).
    """

    def __init__(self, size: int, period: float, initial):
        super().__init__()
        if not period > 0:
            raise ValueError(f"HoldLastValid: period must be > 0, got {period!r}")
        initial = np.asarray(initial, dtype=float)
        if initial.shape != (size,) or not np.all(np.isfinite(initial)):
            raise ValueError(f"HoldLastValid: initial must be {size} finite values, got {initial!r}")
        self._input = self.DeclareVectorInputPort("value", size)
        self._held = self.DeclareDiscreteState(initial)
        self._stamp = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("held", self._held)
        self.DeclareVectorOutputPort(
            "age",
            1,
            lambda c, o: o.SetAtIndex(0, c.get_time() - c.get_discrete_state(self._stamp).GetAtIndex(0)),
            prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._stamp)},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)

    def set_initial(self, context, value) -> None:
        """Set what ``held`` reports in ``context`` (this system's) until the first valid sample."""
        value = np.asarray(value, dtype=float)
        if value.shape != (self._input.size(),) or not np.all(np.isfinite(value)):
            raise ValueError(f"HoldLastValid: initial must be {self._input.size()} finite values, got {value!r}")
        context.get_mutable_discrete_state(self._held).SetFromVector(value)

    def _sample(self, context, discrete_state):
        value = self._input.Eval(context)
        if all(map(math.isfinite, value.tolist())):  # floats: cheaper than two numpy calls
            discrete_state.get_mutable_value(self._held)[:] = value
            discrete_state.get_mutable_value(self._stamp)[0] = context.get_time()
