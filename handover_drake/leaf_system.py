"""LeafSystem: pydrake's, without a cost of about 1 µs per Python system at every Simulator step.

At every step, and at every ``AdvancePendingEvents``, the Simulator asks the diagram for its
witness functions, and each system written in Python is asked through the binding, which first
looks for a Python override of ``DoGetWitnessFunctions``.  None of our systems has one, so the
lookup fails, and pybind11 remembers only lookups that find a C++ function: it fails again at
every step, raising and clearing an ``AttributeError`` each time.  With 22 Python systems that
is 22-30 µs per step of nothing (docs/design.md, 'Python systems at 1 kHz').  Naming a C++
function under that name (any will do: it is never called) makes the lookup find one, which
pybind11 caches as "not overridden", so Drake's own implementation (no witness functions) runs
from then on.  Every Python system of the package derives from this class; a system that does
define witness functions overrides the name as usual.
"""

from pydrake.systems.framework import LeafSystem as _DrakeLeafSystem


class LeafSystem(_DrakeLeafSystem):
    """pydrake's ``LeafSystem``, the witness-function lookup cached (see the module docstring)."""

    DoGetWitnessFunctions = _DrakeLeafSystem.get_name
