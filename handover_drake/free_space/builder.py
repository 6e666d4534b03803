"""The free-space branch u2 of the hybrid controller (paper Appendix A) as one reusable Diagram.

    plant state ──▶ [arm selector] ──▶ JointImpedanceController (eq. 18) ──▶ tau (14)
                          │                     ▲ desired_state, desired_acceleration
                          └─(init)─▶ CentralizedIK ◀── grasp pose / velocity / acceleration
                                        │ commanded end-effector state      ▲
                                        └───────────────▶ VirtualObjectPlanner (eqs. 14-16)
    box_pose_measured (mocap) ─────────────────────────────────▶┘

Rates: the planner (and the hand-over's GraspReleasePlanner between it and the IK) and the IK
tick at the motion capture's 240 Hz, the rate of their only measured input; the joint
impedance runs at the plant's 1 kHz on the IK's desired state moved along its acceleration to
the current time (no 240 Hz steps in the torque).  While ``track_measured`` is high (u1 holds
the box) the IK follows the measured arms and the planner idles.

:func:`make_free_space_controller` builds it from a :class:`FreeSpaceConfig`, and
:func:`add_free_space_branch` adds it to the hand-over diagram, wired to the task supervisor;
:func:`add_box_mocap` makes the 7-vector ``box_pose_measured`` from the plant (optionally noisy,
sampled at the motion-capture rate); :func:`simulate_free_space_reach` is the closed-loop
scenario of ``examples/free_space_reach.py`` and ``tests/test_free_space.py``;
:func:`bench_controllers_free_space` is ``handover-drake bench controllers``.
"""

# No ``from __future__ import annotations``: FreeSpaceConfig is read by yaml_load_typed.
import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, MatrixGain

from handover_drake.scene.controller_plant import ArmsPlant, make_arms_plant
from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model_of
from handover_drake.scene.plant import Scene, SceneConfig, arm_actuation_matrix, arm_state_selector, build_scene
from handover_drake.free_space.box_path_follower import BoxPathFollower, ScriptedBoxPath
from handover_drake.free_space.centralized_ik import CentralizedIK
from handover_drake.free_space.joint_impedance_controller import (
    JointImpedanceController,
    make_inverse_dynamics_joint_impedance,
)
from handover_drake.sensing.noisy_sensor import NoisySensor
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.free_space.virtual_object_planner import PlannerParameters, VirtualObjectPlanner
from handover_drake.slots import pick, ports, require_ports

__all__ = [
    "FreeSpaceConfig",
    "make_free_space_controller",
    "add_free_space_branch",
    "add_box_mocap",
    "ReachResult",
    "simulate_free_space_reach",
    "bench_controllers_free_space",
]

MOCAP_PERIOD = 1.0 / 240.0  # paper: 240 Hz motion capture


