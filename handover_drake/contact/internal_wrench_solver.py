"""A dedicated solver for eq. (27)'s contact program: 6 variables, 16 linear rows, 2 friction cones.

The program (as :class:`~handover_drake.contact.projected_inverse_dynamics_controller.
ProjectedInverseDynamicsController` poses it each tick)::

    minimise    1/2 xi^T Q xi + b^T xi                       (Q symmetric positive definite)
    subject to  w = A xi + w0                                 (12: [m; f] of contact 1, then 2,
                                                               each in its contact-frame axes)
                f_min <= f_z <= f_max                         (unilateral, bounded normal force)
                |m_z| <= gamma f_z                            (torsion)
                |m_x| <= d_y f_z,  |m_y| <= d_x f_z           (centre of pressure in the pad)
                |(f_x, f_y)| <= mu_eff f_z - reserve          (second-order friction cone)

for both contacts.  The 8 linear rows per contact are ``S w_k >= s_0`` (``linear_rows``); the cone
of contact k is ``u_k = (mu_eff f_z - reserve, f_x, f_y)`` in the Lorentz cone ``u_0 >= |u_1..2|``.
Q strictly convex makes the solution unique when the program is feasible.

Method: an active-set method whose subproblem is solved exactly by Newton's method.
For an *active set* (the linear rows held at equality, and per cone: inactive, on its boundary,
or at its apex) the optimum is the root of that set's KKT system::

    Q xi + b = sum_i lambda_i c_i + sum_bd beta_k grad(phi_k) + sum_apex U_k^T z_k
    c_i^T xi = d_i (active rows),  phi_k = u_k0 - |u_k12| = 0 (boundary),  u_k = 0 (apex)

(phi_k is concave and smooth off the cone's axis, so the Lagrangian's Hessian
``Q + sum beta_k |u_k12|^-1 c_k c_k^T`` stays positive definite).  Newton converges
quadratically; the point is accepted only when it is *certified* optimal: every row and cone
feasible, lambda >= 0, beta >= 0, z_k in the (self-dual) Lorentz cone.  For a strictly convex
program these KKT conditions are sufficient, so a certified point is *the* optimum to rounding
(residuals ~1e-12), not an approximation with a solver tolerance.

Which active set?  Each tick first tries the previous tick's (warm start: two or three Newton
solves, the common case in a steady grasp), then the other sets certified in the last ticks
(:class:`DedicatedContactSolver` remembers six: a held box flickers between a few).  Newton
stops on the KKT residual itself (stationarity and boundary gaps at ``1e-12`` of the force
scale), so a converged point costs one residual evaluation, not a confirming step.  When no
remembered set certifies, a primal log-barrier
interior-point method (phase I: minimise the uniform constraint violation sigma, which either
finds a strictly feasible point or certifies ``sigma* > 0``, i.e. infeasibility; phase II: the
barrier path to a duality gap of ~1e-9) locates the optimum, its active set is read off the
complementarity pairs (slack^2 < 1/t), and Newton polishes and certifies it.  If the
polish cannot certify (a degenerate, weakly active constraint), the barrier point is returned
(``method == "barrier"``, accurate to its gap).

Infeasible programs return ``ok = False`` (the controller's ``solver_ok`` = 0), as Clarabel's
unsuccessful result does.

Numpy, and Numba for the fast path's kernel (:mod:`~handover_drake.contact.fast_path_kernel`) and
the general Newton's (:mod:`~handover_drake.contact.active_set_kernel`);
no Drake import.  :class:`MathematicalProgramContactSolver` (below) poses the same
program to Clarabel (or the OSQP inscribed-pyramid variant) through Drake's MathematicalProgram;
the tests use it as the oracle and the controller keeps it selectable.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from handover_drake.contact import active_set_kernel
from handover_drake.contact.fast_path_kernel import pack_constants, solve_fast_path

__all__ = [
    "ContactLimits",
    "InternalWrenchSolution",
    "linear_rows",
    "solve_internal_wrench",
    "DedicatedContactSolver",
    "MathematicalProgramContactSolver",
]

NUM_ROWS = 16
"""Linear rows of both contacts (8 each)."""
CONE_ROWS = np.array([5, 3, 4, 11, 9, 10])
"""Rows of w read by the two cones, [f_z, f_x, f_y] of contact 1 then 2."""
INACTIVE, BOUNDARY, APEX = 0, 1, 2
"""A cone's state in an active set."""


class ContactLimits(NamedTuple):
    """The per-contact limits of the program (module docstring)."""

    mu_eff: float
    """Friction coefficient of the cone (mu / safety factor)."""
    reserve: float
    """Tangential force kept in reserve per contact [N]."""
    f_min: float
    """Least normal force [N]."""
    f_max: float
    """Largest normal force [N]."""
    gamma: float
    """Torsional coefficient [m]."""
    d_x: float
    """Centre-of-pressure half-size along x [m]."""
    d_y: float
    """Centre-of-pressure half-size along y [m]."""


