"""ModeSwitch: forwards the contact or the free controller's command according to ``mode``."""

from pydrake.systems.framework import LeafSystem


class ModeSwitch(LeafSystem):
    """u = u_contact if mode >= 0.5 else u_free.

    Only the selected input is evaluated, so the inactive controller costs nothing.  (Drake's
    ``PortSwitch`` needs an abstract port index; a numeric ``mode`` keeps every selector a plain
    vector system that can be logged and plotted.)

    Input ports (default names; ``input_names`` renames the two commands):
        ``u_contact`` (size n): u1, the contact controller's command (mode 1).
        ``u_free`` (size n): u2, the free-space controller's command (mode 0).
        ``mode`` (1): 0 free, 1 contact.
    Output ports:
        ``u`` (size n): the active command.
    """

    def __init__(self, size: int, input_names: tuple[str, str] = ("u_contact", "u_free")):
        super().__init__()
        if size < 1:
            raise ValueError(f"ModeSwitch: size must be >= 1, got {size!r}")
        when_one, when_zero = input_names
        self._contact = self.DeclareVectorInputPort(when_one, size)
        self._free = self.DeclareVectorInputPort(when_zero, size)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self.DeclareVectorOutputPort("u", size, self._calc)

    def _calc(self, context, output):
        # BasicVector to BasicVector: no numpy copy of the mode or of the command on the way
        # (this runs every tick, twice in the hand-over).
        port = self._contact if self._mode.EvalBasicVector(context).GetAtIndex(0) >= 0.5 else self._free
        output.SetFrom(port.EvalBasicVector(context))
