"""The package's LeafSystem base: Drake's, without a failed override lookup at every step."""

import collections
import importlib
import pkgutil

import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.framework import LeafSystem as DrakeLeafSystem

import handover_drake
from handover_drake.leaf_system import LeafSystem


def _counting(base):
    """A 1 kHz system on ``base`` that counts the attribute lookups that fail on it."""
    class Counting(base):
        def __init__(self):
            super().__init__()
            self.missing = collections.Counter()
            self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._update)

        def _update(self, context, state):
            state.get_mutable_vector().SetAtIndex(0, context.get_time())

        def __getattr__(self, name):  # only called when the normal lookup fails
            self.__dict__.setdefault("missing", collections.Counter())[name] += 1
            raise AttributeError(name)

    return Counting()


@pytest.mark.parametrize("base, misses_per_step", [(DrakeLeafSystem, 1), (LeafSystem, 0)])
def test_the_witness_function_lookup_fails_at_every_step_on_drakes_base_and_never_on_ours(base, misses_per_step):
    builder = DiagramBuilder()
    system = builder.AddSystem(_counting(base))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.0105)
    system.missing.clear()
    for k in range(11, 111):
        simulator.AdvanceTo(k * 1e-3 + 0.5e-3)  # one step and one update each
    assert system.missing["DoGetWitnessFunctions"] == 100 * misses_per_step
    # The system still works, and has no witness functions.
    context = system.GetMyContextFromRoot(simulator.get_context())
    assert context.get_discrete_state_vector()[0] == pytest.approx(0.11)
    assert diagram.GetWitnessFunctions(simulator.get_context()) == []


def test_every_python_system_of_the_package_derives_from_the_cached_base():
    for module in pkgutil.walk_packages(handover_drake.__path__, "handover_drake."):
        if not module.name.startswith("handover_drake.cli"):
            importlib.import_module(module.name)
    found, stack = [], list(DrakeLeafSystem.__subclasses__())
    while stack:
        cls = stack.pop()
        stack.extend(cls.__subclasses__())
        if cls.__module__.startswith("handover_drake.") and cls is not LeafSystem:
            found.append(cls)
    assert len(found) > 30
    plain = sorted(f"{cls.__module__}.{cls.__name__}" for cls in found if not issubclass(cls, LeafSystem))
    assert plain == []
