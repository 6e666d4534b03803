"""The projected inverse dynamics tick's algebra (eqs. 19-27 up to the contact program), compiled
with Numba.

:meth:`ProjectedInverseDynamicsController.evaluate
<handover_drake.contact.projected_inverse_dynamics_controller.ProjectedInverseDynamicsController.evaluate>`
is the readable statement of the controller: numpy, one named term per equation, and every term
returned (``ControllerTerms``) for the tests.  Its output ports, called at 1 kHz, use
:func:`projected_id_terms` instead: the same operations in the same order, on the dynamics terms
Drake computes (M, h, the paddles' Jacobians, biases and poses), but compiled, so the ~40 small
numpy calls of a tick (a microsecond or more each, whatever their size) become one call; its
products and solves are the loops of :mod:`handover_drake.small_linalg`.  The
tests hold the two to 1e-9 on random grasp states, and the closed loop on the hand-over's
metrics.

What it returns is what the rest of the tick needs: the unconstrained torque tau_u (eqs. 22-26),
a = (I - P)(M qdd + h + J^T lambda_0), B = J^T N, and the program's data A = R^T N and
w0 = R^T lambda_0 (contact-frame wrenches w = A xi + w0), so that after eq. (27) gives xi the
torque is tau = tau_u + a + B xi and the contact-frame wrenches are w0 + A xi.

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``); a cache
holding an edited callee's old code is deleted before use, and ``handover-drake compile``
deletes every cache first.
"""

from __future__ import annotations

import numpy as np

from handover_drake.kernel_mode import kernel
from handover_drake.rotations_kernel import quaternion_to_rotation, rotation_error
from handover_drake.small_linalg import matmul, matvec, solve, solve_vector

CONST_SIZE = 21
"""Length of :func:`pack_constants`: box inertia (3, principal, body axes), box mass, gravity (3),
the box impedance's K (6) and D (6), the null-space damping, and 1.0 if the external wrench is
estimated (else 0.0)."""


def pack_constants(box_inertia, box_mass, gravity, K, D, null_space_damping, estimate_external_wrench):
    """The ``const`` argument of :func:`projected_id_terms`, from the controller's configuration."""
    const = np.concatenate((np.asarray(box_inertia, float), [float(box_mass)], np.asarray(gravity, float),
                            np.asarray(K, float), np.asarray(D, float),
                            [float(null_space_damping), 1.0 if estimate_external_wrench else 0.0]))
    assert const.shape == (CONST_SIZE,)
    return const


@kernel
def _skew_into(S, row, col, x, y, z):  # pragma: no cover (compiled)
    """Write [(x, y, z)]x into S[row:row+3, col:col+3]."""
    S[row, col + 1], S[row, col + 2] = -z, y
    S[row + 1, col], S[row + 1, col + 2] = z, -x
    S[row + 2, col], S[row + 2, col + 1] = -y, x


