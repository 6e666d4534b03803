"""The hand-over of the paper's Section IV as one Drake Diagram, built from a scenario file.

A person brings the box; two paddle arms reach it with the virtual-object planner and the joint
impedance controller (u2), detect contact from noisy 240 Hz motion capture alone (the paper's
criterion over d = 6: both paddle contact points against both markers), take it over with the
projected inverse dynamics controller (u1), carry it, put it on the table, open, and - once the
criterion confirms that contact is broken - go home::

    HumanCarrier ──spatial force──▶ MultibodyPlant ──state──▶ PaddlePositions ──▶ estimator
         ▲ mode                       ▲ actuation  └──box state──▶ MocapSensor ──markers──▶ estimator
         │                            │                                 │ box pose
     selector ◀── probabilities ── ContactProbabilityEstimator            ▼
         │ mode                       │                        HoldLastValid ──▶ supervisor, u1
         ▼                            │
    ModeSwitch ◀── u2: VirtualObjectPlanner → GraspReleasePlanner → CentralizedIK → JointImpedance
         ▲    ◀── release switch ◀── u1: ProjectedInverseDynamics ◀── supervisor (box pose desired)

Each named slot (:data:`SLOTS`) can be swapped: by a YAML tag where the scenario has a Union
(``selector``), or in Python with ``replace={"slot": system}``; a replacement is checked for the
slot's ports.  :func:`simulate_handover` runs it and returns logs and the metrics of
:func:`handover_metrics`.
"""

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, PortDataType
from pydrake.systems.primitives import LogVectorOutput, MatrixGain

from handover_drake import scenario as sc
from handover_drake.contact_phase import make_contact_branch
from handover_drake.controller_plant import make_arms_plant
from handover_drake.free_space import FreeSpaceConfig, make_free_space_controller
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.plant import PoseConfig, SceneConfig, arm_actuation_matrix, arm_state_selector, build_scene
from handover_drake.progress import Progress
from handover_drake.slots import check_slot_names, connect_inputs_by_name, pick, ports, require_ports
from handover_drake.systems.grasp_release_planner import GraspReleasePlanner
from handover_drake.systems.handover_supervisor import HandoverSupervisor, Phase
from handover_drake.systems.hold_last_valid import HoldLastValid
from handover_drake.systems.human_carrier import HumanCarrier
from handover_drake.systems.mocap_sensor import MocapSensor
from handover_drake.systems.mode_switch import ModeSwitch
from handover_drake.systems.paddle_contact_monitor import PaddleContactMonitor
from handover_drake.systems.paddle_positions import PaddlePositions
from handover_drake.systems.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.systems.projected_inverse_dynamics_controller import ContactControllerConfig

DEFAULT_SCENARIO = DIAGRAMS_DIR / "handover.yaml"

SLOTS = ("mocap", "estimator", "selector", "carrier", "free_space", "contact", "supervisor")
"""Replaceable components of the hand-over diagram."""

MARKER_OFFSET = 0.17
"""Distance of each marker inside the box from its grasp surface [m] (paper Fig. 5)."""

GRASP_TOLERANCE = 0.002
"""Per-paddle tolerance on top of the marker offset [m].  It must exceed what the criterion
needs to be confident at the true contact distance (about 2.3 standard errors of the window
mean: 0.6 mm at 1 mm noise, T_k = 15) plus small paddle misalignments, and stay small enough
that a paddle a millimetre short of the face is not taken for contact."""


def _default_free_space() -> FreeSpaceConfig:
    # gamma rises over the last ~0.4 m of the person's approach, so the paddles close in only as
    # the box arrives (not chasing it at the edge of the workspace), and they aim 1 cm inside the
    # faces, so they arrive moving and pressing: the contact is real and quick, and the window
    # mean still lags the approach when the paddles touch (no early switch).
    return FreeSpaceConfig(coordination_radius=0.08, coordination_sharpness=30.0, standoff=-0.01)


