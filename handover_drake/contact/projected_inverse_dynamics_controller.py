"""ProjectedInverseDynamicsController: the contact-phase controller u1 (paper Appendix B).

The two paddles hold the box by friction alone.  The torque splits into two orthogonal parts
(eqs. 20, 25), ``tau = P u1^u + (I - P) u1^c``:

* ``P`` (eq. 19) projects onto the null space of the grasp constraint ``J_c`` (eq. 24): the joint
  motions that keep the paddles still relative to each other, i.e. that move the grasped box (6)
  plus each arm's elbow self-motion (1 + 1).  ``u1^u`` (eq. 26) is a Cartesian impedance on the
  box pose in that space.
* ``I - P`` spans the torques that only change the internal (squeezing) wrench between the
  paddles.  ``u1^c`` (eq. 27) is the smallest such torque that keeps both contact wrenches inside
  their friction cones, torsion and centre-of-pressure limits, with a safety factor.

Reading of the paper (what it leaves open, and the choices made here):

1. Model.  With the box in the hand, the arms see its weight and inertia through the contacts.
   The box wrench about its centre O is ``G lambda = M_o Vdot_o + b_o - F_ext``; splitting the
   contact wrenches ``lambda = G^+ G lambda + (I - G^+ G) lambda`` and using ``J^T G^+ = J_o^T``
   (``J_o = (G^T)^+ J``, the box Jacobian) gives the *locked* arms+box dynamics
   ``M_a qdd + h_a + J^T lambda_int = tau`` with ``M_a = M + J_o^T M_o J_o`` and
   ``h_a = h + J_o^T (M_o Jdot_o qd + b_o)``, where ``J^T lambda_int`` lies in the range of
   ``J_c^T`` = range of ``I - P``.  Eqs. (21)-(26) are applied to (M_a, h_a): the paper's M and H
   are read as those of the arms *with the grasped object* (with the arms alone the box's weight
   is never compensated and it sags by m g / K).
2. Eq. (26).  J is the box task Jacobian J_o, x the box pose (position of O and orientation,
   errors in world axes), xd the desired box pose.  ``Lambda_c`` is printed as
   ``(J M_c^{-1} P J_c^T)^{-1}``, but ``P J_c^T = (J_c P)^T = 0``, so that matrix is zero; the
   intended (and derived: ``xdd = J M_c^{-1} P tau + ...``) form is ``(J M_c^{-1} P J^T)^{-1}``.
   ``h_c = Lambda_c (J M_c^{-1} (P H - Pdot qd) - Jdot qd)`` is used as printed, with
   ``Pdot qd = -J_rel^+ Jdot_rel qd`` (exact on the constraint manifold).  The impedance leaves
   the two elbow self-motions free; they get joint damping projected into the task's dynamically
   consistent null space (not in the paper, needed so they do not drift).
3. Eq. (27).  The paper minimises ``u^T (I - P) u`` subject to cone constraints on the contact
   wrenches, which a sensorless controller must *predict*.  Here the prediction is
   ``lambda = G^+ F_box + N xi``: ``F_box = M_o Vdot_pred + b_o - F_ext_est`` is the wrench the
   paddles must apply to the box model (its weight from the configured mass, its predicted
   acceleration under this tick's torque), ``N`` spans the internal wrenches (G N = 0), and the
   6-vector xi (the internal wrench at contact 1; its normal part is the squeeze) is the decision
   variable.  The torque that realises it is
   ``u1^c = (I - P)(M qdd_pred + h + J^T G^+ F_box) + J^T N xi``: the first term keeps the
   internal wrench where it is planned in spite of the arms' own gravity and inertia components
   in the constrained subspace (without it the squeeze would be whatever the arms' weight makes
   it).  The default ``cost="internal_wrench"`` minimises ``|xi_f|^2 + |xi_m / l|^2``, the
   internal force and moment themselves, so the squeeze sits on the (safety-scaled) friction
   cone and the centre of pressure stays central: minimal internal force, the brief of eq. 27.
   ``cost="squeeze_torque"`` minimises the joint torque spent on it, ``|J^T N xi|^2``; seen
   here, it buys torque with internal moments at the centre-of-pressure limit, where the pads
   roll on their edge spheres and the box slides out (so it is not the default).
   ``cost="constrained_torque"`` is the paper's literal ``|u1^c|^2``, which also lets the arms'
   weight do squeezing for free and can squeeze far more than needed.
4. No force sensor.  ``F_ext_est`` (``estimate_external_wrench``) reads the impedance's restoring
   wrench ``K e + D edot`` as the quasi-static balance of an unmodelled push on the box, so a
   push that displaces the box raises the planned squeeze before it can make the box slip.  With
   it off, only the modelled weight and acceleration enter the cone constraints.  A push reaches
   the contacts at once but the motion only tens of ms later, so each cone also keeps
   ``disturbance_reserve / 2`` of tangential force in reserve (without it a 20 N downward push
   on the 2.5 kg box made the contacts chatter for ~30 ms before the estimate caught up).

Contact-frame limits (per paddle, wrench on the box at the paddle_contact origin, axes of the
paddle_contact frame, z = normal into the box): ``f_min <= f_z <= f_max``;
``|f_xy| <= (mu / safety) f_z - reserve / 2`` (a second-order cone for the dedicated solver and
Clarabel, an inscribed pyramid for OSQP); ``|m_z| <= gamma f_z``; ``|m_x| <= d_y f_z``, ``|m_y| <= d_x f_z`` (centre of pressure
inside the ``d_x x d_y`` half-size rectangle).

Cost per tick: one arms-plant evaluation in a reused Context (M, bias, gravity, two Jacobians,
two bias accelerations), one 14 x 14 LU solve with 8 right-hand sides, three 6 x 6 solves, and
one solve of the 6-variable program: by default the dedicated solver of
``internal_wrench_solver`` (warm-started active set; the steady grasp's case compiled), or
Drake's Clarabel/OSQP on a program built once in ``__init__`` whose coefficients are updated in
place.  The output ports run the tick compiled with Numba (through :meth:`evaluate_outputs`):
the arms' dynamics terms in one call of :mod:`~handover_drake.scene.arms_dynamics_kernel`
instead of the plant's queries, then the algebra in
:mod:`~handover_drake.contact.projected_id_kernel`; :meth:`evaluate` is the same tick on the
plant's queries and numpy, every term returned, for reading and for the tests.
Two identities save a round trip: with the push estimated the predicted box acceleration *is*
the commanded one, and ``J^T N xi`` already lies in the range of ``I - P``.  The plant's queries
cost ~33 us hot, the compiled dynamics terms ~3.5; the program ~4 (``bench controllers``).
"""

