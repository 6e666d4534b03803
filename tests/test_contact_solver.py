"""The dedicated solver of eq. (27)'s contact program against Clarabel (the oracle, through
pydrake's ClarabelSolver exactly as the controller posed it before), on random grasp states.

A grasp state is what the controller hands the program each tick: the two paddle frames (facing
each other across the box, tilted at random), the contact separation, and the contact wrenches
G^+ F_box the box load needs (its weight plus a random push wrench), mapped to the contact-frame
wrenches ``w = A xi + w0``.  The generator mixes load kinds so that every limit is the binding
one in a substantial share of the states: tangential loads (friction cones), moments about the
grasp axis (torsion), moments across it (centre of pressure), and loads too large for any
squeeze within f_max (infeasible).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from handover_drake.contact import grasp
from handover_drake.contact.internal_wrench_solver import (
    SEARCH_OFFSET,
    ContactLimits,
    DedicatedContactSolver,
    MathematicalProgramContactSolver,
    linear_rows,
    solve_internal_wrench,
)
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController

CONFIG = ContactControllerConfig()
LIMITS = ContactLimits(
    mu_eff=CONFIG.mu / CONFIG.friction_safety_factor, reserve=0.5 * CONFIG.disturbance_reserve,
    f_min=CONFIG.min_normal_force, f_max=CONFIG.max_normal_force,
    gamma=CONFIG.torsional_coefficient, d_x=CONFIG.cop_half_sizes[0], d_y=CONFIG.cop_half_sizes[1],
)
LENGTH = max(CONFIG.cop_half_sizes)
Q_INTERNAL = 2.0 * np.diag([1.0 / LENGTH**2] * 3 + [1.0] * 3)  # the default cost
ZEROS = np.zeros(6)
NUM_STATES = int(__import__("os").environ.get("NUM_STATES", 10_000))
TOL = 1e-6


def _rotation(rng, angle):
    """A rotation by a random axis and an angle uniform in [0, angle]."""
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    K = grasp.skew(axis * rng.uniform(0.0, angle))
    th = math.sqrt(-0.5 * np.trace(K @ K))
    if th < 1e-12:
        return np.eye(3)
    k = K / th
    return np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * (k @ k)


def random_grasp_state(rng):
    """(A, w0, kind): one random grasp state; kind names the load mix drawn."""
    # Paddle 1 at the origin, z (its normal into the box) along a random direction; paddle 2
    # across the box, its z pointing back, both tilted by up to 8 degrees and spun at random.
    R_base = _rotation(rng, math.pi)
    width = rng.uniform(0.15, 0.35)
    R_1 = R_base @ _rotation(rng, math.radians(8))
    flip = np.diag([1.0, -1.0, -1.0])
    R_2 = R_base @ flip @ _rotation(rng, math.radians(8))
    p_1 = np.zeros(3)
    p_2 = R_base[:, 2] * width + 0.01 * rng.standard_normal(3)
    p_O = 0.5 * (p_1 + p_2) + 0.01 * rng.standard_normal(3)
    G = grasp.grasp_matrix((p_1, p_2), p_O)
    N = grasp.internal_wrench_basis(p_1, p_2)
    # The box load about O: weight of 1-5 kg in a random world direction, plus one of the mixes.
    kind = rng.choice(["tangential", "torsion", "cop", "mixed", "heavy"])
    F = np.zeros(6)
    F[3:] = rng.uniform(10, 50) * _unit(rng)
    if kind == "torsion":  # moment about the grasp axis
        F[:3] += rng.uniform(0.0, 6.0) * rng.choice([-1, 1]) * R_base[:, 2]
    elif kind == "cop":  # moment across the grasp axis
        F[:3] += rng.uniform(0.0, 15.0) * (R_base[:, :2] @ _unit2(rng))
    elif kind == "mixed":
        F[:3] += rng.uniform(0.0, 8.0) * _unit(rng)
        F[3:] += rng.uniform(0.0, 40.0) * _unit(rng)
    elif kind == "heavy":  # loads near and beyond what f_max can hold
        F[3:] = rng.uniform(80, 200) * _unit(rng)
        F[:3] = rng.uniform(0.0, 12.0) * _unit(rng)
    lam_0 = G.T @ grasp.solve_spd(G @ G.T, F[:, None])[:, 0]  # G^+ F
    Rt = np.zeros((12, 12))
    Rt[0:3, 0:3] = Rt[3:6, 3:6] = R_1.T
    Rt[6:9, 6:9] = Rt[9:12, 9:12] = R_2.T
    return Rt @ N, Rt @ lam_0, kind


def _unit(rng):
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _unit2(rng):
    a = rng.uniform(0, 2 * math.pi)
    return np.array([math.cos(a), math.sin(a)])


def _limit_activity(w, tol=1e-6):
    """Which limits hold at equality at the contact-frame wrenches w (12): (cone, torsion,
    cop) flags, measured on the wrench, independent of either solver's bookkeeping."""
    S, s_0 = linear_rows(LIMITS)
    scale = 1.0 + LIMITS.f_max
    cone = torsion = cop = False
    for k in (0, 1):
        wk = w[6 * k : 6 * k + 6]
        slack = S @ wk - s_0
        torsion |= bool(slack[2:4].min() < tol * scale)
        cop |= bool(slack[4:8].min() < tol * scale)
        f_x, f_y, f_z = wk[3:]
        cone |= bool(LIMITS.mu_eff * f_z - LIMITS.reserve - math.hypot(f_x, f_y) < tol * scale)
    return cone, torsion, cop


