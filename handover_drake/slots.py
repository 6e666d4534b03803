"""Named component slots: swapping one system of a diagram for another with matching ports.

A builder gives each replaceable component a slot name ("estimator", "selector", ...).  A
caller may pass ``replace={"selector": my_system}``; the builder then checks with these helpers
that the replacement has the ports the slot is wired through, and fails with a message that
names the slot, the port and what was expected, instead of Drake's generic connection error.
"""

from __future__ import annotations

from typing import Mapping

from pydrake.systems.framework import PortDataType, System


def ports(system: System, kind: str) -> dict:
    """A system's ``"input"`` or ``"output"`` ports by name."""
    count = system.num_input_ports() if kind == "input" else system.num_output_ports()
    get = system.get_input_port if kind == "input" else system.get_output_port
    return {get(i).get_name(): get(i) for i in range(count)}


def _describe(port) -> str:
    if port.get_data_type() == PortDataType.kAbstractValued:
        return "abstract"
    return f"size {port.size()}"


def require_ports(slot: str, system: System, inputs: Mapping[str, int] = {}, outputs: Mapping[str, int] = {}) -> None:
    """Raise ValueError unless ``system`` has every named vector port with the given size."""
    problems = []
    for kind, wanted in (("input", inputs), ("output", outputs)):
        have = ports(system, kind)
        for name, size in wanted.items():
            port = have.get(name)
            if port is None:
                problems.append(f"no {kind} port '{name}' (size {size}); it has {sorted(have) or 'none'}")
            elif port.get_data_type() != PortDataType.kVectorValued or port.size() != size:
                problems.append(f"{kind} port '{name}' is {_describe(port)}, expected size {size}")
    if problems:
        raise ValueError(
            f"slot '{slot}': system '{system.get_name()}' ({type(system).__name__}) does not fit: "
            + "; ".join(problems)
        )


def connect_inputs_by_name(builder, slot: str, system: System, sources: Mapping[str, object]) -> None:
    """Connect every input port of ``system`` to the output port in ``sources`` of the same name.

    ``sources`` maps a name to an ``OutputPort``.  An input with no source of its name, or one of
    another size, is a ValueError naming the slot and the available sources.
    """
    for name, port in ports(system, "input").items():
        source = sources.get(name)
        if source is None:
            raise ValueError(
                f"slot '{slot}': input port '{name}' of '{system.get_name()}' ({type(system).__name__}) "
                f"has no source; available: {sorted(sources)}"
            )
        if source.size() != port.size():
            raise ValueError(
                f"slot '{slot}': input port '{name}' has size {port.size()} but its source has size {source.size()}"
            )
        builder.Connect(source, port)


def pick(slot: str, replace: Mapping[str, System] | None, make_default):
    """The replacement for ``slot`` if one was given, else ``make_default()``."""
    if replace and slot in replace:
        return replace[slot]
    return make_default()


def check_slot_names(replace: Mapping[str, System] | None, slots) -> None:
    """Raise ValueError if ``replace`` names a slot the builder does not have."""
    unknown = sorted(set(replace or {}) - set(slots))
    if unknown:
        raise ValueError(f"unknown slot(s) {unknown}; this diagram has slots {sorted(slots)}")
