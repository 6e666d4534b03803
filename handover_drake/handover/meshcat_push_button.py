"""MeshcatPushButton: a Meshcat button that pushes the box (a second person's shove, on demand)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce

from handover_drake.leaf_system import LeafSystem


class MeshcatPushButton(LeafSystem):
    """Pushes a body with ``force`` [N, world frame, at its origin] for ``duration`` seconds from
    the first poll after each click of the Meshcat button ``button``.

    The button is added to ``meshcat`` in the constructor; clicks are polled every
    ``poll_period`` seconds by a discrete update (so a click acts at a tick of the simulation,
    and a run without clicks is exactly a run without this system: the output list is then
    empty).  A click during a push restarts it.

    Output ports:
        ``spatial_forces`` (abstract list of ExternallyAppliedSpatialForce): empty, or the push;
            for the plant's ``applied_spatial_force`` input (through a multiplexer).

    State: [clicks seen so far, start time of the latest push (NaN: none yet)].
    """

    def __init__(self, meshcat, body_index, force=(0.0, 20.0, 0.0), duration: float = 0.3,
                 button: str = "Push the box (20 N, 0.3 s)", poll_period: float = 0.01):
        super().__init__()
        if not duration > 0:
            raise ValueError(f"MeshcatPushButton: duration must be > 0, got {duration!r}")
        if not poll_period > 0:
            raise ValueError(f"MeshcatPushButton: poll_period must be > 0, got {poll_period!r}")
        self._meshcat = meshcat
        self._button = button
        self._duration = float(duration)
        self._push = ExternallyAppliedSpatialForce()
        self._push.body_index = body_index
        self._push.p_BoBq_B = np.zeros(3)
        self._push.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, dtype=float))
        meshcat.AddButton(button)
        self._state = self.DeclareDiscreteState(np.array([0.0, np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0, self._poll)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc_forces,
            prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._state)})

    @property
    def button(self) -> str:
        """The button's label in Meshcat."""
        return self._button

    def _poll(self, context, discrete_state):
        clicks = self._meshcat.GetButtonClicks(self._button)
        state = discrete_state.get_mutable_value(self._state)
        if clicks > state[0]:
            state[0] = clicks
            state[1] = context.get_time()

    def _calc_forces(self, context, output):
        start = context.get_discrete_state(self._state).GetAtIndex(1)
        active = start == start and start <= context.get_time() < start + self._duration
        output.set_value([self._push] if active else [])