from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, EventStatus, ValueProducer

from handover_drake.contact import grasp, projected_id_kernel
from handover_drake.contact.config import BOX_INERTIA_DIAG, ContactControllerConfig
from handover_drake.contact.internal_wrench_solver import (
    ContactLimits,
    DedicatedContactSolver,
    MathematicalProgramContactSolver,
)
from handover_drake.rotations import quaternion_to_rotation, rotation_error
from handover_drake.scene.controller_plant import ArmsPlant, make_arms_plant
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model, arms_terms
from handover_drake.scene.plant import SceneConfig
from handover_drake.leaf_system import LeafSystem

__all__ = [
    "ContactControllerConfig",
    "ControllerTerms",
    "ProjectedInverseDynamicsController",
    "BOX_INERTIA_DIAG",
]

NUM_JOINTS = 14


class ControllerTerms(NamedTuple):
    """One tick of :meth:`ProjectedInverseDynamicsController.evaluate` (world frame, Drake
    ``[rotational; translational]`` ordering)."""

    tau: np.ndarray
    """Arm torques (14) = tau_unconstrained + tau_constrained (eq. 25)."""
    tau_unconstrained: np.ndarray
    """P u1^u (14)."""
    tau_constrained: np.ndarray
    """(I - P) u1^c (14)."""
    P: np.ndarray
    """Projector onto the null space of J_c (14 x 14)."""
    J: np.ndarray
    """Stacked paddle spatial Jacobians (12 x 14)."""
    G: np.ndarray
    """Grasp matrix about the measured box centre (6 x 12)."""
    N: np.ndarray
    """Internal-wrench basis, G N = 0 (12 x 6)."""
    M_c: np.ndarray
    """P M_a + I - P with M_a the arms+box inertia (14 x 14)."""
    J_o: np.ndarray
    """Box Jacobian (G^T)^+ J (6 x 14)."""
    F_box: np.ndarray
    """Predicted wrench the paddles must apply to the box, about its centre (6)."""
    xi: np.ndarray
    """Internal wrench at contact 1 chosen by the contact program (6)."""
    wrenches_world: np.ndarray
    """Predicted paddle wrenches on the box, at the contact points, world axes (12)."""
    wrenches_contact: np.ndarray
    """The same in each paddle's contact-frame axes (12): the ``contact_wrenches_planned``."""
    solver_ok: bool
    """False if the program failed and the last good xi was reused."""


