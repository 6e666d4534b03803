"""GravityTorques: add or remove the arms' gravity compensation, as the iiwa's torque mode does."""

import numpy as np

from handover_drake.leaf_system import LeafSystem
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of, arms_terms


class GravityTorques(LeafSystem):
    """``tau_out = tau_in + sign * g(q)``, g(q) the torque that holds the arms against gravity.

    In torque mode the iiwa's FRI adds its own gravity compensation g(q) to the commanded torque.
    The controller's branches compute whole joint torques (gravity included, from the arms
    plant), so the controller sends ``tau - g(q)`` (``sign = -1``) and the station applies
    ``command + g(q)`` (``sign = +1``), as the robot would.  g(q) = -tau_g(q), with tau_g
    Drake's ``CalcGravityGeneralizedForces`` of the arms plant (paddles included, box excluded:
    the box's weight is the contact controller's business, carried in its command), computed by
    the compiled arms kernel (:func:`~handover_drake.scene.arms_dynamics_kernel.arms_terms` at
    v = 0, held to Drake's inverse dynamics in a test): a third of the plant's time, in the 1 kHz
    path from a status to its command.

    Input ports:
        ``tau`` (14): joint torques, left 1..7 then right 1..7 [N m].
        ``arm_state`` (28): [q_left, q_right, v_left, v_right] (only q is used).
    Output ports:
        ``tau`` (14): ``tau + sign * g(q)`` [N m].
    """

    def __init__(self, arms, sign: float):
        """``arms``: the :class:`~handover_drake.scene.controller_plant.ArmsPlant`."""
        super().__init__()
        if sign not in (-1.0, 1.0, -1, 1):
            raise ValueError(f"GravityTorques: sign must be +1 or -1, got {sign!r}")
        self._model = arms_dynamics_model_of(arms)
        n = arms.plant.num_positions()
        self._zero = np.zeros(n)
        self._scratch = np.empty((n, n)), np.empty(n), np.empty((12, n)), np.empty(12), np.empty((2, 3, 4))
        self._sign = float(sign)
        self._tau = self.DeclareVectorInputPort("tau", 14)
        self._state = self.DeclareVectorInputPort("arm_state", 28)
        self.DeclareVectorOutputPort("tau", 14, self._calc, {self._tau.ticket(), self._state.ticket()})

    def gravity_compensation(self, q) -> np.ndarray:
        """g(q): the joint torques that hold the arms still against gravity [N m]."""
        mass, bias, jacobian, jdot_v, poses = self._scratch
        arms_terms(self._model, np.asarray(q, dtype=float), self._zero, mass, bias, jacobian, jdot_v, poses)
        return bias.copy()  # C(q, 0) 0 - tau_g(q) = g(q)

    def _calc(self, context, output):
        q = self._state.Eval(context)[:14]
        output.SetFromVector(self._tau.Eval(context) + self._sign * self.gravity_compensation(q))