def linear_rows(limits: ContactLimits) -> tuple[np.ndarray, np.ndarray]:
    """(S, s_0): the 8 linear rows ``S w >= s_0`` of one contact, w = [m; f] (8 x 6, 8).

    Order: f_z >= f_min, -f_z >= -f_max, torsion (2), CoP y-offset |m_x| <= d_y f_z (2),
    CoP x-offset |m_y| <= d_x f_z (2)."""
    g, d_x, d_y = limits.gamma, limits.d_x, limits.d_y
    S = np.array([
        [0, 0, 0, 0, 0, 1.0],
        [0, 0, 0, 0, 0, -1.0],
        [0, 0, -1.0, 0, 0, g],
        [0, 0, 1.0, 0, 0, g],
        [-1.0, 0, 0, 0, 0, d_y],
        [1.0, 0, 0, 0, 0, d_y],
        [0, -1.0, 0, 0, 0, d_x],
        [0, 1.0, 0, 0, 0, d_x],
    ])
    s_0 = np.array([limits.f_min, -limits.f_max] + [0.0] * 6)
    return S, s_0


class InternalWrenchSolution(NamedTuple):
    """What :func:`solve_internal_wrench` found."""

    ok: bool
    """True if the program is feasible and xi is its optimum."""
    xi: np.ndarray | None
    """The optimal internal wrench (6), None if infeasible."""
    objective: float
    """1/2 xi^T Q xi + b^T xi (nan if infeasible)."""
    active_rows: tuple
    """Indices (0..15) of the linear rows held at equality."""
    cone_states: tuple
    """Per cone: INACTIVE (0), BOUNDARY (1) or APEX (2)."""
    multipliers: np.ndarray | None
    """[lambda (active rows), beta (boundary cones), z (3 per apex cone)], in that order."""
    method: str
    """"warm" (the given active set certified), "barrier+newton" (certified after the
    interior-point search), "barrier" (not certifiable; the barrier point), "infeasible"."""


# ----------------------------------------------------------------------------------------------
# Program data


class _Program(NamedTuple):
    """The program in solver form: linear rows C xi >= d, cones U_k xi + v_k in L^3."""

    Q: np.ndarray
    b: np.ndarray
    C: np.ndarray  # 16 x 6
    d: np.ndarray  # 16
    U: np.ndarray  # 6 x 6: cone 1 rows 0..2, cone 2 rows 3..5
    v: np.ndarray  # 6
    scale: float   # force scale of the data [N], for tolerances


def _program(Q, b, A, w0, S_blk, s0_blk, cone_scale, reserve) -> _Program:
    C, d, U, v, scale = active_set_kernel.program_data(A, w0, S_blk, s0_blk, cone_scale, float(reserve))
    return _Program(Q, b, C, d, U, v, float(scale))


# ----------------------------------------------------------------------------------------------
# Newton on one active set's KKT system, and its certificate


NEWTON_MAX_STEPS = 15
"""Newton steps one active set gets before it is given up."""


def _newton(p: _Program, rows, cones, x, mult, max_steps=NEWTON_MAX_STEPS, budget=None):
    """Root of the KKT system of the active set (rows, cones) from (x, mult)
    (:func:`~handover_drake.contact.active_set_kernel.newton`).  Returns (x, mult) or None if
    Newton fails (singular system, cone axis, no convergence, or the step ``budget`` -- a
    one-element list of steps left, shared by a tick's work, each step taking one -- runs out)."""
    steps = max_steps if budget is None else min(max_steps, budget[0])
    if steps <= 0:
        return None
    converged, x, mult, taken = active_set_kernel.newton(
        p.Q, p.b, p.C, p.d, p.U, p.v, p.scale, np.array(rows, dtype=np.int64), np.array(cones, dtype=np.int64),
        np.asarray(x, dtype=float), np.asarray(mult, dtype=float), steps)
    if budget is not None:
        budget[0] -= taken
    return (x, mult) if converged else None


def _certified(p: _Program, rows, cones, x, mult) -> bool:
    """KKT certificate (:func:`~handover_drake.contact.active_set_kernel.certified`): primal
    feasibility of every row and cone, dual feasibility of the active set's multipliers."""
    return bool(active_set_kernel.certified(p.C, p.d, p.U, p.v, p.scale, len(rows), np.array(cones, dtype=np.int64),
                                            np.asarray(x, dtype=float), np.asarray(mult, dtype=float)))


# ----------------------------------------------------------------------------------------------
# Interior-point search (primal log barrier), used when the warm active set does not certify

_DEGREE = NUM_ROWS + 2 * 2  # barrier parameter: 1 per row, 2 per Lorentz cone


CENTER_MAX_STEPS = 60
"""Damped Newton steps one centering gets."""


def _center_step(Q, b, C, d, U, v, t, x):
    """One damped Newton step of the barrier from a strictly feasible x
    (:func:`~handover_drake.contact.active_set_kernel.center_step`; ``Q`` None: the cost is
    b^T x, phase I's).  Returns (x, finished): finished when no step improves (the centre)."""
    has_q = Q is not None
    if not has_q:
        Q = np.zeros((len(x), len(x)))
    return active_set_kernel.center_step(Q, has_q, b, C, d, U, v, float(t), np.asarray(x, dtype=float))


IDLE, PHASE_ONE, PHASE_TWO = 0, 1, 2
"""Stages of the interior-point search."""
PROGRAM_SIZE = 36 + 6 + NUM_ROWS * 6 + NUM_ROWS + 36 + 6 + 1
"""Length of a packed _Program: Q, b, C, d, U, v, scale."""
SEARCH_SIZE = 4 + 7 + PROGRAM_SIZE
"""Length of a packed search: stage, polish due, t, centering steps, iterate (7), program."""