@dataclass
class FreeSpaceConfig:
    """Every number of the u2 branch; the defaults reach the scripted box of the examples."""

    planner_period: float = MOCAP_PERIOD
    """Virtual-object planner tick [s] (authors' code: 2 ms).  Default: the motion capture's
    period, the rate its only measured input changes at (at 1 kHz, 3 ticks in 4 only extrapolate
    the last sample; costs 4x the time for the same information).  Keep it equal to ik_period:
    the planner publishes its targets for one tick ahead, which is exact only then."""
    ik_period: float = MOCAP_PERIOD
    """CentralizedIK tick [s].  Default: the planner's (whose targets it follows; see above).
    The torque still runs at the plant's 1 kHz (the paper's robots): the joint impedance reads
    the IK's desired state moved along its constant-acceleration path to the current time
    (CentralizedIK's ``desired_state``), so the torque does not step at the IK's rate.  The
    hand-over's GraspReleasePlanner ticks at this period too (it sits between planner and IK)."""
    measurement_period: float = MOCAP_PERIOD
    """Motion-capture sample period the planner's filter runs at [s]."""
    measurement_delay: Optional[float] = None
    """Age of a motion-capture sample when the planner reads it [s]; None: one
    measurement_period, right for a sampler on the same grid (see PlannerParameters)."""
    joint_impedance: str = "python"
    """Who computes eq. (18), M (qdd_d - D_d e_v - K_d e_q) + H; all three agree to 1e-8
    (tests/test_free_space.py, against the formula) and give the hand-over the same metrics:

    - ``python`` (default): :class:`JointImpedanceController` (one reused plant context, one
      inverse-dynamics pass);
    - ``inverse_dynamics``: Drake's C++ ``InverseDynamics`` on a ``MatrixGain`` of the inputs
      (:func:`~handover_drake.free_space.joint_impedance_controller.make_inverse_dynamics_joint_impedance`),
      no Python call at 1 kHz.  Not faster here: alone, on the breakdown's logged inputs, its
      three systems cost ~39 µs a tick against the Python system's ~25 (``InverseDynamics``
      copies its input state into its own plant context every evaluation); whole default
      hand-overs were within 1 % of each other (best of four interleaved runs each, 8081f6d);
    - ``drake``: Drake's ``InverseDynamicsController`` (reference acceleration, no integral
      gain).  Its PID keeps an integrator's continuous state even with a zero gain, so the
      simulator integrates it every step: the default hand-over ran 0.77 s per simulated second
      with ``python`` against 0.89 s with ``drake`` (c40111c, interleaved)."""
    filter_bandwidth: float = 8.0
    """Bandwidth of the planner's alpha-beta-gamma filter on the measured box position [rad/s]:
    a triple error pole at exp(-bandwidth * measurement_period).  Lower rejects more noise,
    higher lags less (its steady-state lag is zero for constant accelerations anyway)."""
    object_gain: float = 8.0
    """g of the virtual object: A1 = -g^2 I, A2 = -2 g I (eq. 14) [1/s]."""
    end_effector_gain: float = 10.0
    """g_R of the end-effector coupling/tracking: A1R = -g_R^2 I, A2R = -2 g_R I (eqs. 15-16)."""
    intercept_point: Optional[list[float]] = None
    """x_I, origin of eq. (14), world [m]; None: the scene's hand-over zone centre."""
    coordination_radius: float = 0.35
    """gamma = 1 while the box is within this distance of x_I [m]."""
    coordination_sharpness: float = 20.0
    """c of gamma = exp(-c (||x_e - x_I|| - radius)^2) outside the radius [1/m^2]."""
    standoff: float = 0.0
    """Gap kept between paddle and face at gamma = 1 [m] (0: grasp; a few mm: stop short)."""
    pregrasp_opening: float = -1.0
    """Extra paddle opening along the face normals at gamma = 0 [m]; negative: the arms' initial
    opening (so the paddles start where they are)."""
    approach: Optional[NormalApproachParameters] = None
    """None: the paper's approach (the paddles close with gamma, straight at their grasp points).
    Given (YAML: ``approach: {pregrasp_standoff: 0.06, ...}``): each paddle hovers at a pre-grasp
    ``pregrasp_standoff`` outside its face and closes to ``standoff`` along the normal only once
    both are aligned; see :mod:`~handover_drake.free_space.normal_approach`."""
    ik_damping: float = 0.01
    """lambda of the IK's damped least squares (see CentralizedIK)."""
    ik_orientation_gains: list[float] = field(default_factory=lambda: [100.0, 20.0])
    """(K_p, K_d) of the IK's paddle-orientation servo [1/s^2, 1/s]."""
    ik_position_gains: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """(K_p, K_d) of the IK's translational servo; 0: eq. (16) already closes that loop."""
    ik_rotation_weight: float = 0.5
    """Weight of the rotational rows against the translational ones [m/rad]."""
    ik_null_gains: list[float] = field(default_factory=lambda: [10.0, 2.0 * math.sqrt(10.0)])
    """(k, d) of the IK's null-space posture servo towards q0 [1/s^2, 1/s]."""
    ik_accel_limit: float = 20.0
    """|qdd_d| bound per joint [rad/s^2]."""
    ik_velocity_scale: float = 0.9
    """Fraction of the joints' velocity limits the IK may command."""
    ik_position_margin: float = 0.05
    """Distance the IK keeps from the joints' position limits [rad]."""
    joint_stiffness: list[float] = field(default_factory=lambda: [400.0] * 7)
    """K_d of eq. (18) for joints 1..7 of each arm [1/s^2]."""
    joint_damping: list[float] = field(default_factory=lambda: [40.0] * 7)
    """D_d of eq. (18) for joints 1..7 of each arm [1/s] (2 sqrt(K_d): critically damped)."""

    def planner_parameters(self, scene: Scene) -> PlannerParameters:
        x_i = scene.handover_zone_centre if self.intercept_point is None else self.intercept_point
        return PlannerParameters(
            period=self.planner_period,
            measurement_period=self.measurement_period,
            measurement_delay=self.measurement_delay,
            filter_bandwidth=self.filter_bandwidth,
            object_gain=self.object_gain,
            end_effector_gain=self.end_effector_gain,
            intercept_point=[float(v) for v in x_i],
            coordination_radius=self.coordination_radius,
            coordination_sharpness=self.coordination_sharpness,
            standoff=self.standoff,
            pregrasp_opening=self.pregrasp_opening,
            approach=self.approach,
        )


