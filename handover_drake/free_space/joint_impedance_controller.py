"""JointImpedanceController: the paper's free-space joint-space impedance law, eq. (18)."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import BasicVector

from handover_drake.scene.arms_dynamics_kernel import joint_impedance_torque
from handover_drake.leaf_system import LeafSystem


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

        dynamics_model: optional ``ArmsDynamicsModel.packed()`` of ``plant``
            (:mod:`handover_drake.scene.arms_dynamics_kernel`): then M and H come from one
            compiled call instead of the plant's inverse dynamics (equal to rounding; ~4 us
            against ~12 hot, and less of the caches at 1 kHz). The builders pass it for the
            arms plant.

    Speed (docs/design.md, 'Python systems at 1 kHz'): one plant Context and one MultibodyForces
    are allocated here and reused;
    the output's prerequisites are the three input ports only (not "all sources"), so changing a
    parameter or time does not recompute it.
    """

    def __init__(self, plant: MultibodyPlant, kp, kd, dynamics_model: np.ndarray | None = None):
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
        self._dynamics_model = dynamics_model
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
        if self._dynamics_model is not None:  # the same, compiled in one call
            return joint_impedance_torque(self._dynamics_model, x, x_d, a_d, self._kp, self._kd)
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


def make_inverse_dynamics_joint_impedance(plant: MultibodyPlant, kp, kd):
    """Eq. (18) from Drake's C++ systems only: a Diagram with the ports of
    :class:`JointImpedanceController` (``arm_state``, ``desired_state``, ``desired_acceleration``
    in; ``tau`` out).

    The reference acceleration qdd_d - D_d (qd - qd_d) - K_d (q - q_d) is linear in the inputs:
    one ``MatrixGain`` on their concatenation (a ``Multiplexer``); ``InverseDynamics`` (mode
    ``kInverseDynamics``) turns it into M vdot + C v - tau_g, the same recursive Newton-Euler pass
    as :meth:`JointImpedanceController.compute`.  Unlike ``InverseDynamicsController`` there is
    no PID system, whose integrator adds continuous state (and with it the integrator's
    evaluations at every step) even with a zero integral gain.  Every tick runs in C++: no
    Python call."""
    from pydrake.systems.controllers import InverseDynamics
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import MatrixGain, Multiplexer

    n = plant.num_velocities()
    if plant.num_positions() != n:
        raise ValueError("make_inverse_dynamics_joint_impedance: plant must have nq == nv (no quaternions)")
    kp = np.broadcast_to(np.asarray(kp, dtype=float), (n,))
    kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,))
    if np.any(kp <= 0) or np.any(kd <= 0):
        raise ValueError("make_inverse_dynamics_joint_impedance: kp and kd must be > 0 (positive definite)")
    builder = DiagramBuilder()
    inputs = builder.AddNamedSystem("inputs", Multiplexer([2 * n, 2 * n, n]))
    # [q; qd; q_d; qd_d; qdd_d] -> qdd_d + K_d (q_d - q) + D_d (qd_d - qd)
    gain = np.hstack((-np.diag(kp), -np.diag(kd), np.diag(kp), np.diag(kd), np.eye(n)))
    reference = builder.AddNamedSystem("reference_acceleration", MatrixGain(gain))
    dynamics = builder.AddNamedSystem("inverse_dynamics", InverseDynamics(
        plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics))
    builder.Connect(inputs.get_output_port(), reference.get_input_port())
    builder.Connect(reference.get_output_port(), dynamics.get_input_port_desired_acceleration())
    for index, name in enumerate(("arm_state", "desired_state", "desired_acceleration")):
        builder.ExportInput(inputs.get_input_port(index), name)
    builder.ConnectInput("arm_state", dynamics.get_input_port_estimated_state())
    builder.ExportOutput(dynamics.get_output_port_generalized_force(), "tau")
    diagram = builder.Build()
    diagram.set_name("joint_impedance_controller")
    return diagram
