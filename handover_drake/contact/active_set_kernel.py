"""The dedicated contact solver's general Newton and its certificate, compiled with Numba.

:mod:`~handover_drake.contact.internal_wrench_solver` documents the method: for an active set
(linear rows held at equality, each cone inactive, on its boundary or at its apex) Newton finds
the root of the set's KKT system and the certificate checks that the root is the optimum.  The
fast path (:mod:`~handover_drake.contact.fast_path_kernel`) covers the steady grasp's sets, with
no row active; these kernels cover every set.  In Python a held box whose active set includes a
row (a pad's centre of pressure at its edge while a person pulls the box away) cost about
0.3 ms a tick; compiled, a few µs.

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``).  The
products are :mod:`~handover_drake.small_linalg`'s loops, so results equal numpy's to rounding,
not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.kernel_mode import kernel
from handover_drake.small_linalg import matmul, matvec, solve_vector

BOUNDARY, APEX = 1, 2  # internal_wrench_solver's cone states (a kernel reads only its own module's)


@kernel
def program_data(A, w0, S_blk, s0_blk, cone_scale, reserve):
    """The program in solver form from the tick's data (``internal_wrench_solver._Program``):
    rows C xi >= d (C = S A, d = s_0 - S w0), cones U xi + v (the rows [f_z, f_x, f_y] of each
    contact, scaled by [mu_eff, 1, 1], the reserve taken off f_z's), and the force scale."""
    C = matmul(S_blk, A)
    d = s0_blk - matvec(S_blk, w0)
    U = np.empty((6, A.shape[1]))
    v = np.empty(6)
    for i in range(6):
        row = (5, 3, 4, 11, 9, 10)[i]  # internal_wrench_solver.CONE_ROWS
        for j in range(A.shape[1]):
            U[i, j] = cone_scale[i] * A[row, j]
        v[i] = cone_scale[i] * w0[row]
    v[0] -= reserve
    v[3] -= reserve
    return C, d, U, v, 1.0 + np.abs(d).max()


@kernel
def newton(Q, b, C, d, U, v, scale, rows, cones, x, mult, max_steps):
    """Root of the KKT system of the active set (``rows``: the active rows' indices, ``cones``:
    the two cones' states) from (x, mult), in at most ``max_steps`` Newton steps.  Returns
    (converged, x, mult, steps taken); not converged also on a singular system or a boundary
    cone on its axis (phi is not smooth there)."""
    n_rows = rows.shape[0]
    m = n_rows
    for k in range(2):
        m += 1 if cones[k] == BOUNDARY else 3 if cones[k] == APEX else 0
    C_act = np.empty((n_rows, 6))
    d_act = np.empty(n_rows)
    for j in range(n_rows):
        C_act[j] = C[rows[j]]
        d_act[j] = d[rows[j]]
    tol = 1e-13 * scale
    x, mult = x.copy(), mult.copy()
    K = np.zeros((6 + m, 6 + m))
    rhs = np.empty(6 + m)
    for step_count in range(1, max_steps + 1):
        E = np.empty((m, 6))
        e = np.empty(m)
        L = Q.copy()
        if n_rows:
            E[:n_rows] = C_act
            e[:n_rows] = matvec(C_act, x) - d_act
        i = n_rows
        for k in range(2):
            if cones[k] != BOUNDARY:
                continue
            Uk = U[3 * k : 3 * k + 3]
            u = matvec(Uk, x) + v[3 * k : 3 * k + 3]
            nt = math.hypot(u[1], u[2])
            if nt < 1e-12 * scale:
                return False, x, mult, step_count
            t1, t2 = u[1] / nt, u[2] / nt
            E[i] = Uk[0] - t1 * Uk[1] - t2 * Uk[2]
            e[i] = u[0] - nt
            c = t1 * Uk[2] - t2 * Uk[1]  # U_t^T t_perp: the cone's curvature direction
            L += (mult[i] / nt) * np.outer(c, c)
            i += 1
        for k in range(2):
            if cones[k] == APEX:
                E[i : i + 3] = U[3 * k : 3 * k + 3]
                e[i : i + 3] = matvec(U[3 * k : 3 * k + 3], x) + v[3 * k : 3 * k + 3]
                i += 3
        r = matvec(Q, x) + b - matvec(E.T, mult)
        K[:6, :6] = L
        K[:6, 6:] = -E.T
        K[6:, :6] = E
        rhs[:6] = -r
        rhs[6:] = -e
        step = solve_vector(K, rhs)
        if not np.all(np.isfinite(step)):
            return False, x, mult, step_count
        x = x + step[:6]
        mult = mult + step[6:]
        if np.abs(step[:6]).max() < tol and (m == 0 or np.abs(e).max() < 1e-9 * scale):
            return True, x, mult, step_count
    return False, x, mult, max_steps


@kernel
def certified(C, d, U, v, scale, n_rows, cones, x, mult):
    """The KKT certificate of (x, mult) for an active set with ``n_rows`` rows and ``cones``:
    every row and cone feasible, the rows' and boundary cones' multipliers >= 0, an apex cone's
    in the (self-dual) Lorentz cone.  Stationarity holds by construction (Newton's root)."""
    tol = 1e-9 * scale
    if (matvec(C, x) - d).min() < -tol:
        return False
    u = matvec(U, x) + v
    for k in range(2):
        if u[3 * k] - math.hypot(u[3 * k + 1], u[3 * k + 2]) < -tol:
            return False
    dual_tol = 1e-9 * (1.0 + np.abs(mult).max()) if mult.shape[0] else 0.0
    if n_rows and mult[:n_rows].min() < -dual_tol:
        return False
    i = n_rows
    for k in range(2):
        if cones[k] == BOUNDARY:
            if mult[i] < -dual_tol:
                return False
            i += 1
    for k in range(2):
        if cones[k] == APEX:
            if mult[i] - math.hypot(mult[i + 1], mult[i + 2]) < -dual_tol:
                return False
            i += 3
    return True


# ----------------------------------------------------------------------------------------------
# The interior-point search's centering step (primal log barrier)


@kernel
def _barrier_terms(C, d, U, v, x):
    """(strictly inside, slacks C x - d, cone vectors U x + v, the cones' determinants)."""
    s = matvec(C, x) - d
    u = matvec(U, x) + v
    q0 = u[0] * u[0] - u[1] * u[1] - u[2] * u[2]
    q1 = u[3] * u[3] - u[4] * u[4] - u[5] * u[5]
    inside = s.min() > 0.0 and u[0] > 0.0 and u[3] > 0.0 and q0 > 0.0 and q1 > 0.0
    return inside, s, u, q0, q1


@kernel
def _barrier_value(Q, has_q, b, t, x, s, q0, q1):
    """t f(x) - sum log(slacks) - sum log(cone determinants); f = 1/2 x^T Q x + b^T x (b^T x
    without Q)."""
    f = b @ x
    if has_q:
        f += 0.5 * (x @ matvec(Q, x))
    return t * f - np.log(s).sum() - math.log(q0) - math.log(q1)


@kernel
def _max_step(C, U, dx, s, u):
    """The largest alpha with x + alpha dx still inside every row and cone (inf if none)."""
    alpha = math.inf
    ds = matvec(C, dx)
    for i in range(ds.shape[0]):
        if ds[i] < 0.0:
            alpha = min(alpha, -s[i] / ds[i])
    du = matvec(U, dx)
    for k in range(2):
        u0, u1, u2 = u[3 * k], u[3 * k + 1], u[3 * k + 2]
        d0, d1, d2 = du[3 * k], du[3 * k + 1], du[3 * k + 2]
        # q(a) = u0(a)^2 - |u12(a)|^2 = q0 + 2 b1 a + a2 a^2 > 0 and u0(a) > 0.
        q0 = u0 * u0 - u1 * u1 - u2 * u2
        b1 = u0 * d0 - u1 * d1 - u2 * d2
        a2 = d0 * d0 - d1 * d1 - d2 * d2
        if d0 < 0.0:
            alpha = min(alpha, -u0 / d0)
        if abs(a2) < 1e-300:
            if b1 < 0.0:
                alpha = min(alpha, -q0 / (2.0 * b1))
            continue
        disc = b1 * b1 - a2 * q0
        if disc < 0.0:
            continue  # q never reaches 0 (a2 > 0 here)
        root = math.sqrt(disc)
        for r in ((-b1 - root) / a2, (-b1 + root) / a2):
            if r > 0.0:
                alpha = min(alpha, r)
    return alpha


@kernel
def center_step(Q, has_q, b, C, d, U, v, t, x):
    """One damped Newton step on t f(x) - sum log(slacks) - sum log(cone determinants) from a
    strictly feasible x (n variables: the program's 6, or phase I's 7 with its cost b^T x,
    ``has_q`` False).  Returns (x, finished): finished when no step improves (the centre)."""
    n = x.shape[0]
    _, s, u, q0, q1 = _barrier_terms(C, d, U, v, x)
    value = _barrier_value(Q, has_q, b, t, x, s, q0, q1)
    inv_s = 1.0 / s
    grad = t * b - matvec(C.T, inv_s)
    H = np.zeros((n, n))
    for r in range(C.shape[0]):  # C^T diag(1 / s^2) C
        w = inv_s[r] * inv_s[r]
        for i in range(n):
            a = w * C[r, i]
            if a != 0.0:
                for j in range(n):
                    H[i, j] += a * C[r, j]
    if has_q:
        grad += t * matvec(Q, x)
        H += t * Q
    # Cones: -log(u^T J u) has gradient -2 U^T J u / q, Hessian U^T (4 Ju Ju^T / q^2 -
    # 2 J / q) U, J = diag(1, -1, -1).
    for k in range(2):
        inv_q = 1.0 / (q0 if k == 0 else q1)
        Uk = U[3 * k : 3 * k + 3]
        g = u[3 * k] * Uk[0] - u[3 * k + 1] * Uk[1] - u[3 * k + 2] * Uk[2]  # U_k^T J u_k
        grad -= 2.0 * inv_q * g
        H += 4.0 * inv_q * inv_q * np.outer(g, g)
        H -= 2.0 * inv_q * (np.outer(Uk[0], Uk[0]) - np.outer(Uk[1], Uk[1]) - np.outer(Uk[2], Uk[2]))
    trace = 0.0
    for i in range(n):
        trace += H[i, i]
    for i in range(n):
        H[i, i] += 1e-14 * trace / n
    dx = -solve_vector(H, grad)
    if not np.all(np.isfinite(dx)):
        return x, True
    decrement = -(grad @ dx)
    if decrement < 1e-10:
        return x, True
    step = min(1.0, 0.99 * _max_step(C, U, dx, s, u))
    while True:  # backtracking: stay strictly inside, Armijo decrease
        x_new = x + step * dx
        inside, s_new, _, q0_new, q1_new = _barrier_terms(C, d, U, v, x_new)
        if inside and _barrier_value(Q, has_q, b, t, x_new, s_new, q0_new, q1_new) <= value - 0.25 * step * decrement:
            return x_new, False
        step *= 0.5
        if step < 1e-12:
            return x, True
