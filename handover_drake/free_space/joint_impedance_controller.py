"""JointImpedanceController: the paper's free-space joint-space impedance law, eq. (18)."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import BasicVector, LeafSystem


class JointImpedanceController(LeafSystem):
    """tau = M(q) (qdd_d - D_d (qd - qd_d) - K_d (q - q_d)) + H(q, qd)   (paper eq. 18).

    H(q, qd) = C(q, qd) qd - tau_g(q) (Coriolis/centrifugal minus gravity and any other force
    element of ``plant``).  The whole right-hand side is one recursive Newton-Euler pass,
    ``plant.CalcInverseDynamics(context, vdot_ref, forces)`` with ``forces`` the plant's force
    elements (gravity), which is what Drake's C++ ``InverseDynamicsController`` evaluates too, so
    the two agree to rounding (tests/test_free_space.py checks 1e-8 relative).

    Port layout mirrors ``pydrake.systems.controllers.InverseDynamicsController`` with
    ``has_reference_acceleration=True``, so either can stand in for the other:

    Input ports:
        ``arm_state`` (2n): measured [q; qd] of the controlled arms, in ``plant``'s order
            (for :func:`handover_drake.scene.controller_plant.make_arms_plant`: left joints 1..7, right
            joints 1..7, n = 14) [rad, rad/s].
        ``desired_state`` (2n): [q_d; qd_d] [rad, rad/s].
        ``desired_acceleration`` (n): qdd_d [rad/s^2].
    Output ports:
        ``tau`` (n): generalized forces [N m] (= actuation when the actuation matrix is I, as
            for the arms plant).  Direct feedthrough of all three inputs; no state.

    Parameters:
        plant: finalized arms-only plant (continuous or discrete; only its dynamics are used).
        kp: K_d, diagonal stiffness [1/s^2], scalar or n values (> 0).
        kd: D_d, diagonal damping [1/s], scalar or n values (> 0).

    Speed (DESIGN §5): one plant Context and one MultibodyForces are allocated here and reused;
    the output's prerequisites are the three input ports only (not "all sources"), so changing a
    parameter or time does not recompute it.
    """

    def __init__(self, plant: MultibodyPlant, kp, kd):
        super().__init__()
        n = plant.num_velocities()
        if plant.num_positions() != n:
            raise ValueError("JointImpedanceController: plant must have nq == nv (no quaternions)")
        self._n = n
        self._kp = np.broadcast_to(np.asarray(kp, dtype=float), (n,)).copy()
        self._kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        if np.any(self._kp <= 0) or np.any(self._kd <= 0):
            raise ValueError("JointImpedanceController: kp and kd must be > 0 (positive definite)")
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)
        self._state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self._desired = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._accel = self.DeclareVectorInputPort("desired_acceleration", n)
        self.DeclareVectorOutputPort(
            "tau",
            BasicVector(n),
            self._calc_tau,
            prerequisites_of_calc={
                self._state.ticket(),
                self._desired.ticket(),
                self._accel.ticket(),
            },
        )

    @property
    def kp(self) -> np.ndarray:
        """K_d diagonal (n,)."""
        return self._kp.copy()

    @property
    def kd(self) -> np.ndarray:
        """D_d diagonal (n,)."""
        return self._kd.copy()

    def compute(self, x: np.ndarray, x_d: np.ndarray, a_d: np.ndarray) -> np.ndarray:
        """Eq. (18) for arm state ``x`` (2n), desired state ``x_d`` (2n), acceleration ``a_d`` (n)."""
        n = self._n
        vdot = a_d - self._kd * (x[n:] - x_d[n:]) - self._kp * (x[:n] - x_d[:n])
        plant, context = self._plant, self._plant_context
        plant.SetPositionsAndVelocities(context, x)
        # Force elements (gravity) enter as applied forces, so inverse dynamics returns
        # M vdot + C v - tau_g = M vdot + H.
        plant.CalcForceElementsContribution(context, self._forces)
        return plant.CalcInverseDynamics(context, vdot, self._forces)

    def _calc_tau(self, context, output):
        output.SetFromVector(
            self.compute(self._state.Eval(context), self._desired.Eval(context), self._accel.Eval(context))
        )
