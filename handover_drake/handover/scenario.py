"""The hand-over scenario: every component and number of one run, as ``diagrams/handover.yaml``
fills it in (:func:`load_handover`).
"""

import math
from dataclasses import dataclass, field

from handover_drake.contact.projected_inverse_dynamics_controller import COSTS, SOLVERS, ContactControllerConfig
from handover_drake.criterion import config as sc
from handover_drake.free_space.builder import FreeSpaceConfig
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake import scenario_file as sf
from handover_drake.scenario_file import load_scenario
from handover_drake.scene.plant import SceneConfig
from handover_drake.sensing.builder import MocapConfig

DEFAULT_SCENARIO = DIAGRAMS_DIR / "handover.yaml"

MARKER_OFFSET = 0.17
"""Distance of each marker inside the box from its grasp surface [m] (paper Fig. 5)."""

GRASP_TOLERANCE = 0.002
"""Per-paddle tolerance on top of the marker offset [m].  It must exceed what the criterion
needs to be confident at the true contact distance (about 2.3 standard errors of the window
mean: 0.6 mm at 1 mm noise, T_k = 15) plus small paddle misalignments, and stay small enough
that a paddle a millimetre short of the face is not taken for contact."""


def _default_free_space() -> FreeSpaceConfig:
    # gamma rises over the last ~0.4 m of the person's approach, so the paddles close in only as
    # the box arrives (not chasing it at the edge of the workspace).  They approach along the
    # grasp normals (free_space/normal_approach.py): hover 6 cm outside the faces, keeping out of
    # the box, and close only once aligned with it, at 5 cm/s over the last 8 mm, to 4 mm inside
    # the faces (a light press; u1 squeezes after the switch).  At 5 cm/s the 62 ms window mean
    # still lags the approach when the paddles touch (no early switch); slower would switch
    # before the second paddle touches.  While the box moves faster than 0.3 m/s, a waiting
    # paddle in its path steps sideways out of it (a fast walk from behind an arm otherwise runs
    # the box into that arm's plate: 117-291 N in the robustness matrix without it).
    return FreeSpaceConfig(coordination_radius=0.08, coordination_sharpness=30.0, standoff=-0.004,
                           approach=NormalApproachParameters(dodge_speed=0.3))


@dataclass
class CarrierConfig:
    """The person (see :class:`~handover_drake.handover.human_carrier.HumanCarrier`)."""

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

    def validate(self, prefix: str = "carrier.") -> None:
        """Raise InputError naming the first bad field, e.g. ``carrier.stiffness must be > 0``."""
        sf.check_limits(self, CARRIER_LIMITS, prefix)


CARRIER_LIMITS = {
    "start_position": sf.vector(3), "start_jitter": sf.at_least(0),
    "start_time": sf.at_least(0), "approach_duration": sf.above(0),
    "sway_amplitude": sf.at_least(0), "sway_frequency": sf.at_least(0),
    "stiffness": sf.above(0), "rotational_stiffness": sf.at_least(0),
    "release_delay": sf.at_least(0), "release_duration": sf.above(0),
    "push_force": sf.vector(3), "push_delay": sf.at_least(0), "push_duration": sf.at_least(0),
}


@dataclass
class TaskConfig:
    """What happens after the take-over (see :class:`~handover_drake.handover.handover_supervisor.HandoverSupervisor`)."""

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
    """Random seed: motion-capture noise and the person's start offset.  It is the built
    diagram's default; ``HandoverDiagram.run(seed)`` runs any other seed on the same diagram."""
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
        """Raise InputError (a ValueError) naming the first bad field by its path, e.g.
        ``mocap.rate must be > 0, got 0.0`` (YAML loading bypasses __init__; see LIMITS)."""
        sf.check_limits(self, LIMITS)
        sf.check_criterion(self.estimator, self.selector)
        c = self.contact
        if not c.max_normal_force > c.min_normal_force:
            raise sf.InputError(f"contact.max_normal_force must exceed contact.min_normal_force "
                                f"({c.min_normal_force!r}), got {c.max_normal_force!r}")