class _Search:
    """The interior-point search (module docstring) as a resumable computation.  Phase I
    minimises the uniform constraint violation sigma over (xi, sigma) until a strictly feasible
    xi is found (or sigma* > 0 certifies infeasibility); phase II follows the barrier path,
    reading the active set and polishing it by Newton once the gap is small.  Everything it
    carries between steps is a few numbers and the program it solves (:meth:`pack`), so a
    controller can keep it in its Context and run it a bounded number of steps per tick."""

    __slots__ = ("p", "stage", "polish", "t", "steps", "y", "_phase_one_data")

    def __init__(self, p: _Program, stage, polish, t, steps, y):
        self.p, self.stage, self.polish, self.t, self.steps, self.y = p, stage, polish, t, steps, y
        self._phase_one_data = None

    @classmethod
    def start(cls, p: _Program, x0) -> "_Search":
        """Phase I from x0 with sigma above the worst violation (strictly feasible in (xi, sigma))."""
        s = p.C @ x0 - p.d
        u = p.U @ x0 + p.v
        worst = max(-s.min(), math.hypot(u[1], u[2]) - u[0], math.hypot(u[4], u[5]) - u[3])
        return cls(p, PHASE_ONE, False, 1.0 / p.scale, 0, np.append(x0, worst + p.scale))

    def pack(self, out) -> None:
        """Write the search into ``out`` (SEARCH_SIZE)."""
        out[:4] = (self.stage, float(self.polish), self.t, self.steps)
        out[4:11] = self.y
        offset = 11
        for array in self.p[:6]:
            out[offset : offset + array.size] = array.ravel()
            offset += array.size
        out[offset] = self.p.scale

    @classmethod
    def unpack(cls, packed) -> "_Search | None":
        """The search packed by :meth:`pack`, or None if ``packed`` holds none (stage IDLE)."""
        if packed[0] == IDLE:
            return None
        arrays, offset = [], 11
        for shape in ((6, 6), (6,), (NUM_ROWS, 6), (NUM_ROWS,), (6, 6), (6,)):
            size = int(np.prod(shape))
            arrays.append(packed[offset : offset + size].reshape(shape).copy())
            offset += size
        p = _Program(*arrays, float(packed[offset]))
        return cls(p, int(packed[0]), bool(packed[1]), float(packed[2]), int(packed[3]), packed[4:11].copy())

    def _phase_one_program(self):
        """Phase I's rows and cones over (xi, sigma), and its cost (sigma)."""
        if self._phase_one_data is None:
            p = self.p
            b = np.zeros(7)
            b[6] = 1.0
            self._phase_one_data = (b, np.hstack((p.C, np.ones((NUM_ROWS, 1)))),
                                    np.hstack((p.U, np.array([[1.0], [0], [0], [1.0], [0], [0]]))))
        return self._phase_one_data

    def _to_phase_two(self, x) -> None:
        f = abs(0.5 * x @ self.p.Q @ x + self.p.b @ x)
        self.stage, self.t, self.steps = PHASE_TWO, _DEGREE / (1.0 + f), 0
        self.y = np.append(x, 0.0)

    def run(self, budget=None, polish_steps=NEWTON_MAX_STEPS):
        """Advance until the search ends, or until ``budget`` (a one-element list of steps left,
        decremented by each centering and Newton step) is spent.  A polish gets
        ``polish_steps`` Newton steps and waits for a budget that holds them (a polish that
        does not certify in them is a failed one: the path goes on, as it does after any
        failed polish).  Returns None while unfinished, else (ok, x, rows, cones, mult,
        method) as :func:`_solve`."""
        p = self.p
        while True:
            if budget is not None and budget[0] <= 0:
                return None
            if self.polish:  # read the active set off the barrier point and certify it by Newton
                if budget is not None and budget[0] < polish_steps:
                    return None  # next tick, with the whole budget
                x = self.y[:6]
                rows, cones, mult = _active_set_from_barrier(p, x, self.t)
                out = _newton(p, rows, cones, x, mult, max_steps=polish_steps, budget=budget)
                self.polish = False
                if out is not None and _certified(p, rows, cones, *out):
                    self.stage = IDLE
                    return True, out[0], rows, cones, out[1], "barrier+newton"
                if _DEGREE / self.t < 1e-10 * (1.0 + abs(0.5 * x @ p.Q @ x + p.b @ x)):
                    self.stage = IDLE
                    return True, x, rows, cones, mult, "barrier"
                self.t *= 100.0
                continue
            if budget is not None:
                budget[0] -= 1
            self.steps += 1
            if self.stage == PHASE_ONE:
                margin = 1e-7 * p.scale
                b, C, U = self._phase_one_program()
                self.y, finished = _center_step(None, b, C, p.d, U, p.v, self.t, self.y)
                if not (finished or self.steps >= CENTER_MAX_STEPS or self.y[6] < -margin):
                    continue
                self.steps = 0
                sigma, gap = self.y[6], (_DEGREE + 1) / self.t
                if sigma < -margin or (gap < 1e-12 * p.scale and sigma < 0.0):
                    self._to_phase_two(self.y[:6])
                elif sigma - gap > 0.0 or gap < 1e-12 * p.scale:  # sigma* >= sigma(t) - gap > 0
                    self.stage = IDLE
                    return False, None, (), (INACTIVE, INACTIVE), None, "infeasible"
                else:
                    self.t *= 50.0
            else:
                x, finished = _center_step(p.Q, p.b, p.C, p.d, p.U, p.v, self.t, self.y[:6])
                self.y[:6] = x
                if not (finished or self.steps >= CENTER_MAX_STEPS):
                    continue
                self.steps = 0
                f = abs(0.5 * x @ p.Q @ x + p.b @ x)
                if _DEGREE / self.t < 1e-1 * (1.0 + f):
                    self.polish = True
                else:
                    self.t *= 100.0


