"""Speed figures of the controllers, each next to a reference measured in the same run
(``handover-drake bench controllers``).

- :func:`bench_controllers_free_space`: µs per tick of u2's systems (eq. 18 in Python next to
  Drake's C++ InverseDynamicsController, one CentralizedIK tick, one VirtualObjectPlanner tick).
- :func:`bench_controllers_contact`: µs per tick of u1 (the projected inverse dynamics
  controller with each program solver) and of eq. (27)'s program solve alone.
"""

import statistics
import time

import numpy as np
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder

from handover_drake.contact.grasp_ik import held_box_at_the_zone
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.ik_kernel_warmup import ik_reaching_from
from handover_drake.free_space.joint_impedance_controller import JointImpedanceController
from handover_drake.free_space.virtual_object_planner import VirtualObjectPlanner
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import build_scene

__all__ = ["bench_controllers_free_space", "bench_controllers_contact"]


def _median_us(samples) -> float:
    return statistics.median(samples) * 1e6


def _largest_torque_difference(first, second, inputs) -> float:
    """max over ``inputs`` of |tau_first - tau_second| / max(1, |tau_second|) (inf-norms), each
    of ``first`` and ``second`` a (system, its three input ports, its torque output)."""
    contexts = [system.CreateDefaultContext() for system, _, _ in (first, second)]
    worst = 0.0
    for values in inputs:
        torques = []
        for (_, ports, output), context in zip((first, second), contexts):
            for port, value in zip(ports, values):
                port.FixValue(context, value)
            torques.append(np.array(output.Eval(context)))
        worst = max(worst, np.abs(torques[0] - torques[1]).max() / max(1.0, np.abs(torques[1]).max()))
    return float(worst)


def bench_controllers_free_space(quick: bool = False) -> dict:
    """Median µs per tick, same run: JointImpedanceController (Python, eq. 18) next to Drake's C++
    InverseDynamicsController on the same arms plant (both through the same Python harness: fix
    new input values, evaluate the torque output), one CentralizedIK tick (its periodic
    discrete update) and one VirtualObjectPlanner tick (its planner event).

    ``joint_impedance_max_difference``: the largest difference between the two torques on the
    timed inputs, relative to max(1, |tau|) [1], so the figures are known to time the same
    computation (the two agree to 1e-8: tests/test_free_space.py)."""

    ticks = 300 if quick else 3000
    rng = np.random.default_rng(7)
    scene = build_scene(DiagramBuilder())
    arms = make_arms_plant(scene.config)
    n = arms.plant.num_velocities()
    kp, kd = np.full(n, 400.0), np.full(n, 40.0)
    jic = JointImpedanceController(arms.plant, kp, kd, arms_dynamics_model_of(arms))  # as in the diagram
    idc = InverseDynamicsController(arms.plant, kp, np.zeros(n), kd, True)
    lower, upper = arms.plant.GetPositionLowerLimits(), arms.plant.GetPositionUpperLimits()
    inputs = [
        (
            np.concatenate([rng.uniform(lower, upper), rng.uniform(-1, 1, n)]),
            np.concatenate([rng.uniform(lower, upper), rng.uniform(-1, 1, n)]),
            rng.uniform(-5, 5, n),
        )
        for _ in range(ticks)
    ]

    def time_torque(system, ports, output):
        context = system.CreateDefaultContext()
        samples = []
        for x, x_d, a_d in inputs:
            start = time.perf_counter()
            ports[0].FixValue(context, x)
            ports[1].FixValue(context, x_d)
            ports[2].FixValue(context, a_d)
            output.Eval(context)
            samples.append(time.perf_counter() - start)
        return _median_us(samples)

    jic_ports = [jic.GetInputPort(name) for name in ("arm_state", "desired_state", "desired_acceleration")]
    idc_ports = [
        idc.get_input_port_estimated_state(),
        idc.get_input_port_desired_state(),
        idc.get_input_port_desired_acceleration(),
    ]
    figures = {}
    # Interleave repetitions so both see the same machine load.
    jic_runs, idc_runs = [], []
    for _ in range(1 if quick else 3):
        jic_runs.append(time_torque(jic, jic_ports, jic.get_output_port()))
        idc_runs.append(time_torque(idc, idc_ports, idc.get_output_port_generalized_force()))
    figures["joint_impedance_us"] = statistics.median(jic_runs)
    figures["inverse_dynamics_controller_us"] = statistics.median(idc_runs)
    figures["joint_impedance_over_idc"] = figures["joint_impedance_us"] / figures["inverse_dynamics_controller_us"]
    figures["joint_impedance_max_difference"] = _largest_torque_difference(
        (jic, jic_ports, jic.get_output_port()), (idc, idc_ports, idc.get_output_port_generalized_force()), inputs)

    # One IK tick at the default posture, desired = a small offset (the solve path is the same
    # at every tick; clamping passes are the exception).
    ik, context = ik_reaching_from(arms, scene.q0, rng.uniform(-1, 1, 12))
    p0 = ik.GetOutputPort("end_effector_position").Eval(context).copy()  # the planner's start below
    samples = []
    for _ in range(ticks):
        start = time.perf_counter()
        update = ik.EvalUniquePeriodicDiscreteUpdate(context)
        samples.append(time.perf_counter() - start)
        context.SetDiscreteState(update)
    figures["centralized_ik_us"] = _median_us(samples)

    grasp_offsets = tuple(f.GetFixedPoseInBodyFrame() for f in (scene.grasp_left, scene.grasp_right))
    planner = VirtualObjectPlanner(FreeSpaceConfig().planner_parameters(scene), grasp_offsets)
    context = planner.CreateDefaultContext()
    planner.GetInputPort("box_pose_measured").FixValue(context, [0.9, 0.05, 0.5, 1.0, 0.0, 0.0, 0.0])
    planner.GetInputPort("end_effector_position").FixValue(context, p0)
    planner.GetInputPort("end_effector_velocity").FixValue(context, np.zeros(6))
    planner.GetInputPort("end_effector_acceleration").FixValue(context, np.zeros(6))
    state = context.get_discrete_state().Clone()
    planner._measure(context, state)
    context.SetDiscreteState(state)
    samples = []
    for _ in range(ticks):
        start = time.perf_counter()
        planner._tick(context, state)
        samples.append(time.perf_counter() - start)
    figures["virtual_object_planner_us"] = _median_us(samples)
    return figures


