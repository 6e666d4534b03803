"""The free-space branch's settings (the scenario's ``free_space:`` entry), with their defaults
and checks.

:class:`FreeSpaceConfig` holds every number of u2: the virtual-object planner's (handed to it as
:class:`~handover_drake.free_space.virtual_object_planner.PlannerParameters` by
:meth:`~FreeSpaceConfig.planner_parameters`), the centralized IK's and the joint impedance's; its
:meth:`~FreeSpaceConfig.validate` is the one place their ranges are checked.
"""

# No ``from __future__ import annotations``: FreeSpaceConfig is read by yaml_load_typed.
import math
from dataclasses import dataclass, field
from typing import ClassVar, Optional

from handover_drake import scenario_file as sf
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.free_space.virtual_object_planner import PlannerParameters

__all__ = ["FreeSpaceConfig", "JOINT_IMPEDANCES", "MOCAP_PERIOD"]

JOINT_IMPEDANCES = ("python", "inverse_dynamics", "drake")
"""Who computes eq. (18) (see :attr:`FreeSpaceConfig.joint_impedance`)."""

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
    higher lags less (its steady-state lag is zero for constant accelerations anyway).  Its
    velocity and acceleration estimates lag a motion near the bandwidth by tens of degrees: at 8
    a hand swaying at 0.9 Hz was met by a virtual object overshooting the sway twice over, so the
    hand-over scenarios run it at 25 (docs/design.md, 'Grasp on the move')."""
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

    LIMITS: ClassVar[dict] = {
        "planner_period": sf.above(0), "ik_period": sf.above(0), "measurement_period": sf.above(0),
        "joint_impedance": sf.one_of(*JOINT_IMPEDANCES),
        "filter_bandwidth": sf.above(0), "object_gain": sf.above(0), "end_effector_gain": sf.above(0),
        "intercept_point": sf.vector(3), "coordination_radius": sf.at_least(0),
        "coordination_sharpness": sf.at_least(0), "standoff": sf.finite(), "pregrasp_opening": sf.finite(),
        "ik_damping": sf.at_least(0), "ik_orientation_gains": sf.vector(2, sf.at_least(0)),
        "ik_position_gains": sf.vector(2, sf.at_least(0)), "ik_rotation_weight": sf.at_least(0),
        "ik_null_gains": sf.vector(2, sf.at_least(0)), "ik_accel_limit": sf.above(0),
        "ik_velocity_scale": sf.between(0, 1, low_open=True), "ik_position_margin": sf.at_least(0),
        "joint_stiffness": sf.vector(7, sf.above(0)), "joint_damping": sf.vector(7, sf.above(0)),
    }
    """What each field accepts (checked by :meth:`validate`; ``approach`` checks its own)."""

    def validate(self, path: str = "free_space") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first field out of range, named
        by ``path``: ``free_space.ik_period must be > 0, got 0.0``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if self.approach is not None:
            self.approach.validate(f"{path}.approach")

    def planner_parameters(self, scene) -> PlannerParameters:
        """The planner's numbers; an unset ``intercept_point`` is the ``scene``'s hand-over zone centre."""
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