def _active_set_from_barrier(p: _Program, x, t):
    """Active set and multiplier estimates at a barrier point: a row is active when its slack
    is below its multiplier 1/(t s) (s^2 < 1/t); a cone by its two eigenvalues u_0 -+ |u_12|
    against its dual's 2/(t (u_0 +- |u_12|))."""
    s = p.C @ x - p.d
    rows = tuple(int(i) for i in np.nonzero(s * s < 1.0 / t)[0])
    mult = [1.0 / (t * s[i]) for i in rows]
    u = p.U @ x + p.v
    cones, betas, zs = [], [], []
    for k in (0, 1):
        uk = u[3 * k : 3 * k + 3]
        nt = math.hypot(uk[1], uk[2])
        low, high = uk[0] - nt, uk[0] + nt
        qk = low * high
        z = (2.0 / (t * qk)) * np.array([uk[0], -uk[1], -uk[2]])
        if high * high < 2.0 / t:
            cones.append(APEX)
            zs.extend(z.tolist())
        elif low * low < 2.0 / t:
            cones.append(BOUNDARY)
            betas.append(z[0])
        else:
            cones.append(INACTIVE)
    return rows, tuple(cones), np.array(mult + betas + zs)


def _solve(p: _Program, warm, candidates=()):
    """The optimum of p (module docstring): (ok, x, rows, cones, mult, method).

    ``candidates``: further (rows, cones, x, mult) active sets to try by Newton after ``warm``
    and before the interior-point search ("recent" when one certifies)."""
    if warm is not None:
        rows, cones, x, mult = warm
        out = _newton(p, rows, cones, x, mult)
        if out is not None and _certified(p, rows, cones, *out):
            return True, out[0], rows, cones, out[1], "warm"
    for rows, cones, x, mult in candidates:
        out = _newton(p, rows, cones, x, mult)
        if out is not None and _certified(p, rows, cones, *out):
            return True, out[0], rows, cones, out[1], "recent"
    return _Search.start(p, warm[2] if warm is not None else np.zeros(6)).run()


def solve_internal_wrench(Q, b, A, w0, limits: ContactLimits, warm=None) -> InternalWrenchSolution:
    """Solve the program of the module docstring for one grasp state.

    Args:
        Q, b: the cost 1/2 xi^T Q xi + b^T xi (Q 6 x 6 positive definite, b 6).
        A, w0: the contact-frame wrenches w = A xi + w0 (12 x 6, 12).
        limits: the contact limits.
        warm: optional (active_rows, cone_states, xi, multipliers) of a previous solution, tried
            first.
    """
    S, s_0 = linear_rows(limits)
    S_blk = np.zeros((NUM_ROWS, 12))
    S_blk[:8, :6] = S_blk[8:, 6:] = S
    cone_scale = np.array([limits.mu_eff, 1.0, 1.0] * 2)
    p = _program(np.asarray(Q, float), np.asarray(b, float), np.asarray(A, float),
                 np.asarray(w0, float), S_blk, np.concatenate((s_0, s_0)), cone_scale,
                 limits.reserve)
    ok, x, rows, cones, mult, method = _solve(p, warm)
    objective = float(0.5 * x @ p.Q @ x + p.b @ x) if ok else math.nan
    return InternalWrenchSolution(ok, x, objective, rows, cones, mult, method)


# ----------------------------------------------------------------------------------------------
# A solver's memory as a vector (for the controller's Context)

MAX_MULTIPLIERS = NUM_ROWS + 2 * 3
"""Most multipliers an active set can have: every row, and both cones at their apex (3 each)."""
SET_SIZE = 1 + NUM_ROWS + 2 + 6 + MAX_MULTIPLIERS
"""Length of one packed active set: present flag, rows mask, cone states, xi, multipliers."""
RECENT_SETS = 6
"""How many distinct certified active sets the dedicated solver remembers."""
MEMORY_SIZE = 6 + (1 + RECENT_SETS) * SET_SIZE + SEARCH_SIZE
"""Length of the dedicated solver's memory: xi, the warm set, the remembered sets, the search
in progress."""
SEARCH_OFFSET = 6 + (1 + RECENT_SETS) * SET_SIZE
"""Where the search in progress starts in the memory."""