def bench_controllers_contact(quick: bool = False) -> dict:
    """µs per tick of :class:`ProjectedInverseDynamicsController` (dynamics terms, projections,
    impedance and the contact program), evaluated on its own at a grasp configuration with
    fresh, slightly perturbed inputs every tick so nothing is served from the cache, each tick
    starting from the solver memory the previous one left (saved into the Context as the
    controller's periodic update saves it): with the dedicated program solver (the default,
    ``projected_id``), Clarabel and the OSQP pyramid.

    ``contact_program_us`` / ``contact_program_clarabel_us``: the median µs of eq. (27)'s
    program solve alone, the dedicated solver and Clarabel on the same recorded program data
    (the Clarabel controller's ticks, in order, each solver warm-started by its previous
    tick as in the controller), and their ratio.  ``contact_programs``: how many programs the
    Clarabel controller solved (one per tick when no tick is served from the cache);
    ``contact_programs_solved_by_both`` of them, and ``contact_program_max_solution_difference``
    between the two solvers' internal wrenches there (inf-norm, relative to max(1, |xi|)), so
    the two figures are known to time the same programs, solved."""
    ticks = 200 if quick else 2000
    scene_config, q, box = held_box_at_the_zone()
    arms = make_arms_plant(scene_config)
    figures = {}
    programs = []  # (A, w0) of every Clarabel tick
    for solver, key in (("dedicated", "projected_id"), ("clarabel", "projected_id_clarabel"),
                        ("osqp", "projected_id_osqp")):
        rng = np.random.default_rng(0)  # the same inputs for each solver
        controller = ProjectedInverseDynamicsController(
            ContactControllerConfig(solver=solver), scene_config, arms
        )
        if solver == "clarabel":
            record = controller._solve_contact_program

            def recording(a, B, A, w0, record=record):
                programs.append((A.copy(), w0.copy()))
                return record(a, B, A, w0)

            controller._solve_contact_program = recording
        context = controller.CreateDefaultContext()
        controller.GetInputPort("box_pose_desired").FixValue(context, box)
        pose_port = controller.GetInputPort("box_pose_measured")
        state_port = controller.GetInputPort("arm_state")
        tau_port = controller.GetOutputPort("tau")
        samples = []
        for k in range(ticks + 20):
            x = np.concatenate((q + 1e-4 * rng.standard_normal(14), 1e-2 * rng.standard_normal(14)))
            measured = box.copy()
            measured[4:] += 1e-3 * rng.standard_normal(3)
            state_port.FixValue(context, x)
            pose_port.FixValue(context, measured)
            start = time.perf_counter()
            tau_port.Eval(context)
            if k >= 20:  # warm-up ticks excluded
                samples.append((time.perf_counter() - start) * 1e6)
            # Save the solver memory this tick left, as the controller's periodic update does in
            # a diagram (outside the timing: it reads the tick's cached solution), so the next
            # tick starts warm from it.
            context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
        samples.sort()
        figures[f"{key}_us_median"] = statistics.median(samples)
        figures[f"{key}_us_p95"] = samples[int(0.95 * (len(samples) - 1))]
    # The program alone, both solvers on the same data, interleaved tick by tick.
    config = ContactControllerConfig()
    dedicated = ProjectedInverseDynamicsController(config, scene_config, arms).program_solver
    clarabel = ProjectedInverseDynamicsController(
        ContactControllerConfig(solver="clarabel"), scene_config, arms
    ).program_solver
    times = {"dedicated": [], "clarabel": []}
    solved_by_both, worst = 0, 0.0
    for k, (A, w0) in enumerate(programs):
        ok = {}
        for name, solver in (("dedicated", dedicated), ("clarabel", clarabel)):
            start = time.perf_counter()
            ok[name] = solver.solve(None, None, A, w0)
            if k >= 20:
                times[name].append((time.perf_counter() - start) * 1e6)
        if ok["dedicated"] and ok["clarabel"]:
            solved_by_both += 1
            worst = max(worst, np.abs(dedicated.xi - clarabel.xi).max() / max(1.0, np.abs(clarabel.xi).max()))
    figures["contact_programs"] = len(programs)
    figures["contact_programs_solved_by_both"] = solved_by_both
    figures["contact_program_max_solution_difference"] = float(worst)
    figures["contact_program_us"] = statistics.median(times["dedicated"])
    figures["contact_program_clarabel_us"] = statistics.median(times["clarabel"])
    figures["contact_program_speedup"] = (figures["contact_program_clarabel_us"]
                                          / figures["contact_program_us"])
    return figures
