"""ScopeReceiver: the values of an ``lcmt_scope`` message as a vector (e.g. the controller's mode)."""

import numpy as np
from drake import lcmt_scope
from pydrake.common.value import AbstractValue

from handover_drake.leaf_system import LeafSystem


class ScopeReceiver(LeafSystem):
    """The first ``size`` values of the latest ``lcmt_scope`` (Drake's ``LcmScopeSystem`` sends
    them), ``initial`` until the first message.

    Input ports:
        ``lcmt_scope`` (abstract): an ``LcmSubscriberSystem``'s output (Python serializer).
    Output ports:
        ``value`` (size).
    """

    def __init__(self, size: int, initial=None):
        super().__init__()
        self._size = int(size)
        self._initial = np.zeros(size) if initial is None else np.asarray(initial, dtype=float)
        self._message = self.DeclareAbstractInputPort("lcmt_scope", AbstractValue.Make(lcmt_scope()))
        self.DeclareVectorOutputPort("value", size, self._calc)

    def _calc(self, context, output):
        message = self._message.Eval(context)
        if message.size >= self._size:
            output.SetFromVector(np.asarray(message.value[: self._size], dtype=float))
        else:
            output.SetFromVector(self._initial)
