"""SeededSystem: a LeafSystem base whose randomness comes from its Context."""

import numpy as np
from pydrake.systems.framework import BasicVector

from handover_drake.sensing.tick_generator import TickGenerator
from handover_drake.leaf_system import LeafSystem


class SeededSystem(LeafSystem):
    """Keeps a random seed as a numeric parameter and a tick counter as discrete state.

    :meth:`tick_rng` returns a generator seeded with (seed, tick) and advances the counter, so
    one seed reproduces a run bit for bit, Contexts never share random state, and no global
    ``np.random`` state is touched.  The generator is ``np.random.default_rng((seed, tick))``'s
    exact state set on one reused object (:class:`~handover_drake.sensing.tick_generator.TickGenerator`,
    ~3x cheaper): use it within the tick that asked for it only.
    """

    def __init__(self, seed: int = 0):
        super().__init__()
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(seed)]))
        self._tick_index = self.DeclareDiscreteState(np.zeros(1))
        self._tick_generator = TickGenerator()

    def set_seed(self, context, seed: int) -> None:
        """Set the random seed used by ``context`` (this system's own Context)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(seed))

    def get_seed(self, context) -> int:
        """The random seed of ``context``."""
        return int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))

    def tick_rng(self, context, discrete_state) -> np.random.Generator:
        """The generator of this tick (call once per update), advancing the tick counter."""
        tick = discrete_state.get_mutable_value(self._tick_index)
        rng = self._tick_generator.at(self.get_seed(context), int(tick[0]))
        tick[0] += 1.0
        return rng
