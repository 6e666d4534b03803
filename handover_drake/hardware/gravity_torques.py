"""GravityTorques: add or remove the arms' gravity compensation, as the iiwa's torque mode does."""

import numpy as np
from pydrake.systems.framework import LeafSystem


class GravityTorques(LeafSystem):
    """``tau_out = tau_in + sign * g(q)``, g(q) the torque that holds the arms against gravity.

    In torque mode the iiwa's FRI adds its own gravity compensation g(q) to the commanded torque.
    The controller's branches compute whole joint torques (gravity included, from the arms
    plant), so the controller sends ``tau - g(q)`` (``sign = -1``) and the station applies
    ``command + g(q)`` (``sign = +1``), as the robot would.  g(q) = -tau_g(q), with tau_g Drake's
    ``CalcGravityGeneralizedForces`` of the arms plant (paddles included, box excluded: the box's
    weight is the contact controller's business, carried in its command).

    Input ports:
        ``tau`` (14): joint torques, left 1..7 then right 1..7 [N m].
        ``arm_state`` (28): [q_left, q_right, v_left, v_right] (only q is used).
    Output ports:
        ``tau`` (14): ``tau + sign * g(q)`` [N m].
    """

    def __init__(self, arms_plant, sign: float):
        super().__init__()
        if sign not in (-1.0, 1.0, -1, 1):
            raise ValueError(f"GravityTorques: sign must be +1 or -1, got {sign!r}")
        self._plant = arms_plant
        self._plant_context = arms_plant.CreateDefaultContext()
        self._sign = float(sign)
        self._tau = self.DeclareVectorInputPort("tau", 14)
        self._state = self.DeclareVectorInputPort("arm_state", 28)
        self.DeclareVectorOutputPort("tau", 14, self._calc)

    def gravity_compensation(self, q) -> np.ndarray:
        """g(q): the joint torques that hold the arms still against gravity [N m]."""
        self._plant.SetPositions(self._plant_context, q)
        return -self._plant.CalcGravityGeneralizedForces(self._plant_context)

    def _calc(self, context, output):
        q = self._state.Eval(context)[:14]
        output.SetFromVector(self._tau.Eval(context) + self._sign * self.gravity_compensation(q))