def _pack_set(active_set, out) -> None:
    """Write (rows, cones, xi, mult) into ``out`` (SET_SIZE) in the layout of ``_unpack_set``."""
    rows, cones, x, mult = active_set
    out[:] = 0.0
    out[0] = 1.0
    for row in rows:
        out[1 + row] = 1.0
    out[1 + NUM_ROWS] = cones[0]
    out[2 + NUM_ROWS] = cones[1]
    out[3 + NUM_ROWS : 9 + NUM_ROWS] = x
    out[9 + NUM_ROWS : 9 + NUM_ROWS + len(mult)] = mult


def _unpack_set(packed):
    """(rows, cones, xi, mult) from a packed set, or None if it holds none.  The rows come out
    ascending, as every active set the solver makes has them (_active_set_from_barrier), and the
    number of multipliers follows from the rows and cones."""
    if packed[0] != 1.0:
        return None
    rows = tuple(int(i) for i in np.flatnonzero(packed[1 : 1 + NUM_ROWS]))
    cones = (int(packed[1 + NUM_ROWS]), int(packed[2 + NUM_ROWS]))
    count = len(rows) + sum(1 if c == BOUNDARY else 3 if c == APEX else 0 for c in cones)
    x = packed[3 + NUM_ROWS : 9 + NUM_ROWS].copy()
    mult = packed[9 + NUM_ROWS : 9 + NUM_ROWS + count].copy()
    return rows, cones, x, mult


_COLD_SETS = tuple(((), cones, np.zeros(6), np.zeros(sum(cones))) for cones in
                   ((INACTIVE, INACTIVE), (BOUNDARY, BOUNDARY), (INACTIVE, BOUNDARY), (BOUNDARY, INACTIVE)))
"""A first solve's candidates (nothing remembered yet): the fast path's four active sets from
xi = 0, tried before the search (a box just grasped is usually in one of them)."""


