"""Two-contact grasp algebra for the projected inverse dynamics controller (paper Appendix B).

Pure numpy, no Drake import, so the identities can be checked (and reused offline) on their own.

Conventions (Drake's): a spatial velocity (twist) is ``[omega; v]`` and a spatial force (wrench)
is ``[torque; force]``, both expressed in the world frame W.  Contact i sits at the origin of
paddle i's ``paddle_contact`` frame, C_i, at world position ``p_i``; the box frame origin O (its
centre of mass) is at ``p_O``.  ``lambda_i`` is the wrench paddle i applies ON THE BOX, at C_i.

- Grasp matrix (eq. 24's G, 6 x 12): the box wrench about O is ``G @ [lambda_1; lambda_2]`` with
  ``G_i = [[I, [r_i]x], [0, I]]``, ``r_i = p_i - p_O``.  Its transpose maps the box twist at O to
  the two contact-point twists of a rigid grasp.
- Constraint Jacobian (eq. 24): ``J_c = (I - G^+ G) J`` with ``J`` the 12 x 14 stack of the two
  paddle-frame spatial Jacobians (``blkdiag(J_1, J_2)`` in the paper, whose per-arm blocks are
  the non-zero columns of the rows of each paddle).  ``J_c qdot = 0`` says the two paddle twists
  are those of one rigid body: the paddles do not move relative to each other.
- The same null space is spanned by the 6 x 14 *relative* Jacobian of paddle 2 measured in
  paddle 1 (:func:`relative_jacobian`), which has full row rank where J_c (12 rows, rank 6) does
  not.  Both give the same orthogonal projector ``P = I - J_c^+ J_c`` (eq. 19); the controller
  uses the full-row-rank form because it needs one 6 x 6 solve instead of an SVD, and the tests
  check that the two agree.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "skew",
    "cross",
    "grasp_matrix",
    "internal_wrench_basis",
    "constraint_jacobian",
    "projection_from_constraint",
    "relative_jacobian",
    "relative_bias",
    "projection_from_relative",
    "constrained_inertia",
    "box_jacobian",
    "solve",
    "solve_spd",
]


# Small dense solves.  np.linalg.solve costs ~5-8 µs of Python-side checks for a 6 x 6 system;
# the LAPACK drivers themselves take ~1-2 µs, and the controller does several per tick.
def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A^{-1} B by LU (LAPACK dgesv); raises ``np.linalg.LinAlgError`` if A is singular."""
    _, _, X, info = lapack.dgesv(A, B)
    if info != 0:
        raise np.linalg.LinAlgError("Singular matrix")
    return X


def solve_spd(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A^{-1} B for a symmetric positive definite A by Cholesky (LAPACK dposv); falls back to LU
    if A is not numerically positive definite."""
    _, X, info = lapack.dposv(A, B)
    return X if info == 0 else solve(A, B)


def skew(v) -> np.ndarray:
    """[v]x, the 3 x 3 matrix with ``skew(v) @ w == np.cross(v, w)``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross(a, b) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~40 µs a call on small arrays; this ~2 µs)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def grasp_matrix(p_contacts, p_O) -> np.ndarray:
    """G (6 x 12) for contacts at ``p_contacts`` (2 x 3, world) about the box origin ``p_O``.

    ``G @ [lambda_1; lambda_2]`` is the total wrench on the box about O; each lambda_i is a
    ``[torque; force]`` wrench applied at contact i, in world axes.
    """
    G = np.zeros((6, 12))
    for i, p in enumerate(p_contacts):
        c = 6 * i
        G[:3, c : c + 3] = np.eye(3)
        G[:3, c + 3 : c + 6] = skew(np.asarray(p) - p_O)
        G[3:, c + 3 : c + 6] = np.eye(3)
    return G


def internal_wrench_basis(p_1, p_2) -> np.ndarray:
    """N (12 x 6) with G N = 0: ``N @ xi`` applies the wrench xi at contact 1 and the opposite
    wrench (shifted to contact 2) at contact 2, so nothing reaches the box's motion.  Only the
    contact separation enters (the internal wrenches do not depend on where O is).

    xi is expressed at C_1 in world axes; its force along the line C_1 -> C_2 is the squeeze.
    """
    N = np.zeros((12, 6))
    N[:6, :] = np.eye(6)
    # lambda_2 = -G_2^{-1} G_1 xi, with G_2^{-1} G_1 = [[I, [p_1 - p_2]x], [0, I]].
    N[6:, :] = -np.eye(6)
    N[6:9, 3:6] = -skew(np.asarray(p_1) - np.asarray(p_2))
    return N


def constraint_jacobian(G: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Eq. (24): ``J_c = (I - G^+ G) J`` (12 x n, rank 6 for a non-degenerate grasp)."""
    return J - np.linalg.pinv(G) @ (G @ J)


def projection_from_constraint(J_c: np.ndarray, rcond: float = 1e-10) -> np.ndarray:
    """``P = I - J_c^+ J_c`` (eq. 19) by SVD pseudo-inverse; works for rank-deficient J_c."""
    return np.eye(J_c.shape[1]) - np.linalg.pinv(J_c, rcond=rcond) @ J_c


def relative_jacobian(J_1: np.ndarray, J_2: np.ndarray, p_1, p_2) -> np.ndarray:
    """Jacobian (6 x n) of the spatial velocity of contact frame 2 measured in contact frame 1,
    expressed in world axes: ``[omega_2 - omega_1; v_2 - v_1 - omega_1 x (p_2 - p_1)]``.

    ``J_1``, ``J_2`` are the paddle frames' spatial Jacobians in the world (6 x n each)."""
    J_rel = J_2 - J_1
    J_rel[3:, :] += skew(np.asarray(p_2) - np.asarray(p_1)) @ J_1[:3, :]
    return J_rel


def relative_bias(bias_1, bias_2, V_1, V_2, p_1, p_2) -> np.ndarray:
    """``d/dt(J_rel) qdot`` (6): the world-frame time derivative of :func:`relative_jacobian`'s
    velocity at zero joint acceleration, from each paddle's bias spatial acceleration
    (``Jdot qdot``, 6) and spatial velocity ``V_i = J_i qdot`` (6).

    d/dt [v_2 - v_1 - w_1 x d] = a_2 - a_1 - alpha_1 x d - w_1 x (v_2 - v_1), d = p_2 - p_1.
    """
    d = np.asarray(p_2) - np.asarray(p_1)
    b = np.asarray(bias_2) - np.asarray(bias_1)
    b[3:] -= cross(bias_1[:3], d) + cross(V_1[:3], V_2[3:] - V_1[3:])
    return b


def projection_from_relative(J_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, J_rel^+)``: the projector onto the null space of the full-row-rank relative
    Jacobian, ``P = I - J_rel^T (J_rel J_rel^T)^{-1} J_rel``, and the pseudo-inverse used for it
    (``Pdot qdot = -J_rel^+ (Jdot_rel qdot)`` on the constraint manifold)."""
    pinv = solve_spd(J_rel @ J_rel.T, J_rel).T
    return np.eye(J_rel.shape[1]) - pinv @ J_rel, pinv


def constrained_inertia(P: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Eq. (22): ``M_c = P M + I - P`` (full rank for M SPD and P a projector)."""
    return P @ M + np.eye(M.shape[0]) - P


def box_jacobian(G: np.ndarray, J: np.ndarray) -> np.ndarray:
    """J_o (6 x n) = (G^T)^+ J: the box twist at O from the two paddle twists (least squares
    over the two contacts; exact while the grasp is rigid, where both agree)."""
    return solve_spd(G @ G.T, G @ J)
