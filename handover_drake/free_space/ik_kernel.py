"""The centralized IK's acceleration solve, compiled with Numba.

:meth:`CentralizedIK.solve <handover_drake.free_space.centralized_ik.CentralizedIK.solve>` is the
readable statement of one IK tick (numpy).  The system's periodic tick uses
:func:`ik_acceleration` instead: the same operations after Drake's kinematics (the paddles'
Jacobians, biases, rotations and positions), compiled, so the tick's ~50 small numpy calls become
one call.  The tests hold the two to 1e-9, with joint bounds active and not.

The problem (per tick, at the IK's own state q, v)::

    minimise  |W (J x + Jdot v - a_task)|^2 + lambda^2 |x - x_posture|^2
    subject to lo <= x <= hi   (acceleration, velocity and position limits over one tick)

solved by Cholesky on the unconstrained optimum, then by fixing the violated bounds and
re-solving the free joints until none is violated.

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``); a cache
holding an edited callee's old code is deleted before use, and ``handover-drake compile``
deletes every cache first.
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.kernel_mode import kernel
from handover_drake.rotations_kernel import quaternion_multiply, quaternion_to_rotation, rotation_error

SCALARS = 9
"""Leading scalars of :func:`pack_constants`: kp_rot, kd_rot, kp_pos, kd_pos, k_null, d_null,
lambda^2, a_max, dt."""


def pack_constants(kp_rot, kd_rot, kp_pos, kd_pos, k_null, d_null, lambda2, a_max, dt,
                   w2, q_posture, q_lo, q_hi, v_max) -> np.ndarray:
    """The ``const`` argument of :func:`ik_acceleration`: the scalars of :data:`SCALARS`, then
    the task weights W^2 (12) and, per joint, the posture, the position limits and the velocity
    limit (4 n)."""
    return np.concatenate(([kp_rot, kd_rot, kp_pos, kd_pos, k_null, d_null, lambda2, a_max, dt],
                           w2, q_posture, q_lo, q_hi, v_max)).astype(float)


@kernel
def _solve_spd(H, g):  # pragma: no cover (compiled)
    """H^{-1} g for symmetric positive definite H (Cholesky)."""
    L = np.linalg.cholesky(H)
    n = g.shape[0]
    y = np.empty(n)
    for i in range(n):
        s = g[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


@kernel
def ik_acceleration(J, jdotv, R, p, q, v, p_d, quat_d, V_d, A_d, const):  # pragma: no cover
    """The joint acceleration x of one IK tick at (q, v).

    Args:
        J (12 x n), jdotv (12): both paddles' spatial Jacobians and Jdot v (world).
        R (2 x 3 x 3), p (2 x 3): the paddles' rotations and positions.
        q, v (n): the IK's joint state.
        p_d (6), quat_d (8), V_d (12), A_d (12): the desired paddle positions, orientations
            (wxyz each), spatial velocities and accelerations.
        const: :func:`pack_constants`.
    """
    n = q.shape[0]
    kp_rot, kd_rot, kp_pos, kd_pos = const[0], const[1], const[2], const[3]
    k_null, d_null, lambda2, a_max, dt = const[4], const[5], const[6], const[7], const[8]
    w2 = const[SCALARS:SCALARS + 12]
    base = SCALARS + 12
    q_posture, q_lo = const[base:base + n], const[base + n:base + 2 * n]
    q_hi, v_max = const[base + 2 * n:base + 3 * n], const[base + 3 * n:base + 4 * n]

    # The task acceleration: feed-forward plus PD on orientation and position, per paddle.
    V = J @ v
    b = A_d.copy()
    for i in range(2):
        r = 6 * i
        e = rotation_error(quaternion_to_rotation(quat_d[4 * i:4 * i + 4]), R[i].ravel())
        for k in range(3):
            b[r + k] += kd_rot * (V_d[r + k] - V[r + k]) + kp_rot * e[k]
        if kp_pos != 0.0 or kd_pos != 0.0:
            for k in range(3):
                t = r + 3 + k
                b[t] += kd_pos * (V_d[t] - V[t]) + kp_pos * (p_d[3 * i + k] - p[i, k])
    b -= jdotv
    x_post = k_null * (q_posture - q) - d_null * v

    # Bounds on x for this tick: braking bound sqrt(2 a d) and d / dt, so that one tick never
    # steps past a position limit; where a limit is already violated the velocity bound wins.
    lo = np.empty(n)
    hi = np.empty(n)
    for j in range(n):
        d_hi = max(q_hi[j] - q[j], 0.0)
        d_lo = max(q[j] - q_lo[j], 0.0)
        v_hi = min(min(v_max[j], math.sqrt(2.0 * a_max * d_hi)), d_hi / dt)
        v_lo = max(max(-v_max[j], -math.sqrt(2.0 * a_max * d_lo)), -d_lo / dt)
        hi[j] = min(a_max, (v_hi - v[j]) / dt)
        lo[j] = max(-a_max, (v_lo - v[j]) / dt)
        if lo[j] > hi[j]:
            lo[j] = hi[j] = min(max(0.0, (v_lo - v[j]) / dt), (v_hi - v[j]) / dt)

    JtW = J.T * w2
    H = JtW @ J
    for j in range(n):
        H[j, j] += lambda2
    g = JtW @ b + lambda2 * x_post
    x = _solve_spd(H, g)
    free = np.ones(n, np.bool_)
    for _ in range(n):
        any_over = False
        for j in range(n):
            if free[j] and (x[j] > hi[j] or x[j] < lo[j]):
                x[j] = min(max(x[j], lo[j]), hi[j])
                free[j] = False
                any_over = True
        if not any_over:
            break
        idx = np.nonzero(free)[0]
        m = idx.shape[0]
        if m == 0:
            break
        H_ff = np.empty((m, m))
        g_f = np.empty(m)
        for a in range(m):
            s = g[idx[a]]
            for j in range(n):
                if not free[j]:
                    s -= H[idx[a], j] * x[j]
            g_f[a] = s
            for c in range(m):
                H_ff[a, c] = H[idx[a], idx[c]]
        x_f = _solve_spd(H_ff, g_f)
        for a in range(m):
            x[idx[a]] = x_f[a]
    return x


@kernel
def tick_outputs(q, v, a, J, jdotv, p, quat, dt, x_new, eep, eev, eea, eeq):  # pragma: no cover
    """What a tick writes after its acceleration ``a``: the new state x_new = [q+, v+] (semi-
    implicit Euler, v+ = v + dt a, q+ = q + dt v+), and the commanded end-effector state at the
    end of the tick to first order in dt (no second kinematics pass): V+ = J v+ + dt Jdot v,
    p+ = p + dt v+_lin (eep, eev), A = J a + Jdot v (eea), and the orientations
    q+ = q + dt/2 [0, w+] q, normalised (eeq)."""
    n = q.shape[0]
    for i in range(n):
        v_next = v[i] + dt * a[i]
        x_new[n + i] = v_next
        x_new[i] = q[i] + dt * v_next
    half_dt = 0.5 * dt
    for arm in range(2):
        r = 6 * arm
        V = np.empty(6)
        for k in range(6):
            s_v, s_a = 0.0, 0.0
            for j in range(n):
                s_v += J[r + k, j] * x_new[n + j]
                s_a += J[r + k, j] * a[j]
            V[k] = s_v + dt * jdotv[r + k]
            if k >= 3:
                eev[3 * arm + k - 3] = V[k]
                eep[3 * arm + k - 3] = p[arm, k - 3] + dt * V[k]
                eea[3 * arm + k - 3] = s_a + jdotv[r + k]
        nw, nx, ny, nz = quaternion_multiply((1.0, half_dt * V[0], half_dt * V[1], half_dt * V[2]), quat[arm])
        norm = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        eeq[4 * arm], eeq[4 * arm + 1], eeq[4 * arm + 2], eeq[4 * arm + 3] = nw / norm, nx / norm, ny / norm, nz / norm