class DedicatedContactSolver:
    """The per-tick interface the controller uses: the limits fixed, the last solution kept as
    the next tick's warm start.  What one solve leaves for the next (xi, the warm and the
    remembered active sets) is the solver's *memory*: the controller keeps it in its Context
    (:meth:`memory` after a solve, :meth:`restore_memory` before the next), so the object itself
    holds nothing a run depends on.  ``solve(Q, b, A, w0)`` returns ok and leaves the optimum in
    :attr:`xi` (unchanged when infeasible: the controller keeps the last good internal wrench).

    The warm active set is first tried on the fast path (no linear row active, cones free or on
    their boundary: the steady grasp), then on the general Newton.  Next come the other active
    sets certified in the last ticks (``RECENT`` of them, most recent first; ``last_method``
    "recent"): a held box flickers between a few of them (cones binding, torsion binding), and
    Newton on a remembered set costs 0.02-0.1 ms where the interior-point search that would
    otherwise find it again costs 2-10 ms, in one tick of a 1 kHz loop.  Only then does the
    interior-point search run (module docstring).  A first solve, with nothing remembered,
    tries the fast path's four active sets from xi = 0 (``last_method`` "cold").  Any certified
    point is the optimum (a strictly convex program), so which set is tried first changes the
    cost, not the answer.

    With ``steps_per_tick`` > 0 a solve's work is bounded: the general Newton and the search
    share that many steps (a Newton step or a centering step, ~0.1 ms each; the compiled fast
    path is not counted).  When they run out before a point certifies, the tick keeps the last
    certified wrench (:attr:`xi`, ``last_method`` "pending", solve returns False) and the
    search goes on in the next ticks, on the program of the tick it started in; while it runs
    the general Newton is skipped (the fast path still runs, and a certified fast path ends the
    search).  Its answer, the optimum of that older program, is taken at the tick it finishes
    (``last_method`` "late", solve returns False: not this tick's optimum) and its active set
    is the next tick's warm start.  0: unbounded, the search finishes in the tick.  With
    ``search_between_ticks`` a tick never runs the search: it starts it, and
    :meth:`advance_search`, called between ticks, runs its steps (the same bound) and takes its
    answer as the next tick's warm start."""

    RECENT = RECENT_SETS
    """How many distinct certified active sets are remembered."""

    def __init__(self, limits: ContactLimits, steps_per_tick: int = 0, search_between_ticks: bool = False):
        if isinstance(steps_per_tick, bool) or not (isinstance(steps_per_tick, int) and steps_per_tick >= 0):
            raise ValueError(f"steps_per_tick must be an integer >= 0, got {steps_per_tick!r}")
        self._steps_per_tick = steps_per_tick
        self._between = bool(search_between_ticks) and steps_per_tick > 0
        self._search = None  # the interior-point search in progress (bounded solves only)
        self.last_steps = 0
        """Newton and centering steps the last solve took (bounded solves only)."""
        self._limits = limits
        S, s_0 = linear_rows(limits)
        self._S_blk = np.zeros((NUM_ROWS, 12))
        self._S_blk[:8, :6] = self._S_blk[8:, 6:] = S
        self._s0_blk = np.concatenate((s_0, s_0))
        self._cone_scale = np.array([limits.mu_eff, 1.0, 1.0] * 2)
        self._warm = None
        self._recent = []  # certified (rows, cones, xi, mult), most recent first, distinct sets
        self._Q = self._b = None
        self._reduction = None
        self.xi = np.zeros(6)
        self.last_method = ""
        # The memory above in its Context layout (memory_size), kept in step with every change:
        # restore_memory() skips the unpacking when the Context holds exactly this vector.
        self._memory = self.initial_memory()

    # -- Memory: what one tick leaves for the next, as a vector for the caller's Context -------
    memory_size = MEMORY_SIZE
    """Length of :meth:`memory`: xi (6), the warm active set, then the ``RECENT`` remembered
    ones (each ``SET_SIZE``: present, rows mask (16), cone states (2), xi (6), multipliers
    (``MAX_MULTIPLIERS``, zero-padded))."""

    @staticmethod
    def initial_memory() -> np.ndarray:
        """The memory of a solver that has not solved yet: xi = 0, no active set."""
        return np.zeros(MEMORY_SIZE)

    def memory(self) -> np.ndarray:
        """The solver's memory (a read-only view: copy it into the Context)."""
        view = self._memory.view()
        view.flags.writeable = False
        return view

    def restore_memory(self, memory) -> None:
        """Continue from ``memory`` (as :meth:`memory` gave it, e.g. read from a Context): the
        next :meth:`solve` then gives exactly what it would give after the solves that left it.
        Unpacking is exact (floats copied, active rows sorted as the solver keeps them), so
        skipping it when ``memory`` is the solver's own, byte for byte, is a pure shortcut."""
        memory = np.asarray(memory, dtype=float)
        if memory.shape != (MEMORY_SIZE,):
            raise ValueError(f"DedicatedContactSolver memory must have {MEMORY_SIZE} values, got {memory.shape}")
        if memory.tobytes() == self._memory.tobytes():  # (np.array_equal costs ten times more)
            return
        self._memory = memory.copy()
        self.xi = memory[:6].copy()
        self._warm = _unpack_set(memory[6 : 6 + SET_SIZE])
        recent = (_unpack_set(memory[6 + (k + 1) * SET_SIZE : 6 + (k + 2) * SET_SIZE]) for k in range(self.RECENT))
        self._recent = [r for r in recent if r is not None]
        self._search = _Search.unpack(memory[SEARCH_OFFSET:])

    def set_cost(self, Q, b) -> None:
        """Set a constant cost once (then pass ``Q=None`` to :meth:`solve`)."""
        self._Q, self._b = np.asarray(Q, float), np.asarray(b, float)
        self._reduction = self._reduce(self._Q, self._b)

    def _reduce(self, Q, b):
        """Eliminate xi_m for the fast path: xi_m = -(K xi_f + k), the reduced cost's Hessian
        Hs (its 6 entries) and gradient gs, packed with the limits
        (:func:`~handover_drake.contact.fast_path_kernel.pack_constants`)."""
        K = np.linalg.solve(Q[:3, :3], np.column_stack((Q[:3, 3:], b[:3])))
        Hs = Q[3:, 3:] - Q[3:, :3] @ K[:, :3]
        gs = b[3:] - Q[3:, :3] @ K[:, 3]
        Hs = 0.5 * (Hs + Hs.T)
        entries = (Hs[0, 0], Hs[0, 1], Hs[0, 2], Hs[1, 1], Hs[1, 2], Hs[2, 2])
        return pack_constants(entries, gs, K[:, :3], K[:, 3], self._limits)

    def _fast(self, A, w0, reduction, warm):
        """An active set ``warm`` = (rows, cones, xi, mult) on the fast path
        (:mod:`~handover_drake.contact.fast_path_kernel`, no linear row active, no cone at its
        apex): the certified (rows, cones, xi, mult), or None if it does not apply or certify."""
        rows, cones, x, mult = warm
        if rows or APEX in cones:
            return None
        first, second = cones
        beta_1 = beta_2 = 0.0
        if first == BOUNDARY:
            beta_1 = float(mult[0])
            if second == BOUNDARY:
                beta_2 = float(mult[1])
        elif second == BOUNDARY:
            beta_2 = float(mult[0])
        certified, xi, beta_1, beta_2 = solve_fast_path(A, w0, reduction, first, second, x[3:], beta_1, beta_2)
        if not certified:
            return None
        betas = [beta for beta, state in ((beta_1, first), (beta_2, second)) if state == BOUNDARY]
        return rows, cones, xi, np.array(betas)

    def solve(self, Q, b, A, w0) -> bool:
        """Solve for this tick's data (the constant cost of :meth:`set_cost` if ``Q`` is None);
        returns ok (this tick's optimum is in :attr:`xi`)."""
        self.last_steps = 0
        if Q is None:
            Q, b, reduction = self._Q, self._b, self._reduction
        else:
            reduction = None
        warm = self._warm
        if warm is not None:
            if reduction is None:
                reduction = self._reduce(Q, b)
            found = self._fast(A, w0, reduction, warm)
            if found is not None:
                return self._accept(found, "fast")
        key = warm[:2] if warm is not None else None
        others = [r for r in self._recent if r[:2] != key] if self._recent else list(_COLD_SETS)
        general = []  # remembered sets for the general Newton (rows active, or not on the fast path)
        for candidate in others:
            found = self._fast(A, w0, reduction, candidate) if reduction is not None else None
            if found is not None:
                return self._accept(found, "recent" if self._recent else "cold")
            if candidate[0] or APEX in candidate[1] or reduction is None:
                general.append(candidate)
        p = _program(Q, b, A, w0, self._S_blk, self._s0_blk, self._cone_scale,
                     self._limits.reserve)
        if not self._steps_per_tick:
            return self._take(*_solve(p, warm, general))
        budget = [self._steps_per_tick]
        try:
            return self._bounded(p, warm, general, budget)
        finally:
            self.last_steps = self._steps_per_tick - budget[0]

    def _bounded(self, p: _Program, warm, general, budget) -> bool:
        """The general Newton and the search within ``budget`` steps (class docstring)."""
        late = self._search is not None
        if not late:
            for rows, cones, x, mult in ([warm] if warm is not None else []) + general:
                out = _newton(p, rows, cones, x, mult, budget=budget)
                if out is not None and _certified(p, rows, cones, *out):
                    method = "warm" if warm is not None and (rows, cones) == warm[:2] else "recent"
                    return self._accept((rows, cones, out[0], out[1]), method)
            self._search = _Search.start(p, warm[2] if warm is not None else np.zeros(6))
        if self._between:  # the search's steps are advance_search's, between ticks
            self._search.pack(self._memory[SEARCH_OFFSET:])
            self.last_method = "pending"
            return False
        ok = self._continue_search(budget)
        if ok is None:  # unfinished: keep the last certified wrench, go on next tick
            return False
        if late and ok:
            self.last_method = "late"
        return ok and not late

    def _continue_search(self, budget):
        """Run the search in progress within ``budget``: None while it is unfinished (its
        progress packed into the memory, ``last_method`` "pending"), else whether its outcome
        was taken ok (the search is over)."""
        outcome = self._search.run(budget, min(NEWTON_MAX_STEPS, self._steps_per_tick))
        if outcome is None:
            self._search.pack(self._memory[SEARCH_OFFSET:])
            self.last_method = "pending"
            return None
        self._search = None
        self._memory[SEARCH_OFFSET:] = 0.0
        return self._take(*outcome)

    def compile_kernels(self) -> None:
        """Compile, or load from Numba's cache, the general Newton's and the search's kernels
        (:mod:`~handover_drake.contact.active_set_kernel`) with a solve's argument types: one
        program, one Newton step, one certificate and centering steps of both phases on made-up
        data (the fast path's kernel loads with the controller's first ticks)."""
        A, w0 = np.vstack((np.eye(6), np.eye(6))), np.zeros(12)
        p = _program(np.eye(6), np.zeros(6), A, w0, self._S_blk, self._s0_blk, self._cone_scale, self._limits.reserve)
        _newton(p, (0,), (BOUNDARY, APEX), np.ones(6), np.zeros(5), max_steps=1)  # 1 row + 1 + 3 multipliers
        _certified(p, (0,), (BOUNDARY, APEX), np.ones(6), np.zeros(5))
        search = _Search.start(p, np.zeros(6))
        search.run([2])  # a centering step of phase I
        search._to_phase_two(np.zeros(6))
        search.run([2])  # and of phase II

    def advance_search(self) -> bool:
        """With ``search_between_ticks``: run the search in progress by up to ``steps_per_tick``
        steps (after a tick, before the next); when it ends, its answer (the optimum of the
        program it started on) becomes the next tick's warm start (``last_method`` "late").
        Returns whether there was a search to run; :meth:`memory` then holds its progress."""
        if not self._between or self._search is None:
            return False
        budget = [self._steps_per_tick]
        ok = self._continue_search(budget)
        self.last_steps = self._steps_per_tick - budget[0]
        if ok:
            self.last_method = "late"
        return True

    def _take(self, ok, x, rows, cones, mult, method) -> bool:
        """Take an outcome of the search (or of :func:`_solve`); returns ok."""
        if not ok:
            self.last_method = method
            return False
        if method == "barrier":  # not certified: no active set to start from
            self.xi, self._warm, self.last_method = x, None, method
            self._memory[:6] = x
            self._memory[6 : 6 + SET_SIZE] = 0.0
            return True
        return self._accept((rows, cones, x, mult), method)

    def _accept(self, solution, method: str) -> bool:
        """Take a certified (rows, cones, xi, mult): the answer, the next warm start, and the
        front of the remembered active sets.  A search in progress is dropped (this tick is
        solved)."""
        if self._search is not None:
            self._search = None
            self._memory[SEARCH_OFFSET:] = 0.0
        key = solution[:2]
        memory = self._memory
        memory[:6] = solution[2]
        if self._warm is not None and self._warm[:2] == key:  # the same set: only its point moved
            _, _, x, mult = solution
            memory[9 + NUM_ROWS : 15 + NUM_ROWS] = x
            memory[15 + NUM_ROWS : 15 + NUM_ROWS + len(mult)] = mult
        else:
            _pack_set(solution, memory[6 : 6 + SET_SIZE])
        self.xi = solution[2]
        self._warm = solution
        self.last_method = method
        if not self._recent or self._recent[0][:2] != key:
            self._recent = [solution] + [r for r in self._recent if r[:2] != key][: self.RECENT - 1]
            recent = memory[6 + SET_SIZE :]
            recent[:] = 0.0
            for k, remembered in enumerate(self._recent):
                _pack_set(remembered, recent[k * SET_SIZE : (k + 1) * SET_SIZE])
        else:
            self._recent[0] = solution
            memory[6 + SET_SIZE : 6 + 2 * SET_SIZE] = memory[6 : 6 + SET_SIZE]
        return True


