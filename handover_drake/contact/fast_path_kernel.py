"""The dedicated solver's fast path, compiled with Numba: the steady grasp's program in about a
microsecond.

:class:`~handover_drake.contact.internal_wrench_solver.DedicatedContactSolver` calls
:func:`solve_fast_path` once per tick with the last certified active set.  The fast path applies
when no linear row is active and each friction cone is inactive or on its boundary (a box held
still).  The cones then read the internal force xi_f only (the controller's A has zero moment
columns in the cone rows), so the moment part is eliminated, xi_m = -(K xi_f + k), and Newton
runs on the 3 force variables and at most 2 cone multipliers (a 5 x 5 KKT system solved by its
Schur complement).  The point is returned only if it is *certified*: every linear row and cone
feasible, every boundary multiplier >= 0 (see the solver module for why that is the optimum).

Why compiled: the same arithmetic on Python floats took ~25 µs a tick, almost all of it
interpreter overhead on a few hundred float operations; compiled, the call costs about as much
as the call itself.  Numba caches the machine code next to this file, so only the first
process after an install compiles it (about a second).

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``); a cache
holding an edited callee's old code is deleted before use, and ``handover-drake compile``
deletes every cache first.
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.kernel_mode import kernel

BOUNDARY = 1
"""A cone on its boundary (the solver module's cone states: 0 inactive, 1 boundary, 2 apex)."""

CONST_SIZE = 28
"""Length of the per-cost constants: reduced Hessian (6 entries), reduced gradient (3), K (3 x 3,
row-major), k (3), then the limits mu_eff, reserve, f_min, f_max, gamma, d_x, d_y."""


def pack_constants(Hs, gs, K, k, limits) -> np.ndarray:
    """The ``const`` argument of :func:`solve_fast_path`: the reduced cost (from the solver's
    elimination of xi_m) and the contact limits in one float array (fewer arguments to pass)."""
    const = np.concatenate((np.asarray(Hs, float), np.asarray(gs, float), np.asarray(K, float).ravel(),
                            np.asarray(k, float),
                            [limits.mu_eff, limits.reserve, limits.f_min, limits.f_max, limits.gamma,
                             limits.d_x, limits.d_y]))
    assert const.shape == (CONST_SIZE,)
    return const


@kernel
def _symmetric_product(i11, i12, i13, i22, i23, i33, x1, x2, x3):  # pragma: no cover (compiled)
    """[[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]] @ (x1, x2, x3)."""
    return (i11 * x1 + i12 * x2 + i13 * x3, i12 * x1 + i22 * x2 + i23 * x3,
            i13 * x1 + i23 * x2 + i33 * x3)


@kernel
def solve_fast_path(A, w0, const, cone_1, cone_2, y0, beta_1, beta_2):  # pragma: no cover (compiled)
    """The program's optimum on the fast path from a warm start, or a failure.

    Args:
        A (12 x 6), w0 (12): the contact-frame wrenches w = A xi + w0.
        const: :func:`pack_constants`.
        cone_1, cone_2: the active set's cone states (0 inactive or 1 boundary; never apex).
        y0 (3): the warm start's internal force xi_f.
        beta_1, beta_2: the warm start's cone multipliers (0 for an inactive cone).

    Returns ``(certified, xi (6), beta_1, beta_2)``; xi is meaningless unless certified.
    """
    xi = np.zeros(6)
    # The cones must read xi_f only: cone k reads rows (5, 3, 4) + 6k of w, [f_z, f_x, f_y].
    for r in (5, 3, 4, 11, 9, 10):
        if A[r, 0] != 0.0 or A[r, 1] != 0.0 or A[r, 2] != 0.0:
            return False, xi, 0.0, 0.0
    h11, h12, h13, h22, h23, h33 = const[0], const[1], const[2], const[3], const[4], const[5]
    g1, g2, g3 = const[6], const[7], const[8]
    mu, reserve, f_min, f_max = const[21], const[22], const[23], const[24]
    gamma, d_x, d_y = const[25], const[26], const[27]
    # Cone rows on xi_f: U (6 x 3) and offsets v (6); cone k's rows 3k..3k+2 = (normal, x, y).
    U = np.empty((6, 3))
    v = np.empty(6)
    for c in range(2):
        base = 6 * c
        for j in range(3):
            U[3 * c, j] = mu * A[base + 5, 3 + j]
            U[3 * c + 1, j] = A[base + 3, 3 + j]
            U[3 * c + 2, j] = A[base + 4, 3 + j]
        v[3 * c] = mu * w0[base + 5] - reserve
        v[3 * c + 1] = w0[base + 3]
        v[3 * c + 2] = w0[base + 4]
    scale = 1.0 + f_max
    tol = 1e-12 * scale
    states = (cone_1, cone_2)
    beta = np.array([beta_1, beta_2])
    y1, y2, y3 = y0[0], y0[1], y0[2]
    # Per boundary cone this pass: its index, the gradient of phi_k = u_0 - |u_12|, and phi_k.
    grad_k = np.zeros(2, np.int64)
    grad_e = np.zeros((2, 3))
    grad_phi = np.zeros(2)
    converged_point = False
    for step in range(13):
        L11, L12, L13, L22, L23, L33 = h11, h12, h13, h22, h23, h33
        r1 = h11 * y1 + h12 * y2 + h13 * y3 + g1
        r2 = h12 * y1 + h22 * y2 + h23 * y3 + g2
        r3 = h13 * y1 + h23 * y2 + h33 * y3 + g3
        n_grads = 0
        converged = True
        for k in range(2):
            if states[k] != BOUNDARY:
                continue
            a1, a2, a3 = U[3 * k, 0], U[3 * k, 1], U[3 * k, 2]
            p1, p2, p3 = U[3 * k + 1, 0], U[3 * k + 1, 1], U[3 * k + 1, 2]
            q1, q2, q3 = U[3 * k + 2, 0], U[3 * k + 2, 1], U[3 * k + 2, 2]
            u0 = a1 * y1 + a2 * y2 + a3 * y3 + v[3 * k]
            u1 = p1 * y1 + p2 * y2 + p3 * y3 + v[3 * k + 1]
            u2 = q1 * y1 + q2 * y2 + q3 * y3 + v[3 * k + 2]
            nt = math.hypot(u1, u2)
            if nt < 1e-12 * scale:
                return False, xi, 0.0, 0.0  # on the cone's axis: phi is not smooth there
            t1, t2 = u1 / nt, u2 / nt
            e1, e2, e3 = a1 - t1 * p1 - t2 * q1, a2 - t1 * p2 - t2 * q2, a3 - t1 * p3 - t2 * q3
            # U_t^T t_perp: the direction of the cone's curvature in the Lagrangian's Hessian.
            c1, c2, c3 = t1 * q1 - t2 * p1, t1 * q2 - t2 * p2, t1 * q3 - t2 * p3
            bk = beta[k]
            w = bk / nt
            L11 += w * c1 * c1
            L12 += w * c1 * c2
            L13 += w * c1 * c3
            L22 += w * c2 * c2
            L23 += w * c2 * c3
            L33 += w * c3 * c3
            r1 -= bk * e1
            r2 -= bk * e2
            r3 -= bk * e3
            phi = u0 - nt
            if not abs(phi) <= tol:
                converged = False
            grad_k[n_grads] = k
            grad_e[n_grads, 0], grad_e[n_grads, 1], grad_e[n_grads, 2] = e1, e2, e3
            grad_phi[n_grads] = phi
            n_grads += 1
        # Accept a point on its own KKT residual (stationarity and boundary gaps at rounding).
        if converged and abs(r1) <= tol and abs(r2) <= tol and abs(r3) <= tol:
            converged_point = True
            break
        if step == 12:
            break
        # Inverse of the symmetric 3 x 3 Lagrangian Hessian.
        A11, A12, A13 = L22 * L33 - L23 * L23, L13 * L23 - L12 * L33, L12 * L23 - L13 * L22
        det = L11 * A11 + L12 * A12 + L13 * A13
        if not abs(det) > 1e-300:
            return False, xi, 0.0, 0.0
        s = 1.0 / det
        i11, i12, i13 = A11 * s, A12 * s, A13 * s
        i22, i23, i33 = (L11 * L33 - L13 * L13) * s, (L12 * L13 - L11 * L23) * s, (L11 * L22 - L12 * L12) * s
        # dy = Li (-r + G db), G^T dy = -phi  =>  (G^T Li G) db = G^T Li r - phi.
        Li = (i11, i12, i13, i22, i23, i33)
        z1, z2, z3 = _symmetric_product(*Li, r1, r2, r3)
        y1 -= z1
        y2 -= z2
        y3 -= z3
        if n_grads == 1:
            e1, e2, e3, phi = grad_e[0, 0], grad_e[0, 1], grad_e[0, 2], grad_phi[0]
            l1, l2, l3 = _symmetric_product(*Li, e1, e2, e3)
            s11 = e1 * l1 + e2 * l2 + e3 * l3
            if not s11 > 0.0:
                return False, xi, 0.0, 0.0
            db = (e1 * z1 + e2 * z2 + e3 * z3 - phi) / s11
            y1 += l1 * db
            y2 += l2 * db
            y3 += l3 * db
            beta[grad_k[0]] += db
        elif n_grads == 2:
            e1, e2, e3, phi = grad_e[0, 0], grad_e[0, 1], grad_e[0, 2], grad_phi[0]
            f1, f2, f3, psi = grad_e[1, 0], grad_e[1, 1], grad_e[1, 2], grad_phi[1]
            l1, l2, l3 = _symmetric_product(*Li, e1, e2, e3)
            m1, m2, m3 = _symmetric_product(*Li, f1, f2, f3)
            s11 = e1 * l1 + e2 * l2 + e3 * l3
            s12 = e1 * m1 + e2 * m2 + e3 * m3
            s22 = f1 * m1 + f2 * m2 + f3 * m3
            det2 = s11 * s22 - s12 * s12
            if not det2 > 1e-14 * (s11 * s22):
                return False, xi, 0.0, 0.0
            rhs_1 = e1 * z1 + e2 * z2 + e3 * z3 - phi
            rhs_2 = f1 * z1 + f2 * z2 + f3 * z3 - psi
            db_1 = (s22 * rhs_1 - s12 * rhs_2) / det2
            db_2 = (s11 * rhs_2 - s12 * rhs_1) / det2
            y1 += l1 * db_1 + m1 * db_2
            y2 += l2 * db_1 + m2 * db_2
            y3 += l3 * db_1 + m3 * db_2
            beta[grad_k[0]] += db_1
            beta[grad_k[1]] += db_2
    if not converged_point:
        return False, xi, 0.0, 0.0

    # The certificate: boundary multipliers >= 0, inactive cones feasible.
    cert_tol = 1e-9 * scale
    for k in range(2):
        if states[k] == BOUNDARY:
            if beta[k] < -1e-9 * (1.0 + abs(beta[k])):
                return False, xi, 0.0, 0.0
        else:
            u0 = U[3 * k, 0] * y1 + U[3 * k, 1] * y2 + U[3 * k, 2] * y3 + v[3 * k]
            u1 = U[3 * k + 1, 0] * y1 + U[3 * k + 1, 1] * y2 + U[3 * k + 1, 2] * y3 + v[3 * k + 1]
            u2 = U[3 * k + 2, 0] * y1 + U[3 * k + 2, 1] * y2 + U[3 * k + 2, 2] * y3 + v[3 * k + 2]
            if u0 - math.hypot(u1, u2) < -cert_tol:
                return False, xi, 0.0, 0.0
    # xi_m = -(K xi_f + k)
    for i in range(3):
        xi[i] = -(const[9 + 3 * i] * y1 + const[10 + 3 * i] * y2 + const[11 + 3 * i] * y3 + const[18 + i])
    xi[3], xi[4], xi[5] = y1, y2, y3
    # The linear rows, per contact (the solver's linear_rows): f_min <= f_z <= f_max,
    # |m_z| <= gamma f_z, |m_x| <= d_y f_z, |m_y| <= d_x f_z, on w = A xi + w0.
    for base in (0, 6):
        m_x = w0[base]
        m_y = w0[base + 1]
        m_z = w0[base + 2]
        f_z = w0[base + 5]
        for j in range(6):
            m_x += A[base, j] * xi[j]
            m_y += A[base + 1, j] * xi[j]
            m_z += A[base + 2, j] * xi[j]
            f_z += A[base + 5, j] * xi[j]
        if (f_z - f_min < -cert_tol or f_max - f_z < -cert_tol
                or gamma * f_z - abs(m_z) < -cert_tol or d_y * f_z - abs(m_x) < -cert_tol
                or d_x * f_z - abs(m_y) < -cert_tol):
            return False, xi, 0.0, 0.0
    return True, xi, beta[0], beta[1]