class ProjectedInverseDynamicsController(LeafSystem):
    """Contact-phase controller u1 = P u1^u + (I - P) u1^c (paper eqs. 19-27; module docstring).

    Input ports:
        ``arm_state`` (28): ``[q_left 1..7, q_right 1..7, v_left, v_right]`` (arms-plant order;
            from the full plant state with ``handover_drake.scene.plant.arm_state_selector``).
        ``box_pose_measured`` (7): box pose estimate ``[qw, qx, qy, qz, x, y, z]`` (world; the
            layout of a floating body's positions).  Must be finite.
        ``box_pose_desired`` (7): commanded box pose, same layout.
        ``box_velocity_desired`` (6): commanded box spatial velocity ``[omega; v]`` (world, at the
            box centre).  Optional: unconnected means zero.
        ``box_acceleration_desired`` (6): commanded ``[alpha; a]``.  Optional: unconnected = 0.
        ``impedance_scale`` (6): factors in [0, 1] on the box impedance's K and D per component
            ``[rotation x y z; translation x y z]`` (world axes).  Optional: unconnected = ones.
            The task supervisor lowers them while the person still holds the box (a compliant
            hold: the arms neither fight the person's hand nor read its pull as a push to
            squeeze against); the box's weight and the internal wrench are unaffected.
    Output ports:
        ``tau`` (14): arm joint torques, left joints 1..7 then right 1..7.
        ``contact_wrenches_planned`` (12): the predicted wrench of each paddle on the box,
            ``[m; f]`` in that paddle's contact-frame axes (left then right; f_z = squeeze).
        ``solver_ok`` (1): 1 if this tick's contact program was solved, 0 if the last good
            internal wrench was reused.

    Parameters:
        config: gains, friction model and solver (:class:`ContactControllerConfig`).
        scene_config: base poses and gravity of the arms (default ``SceneConfig()``).
        arms: an arms-only plant to use (default: ``make_arms_plant(scene_config)``).

    Direct feedthrough from every input to the outputs: put it in a loop with a discrete plant,
    whose state output has no feedthrough.  What one tick leaves for the next is the eq. (27)
    solver's memory (the last good internal wrench, the fallback when a solve fails, and the
    warm and remembered active sets the next solve starts from): discrete state, saved by a
    periodic update every ``update_period`` s (default: the scene's time step, so it shares the
    plant step's evaluation of ``tau``).  So a second run of the same diagram, or a cloned
    Context, starts from its own memory, not from what another run left.  The optional input
    ``active`` (1) gates that update: below 0.5 the memory is kept as it is and the update does
    not solve (wire the mode, so that free space does not pay for contact ticks nobody reads);
    unconnected, every update solves.
    """

    def __init__(
        self,
        config: ContactControllerConfig | None = None,
        scene_config: SceneConfig | None = None,
        arms: ArmsPlant | None = None,
        update_period: float | None = None,
    ):
        super().__init__()
        config = config if config is not None else ContactControllerConfig()
        self._check(config)
        self._config = config
        self._arms = arms if arms is not None else make_arms_plant(scene_config)
        plant = self._arms.plant
        if plant.num_positions() != NUM_JOINTS or plant.num_velocities() != NUM_JOINTS:
            raise ValueError("ProjectedInverseDynamicsController needs the 14-joint arms plant")
        # One Context, reused every tick (no per-tick plant allocation).
        self._plant_context = plant.CreateDefaultContext()
        self._world = plant.world_frame()
        self._frames = self._arms.paddle_frames
        self._gravity = np.array(plant.gravity_field().gravity_vector())

        self._arm_state = self.DeclareVectorInputPort("arm_state", 2 * NUM_JOINTS)
        self._box_pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._pose_desired = self.DeclareVectorInputPort("box_pose_desired", 7)
        self._velocity_desired = self.DeclareVectorInputPort("box_velocity_desired", 6)
        self._acceleration_desired = self.DeclareVectorInputPort("box_acceleration_desired", 6)
        self._active = self.DeclareVectorInputPort("active", 1)
        self._impedance_scale = self.DeclareVectorInputPort("impedance_scale", 6)
        self._scaled_constants = None  # (scale, constants): see _constants

        # Gains and box model as arrays, once.
        c = config
        self._K_list = [float(c.rotational_stiffness)] * 3 + [float(c.translational_stiffness)] * 3
        self._D_list = [float(c.rotational_damping)] * 3 + [float(c.translational_damping)] * 3
        self._I_box_list = [float(i) for i in c.box_inertia]  # R I R^T on floats (evaluate)
        self._kernel_constants = projected_id_kernel.pack_constants(
            c.box_inertia, c.box_mass, self._gravity, self._K_list, self._D_list, c.null_space_damping,
            c.estimate_external_wrench)
        self._zeros3 = np.zeros(3)
        self._eye = np.eye(NUM_JOINTS)
        # Per-tick work buffers and templates (constant entries set here; evaluate() writes only
        # the entries that change).
        self._T_rel = np.zeros((6, 12))  # J_rel = T J (evaluate)
        self._T_rel[:3, :3] = self._T_rel[3:, 3:6] = -np.eye(3)
        self._T_rel[:, 6:] = np.eye(6)
        # The last desired quaternion, and its rotation as 9 floats and as a 3 x 3 array.
        self._q_d, self._R_d, self._R_d_matrix = None, None, None
        self._G = grasp.grasp_matrix((np.zeros(3), np.zeros(3)), np.zeros(3))
        self._N = grasp.internal_wrench_basis(np.zeros(3), np.zeros(3))
        self._M_o = np.zeros((6, 6))
        self._M_o[3:, 3:] = c.box_mass * np.eye(3)
        self._b_o = np.zeros(6)
        self._b_o[3:] = -c.box_mass * self._gravity
        self._rhs = np.empty((NUM_JOINTS, 8))
        # The output ports' dynamics terms (evaluate_outputs): the model and the buffers, once.
        self._dynamics_model = arms_dynamics_model(plant, self._frames).packed()
        self._M, self._h = np.empty((NUM_JOINTS, NUM_JOINTS)), np.empty(NUM_JOINTS)
        self._J, self._bias, self._X = np.empty((12, NUM_JOINTS)), np.empty(12), np.empty((2, 3, 4))
        self._Rt = np.zeros((12, 12))

        self._build_program()
        # The solver's memory (its warm start and the fallback wrench) is Context state; the
        # solver object is scratch, restored from the Context before each solve.
        solver = self._program_solver
        self._memory = self.DeclareDiscreteState(solver.initial_memory())
        if update_period is None:
            time_step = (scene_config or SceneConfig()).time_step
            update_period = time_step if time_step > 0 else 1e-3
        if not update_period > 0:
            raise ValueError(f"ProjectedInverseDynamicsController: update_period must be > 0, got {update_period!r}")
        self.DeclarePeriodicDiscreteUpdateEvent(float(update_period), 0.0, self._remember)

        # Everything is computed once per Context change into one cache entry; the outputs read
        # slices of it.  Layout: tau (14) | wrenches (12) | solver_ok (1) | the solver's memory
        # after this tick's solve (what the next update saves).
        self._values = np.empty(NUM_JOINTS + 13 + solver.memory_size)
        self._cache = self.DeclareCacheEntry(
            "projected inverse dynamics solution",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(BasicVector(NUM_JOINTS + 13 + solver.memory_size)),
                calc=self._calc_solution,
            ),
            {self.all_input_ports_ticket(), self.discrete_state_ticket(self._memory)},
        )
        self.DeclareVectorOutputPort(
            "tau", NUM_JOINTS, lambda ctx, out: out.SetFromVector(self._solution(ctx)[:14]),
            {self._cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "contact_wrenches_planned", 12,
            lambda ctx, out: out.SetFromVector(self._solution(ctx)[14:26]),
            {self._cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "solver_ok", 1, lambda ctx, out: out.SetFromVector(self._solution(ctx)[26:27]),
            {self._cache.ticket()},
        )

    # ------------------------------------------------------------------------------------------
    @staticmethod
    def _check(c: ContactControllerConfig) -> None:
        c.validate()

    @property
    def config(self) -> ContactControllerConfig:
        """The configuration this controller was built with."""
        return self._config

    @property
    def arms(self) -> ArmsPlant:
        """The arms-only plant used for M, h and the Jacobians."""
        return self._arms

    def _solution(self, context) -> np.ndarray:
        return self._cache.Eval(context).get_value()

    # ------------------------------------------------------------------------------------------
    def _build_program(self) -> None:
        """The contact program's solver (internal_wrench_solver), built once; each tick only
        passes it the new coefficients."""
        c = self._config
        d_x, d_y = c.cop_half_sizes
        limits = ContactLimits(
            mu_eff=c.mu / c.friction_safety_factor, reserve=0.5 * c.disturbance_reserve,
            f_min=c.min_normal_force, f_max=c.max_normal_force, gamma=c.torsional_coefficient,
            d_x=d_x, d_y=d_y,
        )
        if c.solver == "dedicated":
            self._program_solver = DedicatedContactSolver(limits, c.solver_steps_per_tick, c.search_between_ticks)
        else:
            self._program_solver = MathematicalProgramContactSolver(limits, c.solver,
                                                                    c.pyramid_facets)
        # Whether the periodic update advances a search (decided once, not per tick).
        self._search_between_ticks = c.solver == "dedicated" and c.search_between_ticks and c.solver_steps_per_tick > 0
        # |xi_f|^2 + |xi_m / l|^2 (constant: set once, not per tick).
        length = max(max(c.cop_half_sizes), 1e-3)
        self._Q_internal = 2.0 * np.diag([1.0 / length**2] * 3 + [1.0] * 3)
        self._zeros6 = np.zeros(6)
        if c.cost == "internal_wrench":
            self._program_solver.set_cost(self._Q_internal, self._zeros6)

    @property
    def program_solver(self):
        """The solver of eq. (27)'s program (DedicatedContactSolver or
        MathematicalProgramContactSolver); ``solve(Q, b, A, w0)``, Q None for the constant
        internal-wrench cost."""
        return self._program_solver

    # ------------------------------------------------------------------------------------------
    def _remember(self, context, discrete_state):
        """The periodic update: save the memory this tick's solve leaves (the cache entry the
        plant's simultaneous update evaluates too), a search in progress advanced by its steps
        (``search_between_ticks``), unless ``active`` says the controller is off."""
        if self._active.HasValue(context) and self._active.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        memory = self._solution(context)[27:]
        if self._search_between_ticks:  # a search in progress takes its steps here
            self._program_solver.restore_memory(memory)
            if self._program_solver.advance_search():
                memory = self._program_solver.memory()
        discrete_state.set_value(self._memory, memory)
        return EventStatus.Succeeded()

    def memory(self, context) -> np.ndarray:
        """The solver memory held in ``context`` (this system's): what the next tick starts from."""
        return context.get_discrete_state(self._memory).value().copy()

    def _calc_solution(self, context, abstract_value) -> None:
        self._program_solver.restore_memory(context.get_discrete_state(self._memory).value())
        tau, wrenches, ok = self.evaluate_outputs(
            self._arm_state.Eval(context),
            self._box_pose.Eval(context),
            self._pose_desired.Eval(context),
            self._optional(self._velocity_desired, context),
            self._optional(self._acceleration_desired, context),
            self._impedance_scale.Eval(context) if self._impedance_scale.HasValue(context) else None,
        )
        values = self._values
        values[:14] = tau
        values[14:26] = wrenches
        values[26] = 1.0 if ok else 0.0
        values[27:] = self._program_solver.memory()
        abstract_value.get_mutable_value().SetFromVector(values)

    def evaluate_outputs(self, x, box_pose, pose_desired, velocity_desired, acceleration_desired,
                         impedance_scale=None):
        """What the output ports need from one tick, ``(tau, wrenches_contact, solver_ok)``: the
        same tick as :meth:`evaluate`, with the dynamics terms from the compiled
        :func:`~handover_drake.scene.arms_dynamics_kernel.arms_terms` and the algebra in the
        compiled :func:`~handover_drake.contact.projected_id_kernel.projected_id_terms` (the tests
        hold the two to 1e-9).  ``impedance_scale`` (6, or None: ones) as the input port."""
        # The arms' dynamics terms from one compiled call, not ten Drake calls (equal to Drake's
        # to rounding: arms_dynamics_kernel and its tests).
        M, h, J, bias, X = self._M, self._h, self._J, self._bias, self._X
        arms_terms(self._dynamics_model, x[:NUM_JOINTS], x[NUM_JOINTS:], M, h, J, bias, X)
        self._update_desired_rotation(pose_desired[:4].tolist())
        tau_u, a, B, A, w0 = projected_id_kernel.projected_id_terms(
            M, h, J, bias, X[0], X[1],
            x[NUM_JOINTS:], box_pose, pose_desired, velocity_desired, acceleration_desired,
            self._R_d_matrix, self._G, self._N, self._constants(impedance_scale))
        ok = self._solve_contact_program(a, B, A, w0)
        # a + B xi is already in range(I - P) (see evaluate).
        tau, wrenches = projected_id_kernel.torque_and_wrenches(tau_u, a, B, A, w0, self._program_solver.xi)
        return tau, wrenches, ok

    def evaluate(self, x, box_pose, pose_desired, velocity_desired, acceleration_desired, impedance_scale=None):
        """One controller tick outside a Context, the readable statement of the controller.
        Arguments as the input ports (``impedance_scale`` None: ones); returns
        :class:`ControllerTerms` with tau and the intermediate terms.  The output ports run the
        same tick through :meth:`evaluate_outputs` (compiled algebra, the outputs only)."""
        # Kept close to the compiled kernel's order of operations (so the tests can hold the two
        # to 1e-9): the small blocks are filled in preallocated templates, 3-vector algebra is
        # done on Python floats, the small solves go straight to LAPACK (grasp.solve /
        # solve_spd), and products that share a factor are batched.
        c = self._config
        plant, pc = self._arms.plant, self._plant_context
        v = x[NUM_JOINTS:]
        plant.SetPositionsAndVelocities(pc, x)

        # --- Arms-plant dynamics and paddle kinematics -----------------------------------------
        M = plant.CalcMassMatrix(pc)
        h = plant.CalcBiasTerm(pc)
        h -= plant.CalcGravityGeneralizedForces(pc)
        kV, f_1, f_2, world, z3 = JacobianWrtVariable.kV, *self._frames, self._world, self._zeros3
        J = np.empty((12, NUM_JOINTS))  # [J_1; J_2]; fresh, it is returned in the terms
        J[:6] = plant.CalcJacobianSpatialVelocity(pc, kV, f_1, z3, world, world)
        J[6:] = plant.CalcJacobianSpatialVelocity(pc, kV, f_2, z3, world, world)
        bias = np.empty(12)  # [Jdot_1 v; Jdot_2 v]
        bias[:6] = plant.CalcBiasSpatialAcceleration(pc, kV, f_1, z3, world, world).get_coeffs()
        bias[6:] = plant.CalcBiasSpatialAcceleration(pc, kV, f_2, z3, world, world).get_coeffs()
        # Each pose as one 3 x 4 [R | p] (one call instead of rotation(), matrix(), translation()).
        X_1, X_2 = f_1.CalcPoseInWorld(pc).GetAsMatrix34(), f_2.CalcPoseInWorld(pc).GetAsMatrix34()
        R_1, R_2 = X_1[:, :3], X_2[:, :3]
        p1x, p1y, p1z = X_1[:, 3].tolist()
        p2x, p2y, p2z = X_2[:, 3].tolist()
        J_1 = J[:6]
        V = J @ v
        w1x, w1y, w1z, v1x, v1y, v1z, _, _, _, v2x, v2y, v2z = V.tolist()

        # --- Constraint projection (eqs. 19, 24): P from the full-row-rank relative Jacobian ---
        # J_rel = J_2 - J_1 with [d]x J_1^w added to its linear rows (grasp.relative_jacobian).
        # One product with the 6 x 12 template T = [[-I, 0, I, 0], [[d]x, -I, 0, I]] (only its
        # [d]x block changes), instead of a difference, a product and a sum.
        dx, dy, dz = p2x - p1x, p2y - p1y, p2z - p1z
        T = self._T_rel
        T[3, 1], T[3, 2], T[4, 0], T[4, 2], T[5, 0], T[5, 1] = -dz, dy, dz, -dx, -dy, dx
        J_rel = T @ J
        # P = I - J_rel^+ J_rel with J_rel^+ = J_rel^T (J_rel J_rel^T)^{-1} (grasp.projection_...).
        J_rel_pinv = grasp.solve_spd(J_rel @ J_rel.T, J_rel).T
        I_P = J_rel_pinv @ J_rel
        P = self._eye - I_P
        # Jdot_rel v (grasp.relative_bias), on floats: b_2 - b_1 - alpha_1 x d - w_1 x (v_2 - v_1).
        bl = bias.tolist()
        a1x, a1y, a1z = bl[:3]
        ux, uy, uz = v2x - v1x, v2y - v1y, v2z - v1z
        rel_bias = np.array((
            bl[6] - bl[0], bl[7] - bl[1], bl[8] - bl[2],
            (bl[9] - bl[3]) - ((a1y * dz - a1z * dy) + (w1y * uz - w1z * uy)),
            (bl[10] - bl[4]) - ((a1z * dx - a1x * dz) + (w1z * ux - w1x * uz)),
            (bl[11] - bl[5]) - ((a1x * dy - a1y * dx) + (w1x * uy - w1y * ux)),
        ))
        minus_Pdot_v = J_rel_pinv @ rel_bias  # -Pdot v

        # --- Box task: G, J_o, Jdot_o v, box model -----------------------------------------------
        qw, qx, qy, qz, pOx, pOy, pOz = box_pose.tolist()
        R_box = quaternion_to_rotation((qw, qx, qy, qz))
        r1x, r1y, r1z = p1x - pOx, p1y - pOy, p1z - pOz
        r2x, r2y, r2z = p2x - pOx, p2y - pOy, p2z - pOz
        G = self._G  # grasp.grasp_matrix: only the two [r_i]x blocks change
        G[0, 4], G[0, 5], G[1, 3], G[1, 5], G[2, 3], G[2, 4] = -r1z, r1y, r1z, -r1x, -r1y, r1x
        G[0, 10], G[0, 11], G[1, 9], G[1, 11], G[2, 9], G[2, 10] = -r2z, r2y, r2z, -r2x, -r2y, r2x
        G = G.copy()  # returned in the terms
        Gt_pinv = grasp.solve_spd(G @ G.T, G)  # (G^T)^+ = (G G^T)^{-1} G, 6 x 12
        J_o = Gt_pinv @ J
        V_o = J_o @ v
        V_o_list = V_o.tolist()
        wx, wy, wz = V_o_list[:3]
        # d/dt (G^T)^+ applied to a rigid twist field: + [0; (w x r_i) x w] per contact.
        corrected = bl[:]
        for k, (rx, ry, rz) in ((3, (r1x, r1y, r1z)), (9, (r2x, r2y, r2z))):
            cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
            corrected[k] += cy * wz - cz * wy
            corrected[k + 1] += cz * wx - cx * wz
            corrected[k + 2] += cx * wy - cy * wx
        Jdot_o_v = Gt_pinv @ np.array(corrected)
        M_o = self._M_o  # blkdiag(I_W, m I); the m I block is set once
        # I_W = R diag(I) R^T and I_W w, on floats (symmetric: 6 entries).
        R00, R01, R02, R10, R11, R12, R20, R21, R22 = R_box
        I0, I1, I2 = self._I_box_list
        A00, A01, A02 = R00 * I0, R01 * I1, R02 * I2
        A10, A11, A12 = R10 * I0, R11 * I1, R12 * I2
        A20, A21, A22 = R20 * I0, R21 * I1, R22 * I2
        W00 = A00 * R00 + A01 * R01 + A02 * R02
        W01 = A00 * R10 + A01 * R11 + A02 * R12
        W02 = A00 * R20 + A01 * R21 + A02 * R22
        W11 = A10 * R10 + A11 * R11 + A12 * R12
        W12 = A10 * R20 + A11 * R21 + A12 * R22
        W22 = A20 * R20 + A21 * R21 + A22 * R22
        M_o[:3, :3] = ((W00, W01, W02), (W01, W11, W12), (W02, W12, W22))
        Iwx = W00 * wx + W01 * wy + W02 * wz
        Iwy = W01 * wx + W11 * wy + W12 * wz
        Iwz = W02 * wx + W12 * wy + W22 * wz
        b_o = self._b_o  # [w x I_W w; -m g]; the force part is constant
        b_o[:3] = (wy * Iwz - wz * Iwy, wz * Iwx - wx * Iwz, wx * Iwy - wy * Iwx)
        M_a = M + J_o.T @ (M_o @ J_o)
        h_a = h + J_o.T @ (M_o @ Jdot_o_v + b_o)

        # --- Unconstrained part u1^u (eqs. 22, 23, 26) ------------------------------------------
        M_c = P @ M_a + I_P  # grasp.constrained_inertia
        # Null-space torque: hold the elbows' self-motion against gravity and damp it.
        tau_0 = h_a - c.null_space_damping * v
        rhs = self._rhs  # P [J_o^T, h_a, tau_0], then - Pdot v on column 6
        rhs[:, :6] = J_o.T
        rhs[:, 6] = h_a
        rhs[:, 7] = tau_0
        rhs = P @ rhs
        rhs[:, 6] += minus_Pdot_v
        X = grasp.solve(M_c, rhs)  # M_c^{-1} [P J_o^T, P h_a - Pdot v, P tau_0]
        X_J = X[:, :6]
        JX = J_o @ X  # [Lambda_c^{-1}, J_o M_c^{-1} (P h_a - Pdot v), J_o M_c^{-1} P tau_0]

        pose_d = pose_desired.tolist()
        self._update_desired_rotation(pose_d[:4])
        # K e + D (V_o - V_d) on floats (one array at the end); e's rotation part is R_box's error
        # from R_d, the rotation vector of R_box R_d^T (rotation_error's first argument is the left one).
        ex, ey, ez = rotation_error(R_box, self._R_d)
        e = (ex, ey, ez, pOx - pose_d[4], pOy - pose_d[5], pOz - pose_d[6])
        K_list, D_list = self._K_list, self._D_list
        if impedance_scale is not None:
            scale = self._checked_scale(impedance_scale).tolist()
            K_list = [k * f for k, f in zip(K_list, scale)]
            D_list = [d * f for d, f in zip(D_list, scale)]
        restoring = np.array([k * ek + d * (vk - vdk) for k, ek, d, vk, vdk in zip(
            K_list, e, D_list, V_o_list, velocity_desired.tolist())])
        # Eq. (26) plus the null-space damping, both through Lambda_c, with one solve:
        # F + F_null = Lambda_c (J_o X_6 - Jdot_o v + A_d - J_o X_7) - restoring
        # (h_c = Lambda_c (J_o X_6 - Jdot_o v), F_null = -Lambda_c J_o X_7, N^T as before).
        task = grasp.solve(JX[:, :6], JX[:, 6] - Jdot_o_v + acceleration_desired - JX[:, 7])
        F_total = task - restoring
        u_u = J_o.T @ F_total + tau_0
        tau_u = P @ u_u

        # --- Predicted motion and contact load (no force sensor) -------------------------------
        # qdd = M_c^{-1} (P tau - P h_a + Pdot v), with P tau = P J_o^T (F + F_null) + P tau_0,
        # plus M_c^{-1} P J_o^T F_ext for the push's own effect on the motion.
        if c.estimate_external_wrench:
            qdd = X_J @ task + X[:, 7] - X[:, 6]  # F_total + F_ext = task
            # Vdot_o = J_o qdd + Jdot_o v = (J_o X_J) task + J_o (X_7 - X_6) + Jdot_o v, and
            # J_o X_J task = J_o X_6 - Jdot_o v + A_d - J_o X_7 by the solve above, so the
            # predicted box acceleration is the commanded one: with the push estimated as the
            # balance of the impedance, the box is predicted to follow A_d exactly.
            F_box = M_o @ acceleration_desired + b_o - restoring
        else:
            qdd = X_J @ F_total + X[:, 7] - X[:, 6]
            F_box = M_o @ (J_o @ qdd + Jdot_o_v) + b_o
        lam_0 = Gt_pinv.T @ F_box  # G^+ F_box = G^T (G G^T)^{-1} F_box
        N = self._N  # grasp.internal_wrench_basis: only -[p_1 - p_2]x changes
        N[6, 4], N[6, 5], N[7, 3], N[7, 5], N[8, 3], N[8, 4] = -dz, dy, dz, -dx, -dy, dx
        N = N.copy()  # returned in the terms
        a = I_P @ (M @ qdd + h + J.T @ lam_0)
        B = J.T @ N

        # --- Constrained part u1^c (eq. 27) ---------------------------------------------------
        Rt = self._Rt  # blkdiag(R_1^T, R_1^T, R_2^T, R_2^T): world -> contact-frame axes
        Rt[0:3, 0:3] = Rt[3:6, 3:6] = R_1.T
        Rt[6:9, 6:9] = Rt[9:12, 9:12] = R_2.T
        ok = self._solve_contact_program(a, B, Rt @ N, Rt @ lam_0)
        xi = self._program_solver.xi
        # a is already (I - P)(...), and B = J^T N lies in range(J_rel^T) = range(I - P) (an
        # internal wrench only loads the constraint), so (I - P)(a + B xi) = a + B xi.
        tau_c = a + B @ xi
        tau = tau_u + tau_c

        lam = lam_0 + N @ xi
        return ControllerTerms(
            tau=tau, tau_unconstrained=tau_u, tau_constrained=tau_c, P=P, J=J, G=G, N=N,
            M_c=M_c, J_o=J_o, F_box=F_box, xi=xi.copy(), wrenches_world=lam,
            wrenches_contact=Rt @ lam, solver_ok=ok,
        )

    def _update_desired_rotation(self, q_d: list) -> None:
        """Convert the desired quaternion when it changes (it is piecewise constant: HOLD,
        SETTLE), for both tick paths."""
        if q_d != self._q_d:
            self._q_d, self._R_d = q_d, quaternion_to_rotation(q_d)
            self._R_d_matrix = np.array(self._R_d).reshape(3, 3)

    # Where K (6) and D (6) sit in projected_id_kernel.pack_constants' array: after the box
    # inertia (3), its mass (1) and gravity (3).
    _K_SLICE, _D_SLICE = slice(7, 13), slice(13, 19)

    def _constants(self, impedance_scale) -> np.ndarray:
        """The kernel's constants, with K and D scaled by ``impedance_scale`` (None: as built).
        The scale changes a few times a run, so the scaled copy of the last one is kept (a pure
        function of the input: a memo, not state) and checked and made only on a change."""
        if impedance_scale is None:
            return self._kernel_constants
        key = tuple(np.asarray(impedance_scale, dtype=float).tolist())
        memo = self._scaled_constants
        if memo is not None and memo[0] == key:
            return memo[1]
        scale = self._checked_scale(impedance_scale)
        const = self._kernel_constants.copy()
        const[self._K_SLICE] *= scale
        const[self._D_SLICE] *= scale
        self._scaled_constants = (key, const)
        return const

    @staticmethod
    def _checked_scale(impedance_scale) -> np.ndarray:
        scale = np.asarray(impedance_scale, dtype=float)
        if scale.shape != (6,) or not np.all((scale >= 0.0) & (scale <= 1.0)):
            raise ValueError(f"ProjectedInverseDynamicsController: impedance_scale must be 6 factors in [0, 1], "
                             f"got {impedance_scale!r}")
        return scale

    @staticmethod
    def _optional(port, context) -> np.ndarray:
        return port.Eval(context) if port.HasValue(context) else np.zeros(6)

    def _solve_contact_program(self, a, B, A, w0) -> bool:
        """Solve this tick's program for xi (left in ``program_solver.xi``); keeps the last good
        xi (and returns False) if it is infeasible or the solver fails.  The contact-frame
        wrenches (12, both contacts) are ``A xi + w0``."""
        c = self._config
        Q = b = None  # the internal-wrench cost is constant (set once)
        if c.cost != "internal_wrench":
            BtB = B.T @ B
            Q = 2.0 * (BtB + 1e-9 * np.trace(BtB) * np.eye(6))
            b = 2.0 * (B.T @ a) if c.cost == "constrained_torque" else self._zeros6
        return self._program_solver.solve(Q, b, A, w0)