class MathematicalProgramContactSolver:
    """The same program posed to Drake's MathematicalProgram, built once; each ``solve`` updates
    its coefficients in place.  ``"clarabel"``: the second-order cones (the oracle of the tests);
    ``"osqp"``: each cone replaced by an inscribed pyramid of ``pyramid_facets`` facets (a QP).
    Same interface as :class:`DedicatedContactSolver`."""

    def __init__(self, limits: ContactLimits, solver: str = "clarabel", pyramid_facets: int = 8):
        from pydrake.solvers import (
            ClarabelSolver,
            MathematicalProgram,
            MathematicalProgramResult,
            OsqpSolver,
            SolverOptions,
        )

        self._limits = limits
        S, s_0 = linear_rows(limits)
        rows, offsets = [list(r) for r in S], list(s_0)
        if solver == "osqp":
            # Inscribed pyramid: every facet lies inside the cone of mu_eff.
            mu_in = limits.mu_eff * math.cos(math.pi / pyramid_facets)
            for k in range(pyramid_facets):
                th = 2 * math.pi * k / pyramid_facets
                rows.append([0, 0, 0, -math.cos(th), -math.sin(th), mu_in])
                offsets.append(limits.reserve * math.cos(math.pi / pyramid_facets))
        S = np.array(rows)
        self._S_offset = np.array(offsets * 2)
        n_rows = 2 * len(rows)
        self._S_blk = np.zeros((n_rows, 12))  # blkdiag(S, S): both contacts' rows in one product
        self._S_blk[: len(rows), :6] = self._S_blk[len(rows) :, 6:] = S
        self._inf_rows = np.full(n_rows, np.inf)
        # Cone k reads [f_z, f_x, f_y] of contact k, scaled by [mu_eff, 1, 1].
        self._cone_rows = [CONE_ROWS[:3], CONE_ROWS[3:]]
        self._cone_scale = np.array([limits.mu_eff, 1.0, 1.0])
        prog = MathematicalProgram()
        xi = prog.NewContinuousVariables(6, "xi")
        self._cost = prog.AddQuadraticCost(np.eye(6), np.zeros(6), xi, is_convex=True).evaluator()
        self._cost_set = None
        self._linear = prog.AddLinearConstraint(
            np.zeros((n_rows, 6)), np.zeros(n_rows), np.full(n_rows, np.inf), xi
        ).evaluator()
        self._cones = []
        if solver == "clarabel":
            for _ in range(2):
                # z = A xi + b in the Lorentz cone: z_0 >= |z_1..2|, z = [mu_eff f_z; f_x; f_y].
                binding = prog.AddLorentzConeConstraint(np.zeros((3, 6)), np.zeros(3), xi)
                self._cones.append(binding.evaluator())
            self._solver = ClarabelSolver()
        else:
            self._solver = OsqpSolver()
        self._options = SolverOptions()
        if solver == "osqp":
            # Tight enough that the squeeze lands on the pyramid (defaults stop at ~1e-3 N).
            self._options.SetOption(self._solver.id(), "eps_abs", 1e-6)
            self._options.SetOption(self._solver.id(), "eps_rel", 1e-6)
            self._options.SetOption(self._solver.id(), "polishing", 1)
        self._prog = prog
        self._result = MathematicalProgramResult()
        self.xi = np.zeros(6)

    memory_size = 6
    """Length of :meth:`memory`: the last good xi (the solver's initial guess and the fallback)."""

    @staticmethod
    def initial_memory() -> np.ndarray:
        """The memory before the first solve: xi = 0."""
        return np.zeros(6)

    def memory(self) -> np.ndarray:
        """The last good xi (a copy)."""
        return self.xi.copy()

    def restore_memory(self, memory) -> None:
        """Continue from ``memory`` (the last good xi, e.g. read from a Context)."""
        memory = np.asarray(memory, dtype=float)
        if memory.shape != (6,):
            raise ValueError(f"MathematicalProgramContactSolver memory must have 6 values, got {memory.shape}")
        self.xi = memory.copy()

    def set_cost(self, Q, b) -> None:
        """Set a constant cost once (then pass ``Q=None`` to :meth:`solve`)."""
        self._cost.UpdateCoefficients(Q, b, 0.0, True)

    def solve(self, Q, b, A, w0) -> bool:
        """Update the coefficients (the cost too unless ``Q`` is None) and solve; the solution
        is left in :attr:`xi` (the last good one stays when the solve fails, which returns
        False).  The last good xi also seeds the solver."""
        S_blk = self._S_blk
        self._linear.UpdateCoefficients(S_blk @ A, self._S_offset - S_blk @ w0, self._inf_rows)
        reserve = self._limits.reserve
        for cone, rows in zip(self._cones, self._cone_rows):
            b_c = self._cone_scale * w0[rows]
            b_c[0] -= reserve
            cone.UpdateCoefficients(self._cone_scale[:, None] * A[rows], b_c)
        if Q is not None:
            self._cost.UpdateCoefficients(Q, b, 0.0, True)
        self._solver.Solve(self._prog, self.xi, self._options, self._result)
        if not self._result.is_success():
            return False
        self.xi = self._result.GetSolution()  # xi is the program's only variable
        return True