@dataclass
class MocapConfig:
    """The motion-capture system (see :class:`~handover_drake.systems.mocap_sensor.MocapSensor`)."""

    rate: float = 240.0
    """Sample rate [Hz] (the paper's OptiTrack: 240 Hz)."""
    noise_std: float = 0.002
    """Noise of each marker, per axis [m] (independent between markers)."""
    rotation_noise_std: float = 0.005
    """Orientation noise [rad] (a random rotation vector per sample)."""
    dropout_probability: float = 0.005
    """Chance to lose a sample with the paddles far away."""
    occluded_dropout_probability: float = 0.05
    """Chance to lose a sample with the paddles on the box (they hide markers)."""
    occlusion_distance: float = 0.1
    """Paddle-to-grasp distance below which the occlusion grows [m]."""
    outlier_probability: float = 0.0
    """Chance that a delivered sample is wrong by ``outlier_magnitude``."""
    outlier_magnitude: float = 0.05
    """Size of an outlier [m]."""
    forced_dropouts: list[list[float]] = field(default_factory=list)
    """[start, end] time windows [s] in which every sample is lost."""


@dataclass
class CarrierConfig:
    """The person (see :class:`~handover_drake.systems.human_carrier.HumanCarrier`)."""

    start_position: list[float] = field(default_factory=lambda: [1.1, 0.05, 0.35])
    """Where the person picks the box up (box centre, world) [m]."""
    start_jitter: float = 0.03
    """Seeded random offset of the start position, per axis, uniform in +-this [m]."""
    start_time: float = 0.3
    """When the person starts walking [s]."""
    approach_duration: float = 3.0
    """Minimum-jerk approach to the hand-over zone [s]."""
    sway_amplitude: float = 0.005
    """Sway of the hand while holding [m]."""
    sway_frequency: float = 0.4
    """[Hz]."""
    stiffness: float = 400.0
    """Hand impedance [N/m] (critically damped with the box mass)."""
    rotational_stiffness: float = 10.0
    """Hand rotational impedance [N m/rad]."""
    release_delay: float = 0.5
    """Contact mode must hold this long before the person lets go [s]."""
    release_duration: float = 0.5
    """The hand's force ramps to zero over this time [s]."""
    push_force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """A second person's push during the carry (paper Fig. 4d-f), world [N]; zeros: none."""
    push_delay: float = 1.0
    """Push start after the release has finished [s]."""
    push_duration: float = 0.3
    """[s]."""


@dataclass
class TaskConfig:
    """What happens after the take-over (see :class:`HandoverSupervisor`)."""

    place_position: list[float] = field(default_factory=lambda: [0.5, 0.0, 0.127])
    """Box centre when placed: on the table top (z = 0) with the box half-height 0.125 [m]."""
    lift_clearance: float = 0.08
    """Height above the place pose the box is carried to before lowering [m]."""
    load_delay: float = 0.3
    """Wait after the person let go, before the carry [s]."""
    carry_duration: float = 2.5
    """[s]."""
    lower_duration: float = 1.5
    """[s]."""
    settle_duration: float = 0.5
    """[s]."""
    press_depth: float = 0.004
    """Commanded depth below the resting height, so the table takes the weight [m]."""
    opening: float = 0.06
    """How far the paddles back off the faces when releasing [m]."""
    opening_duration: float = 1.0
    """[s]."""
    retreat_duration: float = 2.0
    """Return home after the criterion confirms the release [s]."""