LIMITS = {
    # What a user may set in a hand-over scenario, and what each accepts (the estimator and the
    # selector: scenario_file.check_criterion).  tests/test_cli_errors.py checks every path exists.
    "duration": sf.above(0), "seed": sf.integer_at_least(0),
    "scene.time_step": sf.at_least(0),
    "scene.discrete_contact_approximation": sf.one_of("sap", "tamsi", "similar", "lagged"),
    "scene.contact_model": sf.one_of("point", "hydroelastic", "hydroelastic_with_fallback"),
    **{f"scene.{pose}.{part}": sf.vector(3) for pose in ("left_arm_base", "right_arm_base", "table_pose", "box_pose")
       for part in ("xyz", "rpy")},
    "scene.handover_zone_centre": sf.vector(3),
    "scene.left_arm_q0": sf.vector(7), "scene.right_arm_q0": sf.vector(7),
    "mocap.rate": sf.above(0), "mocap.noise_std": sf.at_least(0), "mocap.rotation_noise_std": sf.at_least(0),
    "mocap.dropout_probability": sf.probability(), "mocap.occluded_dropout_probability": sf.probability(),
    "mocap.occlusion_distance": sf.above(0), "mocap.outlier_probability": sf.probability(),
    "mocap.outlier_magnitude": sf.at_least(0), "mocap.forced_dropouts": sf.time_windows(),
    "mocap.burst_dropout_fraction": sf.probability(), "mocap.burst_duration": sf.positive_range(),
    **{f"carrier.{key}": limit for key, limit in CARRIER_LIMITS.items()},
    "free_space.planner_period": sf.above(0), "free_space.ik_period": sf.above(0),
    "free_space.measurement_period": sf.above(0), "free_space.filter_bandwidth": sf.above(0),
    "free_space.object_gain": sf.above(0), "free_space.end_effector_gain": sf.above(0),
    "free_space.intercept_point": sf.vector(3), "free_space.coordination_radius": sf.at_least(0),
    "free_space.coordination_sharpness": sf.at_least(0), "free_space.standoff": sf.finite(),
    "free_space.pregrasp_opening": sf.finite(), "free_space.ik_damping": sf.at_least(0),
    "free_space.ik_orientation_gains": sf.vector(2, sf.at_least(0)),
    "free_space.ik_position_gains": sf.vector(2, sf.at_least(0)),
    "free_space.ik_rotation_weight": sf.at_least(0), "free_space.ik_null_gains": sf.vector(2, sf.at_least(0)),
    "free_space.ik_accel_limit": sf.above(0), "free_space.ik_velocity_scale": sf.between(0, 1, low_open=True),
    "free_space.ik_position_margin": sf.at_least(0),
    "free_space.joint_stiffness": sf.vector(7, sf.above(0)), "free_space.joint_damping": sf.vector(7, sf.above(0)),
    **{f"contact.{name}": sf.at_least(0) for name in (
        "translational_stiffness", "rotational_stiffness", "translational_damping", "rotational_damping",
        "null_space_damping", "disturbance_reserve", "min_normal_force", "torsional_coefficient")},
    "contact.mu": sf.above(0), "contact.friction_safety_factor": sf.at_least(1),
    "contact.max_normal_force": sf.above(0), "contact.cop_half_sizes": sf.vector(2, sf.at_least(0)),
    "contact.solver": sf.one_of(*SOLVERS), "contact.pyramid_facets": sf.integer_at_least(3),
    "contact.cost": sf.one_of(*COSTS), "contact.box_mass": sf.above(0),
    "contact.box_inertia": sf.vector(3, sf.above(0)),
    "task.place_position": sf.vector(3), "task.lift_clearance": sf.at_least(0), "task.load_delay": sf.at_least(0),
    "task.carry_duration": sf.above(0), "task.lower_duration": sf.above(0), "task.settle_duration": sf.at_least(0),
    "task.press_depth": sf.at_least(0), "task.opening": sf.above(0), "task.opening_duration": sf.above(0),
    "task.retreat_duration": sf.above(0),
}


def load_handover(path=DEFAULT_SCENARIO) -> HandoverScenario:
    """Read a :class:`HandoverScenario` from a YAML file."""
    return load_scenario(HandoverScenario, path)
