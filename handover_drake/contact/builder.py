"""The contact phase: the projected inverse dynamics controller u1 wired into diagrams.

- :func:`make_contact_branch`: the u1 branch as a sub-Diagram (full plant state, box pose
  measured and desired in; ``tau`` for the 14 arm actuators out), to sit beside the free-space
  branch u2 in the hand-over diagram.
- :func:`add_contact_branch`: adds that branch to the hand-over diagram, wired to the task
  supervisor.
- :func:`grasp_configuration`: arm joint angles with both paddles on the box grasp frames
  (optionally pressed ``penetration`` into the box), by InverseKinematics.
- :func:`build_contact_simulation`: scene (box held in the air by the paddles) + branch + a
  minimum-jerk box command + pushes, used by the tests, ``examples/contact_hold.py`` and the
  benchmark.
- :func:`bench_controllers_contact`: µs per controller tick (``handover-drake bench controllers``).

The box is held only by contact and friction: nothing here welds, joints or attaches it.
"""

from __future__ import annotations

import statistics
import time
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain

from handover_drake.scene.controller_plant import ArmsPlant, make_arms_plant
from handover_drake.scene.plant import (
    PoseConfig,
    Scene,
    SceneConfig,
    arm_actuation_matrix,
    arm_position_indices,
    arm_state_selector,
    build_scene,
    make_scene_diagram,
)
from handover_drake.contact.min_jerk_pose_trajectory import (
    MinimumJerkPoseTrajectory,
    pose_to_vector,
)
from handover_drake.contact.projected_inverse_dynamics_controller import (
    ContactControllerConfig,
    ProjectedInverseDynamicsController,
)
from handover_drake.contact.spatial_force_pulses import ForcePulse, SpatialForcePulses
from handover_drake.slots import pick, ports, require_ports

__all__ = [
    "box_pose_selector",
    "make_contact_branch",
    "add_contact_branch",
    "grasp_configuration",
    "ContactSimulation",
    "build_contact_simulation",
    "bench_controllers_contact",
]


def box_pose_selector(scene: Scene) -> np.ndarray:
    """Matrix (7 x nx) picking the box's floating positions ``[qw, qx, qy, qz, x, y, z]`` out of
    the full plant state: the true box pose, in the layout of ``box_pose_measured``."""
    plant = scene.plant
    start = plant.GetBodyByName("box", scene.box).floating_positions_start()
    S = np.zeros((7, plant.num_multibody_states()))
    S[np.arange(7), start + np.arange(7)] = 1.0
    return S


