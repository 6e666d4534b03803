"""SpatialForcePulses: constant pushes on one body during given time windows (a disturbance)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex

from handover_drake.leaf_system import LeafSystem

__all__ = ["ForcePulse", "SpatialForcePulses"]


@dataclass
class ForcePulse:
    """One push: ``force`` [N] (world axes) at the body origin for t in [start, start + duration)."""

    start: float
    duration: float
    force: tuple[float, float, float]


class SpatialForcePulses(LeafSystem):
    """Applies the force of whichever pulse is active (they add if they overlap) at the origin
    of body ``body_index``; nothing outside the pulses.

    Output ports:
        ``spatial_forces`` (abstract, list of ``ExternallyAppliedSpatialForce``): connect to the
            plant's ``get_applied_spatial_force_input_port()``.
    """

    def __init__(self, body_index: BodyIndex, pulses: list[ForcePulse]):
        super().__init__()
        self._body = body_index
        self._pulses = [
            (float(p.start), float(p.start + p.duration), np.asarray(p.force, dtype=float))
            for p in pulses
        ]
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            {self.time_ticket()},
        )

    def force_at(self, t: float) -> np.ndarray:
        """Total force [N] applied at time t."""
        f = np.zeros(3)
        for start, end, force in self._pulses:
            if start <= t < end:
                f += force
        return f

    def _calc(self, context, output):
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body
        push.p_BoBq_B = np.zeros(3)
        push.F_Bq_W = SpatialForce(np.zeros(3), self.force_at(context.get_time()))
        output.set_value([push])
