"""MessageAge: how old the latest message is, from its time stamp."""

import math

from handover_drake.leaf_system import LeafSystem



class MessageAge(LeafSystem):
    """``age = t - stamp`` [s]; NaN before the first message (Drake's receivers read a stamp of 0
    until then).

    Input ports:
        ``time`` (1): a receiver's message time stamp [s] (e.g. ``IiwaCommandReceiver``'s ``time``).
    Output ports:
        ``age`` (1) [s].
    """

    def __init__(self):
        super().__init__()
        self._stamp = self.DeclareVectorInputPort("time", 1)
        self.DeclareVectorOutputPort("age", 1, self._calc)

    def _calc(self, context, output):
        stamp = self._stamp.Eval(context)[0]
        output.SetAtIndex(0, context.get_time() - stamp if stamp > 0.0 else math.nan)