def make_contact_branch(
    scene: Scene,
    config: ContactControllerConfig | None = None,
    arms: ArmsPlant | None = None,
) -> Diagram:
    """The contact-phase branch u1 as a Diagram named ``contact_branch``.

    Input ports: ``plant_state`` (the full scene plant's state), ``box_pose_measured`` (7),
    ``box_pose_desired`` (7), ``box_velocity_desired`` (6), ``box_acceleration_desired`` (6)
    (the last two may stay unconnected: zero), ``active`` (1, optional: the mode; while it is 0
    the controller's solver memory is left as it is).  Output ports: ``tau`` (14, left joints 1..7 then
    right 1..7: the arms-plant order; map to the plant's actuation with
    ``arm_actuation_matrix``), ``contact_wrenches_planned`` (12), ``solver_ok`` (1).
    The controller system inside is named ``projected_inverse_dynamics``.
    """
    arms = arms if arms is not None else make_arms_plant(scene.config)
    builder = DiagramBuilder()
    select = builder.AddNamedSystem(
        "arm_state_selector", MatrixGain(arm_state_selector(scene.plant, scene.arm_instances))
    )
    controller = builder.AddNamedSystem(
        "projected_inverse_dynamics",
        ProjectedInverseDynamicsController(config, scene.config, arms),
    )
    builder.Connect(select.get_output_port(), controller.GetInputPort("arm_state"))
    builder.ExportInput(select.get_input_port(), "plant_state")
    for name in ("box_pose_measured", "box_pose_desired", "box_velocity_desired",
                 "box_acceleration_desired", "active"):
        builder.ExportInput(controller.GetInputPort(name), name)
    for name in ("tau", "contact_wrenches_planned", "solver_ok"):
        builder.ExportOutput(controller.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("contact_branch")
    return diagram



def add_contact_branch(builder, scene: Scene, arms: ArmsPlant, config: ContactControllerConfig, plant_state,
                       box_pose_held, supervisor, replace=None):
    """Add the ``contact`` slot (u1) of the hand-over and wire it to the task supervisor.

    The default is :func:`make_contact_branch`.  It reads the plant state, the last valid box
    pose (``box_pose_held``), and the supervisor's desired box pose, velocity and acceleration:
    its ``box_reference`` output (19 = pose | velocity | acceleration) through a
    ``Demultiplexer`` where it has one, else its three outputs of those names.  Returns the
    branch; its output is ``tau`` (14).
    """
    nx = scene.plant.num_multibody_states()
    contact = pick("contact", replace, lambda: make_contact_branch(scene, config, arms))
    builder.AddNamedSystem("contact", contact)
    require_ports("contact", contact, inputs={"plant_state": nx, "box_pose_measured": 7, "box_pose_desired": 7,
                                              "box_velocity_desired": 6, "box_acceleration_desired": 6},
                  outputs={"tau": 14})
    builder.Connect(plant_state, contact.GetInputPort("plant_state"))
    builder.Connect(box_pose_held, contact.GetInputPort("box_pose_measured"))
    names = ("box_pose_desired", "box_velocity_desired", "box_acceleration_desired")
    reference = ports(supervisor, "output").get("box_reference")
    if reference is not None and reference.size() == 19:
        # One Python call a tick for the whole reference, split in C++ (three output ports
        # were three calls back into Python at every step of the hold, plus the cache's).
        split = builder.AddNamedSystem("box_reference_split", Demultiplexer([7, 6, 6]))
        builder.Connect(reference, split.get_input_port())
        for index, name in enumerate(names):
            builder.Connect(split.get_output_port(index), contact.GetInputPort(name))
    else:
        for name in names:
            builder.Connect(supervisor.GetOutputPort(name), contact.GetInputPort(name))
    return contact

def grasp_configuration(
    scene_config: SceneConfig | None = None,
    penetration: float = 0.0,
    tolerance: float = 1e-6,
) -> np.ndarray:
    """Arm joint angles (14, left then right) with both paddle contact frames on the grasp
    frames of the box at ``scene_config.box_pose`` (z axes aligned), each moved ``penetration``
    [m] along its z axis into the box; closest to the scene's q0, within joint limits."""
    diagram, scene = make_scene_diagram(scene_config)
    plant = scene.plant
    plant_context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    ik = InverseKinematics(plant, plant_context, with_joint_limits=True)
    q = ik.q()
    for paddle, grasp_frame in [
        (scene.left_paddle_contact, scene.grasp_left),
        (scene.right_paddle_contact, scene.grasp_right),
    ]:
        target = np.array([0.0, 0.0, penetration])
        ik.AddPositionConstraint(
            paddle, [0, 0, 0], grasp_frame, target - tolerance, target + tolerance
        )
        ik.AddAngleBetweenVectorsConstraint(
            grasp_frame, [0, 0, 1], paddle, [0, 0, 1], 0.0, 10 * tolerance
        )
    iq = arm_position_indices(plant, scene.arm_instances)
    q_start = plant.GetPositions(plant_context)
    box_q = np.setdiff1d(np.arange(plant.num_positions()), iq)
    prog = ik.get_mutable_prog()
    prog.AddBoundingBoxConstraint(q_start[box_q], q_start[box_q], q[box_q])
    prog.AddQuadraticErrorCost(np.eye(len(iq)), scene.q0, q[iq])
    result = Solve(prog, q_start)
    if not result.is_success():
        raise RuntimeError(f"grasp IK failed: {result.get_solution_result()}")
    return result.GetSolution(q)[iq]


class ContactSimulation(NamedTuple):
    """What :func:`build_contact_simulation` made."""

    diagram: Diagram
    """Plant + contact branch + box command + pushes (+ Meshcat, if asked)."""
    scene: Scene
    """The scene (box starts at ``scene.config.box_pose``, in the air between the paddles)."""
    controller: ProjectedInverseDynamicsController
    """The controller inside the branch."""
    branch: Diagram
    """The contact branch (:func:`make_contact_branch`)."""
    trajectory: MinimumJerkPoseTrajectory
    """The desired box pose source."""
    pushes: SpatialForcePulses
    """The disturbance source (pushes on the box)."""
    q_grasp: np.ndarray
    """Initial arm configuration (14)."""


def build_contact_simulation(
    config: ContactControllerConfig | None = None,
    box_xyz=None,
    penetration: float = 0.0015,
    carry_offset=(0.0, 0.0, 0.0),
    carry_start: float = 1e9,
    carry_duration: float = 1.0,
    pushes: list[ForcePulse] | None = None,
    meshcat=None,
    q_grasp: np.ndarray | None = None,
) -> ContactSimulation:
    """A runnable diagram: the box at ``box_xyz`` (default: the hand-over zone centre) squeezed
    between the paddles (arms from :func:`grasp_configuration` with ``penetration``), the u1
    branch fed the TRUE box pose, the command holding the start pose and then moving it by
    ``carry_offset`` [m] (minimum jerk, from ``carry_start`` for ``carry_duration`` s), and
    ``pushes`` on the box.  ``q_grasp`` (14) overrides the IK start; either way the scene's
    default arm positions are set to it, so a fresh Context starts in the grasp.

    The u1 branch is fed the true pose here; a motion-capture model plugs into the same
    ``box_pose_measured`` port (it must deliver finite poses: see the controller)."""
    scene_config = SceneConfig()
    xyz = list(scene_config.handover_zone_centre) if box_xyz is None else list(box_xyz)
    scene_config.box_pose = PoseConfig(xyz=xyz, rpy=[0.0, 0.0, 0.0])
    if q_grasp is None:
        q_grasp = grasp_configuration(scene_config, penetration)
    scene_config.left_arm_q0 = list(q_grasp[:7])
    scene_config.right_arm_q0 = list(q_grasp[7:])

    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    branch = builder.AddSystem(make_contact_branch(scene, config))
    to_u = builder.AddNamedSystem(
        "arm_actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances))
    )
    box_pose = builder.AddNamedSystem("box_pose_true", MatrixGain(box_pose_selector(scene)))
    X_start = scene_config.box_pose.to_rigid_transform()
    X_end = RigidTransform(X_start.rotation(), X_start.translation() + np.asarray(carry_offset))
    trajectory = builder.AddNamedSystem(
        "box_command", MinimumJerkPoseTrajectory(X_start, X_end, carry_start, carry_duration)
    )
    push_source = builder.AddNamedSystem(
        "box_pushes",
        SpatialForcePulses(plant.GetBodyByName("box", scene.box).index(), pushes or []),
    )
    builder.Connect(plant.get_state_output_port(), branch.GetInputPort("plant_state"))
    builder.Connect(plant.get_state_output_port(), box_pose.get_input_port())
    builder.Connect(box_pose.get_output_port(), branch.GetInputPort("box_pose_measured"))
    builder.Connect(trajectory.GetOutputPort("pose"), branch.GetInputPort("box_pose_desired"))
    builder.Connect(trajectory.GetOutputPort("velocity"),
                    branch.GetInputPort("box_velocity_desired"))
    builder.Connect(trajectory.GetOutputPort("acceleration"),
                    branch.GetInputPort("box_acceleration_desired"))
    builder.Connect(branch.GetOutputPort("tau"), to_u.get_input_port())
    builder.Connect(to_u.get_output_port(), plant.get_actuation_input_port())
    builder.Connect(push_source.get_output_port(), plant.get_applied_spatial_force_input_port())
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("contact_phase_simulation")
    controller = branch.GetSubsystemByName("projected_inverse_dynamics")
    return ContactSimulation(diagram, scene, controller, branch, trajectory, push_source,
                             np.asarray(q_grasp))


def _held_box_at_the_zone():
    """(scene_config, q, box): the box at the hand-over zone, the arms' grasp of it (1.5 mm
    into the faces) and the box pose as a 7-vector: the state the controller benches and the
    kernels' compile tick at."""
    scene_config = SceneConfig()
    scene_config.box_pose = PoseConfig(xyz=list(scene_config.handover_zone_centre))
    q = grasp_configuration(scene_config, 0.0015)
    return scene_config, q, pose_to_vector(scene_config.box_pose.to_rigid_transform())


def bench_controllers_contact(quick: bool = False) -> dict:
    """µs per tick of :class:`ProjectedInverseDynamicsController` (dynamics terms, projections,
    impedance and the contact program), evaluated on its own at a grasp configuration with
    fresh, slightly perturbed inputs every tick so nothing is served from the cache: with the
    dedicated program solver (the default, ``projected_id``), Clarabel and the OSQP pyramid.

    ``contact_program_us`` / ``contact_program_clarabel_us``: the median µs of eq. (27)'s
    program solve alone, the dedicated solver and Clarabel on the same recorded program data
    (the Clarabel controller's ticks, in order, each solver warm-started by its previous
    tick as in the controller), and their ratio."""
    ticks = 200 if quick else 2000
    scene_config, q, box = _held_box_at_the_zone()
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
    for k, (A, w0) in enumerate(programs):
        for name, solver in (("dedicated", dedicated), ("clarabel", clarabel)):
            start = time.perf_counter()
            solver.solve(None, None, A, w0)
            if k >= 20:
                times[name].append((time.perf_counter() - start) * 1e6)
    figures["contact_program_us"] = statistics.median(times["dedicated"])
    figures["contact_program_clarabel_us"] = statistics.median(times["clarabel"])
    figures["contact_program_speedup"] = (figures["contact_program_clarabel_us"]
                                          / figures["contact_program_us"])
    return figures


def compile_contact_kernels() -> None:
    """Compile, or load from Numba's cache, the contact branch's compiled kernels (the
    controller's tick algebra and the solver's fast path) by running a few controller ticks at
    a grasp: the same code path as in a diagram, so the same argument types and the same
    machine code.  A simulation would otherwise compile them at its first contact tick (about
    15 s, once per install; ``handover-drake compile``)."""
    scene_config, q, box = _held_box_at_the_zone()
    period = 1e-3
    controller = ProjectedInverseDynamicsController(ContactControllerConfig(), scene_config, update_period=period)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("box_pose_desired").FixValue(context, box)
    controller.GetInputPort("box_pose_measured").FixValue(context, box)
    # The first tick has no warm start (interior point); the later ones start from the memory
    # the periodic update saved (in the Context) and take the fast path.
    simulator = Simulator(controller, context)
    for k in range(3):
        controller.GetInputPort("arm_state").FixValue(context, np.concatenate((q, np.full(14, 1e-4 * k))))
        simulator.AdvanceTo(k * period)
        controller.GetOutputPort("tau").Eval(context)