def _violation(w):
    """Largest violation [N] of any limit at the contact-frame wrenches w (0 if feasible)."""
    S, s_0 = linear_rows(LIMITS)
    worst = 0.0
    for k in (0, 1):
        wk = w[6 * k : 6 * k + 6]
        worst = max(worst, -(S @ wk - s_0).min(),
                    math.hypot(wk[3], wk[4]) - (LIMITS.mu_eff * wk[5] - LIMITS.reserve))
    return worst


def _clarabel():
    oracle = MathematicalProgramContactSolver(LIMITS, "clarabel")
    oracle.set_cost(Q_INTERNAL, ZEROS)
    return oracle


def _objective(Q, b, xi):
    return 0.5 * xi @ Q @ xi + b @ xi


def test_dedicated_matches_clarabel_on_random_grasp_states():
    """10^4 random grasp states, default cost: the same feasibility flag, the same objective to
    1e-6 (relative), and the same solution, both solved cold (no warm start)."""
    rng = np.random.default_rng(20240611)
    oracle = _clarabel()
    counts = dict(cone=0, torsion=0, cop=0, infeasible=0, feasible=0)
    worst_objective = worst_solution = worst_bound = 0.0
    methods = {}
    start = time.perf_counter()
    for _ in range(NUM_STATES):
        A, w0, _ = random_grasp_state(rng)
        mine = solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS)
        oracle.xi = np.zeros(6)  # cold, as the dedicated solve
        ok = oracle.solve(None, None, A, w0)
        assert mine.ok == ok, (mine.method, oracle._result.get_solution_result())
        methods[mine.method] = methods.get(mine.method, 0) + 1
        if not ok:
            counts["infeasible"] += 1
            continue
        counts["feasible"] += 1
        cone, torsion, cop = _limit_activity(A @ mine.xi + w0)
        counts["cone"] += cone
        counts["torsion"] += torsion
        counts["cop"] += cop
        assert _violation(A @ mine.xi + w0) < 1e-9 * (1 + LIMITS.f_max)
        f_mine, f_oracle = mine.objective, _objective(Q_INTERNAL, ZEROS, oracle.xi)
        worst_objective = max(worst_objective, abs(f_mine - f_oracle) / max(1.0, abs(f_oracle)))
        # Never worse than Clarabel, and Clarabel's point no farther from the optimum than its
        # suboptimality allows: f strongly convex in the Q-norm gives, for a point x_c violating
        # the limits by v, 1/2 |x_c - x*|_Q^2 <= f(x_c) - f(x*) + |multipliers|_1 v.
        # (Clarabel's point may violate a limit by up to its feasibility tolerance, which can
        # buy it an objective below the optimum by at most |multipliers|_1 v.)
        slack = (np.abs(mine.multipliers).sum() * _violation(A @ oracle.xi + w0)
                 + 1e-9 * max(1.0, abs(f_oracle)))
        assert f_mine <= f_oracle + slack
        diff = mine.xi - oracle.xi
        allowed = f_oracle - f_mine + slack
        worst_bound = max(worst_bound, 0.5 * diff @ Q_INTERNAL @ diff / allowed)
        worst_solution = max(worst_solution, np.abs(diff).max() / max(1.0, np.abs(oracle.xi).max()))
    elapsed = time.perf_counter() - start
    print(f"\n{NUM_STATES} states in {elapsed:.1f} s: {counts}, methods {methods}; worst relative "
          f"objective difference {worst_objective:.2e}, solution (inf-norm, relative) "
          f"{worst_solution:.2e}, strong-convexity bound ratio {worst_bound:.2e}")
    for kind in ("cone", "torsion", "cop", "infeasible"):
        assert counts[kind] >= 0.05 * NUM_STATES, (kind, counts)
    assert worst_objective <= TOL
    # The solution: Clarabel's own (AlmostSolved at tighter tolerances) error along the curve
    # where both cones meet is ~1e-5 relative, so the check is the strong-convexity bound
    # (ratio <= 1), with the inf-norm difference printed.
    assert worst_bound <= 1.0