@dataclass
class HandoverScenario:
    """One run of the hand-over: every component and number."""

    duration: float = 14.0
    """Simulated time [s]."""
    seed: int = 0
    """Random seed: motion-capture noise and the person's start offset."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    """The plant (arms, box, table); the box starts at the carrier's start position."""
    mocap: MocapConfig = field(default_factory=MocapConfig)
    carrier: CarrierConfig = field(default_factory=CarrierConfig)
    estimator: sc.ContactProbabilityEstimator = field(
        default_factory=lambda: sc.ContactProbabilityEstimator(
            window_size=15, contact_distance=math.sqrt(2.0) * (MARKER_OFFSET + GRASP_TOLERANCE), mode="normal"
        )
    )
    """The criterion over d = 6; delta is the stacked two-paddle distance, sqrt(2) x (offset +
    tolerance).  Its tick is the motion-capture period."""
    selector: sc.Selector = field(default_factory=lambda: sc.ConfidenceSelector(confidence=0.99, release=True))
    """The transition rule (YAML tag)."""
    free_space: FreeSpaceConfig = field(default_factory=_default_free_space)
    """u2: planner, IK and joint impedance gains."""
    contact: ContactControllerConfig = field(default_factory=ContactControllerConfig)
    """u1: projected inverse dynamics gains and friction model."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """Carry, place and release."""

    def validate(self) -> None:
        """Raise ValueError naming a bad field (YAML loading bypasses __init__)."""
        if not self.duration > 0:
            raise ValueError(f"duration must be > 0, got {self.duration!r}")
        if len(self.carrier.start_position) != 3 or len(self.task.place_position) != 3:
            raise ValueError("carrier.start_position and task.place_position need 3 values")


def load_handover(path=DEFAULT_SCENARIO) -> HandoverScenario:
    """Read a :class:`HandoverScenario` from a YAML file."""
    return sc.load_scenario(HandoverScenario, path)


@dataclass
class HandoverDiagram:
    """The built diagram and what a caller needs from it."""

    diagram: object
    scene: object
    systems: dict
    """Systems by slot name, plus "switch", "release_switch", "monitor", "paddles"."""
    loggers: dict
    """VectorLogSinks by signal name."""
    visualizer: Optional[MeshcatVisualizer]
    scenario: HandoverScenario


def build_handover(scenario: HandoverScenario, replace: Optional[dict] = None, meshcat: Optional[Meshcat] = None) -> HandoverDiagram:
    """Build the hand-over Diagram (see the module docstring).

    ``replace`` maps slot names of :data:`SLOTS` to systems used instead of the configured ones;
    each is checked for the ports it is wired through.  With ``meshcat`` the scene is drawn there
    (illustration geometry).
    """
    check_slot_names(replace, SLOTS)
    scenario.validate()
    s = scenario
    rng = np.random.default_rng(s.seed)
    start = np.asarray(s.carrier.start_position, dtype=float) + rng.uniform(-1, 1, 3) * s.carrier.start_jitter
    scene_config = dataclasses.replace(s.scene, box_pose=PoseConfig(xyz=[float(v) for v in start], rpy=[0.0, 0.0, 0.0]))

    builder = DiagramBuilder()
    scene = build_scene(builder, scene_config)
    plant = scene.plant
    arms = make_arms_plant(scene_config)
    period = 1.0 / s.mocap.rate
    box_body = plant.GetBodyByName("box", scene.box)
    systems = {}

    arm_state = builder.AddNamedSystem("arm_state", MatrixGain(arm_state_selector(plant, scene.arm_instances)))
    builder.Connect(plant.get_state_output_port(), arm_state.get_input_port())
    paddles = builder.AddNamedSystem("paddle_positions", PaddlePositions(arms.plant, arms.paddle_frames))
    builder.Connect(arm_state.get_output_port(), paddles.GetInputPort("arm_state"))
    systems["paddles"] = paddles

    def in_box(frame):
        return np.asarray(frame.GetFixedPoseInBodyFrame().translation(), dtype=float)

    m = s.mocap
    mocap = pick("mocap", replace, lambda: MocapSensor(
        [in_box(scene.marker_left), in_box(scene.marker_right)],
        [in_box(scene.grasp_left), in_box(scene.grasp_right)],
        rate=m.rate, noise_std=m.noise_std, rotation_noise_std=m.rotation_noise_std,
        dropout_probability=m.dropout_probability, occluded_dropout_probability=m.occluded_dropout_probability,
        occlusion_distance=m.occlusion_distance, outlier_probability=m.outlier_probability,
        outlier_magnitude=m.outlier_magnitude, forced_dropouts=m.forced_dropouts, seed=s.seed,
    ))
    builder.AddNamedSystem("mocap", mocap)
    require_ports("mocap", mocap, inputs={"box_state": 13, "paddle_positions": 6},
                  outputs={"box_pose_measured": 7, "marker_positions_measured": 6})
    builder.Connect(plant.get_state_output_port(scene.box), mocap.GetInputPort("box_state"))
    builder.Connect(paddles.GetOutputPort("paddle_positions"), mocap.GetInputPort("paddle_positions"))
    systems["mocap"] = mocap

    initial_pose = np.concatenate([[1.0, 0.0, 0.0, 0.0], start])
    held_pose = builder.AddNamedSystem("box_pose_held", HoldLastValid(7, period, initial_pose))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), held_pose.GetInputPort("value"))

    criterion = s.estimator.parameters(dimension=6, default_noise_std=s.mocap.noise_std)
    estimator = pick("estimator", replace, lambda: ContactProbabilityEstimator(criterion, period))
    builder.AddNamedSystem("estimator", estimator)
    require_ports("estimator", estimator, inputs={"system_position": 6, "agent_position": 6})
    builder.Connect(paddles.GetOutputPort("paddle_positions"), estimator.GetInputPort("system_position"))
    builder.Connect(mocap.GetOutputPort("marker_positions_measured"), estimator.GetInputPort("agent_position"))
    systems["estimator"] = estimator

    selector = pick("selector", replace, lambda: s.selector.build(
        contact_distance=criterion.contact_distance, period=period, noise_std=criterion.noise_std))
    builder.AddNamedSystem("selector", selector)
    require_ports("selector", selector, outputs={"mode": 1})
    connect_inputs_by_name(builder, "selector", selector, ports(estimator, "output"))
    mode = selector.GetOutputPort("mode")
    systems["selector"] = selector

    c = s.carrier
    carrier = pick("carrier", replace, lambda: HumanCarrier(
        box_body.index(), box_body.default_mass(), start, scene.handover_zone_centre,
        start_time=c.start_time, approach_duration=c.approach_duration, sway_amplitude=c.sway_amplitude,
        sway_frequency=c.sway_frequency, stiffness=c.stiffness, rotational_stiffness=c.rotational_stiffness,
        release_delay=c.release_delay, release_duration=c.release_duration, push_force=c.push_force,
        push_delay=c.push_delay, push_duration=c.push_duration,
    ))
    builder.AddNamedSystem("carrier", carrier)
    require_ports("carrier", carrier, inputs={"box_state": 13, "mode": 1}, outputs={"released": 1})
    forces = ports(carrier, "output").get("spatial_forces")
    if forces is None or forces.get_data_type() != PortDataType.kAbstractValued:
        raise ValueError("slot 'carrier': needs an abstract output port 'spatial_forces' (ExternallyAppliedSpatialForce list)")
    builder.Connect(plant.get_state_output_port(scene.box), carrier.GetInputPort("box_state"))
    builder.Connect(mode, carrier.GetInputPort("mode"))
    builder.Connect(forces, plant.get_applied_spatial_force_input_port())
    systems["carrier"] = carrier

    t = s.task
    supervisor = pick("supervisor", replace, lambda: HandoverSupervisor(
        t.place_position, lift_clearance=t.lift_clearance, load_delay=t.load_delay,
        carry_duration=t.carry_duration, lower_duration=t.lower_duration,
        settle_duration=t.settle_duration, press_depth=t.press_depth,
    ))
    builder.AddNamedSystem("supervisor", supervisor)
    require_ports("supervisor", supervisor, inputs={"mode": 1, "carrier_released": 1, "box_pose_measured": 7},
                  outputs={"box_pose_desired": 7, "box_velocity_desired": 6, "box_acceleration_desired": 6,
                           "release_command": 1, "retreat_command": 1})
    builder.Connect(mode, supervisor.GetInputPort("mode"))
    builder.Connect(carrier.GetOutputPort("released"), supervisor.GetInputPort("carrier_released"))
    builder.Connect(held_pose.GetOutputPort("held"), supervisor.GetInputPort("box_pose_measured"))
    systems["supervisor"] = supervisor

    home = np.concatenate([frame.CalcPoseInWorld(plant.CreateDefaultContext()).translation() for frame in scene.paddle_frames])
    nx = plant.num_multibody_states()
    free = pick("free_space", replace, lambda: make_free_space_controller(
        scene, s.free_space, arms,
        target_filter=GraspReleasePlanner(home, opening=t.opening, opening_duration=t.opening_duration,
                                          retreat_duration=t.retreat_duration),
    ))
    builder.AddNamedSystem("free_space", free)
    require_ports("free_space", free, inputs={"plant_state": nx, "box_pose_measured": 7, "release_command": 1,
                                              "retreat_command": 1}, outputs={"tau": 14})
    builder.Connect(plant.get_state_output_port(), free.GetInputPort("plant_state"))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), free.GetInputPort("box_pose_measured"))
    builder.Connect(supervisor.GetOutputPort("release_command"), free.GetInputPort("release_command"))
    builder.Connect(supervisor.GetOutputPort("retreat_command"), free.GetInputPort("retreat_command"))
    if "track_measured" in ports(free, "input") and "free_space_idle" in ports(supervisor, "output"):
        builder.Connect(supervisor.GetOutputPort("free_space_idle"), free.GetInputPort("track_measured"))
    systems["free_space"] = free

    contact = pick("contact", replace, lambda: make_contact_branch(scene, s.contact, arms))
    builder.AddNamedSystem("contact", contact)
    require_ports("contact", contact, inputs={"plant_state": nx, "box_pose_measured": 7, "box_pose_desired": 7,
                                              "box_velocity_desired": 6, "box_acceleration_desired": 6},
                  outputs={"tau": 14})
    builder.Connect(plant.get_state_output_port(), contact.GetInputPort("plant_state"))
    builder.Connect(held_pose.GetOutputPort("held"), contact.GetInputPort("box_pose_measured"))
    for name in ("box_pose_desired", "box_velocity_desired", "box_acceleration_desired"):
        builder.Connect(supervisor.GetOutputPort(name), contact.GetInputPort(name))
    systems["contact"] = contact

    # Once the box is down, the contact-mode command is the opening motion, which the free-space
    # machinery (planner -> release planner -> IK -> joint impedance) produces; the selector
    # still decides when contact is over.
    release_switch = builder.AddNamedSystem("release_switch", ModeSwitch(14, input_names=("u_release", "u_hold")))
    builder.Connect(free.GetOutputPort("tau"), release_switch.GetInputPort("u_release"))
    builder.Connect(contact.GetOutputPort("tau"), release_switch.GetInputPort("u_hold"))
    builder.Connect(supervisor.GetOutputPort("release_command"), release_switch.GetInputPort("mode"))
    switch = builder.AddNamedSystem("switch", ModeSwitch(14))
    builder.Connect(release_switch.GetOutputPort("u"), switch.GetInputPort("u_contact"))
    builder.Connect(free.GetOutputPort("tau"), switch.GetInputPort("u_free"))
    builder.Connect(mode, switch.GetInputPort("mode"))
    actuation = builder.AddNamedSystem("actuation", MatrixGain(arm_actuation_matrix(plant, scene.arm_instances)))
    builder.Connect(switch.GetOutputPort("u"), actuation.get_input_port())
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())
    systems["switch"], systems["release_switch"] = switch, release_switch

    paddle_bodies = [frame.body().index() for frame in scene.paddle_frames]
    monitor = builder.AddNamedSystem("contact_monitor", PaddleContactMonitor(box_body.index(), paddle_bodies))
    builder.Connect(plant.get_contact_results_output_port(), monitor.GetInputPort("contact_results"))
    systems["monitor"] = monitor

    signals = {
        "box_state": plant.get_state_output_port(scene.box),
        "paddle_positions": paddles.GetOutputPort("paddle_positions"),
        "markers_measured": mocap.GetOutputPort("marker_positions_measured"),
        "mode": mode,
        "phase": supervisor.GetOutputPort("phase") if "phase" in ports(supervisor, "output") else None,
        "paddle_in_contact": monitor.GetOutputPort("paddle_in_contact"),
        "paddle_normal_force": monitor.GetOutputPort("paddle_normal_force"),
        "box_on_support": monitor.GetOutputPort("box_on_support"),
        "carrier_released": carrier.GetOutputPort("released"),
    }
    for name in ("contact_probability", "separation_probability", "distance_measured", "distance_mean"):
        signals[name] = ports(estimator, "output").get(name)
    loggers = {}
    for name, port in signals.items():
        if port is not None:
            loggers[name] = LogVectorOutput(port, builder, period)
            loggers[name].set_name(f"log_{name}")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene.scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
        )
    diagram = builder.Build()
    diagram.set_name("handover")
    return HandoverDiagram(diagram, scene, systems, loggers, visualizer, scenario)


@dataclass
class HandoverResult:
    """Logs of one run (sampled at the motion-capture rate) and its metrics."""

    t: np.ndarray
    logs: dict
    """Signal name -> array (rows = components, columns = samples)."""
    metrics: dict
    scenario: HandoverScenario


def simulate_handover(
    scenario: HandoverScenario,
    replace: Optional[dict] = None,
    meshcat: Optional[Meshcat] = None,
    record: Optional[str] = None,
    realtime: bool = False,
    show_progress: bool = True,
) -> HandoverResult:
    """Build and simulate ``scenario.duration`` seconds; optionally record a Meshcat replay.

    ``record`` is a path for a self-contained HTML replay (needs ``meshcat``, made here if
    None).  ``realtime`` paces the simulation at the wall clock (for watching live).
    """
    if record and meshcat is None:
        meshcat = Meshcat()
    built = build_handover(scenario, replace, meshcat)
    simulator = Simulator(built.diagram)
    if realtime:
        simulator.set_target_realtime_rate(1.0)
    if built.visualizer is not None and record:
        # Keep drawing live while recording only when someone watches (--meshcat).
        built.visualizer.StartRecording(set_transforms_while_recording=realtime)
    bar = Progress(total=scenario.duration, label="handover", unit="s", quiet=not show_progress)
    wall_start = time.perf_counter()
    simulator.Initialize()
    t = 0.0
    while t < scenario.duration - 1e-9:
        t = min(t + 0.1, scenario.duration)
        simulator.AdvanceTo(t)
        bar.update(t)
    bar.close()
    wall = time.perf_counter() - wall_start
    if built.visualizer is not None and record:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        Path(record).parent.mkdir(parents=True, exist_ok=True)
        Path(record).write_text(meshcat.StaticHtml())
    context = simulator.get_context()
    logs = {}
    times = None
    for name, logger in built.loggers.items():
        log = logger.FindLog(context)
        logs[name] = log.data().copy()
        times = log.sample_times().copy() if times is None else times
    metrics = handover_metrics(times, logs, scenario)
    metrics["sim_time_s"] = float(scenario.duration)
    metrics["wall_time_s"] = float(wall)
    return HandoverResult(times, logs, metrics, scenario)


def handover_metrics(t, logs, scenario: HandoverScenario) -> dict:
    """The run's figures from its logs.

    - ``placed_error_m``: distance of the final box centre from the place target.
    - ``tilt_deg``: final angle between the box's z axis and the vertical.
    - ``handed_over``: the person let go (after a steady contact mode).
    - ``dropped``: the box left both paddles for more than 50 ms while only the robots held it
      (carry to settle), or ended on a support more than 5 cm from the target.
    - ``switches`` (and ``switches_to_contact``, ``switches_to_free``): mode changes.
    - ``false_contact_s``: seconds in contact mode while Drake reports no paddle touching the box,
      before the release was commanded (after it, the time to confirm the break is
      ``release_delay_s``).
    - ``detection_delay_s``: from the first instant both paddles touch to the first switch to
      contact (negative: switched before touching).
    - ``release_delay_s``: from the last paddle leaving the box after the release command to the
      switch back to free.
    """
    dt = float(np.median(np.diff(t)))
    box = logs["box_state"]
    q, p = box[:4, -1], box[4:7, -1]
    target = np.asarray(scenario.task.place_position, dtype=float)
    placed_error = float(np.linalg.norm(p - target))
    w, x, y, z = q / np.linalg.norm(q)
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))
    mode = logs["mode"][0] >= 0.5
    touching = logs["paddle_in_contact"]
    both = (touching[0] > 0.5) & (touching[1] > 0.5)
    none = (touching[0] < 0.5) & (touching[1] < 0.5)
    phase = logs["phase"][0] if "phase" in logs else np.zeros_like(t)
    released = phase >= Phase.RELEASE
    changes = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    to_contact = [k for k in changes if mode[k]]
    to_free = [k for k in changes if not mode[k]]
    robots_only = (phase >= Phase.CARRY) & (phase <= Phase.SETTLE)
    lost = robots_only & none
    on_support = logs["box_on_support"][0] > 0.5
    handed_over = bool(np.any(logs["carrier_released"][0] > 0.5))
    # Dropped: the robots alone lost the box, or it ended on a support away from the target.
    dropped = bool(_longest_run(lost) * dt > 0.05 or (handed_over and on_support[-1] and placed_error > 0.05))
    first_both = np.flatnonzero(both)
    detection = None
    if to_contact and first_both.size:
        detection = float(t[to_contact[0]] - t[first_both[0]])
    release_delay = None
    if to_free and np.any(released):
        first_release = np.flatnonzero(released)[0]
        touching_after = np.flatnonzero(~none[first_release:])
        left = first_release + (touching_after[-1] + 1 if touching_after.size else 0)
        release_delay = float(t[to_free[-1]] - t[min(left, len(t) - 1)])
    return {
        "placed_error_m": placed_error,
        "tilt_deg": tilt,
        "handed_over": handed_over,
        "dropped": dropped,
        "switches": int(len(changes)),
        "switches_to_contact": len(to_contact),
        "switches_to_free": len(to_free),
        "false_contact_s": float(np.count_nonzero(mode & none & ~released) * dt),
        "detection_delay_s": detection,
        "release_delay_s": release_delay,
        "first_contact_time_s": float(t[to_contact[0]]) if to_contact else None,
    }


def _longest_run(flags) -> int:
    """Length of the longest run of True in a boolean array."""
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def bench_handover(quick: bool = False) -> dict:
    """Wall time per simulated second of the default hand-over, next to the same plant stepped
    with zero torques in the same run (``handover-drake bench handover``)."""
    from pydrake.systems.primitives import ConstantVectorSource

    scenario = load_handover()
    duration = 3.0 if quick else scenario.duration
    scenario = dataclasses.replace(scenario, duration=duration)
    full = simulate_handover(scenario, show_progress=False).metrics["wall_time_s"] / duration

    def plant_only() -> float:
        builder = DiagramBuilder()
        scene = build_scene(builder, dataclasses.replace(
            scenario.scene, box_pose=PoseConfig(xyz=list(scenario.carrier.start_position), rpy=[0.0, 0.0, 0.0])))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(scene.plant.num_actuated_dofs())))
        builder.Connect(zero.get_output_port(), scene.plant.get_actuation_input_port())
        simulator = Simulator(builder.Build())
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        return (time.perf_counter() - start) / duration

    plant = float(np.median([plant_only() for _ in range(3)]))
    return {
        "wall_per_sim_s": full,
        "plant_only_wall_per_sim_s": plant,
        "systems_over_plant": full / plant,
        "real_time_factor": 1.0 / full,
    }