@kernel
def projected_id_terms(M, h, J, bias, X_1, X_2, v, box_pose, pose_desired, velocity_desired,
                       acceleration_desired, R_d, G_template, N_template, const):  # pragma: no cover
    """One tick's terms up to eq. (27) (module docstring).

    Args:
        M (14 x 14), h (14): the arms' mass matrix and bias term without gravity (C v - tau_g).
        J (12 x 14), bias (12): the paddles' spatial Jacobians and Jdot v, [paddle 1; paddle 2],
            each [angular; linear], world axes, at the paddle contact points.
        X_1, X_2 (3 x 4): the paddle contact frames' poses [R | p] in world.
        v (14): joint velocities.
        box_pose (7), pose_desired (7): [qw qx qy qz x y z], measured and desired.
        velocity_desired, acceleration_desired (6): the box's desired twist and its derivative.
        R_d (3 x 3): the desired orientation as a rotation matrix.
        G_template (6 x 12), N_template (12 x 6): the grasp matrix and internal wrench basis with
            zero lever arms (their skew blocks are filled here).
        const: :func:`pack_constants`.

    Returns ``(tau_u, a, B, A, w0)`` (module docstring).
    """
    n = M.shape[0]
    I0, I1, I2, mass = const[0], const[1], const[2], const[3]
    g = const[4:7]
    K, D = const[7:13], const[13:19]
    null_damping, estimate = const[19], const[20] != 0.0
    p1x, p1y, p1z = X_1[0, 3], X_1[1, 3], X_1[2, 3]
    p2x, p2y, p2z = X_2[0, 3], X_2[1, 3], X_2[2, 3]
    V = matvec(J, v)
    w1x, w1y, w1z = V[0], V[1], V[2]
    v1x, v1y, v1z = V[3], V[4], V[5]
    v2x, v2y, v2z = V[9], V[10], V[11]

    # Constraint projection (eqs. 19, 24): J_rel = [[-I, 0, I, 0], [[d]x, -I, 0, I]] J,
    # P = I - J_rel^+ J_rel with J_rel^+ = J_rel^T (J_rel J_rel^T)^{-1}.
    dx, dy, dz = p2x - p1x, p2y - p1y, p2z - p1z
    T = np.zeros((6, 12))
    for i in range(3):
        T[i, i] = -1.0
        T[3 + i, 3 + i] = -1.0
    for i in range(6):
        T[i, 6 + i] = 1.0
    _skew_into(T, 3, 0, dx, dy, dz)
    J_rel = matmul(T, J)
    J_rel_pinv = np.ascontiguousarray(solve(matmul(J_rel, J_rel.T), J_rel).T)
    I_P = matmul(J_rel_pinv, J_rel)
    P = np.eye(n) - I_P
    # Jdot_rel v = b_2 - b_1 - alpha_1 x d - w_1 x (v_2 - v_1) (linear rows).
    a1x, a1y, a1z = bias[0], bias[1], bias[2]
    ux, uy, uz = v2x - v1x, v2y - v1y, v2z - v1z
    rel_bias = np.empty(6)
    rel_bias[0], rel_bias[1], rel_bias[2] = bias[6] - bias[0], bias[7] - bias[1], bias[8] - bias[2]
    rel_bias[3] = (bias[9] - bias[3]) - ((a1y * dz - a1z * dy) + (w1y * uz - w1z * uy))
    rel_bias[4] = (bias[10] - bias[4]) - ((a1z * dx - a1x * dz) + (w1z * ux - w1x * uz))
    rel_bias[5] = (bias[11] - bias[5]) - ((a1x * dy - a1y * dx) + (w1x * uy - w1y * ux))
    minus_Pdot_v = matvec(J_rel_pinv, rel_bias)

    # Box task: G, J_o = (G^T)^+ J, Jdot_o v, the box's inertia in world axes.
    pOx, pOy, pOz = box_pose[4], box_pose[5], box_pose[6]
    R_rows = quaternion_to_rotation(box_pose[:4])
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = R_rows[3 * i + j]
    r1x, r1y, r1z = p1x - pOx, p1y - pOy, p1z - pOz
    r2x, r2y, r2z = p2x - pOx, p2y - pOy, p2z - pOz
    G = G_template.copy()
    _skew_into(G, 0, 3, r1x, r1y, r1z)
    _skew_into(G, 0, 9, r2x, r2y, r2z)
    Gt_pinv = solve(matmul(G, G.T), G)  # (G^T)^+ = (G G^T)^{-1} G, 6 x 12
    J_o = matmul(Gt_pinv, J)
    V_o = matvec(J_o, v)
    wx, wy, wz = V_o[0], V_o[1], V_o[2]
    # d/dt (G^T)^+ on a rigid twist field: + [0; (w x r_i) x w] per contact.
    corrected = bias.copy()
    for k in (3, 9):
        if k == 3:
            rx, ry, rz = r1x, r1y, r1z
        else:
            rx, ry, rz = r2x, r2y, r2z
        cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
        corrected[k] += cy * wz - cz * wy
        corrected[k + 1] += cz * wx - cx * wz
        corrected[k + 2] += cx * wy - cy * wx
    Jdot_o_v = matvec(Gt_pinv, corrected)
    M_o = np.zeros((6, 6))
    inertia = (I0, I1, I2)
    for i in range(3):
        for j in range(3):
            s = 0.0
            for l in range(3):
                s += R[i, l] * inertia[l] * R[j, l]
            M_o[i, j] = s
        M_o[3 + i, 3 + i] = mass
    Iwx = M_o[0, 0] * wx + M_o[0, 1] * wy + M_o[0, 2] * wz
    Iwy = M_o[1, 0] * wx + M_o[1, 1] * wy + M_o[1, 2] * wz
    Iwz = M_o[2, 0] * wx + M_o[2, 1] * wy + M_o[2, 2] * wz
    b_o = np.empty(6)
    b_o[0], b_o[1], b_o[2] = wy * Iwz - wz * Iwy, wz * Iwx - wx * Iwz, wx * Iwy - wy * Iwx
    b_o[3], b_o[4], b_o[5] = -mass * g[0], -mass * g[1], -mass * g[2]
    J_o_T = np.ascontiguousarray(J_o.T)
    M_a = M + matmul(J_o_T, matmul(M_o, J_o))
    h_a = h + matvec(J_o_T, matvec(M_o, Jdot_o_v) + b_o)

    # Unconstrained part u1^u (eqs. 22, 23, 26).
    M_c = matmul(P, M_a) + I_P
    tau_0 = h_a - null_damping * v
    rhs = np.empty((n, 8))
    rhs[:, :6] = J_o_T
    rhs[:, 6] = h_a
    rhs[:, 7] = tau_0
    rhs = matmul(P, rhs)
    rhs[:, 6] += minus_Pdot_v
    X = solve(M_c, rhs)  # M_c^{-1} [P J_o^T, P h_a - Pdot v, P tau_0]
    X_J = np.ascontiguousarray(X[:, :6])
    JX = matmul(J_o, X)
    # The box impedance: K e + D (V_o - V_d), e = [rotation vector of R R_d^T; p_O - p_d].
    ex, ey, ez = rotation_error(R_rows, R_d.ravel())
    e = np.array((ex, ey, ez, pOx - pose_desired[4], pOy - pose_desired[5], pOz - pose_desired[6]))
    restoring = K * e + D * (V_o - velocity_desired)
    # Eq. (26) and the null-space damping through Lambda_c, in one solve.
    task = solve_vector(np.ascontiguousarray(JX[:, :6]), JX[:, 6] - Jdot_o_v + acceleration_desired - JX[:, 7])
    F_total = task - restoring
    u_u = matvec(J_o_T, F_total) + tau_0
    tau_u = matvec(P, u_u)

    # Predicted motion and contact load (no force sensor).
    if estimate:
        qdd = matvec(X_J, task) + X[:, 7] - X[:, 6]
        F_box = matvec(M_o, acceleration_desired) + b_o - restoring
    else:
        qdd = matvec(X_J, F_total) + X[:, 7] - X[:, 6]
        F_box = matvec(M_o, matvec(J_o, qdd) + Jdot_o_v) + b_o
    lam_0 = matvec(Gt_pinv.T, F_box)
    N = N_template.copy()
    N[6, 4], N[6, 5], N[7, 3], N[7, 5], N[8, 3], N[8, 4] = -dz, dy, dz, -dx, -dy, dx
    J_T = np.ascontiguousarray(J.T)
    a = matvec(I_P, matvec(M, qdd) + h + matvec(J_T, lam_0))
    B = matmul(J_T, N)
    # World -> contact-frame axes: blkdiag(R_1^T, R_1^T, R_2^T, R_2^T).
    A = np.empty((12, 6))
    w0 = np.empty(12)
    for block in range(4):
        X_c = X_1 if block < 2 else X_2
        r0 = 3 * block
        for i in range(3):
            w = 0.0
            for l in range(3):
                w += X_c[l, i] * lam_0[r0 + l]
            w0[r0 + i] = w
            for j in range(6):
                s = 0.0
                for l in range(3):
                    s += X_c[l, i] * N[r0 + l, j]
                A[r0 + i, j] = s
    return tau_u, a, B, A, w0


@kernel
def torque_and_wrenches(tau_u, a, B, A, w0, xi):  # pragma: no cover (compiled)
    """After eq. (27) gave xi: (tau_u + a + B xi, w0 + A xi), the torque and the contact-frame
    wrenches.  One call instead of four numpy operations a tick."""
    return tau_u + a + matvec(B, xi), w0 + matvec(A, xi)