def test_warm_start_follows_a_moving_grasp_and_matches_clarabel():
    """A slowly moving grasp state (the controller's case): after the first tick the warm
    active set certifies on the fast path, and every tick matches Clarabel."""
    rng = np.random.default_rng(7)
    A, w0, _ = random_grasp_state(rng)
    while not solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS).ok:
        A, w0, _ = random_grasp_state(rng)
    solver = DedicatedContactSolver(LIMITS)
    solver.set_cost(Q_INTERNAL, ZEROS)
    oracle = _clarabel()
    fast = 0
    for _ in range(200):
        A_k = A + 1e-4 * rng.standard_normal(A.shape) * (A != 0)
        w0_k = w0 + 1e-2 * rng.standard_normal(12)
        assert solver.solve(None, None, A_k, w0_k) == oracle.solve(None, None, A_k, w0_k)
        fast += solver.last_method == "fast"
        f_mine = _objective(Q_INTERNAL, ZEROS, solver.xi)
        f_oracle = _objective(Q_INTERNAL, ZEROS, oracle.xi)
        assert abs(f_mine - f_oracle) <= TOL * max(1.0, abs(f_oracle))
        assert f_mine <= f_oracle + 1e-9 * max(1.0, abs(f_oracle))
    assert fast >= 150, fast


def test_remembered_active_sets_spare_the_barrier_search_when_the_grasp_flickers():
    """A grasp that flickers between states with different optimal active sets (as a held box
    does between cones binding and torsion binding): once each set has been found, a return
    to it is solved from the remembered set ("fast" or "recent"), never by the interior-point
    search again, and every tick matches Clarabel."""
    rng = np.random.default_rng(11)
    states, sets = [], set()
    while len(states) < 3:  # three feasible grasp states with three different active sets
        A, w0, _ = random_grasp_state(rng)
        cold = solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS)
        if cold.ok and cold.method != "barrier" and (cold.active_rows, cold.cone_states) not in sets:
            sets.add((cold.active_rows, cold.cone_states))
            states.append((A, w0))
    solver = DedicatedContactSolver(LIMITS)
    solver.set_cost(Q_INTERNAL, ZEROS)
    oracle = _clarabel()
    methods = []
    for k in range(60):
        A, w0 = states[int(rng.integers(3))] if k >= 3 else states[k]
        A_k = A + 1e-5 * rng.standard_normal(A.shape) * (A != 0)
        w0_k = w0 + 1e-3 * rng.standard_normal(12)
        assert solver.solve(None, None, A_k, w0_k) and oracle.solve(None, None, A_k, w0_k)
        methods.append(solver.last_method)
        f_mine, f_oracle = _objective(Q_INTERNAL, ZEROS, solver.xi), _objective(Q_INTERNAL, ZEROS, oracle.xi)
        assert abs(f_mine - f_oracle) <= TOL * max(1.0, abs(f_oracle))
    assert not set(methods[3:]) & {"barrier+newton", "barrier"}, methods
    assert "recent" in methods[3:], methods


@pytest.mark.parametrize("seed", [1, 2])
def test_general_cost_matches_clarabel(seed):
    """A random positive definite Q and linear term b (the torque costs' form): same flag and
    objective as Clarabel on 300 random grasp states."""
    rng = np.random.default_rng(seed)
    oracle = MathematicalProgramContactSolver(LIMITS, "clarabel")
    for _ in range(300):
        A, w0, _ = random_grasp_state(rng)
        M = rng.standard_normal((6, 6))
        Q = 2.0 * (M.T @ M + 0.1 * np.eye(6))
        b = 10.0 * rng.standard_normal(6)
        mine = solve_internal_wrench(Q, b, A, w0, LIMITS)
        oracle.xi = np.zeros(6)
        assert mine.ok == oracle.solve(Q, b, A, w0)
        if mine.ok:
            f_oracle = _objective(Q, b, oracle.xi)
            assert abs(mine.objective - f_oracle) <= TOL * max(1.0, abs(f_oracle))


