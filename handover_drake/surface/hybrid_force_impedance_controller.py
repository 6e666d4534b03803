"""HybridForceImpedanceController: one arm's pad on a surface, by impedance along it and a set
force across it (u1), or by impedance only (u2); the other arm held at home."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.tree import JacobianWrtVariable

from handover_drake.rotations import rotation_error
from handover_drake.surface.config import SurfaceControllerConfig
from handover_drake.leaf_system import LeafSystem

MAX_TASK_INERTIA = 50.0
"""The largest eigenvalue the pad's task-space inertia may take [kg, kg m^2] (a few times the
arm's own, far from singular configurations)."""


class HybridForceImpedanceController(LeafSystem):
    """An operational-space law for the pad frame of one arm (Khatib's, with the arm's own
    inertia), hybrid across the surface in u1:

        tau = J^T W + g(q) + N M (K_q (q_home - q) - D_q v),
        W   = Lambda a,   a = [K_r e_R + D_r (w_d - w);  P_t (K e_p + D (v_d - v))]

    and in u1 the force part of W replaced across the surface: f <- P_t f - n (f_n + m_n D_n
    n.(v - v_d)), m_n = n^T Lambda_v n the pad's inertia along n

    with Lambda = (J M^-1 J^T)^-1 the pad's task-space inertia, e_p = p_d - p and e_R the
    rotation vector of R_d R^T.  With ``force_controlled`` (u1, the contact controller of paper
    Fig. 1) P_t = I - n n^T: an impedance along the surface, a damping and the set force
    ``normal_force`` f_n across it (positive pushes; no force sensor: the force is commanded
    through J^T with gravity compensated from the model), the damping towards the desired
    normal velocity (a lift off).  Without it (u2,
    free space) P_t = I and nothing is replaced: an impedance on all six axes.  The gains
    are per unit of the task's inertia ([1/s^2], [1/s]), so every direction of the pad behaves
    alike, the light wrist as the heavy shoulder.  The posture torque acts in the null space of
    the pad Jacobian (N = I - J^T Jbar^T, Jbar = M^-1 J^T Lambda, the dynamically consistent
    one); the other arm is held at home by a joint PD scaled by its mass matrix.

    Input ports:
        ``arm_state`` (28): [q_left, q_right, v_left, v_right] (the arms plant's order).
        ``pose_desired`` (7): the pad frame's desired pose, [qw qx qy qz x y z].
        ``velocity_desired`` (6): [omega; v] desired, world [rad/s, m/s].
        ``normal_force`` (1): f_n [N] (read only with ``force_controlled``).
    Output ports:
        ``tau`` (14): joint torques, left 1..7 then right 1..7 [N m].

    Parameters:
        arms_plant: the arms plant (``scene.controller_plant.make_arms_plant``).
        pad_frame: its pad frame of the working arm (``paddle_frames[arm]``).
        arm: 0 (left) or 1 (right), the working arm.
        config: the gains.
        home: the 14 joint angles of the posture (the working arm's null space) and of the
            other arm's hold.
        normal: the surface's outward normal in world.
        force_controlled: u1 (True) or u2 (False).
    """

    def __init__(self, arms_plant, pad_frame, arm: int, config: SurfaceControllerConfig, home, normal,
                 force_controlled: bool):
        super().__init__()
        config.validate()
        if arm not in (0, 1):
            raise ValueError(f"HybridForceImpedanceController: arm must be 0 or 1, got {arm!r}")
        self._plant = arms_plant
        self._context = arms_plant.CreateDefaultContext()
        self._frame = pad_frame
        self._world = arms_plant.world_frame()
        self._c = config
        self._home = np.asarray(home, dtype=float).reshape(14)
        normal = np.asarray(normal, dtype=float)
        self._n = normal / np.linalg.norm(normal)
        self._force_controlled = bool(force_controlled)
        self._P_t = np.eye(3) - np.outer(self._n, self._n) if force_controlled else np.eye(3)
        self._joints = slice(7 * arm, 7 * arm + 7)
        self._other = slice(7 * (1 - arm), 7 * (1 - arm) + 7)
        self._state = self.DeclareVectorInputPort("arm_state", 28)
        self._pose = self.DeclareVectorInputPort("pose_desired", 7)
        self._velocity = self.DeclareVectorInputPort("velocity_desired", 6)
        self._force = self.DeclareVectorInputPort("normal_force", 1)
        prerequisites = {self._state.ticket(), self._pose.ticket(), self._velocity.ticket()}
        if self._force_controlled:
            prerequisites.add(self._force.ticket())
        self.DeclareVectorOutputPort("tau", 14, self._calc_tau, prerequisites)

    def torque(self, x, pose_desired, velocity_desired, normal_force: float = 0.0) -> np.ndarray:
        """The command for arm state ``x`` (28) and the references (see the class docstring)."""
        c, plant, context = self._c, self._plant, self._context
        q, v = x[:14], x[14:]
        arm, other = self._joints, self._other
        plant.SetPositionsAndVelocities(context, x)
        X_WF = self._frame.CalcPoseInWorld(context)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, self._frame, np.zeros(3),
                                              self._world, self._world)[:, arm]
        M_all = plant.CalcMassMatrix(context)
        M = M_all[arm, arm]
        velocity = J @ v[arm]
        w, p_dot = velocity[:3], velocity[3:]
        quaternion = np.asarray(pose_desired[:4], dtype=float)
        R_d = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion))).matrix()
        e_R = np.asarray(rotation_error(R_d.ravel(), X_WF.rotation().matrix().ravel()))
        alpha = c.rotational_stiffness * e_R + c.rotational_damping * (velocity_desired[:3] - w)
        acceleration = self._P_t @ (c.translational_stiffness * (np.asarray(pose_desired[4:7]) - X_WF.translation())
                                    + c.translational_damping * (velocity_desired[3:] - p_dot))
        M_inv_Jt = np.linalg.solve(M, J.T)
        # Lambda = (J M^-1 J^T)^-1, its eigenvalues capped near a singularity (where the pad
        # cannot move along some direction and its inertia there grows without bound).
        eigenvalues, vectors = np.linalg.eigh(J @ M_inv_Jt)
        Lambda = (vectors / np.maximum(eigenvalues, 1.0 / MAX_TASK_INERTIA)) @ vectors.T
        wrench = Lambda @ np.concatenate([alpha, acceleration])
        if self._force_controlled:
            # Across the surface only the set force and a damping: the motion terms' normal
            # component (through Lambda's coupling) is taken out, so the wipe does not lift the pad.
            n = self._n
            mass = n @ Lambda[3:, 3:] @ n
            damping = mass * c.normal_damping * (n @ (p_dot - velocity_desired[3:]))
            wrench[3:] = self._P_t @ wrench[3:] - (normal_force + damping) * n
        tau = -plant.CalcGravityGeneralizedForces(context)  # g(q): what holds the arms still
        tau[arm] += J.T @ wrench
        # Posture and joint damping in the pad Jacobian's (dynamically consistent) null space.
        J_bar = M_inv_Jt @ Lambda
        null = np.eye(7) - J.T @ J_bar.T
        posture = M @ (c.posture_stiffness * (self._home[arm] - q[arm]) - c.joint_damping * v[arm])
        tau[arm] += null @ posture
        k = c.hold_stiffness
        tau[other] += M_all[other, other] @ (k * (self._home[other] - q[other]) - 2.0 * math.sqrt(k) * v[other])
        return tau

    def _calc_tau(self, context, output):
        force = self._force.Eval(context)[0] if self._force_controlled else 0.0
        output.SetFromVector(self.torque(self._state.Eval(context), self._pose.Eval(context),
                                         self._velocity.Eval(context), force))