def make_free_space_controller(
    scene: Scene,
    config: Optional[FreeSpaceConfig] = None,
    arms: Optional[ArmsPlant] = None,
    target_filter=None,
) -> Diagram:
    """The u2 branch as a Diagram named ``free_space_controller``.

    ``target_filter``, if given, is a system inserted between the planner and the IK: it has
    input and output ports named ``grasp_{position,orientation,velocity,acceleration}_desired``
    (the planner's layouts); inputs named ``end_effector_{position,velocity,acceleration}`` get
    the IK's commanded end-effector state (as the planner does), and its other input ports are
    exported under their own names (e.g. the hand-over's ``GraspReleasePlanner`` adds
    ``release_command`` and ``retreat_command``), except ``track_measured``, which gets the
    diagram's.  If it has an output ``planner_idle``, that drives the planner's ``idle`` input
    (instead of ``track_measured``).

    Input ports:
        ``plant_state`` (scene plant's nx): the full plant state [q; v] (box included).
        ``track_measured`` (1), optional: high while u2 is not in control: the IK follows the
            measured arms and the planner idles (see CentralizedIK, VirtualObjectPlanner).
        ``box_pose_measured`` (7): quaternion wxyz + box centre xyz [m], world (NaN = lost).
    Output ports:
        ``tau`` (14): arm joint torques, left joints 1..7 then right 1..7 [N m]
            (map to the plant's actuation with ``arm_actuation_matrix``; for the scene plant it is
            the identity).
        ``desired_state`` (28), ``desired_acceleration`` (14): the IK's q_d, v_d, qdd_d.
        ``end_effector_position_commanded`` (6): the paddles' commanded contact points p(q_d).
        ``grasp_position_desired`` (6), ``virtual_object_state`` (6), ``coordination`` (3),
        ``box_state_estimated`` (9): the planner's outputs (see VirtualObjectPlanner).
    The IK starts from the plant's arm state at initialization (Simulator.Initialize).
    """
    config = config if config is not None else FreeSpaceConfig()
    arms = arms if arms is not None else make_arms_plant(scene.config)
    plant = scene.plant
    builder = DiagramBuilder()

    selector = builder.AddNamedSystem("arm_state_selector", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    grasp_offsets = tuple(frame.GetFixedPoseInBodyFrame() for frame in (scene.grasp_left, scene.grasp_right))
    if not all(f.body().index() == scene.box_frame.body().index() for f in (scene.grasp_left, scene.grasp_right)):
        raise ValueError("grasp frames must be fixed to the box body")
    planner = builder.AddNamedSystem(
        "virtual_object_planner", VirtualObjectPlanner(config.planner_parameters(scene), grasp_offsets)
    )
    ik = builder.AddNamedSystem(
        "centralized_ik",
        CentralizedIK(
            arms.plant,
            arms.paddle_frames,
            config.ik_period,
            scene.q0,
            damping=config.ik_damping,
            position_gains=tuple(config.ik_position_gains),
            orientation_gains=tuple(config.ik_orientation_gains),
            rotation_weight=config.ik_rotation_weight,
            null_gains=tuple(config.ik_null_gains),
            accel_limit=config.ik_accel_limit,
            velocity_scale=config.ik_velocity_scale,
            position_margin=config.ik_position_margin,
        ),
    )
    kp, kd = np.tile(config.joint_stiffness, 2), np.tile(config.joint_damping, 2)
    if config.joint_impedance == "drake":
        controller = builder.AddNamedSystem(
            "joint_impedance_controller",
            InverseDynamicsController(arms.plant, kp, np.zeros_like(kp), kd, True),
        )
        controller_ports = (controller.get_input_port_estimated_state(), controller.get_input_port_desired_state(),
                            controller.get_input_port_desired_acceleration(),
                            controller.get_output_port_generalized_force())
    elif config.joint_impedance in ("python", "inverse_dynamics"):
        system = (JointImpedanceController(arms.plant, kp, kd, arms_dynamics_model_of(arms))
                  if config.joint_impedance == "python"
                  else make_inverse_dynamics_joint_impedance(arms.plant, kp, kd))
        controller = builder.AddNamedSystem("joint_impedance_controller", system)
        controller_ports = tuple(controller.GetInputPort(name) for name in
                                 ("arm_state", "desired_state", "desired_acceleration")) + (controller.GetOutputPort("tau"),)
    else:
        raise ValueError("free_space.joint_impedance must be 'python', 'inverse_dynamics' or 'drake', "
                         f"got {config.joint_impedance!r}")
    arm_state_in, desired_state_in, desired_acceleration_in, tau_out = controller_ports
    targets = [f"grasp_{name}_desired" for name in ("position", "orientation", "velocity", "acceleration")]
    if target_filter is None:
        for name in targets:
            builder.Connect(planner.GetOutputPort(name), ik.GetInputPort(name))
    else:
        builder.AddNamedSystem("target_filter", target_filter)
        for name in targets:
            builder.Connect(planner.GetOutputPort(name), target_filter.GetInputPort(name))
            builder.Connect(target_filter.GetOutputPort(name), ik.GetInputPort(name))
        commanded = [f"end_effector_{name}" for name in ("position", "velocity", "acceleration", "orientation")]
        for i in range(target_filter.num_input_ports()):
            port = target_filter.get_input_port(i)
            if port.get_name() in commanded:  # the IK's commanded end-effector state, for feedback
                builder.Connect(ik.GetOutputPort(port.get_name()), port)
            elif port.get_name() not in targets and port.get_name() != "track_measured":
                builder.ExportInput(port, port.get_name())
    for name in ("position", "velocity", "acceleration", "orientation"):
        builder.Connect(ik.GetOutputPort(f"end_effector_{name}"), planner.GetInputPort(f"end_effector_{name}"))
    builder.Connect(selector.get_output_port(), ik.GetInputPort("arm_state"))
    builder.Connect(selector.get_output_port(), arm_state_in)
    builder.Connect(ik.GetOutputPort("desired_state"), desired_state_in)
    builder.Connect(ik.GetOutputPort("desired_acceleration"), desired_acceleration_in)

    builder.ExportInput(selector.get_input_port(), "plant_state")
    builder.ExportInput(planner.GetInputPort("box_pose_measured"), "box_pose_measured")
    # Optional: high while another controller drives the arms, so the IK follows the measured
    # arms (one kinematics pass) and u2 takes over from where the arms are, and the planner
    # idles (filter only; see VirtualObjectPlanner): nothing of u2's output is used meanwhile.
    builder.ExportInput(ik.GetInputPort("track_measured"), "track_measured")
    if target_filter is not None and target_filter.HasInputPort("track_measured"):
        builder.ConnectInput("track_measured", target_filter.GetInputPort("track_measured"))
    if target_filter is not None and target_filter.HasOutputPort("planner_idle"):
        # The filter knows when nothing reads the planner (e.g. the release path replaced it).
        builder.Connect(target_filter.GetOutputPort("planner_idle"), planner.GetInputPort("idle"))
    else:
        builder.ConnectInput("track_measured", planner.GetInputPort("idle"))
    builder.ExportOutput(tau_out, "tau")
    builder.ExportOutput(ik.GetOutputPort("desired_state"), "desired_state")
    builder.ExportOutput(ik.GetOutputPort("desired_acceleration"), "desired_acceleration")
    builder.ExportOutput(ik.GetOutputPort("end_effector_position"), "end_effector_position_commanded")
    for name in ("grasp_position_desired", "virtual_object_state", "coordination", "box_state_estimated"):
        builder.ExportOutput(planner.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("free_space_controller")
    return diagram



def add_free_space_branch(builder, scene: Scene, arms: ArmsPlant, config: FreeSpaceConfig, target_filter,
                          plant_state: OutputPort, box_pose_measured: OutputPort, supervisor, replace=None):
    """Add the ``free_space`` slot (u2) of the hand-over and wire it to the task supervisor.

    The default is :func:`make_free_space_controller` with ``target_filter`` (the hand-over's
    ``GraspReleasePlanner``).  It reads the plant state, the measured box pose, and the
    supervisor's ``release_command``, ``retreat_command`` and, when both sides have it,
    ``free_space_idle`` (into ``track_measured``).  Returns the branch; its output is ``tau`` (14).
    """
    nx = scene.plant.num_multibody_states()
    free = pick("free_space", replace, lambda: make_free_space_controller(scene, config, arms, target_filter=target_filter))
    builder.AddNamedSystem("free_space", free)
    require_ports("free_space", free, inputs={"plant_state": nx, "box_pose_measured": 7, "release_command": 1,
                                              "retreat_command": 1}, outputs={"tau": 14})
    builder.Connect(plant_state, free.GetInputPort("plant_state"))
    builder.Connect(box_pose_measured, free.GetInputPort("box_pose_measured"))
    builder.Connect(supervisor.GetOutputPort("release_command"), free.GetInputPort("release_command"))
    builder.Connect(supervisor.GetOutputPort("retreat_command"), free.GetInputPort("retreat_command"))
    if "track_measured" in ports(free, "input") and "free_space_idle" in ports(supervisor, "output"):
        builder.Connect(supervisor.GetOutputPort("free_space_idle"), free.GetInputPort("track_measured"))
    return free

def add_box_mocap(
    builder: DiagramBuilder, scene: Scene, noise_std: float = 0.0, period: float = MOCAP_PERIOD, seed: int = 0
) -> tuple[OutputPort, NoisySensor]:
    """Motion capture of the box: the 7-vector [qw, qx, qy, qz, x, y, z] of the box pose,
    sampled every ``period`` with Gaussian noise ``noise_std`` [m] on the position (orientation
    exact).  Returns (the ``measured`` port, the NoisySensor, for its seed)."""
    plant = scene.plant
    S = np.zeros((7, 13))
    S[:, :7] = np.eye(7)  # plant box state: [qw qx qy qz x y z w v]
    reorder = builder.AddNamedSystem("box_pose_from_state", MatrixGain(S))
    builder.Connect(plant.get_state_output_port(scene.box), reorder.get_input_port())
    sensor = builder.AddNamedSystem(
        "box_mocap", NoisySensor(7, period, noise_std=[0.0] * 4 + [noise_std] * 3, seed=seed)
    )
    builder.Connect(reorder.get_output_port(), sensor.get_input_port())
    return sensor.GetOutputPort("measured"), sensor


# ---------------------------------------------------------------------------------------------
# The closed-loop reach scenario


@dataclass
class ReachResult:
    """Logs of :func:`simulate_free_space_reach` (times at the log period)."""

    t: np.ndarray
    """Sample times (N,) [s]."""
    paddle_position: np.ndarray
    """Actual paddle contact points (N, 2, 3) [m] (left, right)."""
    paddle_velocity: np.ndarray
    """Their translational velocities (N, 2, 3) [m/s]."""
    grasp_position: np.ndarray
    """The box's actual grasp points (N, 2, 3) [m]."""
    grasp_velocity: np.ndarray
    """Their velocities (N, 2, 3) [m/s]."""
    paddle_z_error: np.ndarray
    """Angle between each paddle's z axis and its grasp frame's z axis (N, 2) [rad]."""
    arm_q: np.ndarray
    """Arm joint positions (N, 14) [rad]."""
    coordination: np.ndarray
    """gamma, gammadot, gammaddot (N, 3)."""
    arm_arm_distance: np.ndarray
    """Smallest signed distance between a left-arm and a right-arm geometry (N,) [m]."""
    virtual_grasp_position: np.ndarray
    """The planner's desired grasp points x_v^i (N, 2, 3) [m]."""
    virtual_object_state: np.ndarray
    """The planner's [x_v, xdot_v] (N, 6)."""
    box_state_estimated: np.ndarray
    """The planner's filtered box [x_e, xdot_e, xddot_e] (N, 9)."""
    commanded_paddle_position: np.ndarray
    """The IK's commanded paddle contact points p(q_d) (N, 2, 3) [m]."""
    box_stop_time: float
    """When the scripted box comes to rest [s]."""
    wall_time: float
    """Wall-clock simulation time [s]."""


def _arm_arm_distance(scene: Scene, query, inspector) -> float:
    """Smallest signed distance over geometry pairs with one geometry on each arm."""
    plant = scene.plant
    left = set(plant.GetBodyIndices(scene.left_arm))
    right = set(plant.GetBodyIndices(scene.right_arm))
    best = math.inf
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.5):
        a = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A)).index()
        b = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B)).index()
        if (a in left and b in right) or (a in right and b in left):
            best = min(best, pair.distance)
    return best