def test_solver_config_is_validated_and_loads_from_yaml():
    """``solver`` accepts dedicated (the default), clarabel and osqp, from YAML too; anything
    else is a one-line ValueError."""
    assert ContactControllerConfig().solver == "dedicated"
    config = yaml_load_typed(schema=ContactControllerConfig, data="solver: clarabel\n")
    assert config.solver == "clarabel"
    controller = ProjectedInverseDynamicsController(config)
    assert isinstance(controller.program_solver, MathematicalProgramContactSolver)
    assert isinstance(ProjectedInverseDynamicsController().program_solver, DedicatedContactSolver)
    with pytest.raises(ValueError, match="contact.solver must be one of 'dedicated', 'clarabel', 'osqp', got 'ecos'") as error:
        ProjectedInverseDynamicsController(ContactControllerConfig(solver="ecos"))
    assert "\n" not in str(error.value)


def test_fast_path_kernel_certifies_only_the_optimum_and_refuses_other_structures():
    """The compiled fast path (fast_path_kernel.solve_fast_path), given every cone active set it
    handles ((inactive | boundary)^2, no linear row) on random grasp states: whenever it
    certifies a point, that point is the program's optimum (the general solver's, to 1e-8 of
    the force scale), it certifies the optimum's own set when that set is of its kind, and it
    refuses a program whose cones read the internal moment (not the controller's structure)."""
    from handover_drake.contact.fast_path_kernel import solve_fast_path
    from handover_drake.contact.internal_wrench_solver import BOUNDARY, INACTIVE

    rng = np.random.default_rng(3)
    solver = DedicatedContactSolver(LIMITS)
    constants = solver._reduce(Q_INTERNAL, ZEROS)
    certified = own_set_certified = own_set_cases = 0
    for _ in range(300):
        A, w0, _ = random_grasp_state(rng)
        exact = solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS)
        if not exact.ok or exact.method == "barrier":
            continue
        scale = 1.0 + LIMITS.f_max
        for cones in ((INACTIVE, INACTIVE), (INACTIVE, BOUNDARY), (BOUNDARY, INACTIVE), (BOUNDARY, BOUNDARY)):
            start = exact.xi[3:] + 0.5 * rng.standard_normal(3)  # a warm start off the optimum
            ok, xi, beta_1, beta_2 = solve_fast_path(A, w0, constants, cones[0], cones[1], start, 1.0, 1.0)
            own = not exact.active_rows and cones == exact.cone_states
            own_set_cases += own
            if ok:
                certified += 1
                np.testing.assert_allclose(xi, exact.xi, rtol=0, atol=1e-8 * scale)
                assert min(beta_1, beta_2) >= -1e-9 * scale
            own_set_certified += own and ok
        bent = A.copy()
        bent[5, 0] = 1e-3  # the first cone's normal force now reads xi_m
        assert not solve_fast_path(bent, w0, constants, exact.cone_states[0] % 2, exact.cone_states[1] % 2,
                                   exact.xi[3:], 1.0, 1.0)[0]
    assert own_set_cases >= 30 and own_set_certified >= 0.9 * own_set_cases, (own_set_certified, own_set_cases)
    assert certified >= own_set_certified


def _states_that_need_the_search(count: int = 12, seed: int = 5) -> list:
    """(A, w0, optimum) of random grasp states whose optimum only the interior-point search finds."""
    rng = np.random.default_rng(seed)
    states = []
    while len(states) < count:
        A, w0, _ = random_grasp_state(rng)
        exact = solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS)
        if exact.ok and exact.method == "barrier+newton":
            states.append((A, w0, exact.xi))
    return states


