"""ModeSwitch: forwards the contact or the free controller's command according to ``mode``."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPortIndex
from pydrake.systems.primitives import PortSwitch

from handover_drake.leaf_system import LeafSystem


class ModeSwitch(Diagram):
    """u = u_contact if mode >= 0.5 else u_free.

    Only the selected input is evaluated, so the inactive controller costs nothing.  Inside,
    Drake's C++ ``PortSwitch`` forwards the command at every plant step, and a small
    :class:`ModeToPortIndex` turns the numeric ``mode`` into the port index ``PortSwitch``
    selects by; it runs only when the mode's value may have changed (at the selector's rate), so
    no Python runs in the 1 kHz command path.  A numeric ``mode`` keeps every selector a plain
    vector system that can be logged and plotted.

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
        builder = DiagramBuilder()
        switch = builder.AddNamedSystem("port_switch", PortSwitch(size))
        contact = switch.DeclareInputPort(when_one)
        free = switch.DeclareInputPort(when_zero)
        selector = builder.AddNamedSystem("mode_to_port_index", ModeToPortIndex(contact.get_index(), free.get_index()))
        builder.Connect(selector.get_output_port(), switch.get_port_selector_input_port())
        builder.ExportInput(contact, when_one)
        builder.ExportInput(free, when_zero)
        builder.ExportInput(selector.get_input_port(), "mode")
        builder.ExportOutput(switch.get_output_port(), "u")
        builder.BuildInto(self)


class ModeToPortIndex(LeafSystem):
    """The ``PortSwitch`` index of the active command: ``when_one`` if mode >= 0.5, else
    ``when_zero``.

    Input ports:
        ``mode`` (1): 0 free, 1 contact.
    Output ports:
        ``port_index`` (abstract ``InputPortIndex``): computed only when ``mode`` may have
            changed (its only prerequisite, not the time), so between two mode samples Drake
            serves it from the cache.
    """

    def __init__(self, when_one: InputPortIndex, when_zero: InputPortIndex):
        super().__init__()
        self._indices = (InputPortIndex(int(when_zero)), InputPortIndex(int(when_one)))
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self.DeclareAbstractOutputPort(
            "port_index", lambda: AbstractValue.Make(InputPortIndex(0)), self._calc,
            prerequisites_of_calc={self._mode.ticket()})

    def _calc(self, context, output) -> None:
        output.set_value(self._indices[1 if self._mode.Eval(context)[0] >= 0.5 else 0])