def simulate_free_space_reach(
    config: Optional[FreeSpaceConfig] = None,
    path: Optional[ScriptedBoxPath] = None,
    noise_std: float = 0.0,
    seed: int = 0,
    duration: Optional[float] = None,
    meshcat: Optional[Meshcat] = None,
    record: bool = False,
    scene_config: Optional[SceneConfig] = None,
    log_period: float = 0.01,
) -> ReachResult:
    """Both paddles reach the scripted moving box: scene plant + BoxPathFollower + mocap + u2.

    The box is a free body pushed along ``path`` by :class:`BoxPathFollower` (so it moves as
    scripted whatever the arms do, unless they push it); the arms start at q0; the controller
    sees only the box's motion-capture pose (240 Hz, ``noise_std`` on the position).  Runs to
    ``duration`` (default: path end + 0.5 s).  If ``meshcat`` is given it is drawn there, and
    ``record`` records the run for ``meshcat.StaticHtml()``.
    """
    config = config if config is not None else FreeSpaceConfig(standoff=0.004)
    path = path if path is not None else ScriptedBoxPath()
    duration = duration if duration is not None else path.end_time + 0.5
    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    box_body = plant.GetBodyByName("box", scene.box)

    follower = builder.AddNamedSystem(
        "box_path_follower", BoxPathFollower(plant, box_body, path, np.eye(3))
    )
    builder.Connect(plant.get_state_output_port(scene.box), follower.get_input_port())
    builder.Connect(follower.get_output_port(), plant.get_applied_spatial_force_input_port())
    mocap, sensor = add_box_mocap(builder, scene, noise_std=noise_std, seed=seed)
    controller = builder.AddSystem(make_free_space_controller(scene, config))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("plant_state"))
    builder.Connect(mocap, controller.GetInputPort("box_pose_measured"))
    actuation = builder.AddNamedSystem("arm_actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(controller.GetOutputPort("tau"), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, log_period)
    gamma_log = LogVectorOutput(controller.GetOutputPort("coordination"), builder, log_period)
    virtual_log = LogVectorOutput(controller.GetOutputPort("grasp_position_desired"), builder, log_period)
    object_log = LogVectorOutput(controller.GetOutputPort("virtual_object_state"), builder, log_period)
    estimate_log = LogVectorOutput(controller.GetOutputPort("box_state_estimated"), builder, log_period)
    commanded_log = LogVectorOutput(controller.GetOutputPort("end_effector_position_commanded"), builder, log_period)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, box_body, RigidTransform(path.position(0.0)))
    plant.SetFreeBodySpatialVelocity(plant_context, box_body, SpatialVelocity(np.zeros(3), path.velocity(0.0)))
    sensor.set_seed(sensor.GetMyMutableContextFromRoot(context), seed)
    if visualizer is not None and record:
        visualizer.StartRecording()
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    if visualizer is not None and record:
        visualizer.PublishRecording()

    # Post-process the logged states with a scratch diagram context (FK, geometry queries).
    log = state_log.FindLog(context)
    t = log.sample_times()
    X = log.data().T
    scratch = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(scratch)
    sg_context = scene.scene_graph.GetMyContextFromRoot(scratch)
    query_port = scene.scene_graph.get_query_output_port()
    world = plant.world_frame()
    paddles = scene.paddle_frames
    grasps = (scene.grasp_left, scene.grasp_right)
    n = len(t)
    pp, pv, gp, gv = (np.zeros((n, 2, 3)) for _ in range(4))
    zerr = np.zeros((n, 2))
    dist = np.zeros(n)
    iq = np.array([plant.GetJointByName(f"iiwa_joint_{j}", m).position_start() for m in scene.arm_instances for j in range(1, 8)])
    for k in range(n):
        plant.SetPositionsAndVelocities(pc, X[k])
        v = X[k][plant.num_positions():]
        for i in range(2):
            for frames, P, V in ((paddles, pp, pv), (grasps, gp, gv)):
                P[k, i] = frames[i].CalcPoseInWorld(pc).translation()
                J = plant.CalcJacobianTranslationalVelocity(pc, JacobianWrtVariable.kV, frames[i], np.zeros(3), world, world)
                V[k, i] = J @ v
            z_p = paddles[i].CalcPoseInWorld(pc).rotation().matrix()[:, 2]
            z_g = grasps[i].CalcPoseInWorld(pc).rotation().matrix()[:, 2]
            zerr[k, i] = math.acos(min(1.0, max(-1.0, float(z_p @ z_g))))
        dist[k] = _arm_arm_distance(scene, query_port.Eval(sg_context), query_port.Eval(sg_context).inspector())
    return ReachResult(
        t=t,
        paddle_position=pp,
        paddle_velocity=pv,
        grasp_position=gp,
        grasp_velocity=gv,
        paddle_z_error=zerr,
        arm_q=X[:, iq],
        coordination=gamma_log.FindLog(context).data().T,
        arm_arm_distance=dist,
        virtual_grasp_position=virtual_log.FindLog(context).data().T.reshape(-1, 2, 3),
        virtual_object_state=object_log.FindLog(context).data().T,
        box_state_estimated=estimate_log.FindLog(context).data().T,
        commanded_paddle_position=commanded_log.FindLog(context).data().T.reshape(-1, 2, 3),
        box_stop_time=path.end_time,
        wall_time=wall,
    )