def test_bounded_solver_keeps_each_tick_within_its_steps_and_answers_late_with_the_optimum():
    """``steps_per_tick`` bounds a solve's general Newton and interior-point work.  On jumps
    between random grasp states (each jump needs the search), no tick takes more than the bound;
    while the search runs the tick keeps the last certified wrench ("pending", not ok); the
    search's answer, taken at a later tick ("late"), is the optimum of the program it started
    on (the unbounded solver's, to rounding); and the search state survives the Context round
    trip: a fresh solver restored from the memory at every tick gives the same ticks."""
    states = _states_that_need_the_search()
    bound = 6
    solver = DedicatedContactSolver(LIMITS, steps_per_tick=bound)
    solver.set_cost(Q_INTERNAL, ZEROS)
    methods, memory, late = [], solver.memory().copy(), 0
    for A, w0, optimum in states:
        started, previous = len(methods), solver.xi.copy()
        for _ in range(200):  # the same program, tick after tick, until it is answered
            twin = DedicatedContactSolver(LIMITS, steps_per_tick=bound)
            twin.set_cost(Q_INTERNAL, ZEROS)
            twin.restore_memory(memory)
            ok = solver.solve(None, None, A, w0)
            assert twin.solve(None, None, A, w0) == ok and np.array_equal(twin.xi, solver.xi)
            memory = solver.memory().copy()
            methods.append(solver.last_method)
            assert solver.last_steps <= bound
            if solver.last_method == "pending":
                assert not ok and np.array_equal(solver.xi, previous)
                continue
            break
        assert methods[-1] in ("late", "warm", "recent", "fast"), methods[started:]
        late += methods[-1] == "late"
        np.testing.assert_allclose(solver.xi, optimum, rtol=0, atol=1e-9 * (1.0 + LIMITS.f_max))
    assert late >= 6 and "pending" in methods, methods
    with pytest.raises(ValueError, match="steps_per_tick must be an integer >= 0, got -1"):
        DedicatedContactSolver(LIMITS, steps_per_tick=-1)


def test_a_search_between_ticks_leaves_each_tick_the_fast_path_and_answers_with_the_optimum():
    """``search_between_ticks``: a tick that does not certify starts the search and runs none of
    its steps (the packed search in the memory is what the tick found); ``advance_search``,
    between ticks, runs at most the bound; its answer is the optimum of the program it started
    on, the next tick's warm start; and the memory carries it all (a fresh solver restored from
    it, tick and update alike, gives the same)."""
    states = _states_that_need_the_search()
    bound = 6

    def fresh(memory):
        solver = DedicatedContactSolver(LIMITS, steps_per_tick=bound, search_between_ticks=True)
        solver.set_cost(Q_INTERNAL, ZEROS)
        solver.restore_memory(memory)
        return solver

    solver = fresh(DedicatedContactSolver.initial_memory())
    memory, searched = solver.memory().copy(), 0
    for A, w0, optimum in states:
        for _ in range(200):
            twin = fresh(memory)
            ok = solver.solve(None, None, A, w0)
            assert twin.solve(None, None, A, w0) == ok and np.array_equal(twin.xi, solver.xi)
            if solver.last_method != "pending":
                break
            tick_memory = solver.memory().copy()
            if np.any(memory[SEARCH_OFFSET:]):  # a search in progress: the tick left it untouched
                assert np.array_equal(tick_memory[SEARCH_OFFSET:], memory[SEARCH_OFFSET:])
            assert solver.advance_search() and twin.advance_search()
            assert solver.last_steps <= bound and np.array_equal(solver.memory(), twin.memory())
            memory = solver.memory().copy()
            if solver.last_method == "late":
                searched += 1
                np.testing.assert_allclose(solver.xi, optimum, rtol=0, atol=1e-9 * (1.0 + LIMITS.f_max))
        else:
            raise AssertionError("never answered")
        memory = solver.memory().copy()
        np.testing.assert_allclose(solver.xi, optimum, rtol=0, atol=1e-9 * (1.0 + LIMITS.f_max))
    assert searched >= 6
    assert not fresh(DedicatedContactSolver.initial_memory()).advance_search()  # nothing to run


def test_bounded_search_gives_the_unbounded_answer_when_its_polish_fits():
    """With a bound that holds a whole polish (15 Newton steps), the search spread over ticks
    walks the same path as the one run in a single tick: the same optimum, bit for bit."""
    rng = np.random.default_rng(9)
    searched = 0
    for _ in range(60):
        A, w0, _ = random_grasp_state(rng)
        exact = solve_internal_wrench(Q_INTERNAL, ZEROS, A, w0, LIMITS)
        if not exact.ok or exact.method != "barrier+newton" or not exact.active_rows:
            continue  # (an optimum without active rows is found at once on the fast path, "cold")
        solver = DedicatedContactSolver(LIMITS, steps_per_tick=15)
        solver.set_cost(Q_INTERNAL, ZEROS)
        while not solver.solve(None, None, A, w0) and solver.last_method == "pending":
            pass
        # A search that started and ended in one tick is "barrier+newton" and ok; later, "late".
        assert solver.last_method in ("barrier+newton", "late")
        assert np.array_equal(solver.xi, exact.xi)
        searched += solver.last_method == "late"
    assert searched >= 5, searched