# ---------------------------------------------------------------------------------------------
# Benchmark


def _median_us(samples) -> float:
    return statistics.median(samples) * 1e6


def bench_controllers_free_space(quick: bool = False) -> dict:
    """Median µs per tick, same run: JointImpedanceController (Python, eq. 18) next to Drake's C++
    InverseDynamicsController on the same arms plant (both through the same Python harness: fix
    new input values, evaluate the torque output), one CentralizedIK tick (its periodic
    discrete update) and one VirtualObjectPlanner tick (its planner event)."""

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

    # One IK tick at the default posture, desired = a small offset (the solve path is the same
    # at every tick; clamping passes are the exception).
    ik, context = _ik_reaching_from(arms, scene.q0, rng.uniform(-1, 1, 12))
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


def _ik_reaching_from(arms, q0, acceleration_desired):
    """A 1 kHz CentralizedIK at posture q0 and its Context, its inputs fixed: the paddles'
    targets 1 cm off in x, y and z, upright orientations, zero velocity and the given
    acceleration (12)."""
    ik = CentralizedIK(arms.plant, arms.paddle_frames, 0.001, q0)
    context = ik.CreateDefaultContext()
    p0 = ik.GetOutputPort("end_effector_position").Eval(context).copy()
    ik.GetInputPort("grasp_position_desired").FixValue(context, p0 + 0.01)
    ik.GetInputPort("grasp_orientation_desired").FixValue(context, np.tile([1.0, 0.0, 0.0, 0.0], 2))
    ik.GetInputPort("grasp_velocity_desired").FixValue(context, np.zeros(12))
    ik.GetInputPort("grasp_acceleration_desired").FixValue(context, acceleration_desired)
    return ik, context


def compile_ik_kernel() -> None:
    """Compile, or load from Numba's cache, the free-space branch's compiled kernels (the IK's
    acceleration solve and the arms' dynamics terms; eq. (18)) by running one IK tick and one
    eq. (18) evaluation (the same code paths as in a diagram; ``handover-drake compile``)."""
    scene_config = SceneConfig()
    q0 = np.asarray(scene_config.left_arm_q0 + scene_config.right_arm_q0)
    arms = make_arms_plant(scene_config)
    ik, context = _ik_reaching_from(arms, q0, np.zeros(12))
    ik.EvalUniquePeriodicDiscreteUpdate(context)
    config = FreeSpaceConfig()
    controller = JointImpedanceController(arms.plant, np.tile(config.joint_stiffness, 2),
                                          np.tile(config.joint_damping, 2), arms_dynamics_model_of(arms))
    context = controller.CreateDefaultContext()
    x = np.concatenate((q0, np.zeros(14)))
    for name, value in (("arm_state", x), ("desired_state", x), ("desired_acceleration", np.zeros(14))):
        controller.GetInputPort(name).FixValue(context, value)
    controller.GetOutputPort("tau").Eval(context)
