"""BoxPathFollower: moves the free box along a scripted path by an applied spatial force.

Used where the box must move on a known path without a person model (the free-space examples
and tests): the box stays a free body of the plant, so its pose is what the plant simulates and
what motion capture measures, and it can still be touched; the path is followed by a stiff PD
force with acceleration and gravity feed-forward instead of being set kinematically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import RigidBody

from handover_drake.rotations import quaternion_to_rotation, rotation_error
from handover_drake.leaf_system import LeafSystem

__all__ = ["ScriptedBoxPath", "BoxPathFollower"]


@dataclass
class ScriptedBoxPath:
    """A straight-line path from ``start`` to ``stop``: constant ``speed`` from t = 0, then a
    cosine speed ramp to rest over ``stop_time`` s (speed v(t) = speed (1 + cos(pi s)) / 2 for
    s = (t - t_brake) / stop_time), ending exactly at ``stop``.  Position, velocity and
    acceleration are continuous; orientation is held constant (the box's initial one)."""

    start: tuple = (1.15, 0.1, 0.55)
    """Box centre at t = 0, world [m]."""
    stop: tuple = (0.55, 0.0, 0.45)
    """Box centre at rest, world [m]."""
    speed: float = 0.2
    """Cruise speed [m/s] (the box moves at it from t = 0)."""
    stop_time: float = 2.0
    """Duration of the braking ramp [s]; braking covers speed * stop_time / 2 m."""

    def __post_init__(self):
        self._p0 = np.asarray(self.start, dtype=float)
        self._p1 = np.asarray(self.stop, dtype=float)
        length = float(np.linalg.norm(self._p1 - self._p0))
        self._u = (self._p1 - self._p0) / length
        brake = 0.5 * self.speed * self.stop_time
        if brake > length:
            raise ValueError("ScriptedBoxPath: path too short for its braking ramp")
        self.brake_time = (length - brake) / self.speed
        """Time the braking starts [s]."""
        self.end_time = self.brake_time + self.stop_time
        """Time the box comes to rest at ``stop`` [s]."""
        self.length = length

    def arc(self, t: float):
        """(s, sdot, sddot): distance along the path, speed and acceleration at time t."""
        v, tb, T = self.speed, self.brake_time, self.stop_time
        if t <= tb:
            return v * t, v, 0.0
        if t >= self.end_time:
            return self.length, 0.0, 0.0
        x = (t - tb) / T
        s = v * tb + 0.5 * v * (t - tb) + 0.5 * v * T / math.pi * math.sin(math.pi * x)
        return s, 0.5 * v * (1.0 + math.cos(math.pi * x)), -0.5 * v * math.pi / T * math.sin(math.pi * x)

    def position(self, t: float) -> np.ndarray:
        return self._p0 + self.arc(t)[0] * self._u

    def velocity(self, t: float) -> np.ndarray:
        return self.arc(t)[1] * self._u

    def acceleration(self, t: float) -> np.ndarray:
        return self.arc(t)[2] * self._u


class BoxPathFollower(LeafSystem):
    """Spatial force on the box so that it follows a :class:`ScriptedBoxPath`.

    f = m (a_ref + kp (p_ref - p) + kd (v_ref - v)) - m g,
    tau = I_W (kp_rot e_R - kd_rot w), e_R the rotation vector from the box's orientation to
    ``orientation`` (the path's fixed one); applied at the box's centre of mass.

    Input ports:
        ``box_state`` (13): the box's plant state [qw, qx, qy, qz, x, y, z, w (3), v (3)]
            (``plant.get_state_output_port(box_instance)``).
    Output ports:
        ``spatial_force`` (abstract, list of ExternallyAppliedSpatialForce): connect to
            ``plant.get_applied_spatial_force_input_port()``.

    Parameters:
        plant: the scene plant (for the body's mass, inertia and gravity).
        body: the box body.
        path: the path to follow.
        orientation: 3 x 3 rotation matrix held by the box (world).
        gains: (kp, kd) translational [1/s^2, 1/s] (explicit: keep kd dt / 1 << 1).
        rotation_gains: (kp_rot, kd_rot) [1/s^2, 1/s].
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        body: RigidBody,
        path: ScriptedBoxPath,
        orientation: np.ndarray,
        gains=(900.0, 60.0),
        rotation_gains=(400.0, 40.0),
    ):
        super().__init__()
        self._path = path
        self._index = body.index()
        context = plant.CreateDefaultContext()
        inertia = body.CalcSpatialInertiaInBodyFrame(context)
        self._m = inertia.get_mass()
        self._I_B = inertia.CalcRotationalInertia().CopyToFullMatrix3()
        self._g = plant.gravity_field().gravity_vector().copy()
        self._R_ref_rows = tuple(np.asarray(orientation, dtype=float).ravel().tolist())
        self._kp, self._kd = map(float, gains)
        self._kp_r, self._kd_r = map(float, rotation_gains)
        self._state = self.DeclareVectorInputPort("box_state", 13)
        self.DeclareAbstractOutputPort(
            "spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            prerequisites_of_calc={self._state.ticket(), self.time_ticket()},
        )

    @property
    def path(self) -> ScriptedBoxPath:
        return self._path

    def _calc(self, context, output):
        x = self._state.Eval(context)
        t = context.get_time()
        R_rows = quaternion_to_rotation(x[0:4].tolist())
        R = np.array(R_rows).reshape(3, 3)
        p, w, v = x[4:7], x[7:10], x[10:13]
        path = self._path
        f = self._m * (
            path.acceleration(t)
            + self._kp * (path.position(t) - p)
            + self._kd * (path.velocity(t) - v)
            - self._g
        )
        I_W = R @ self._I_B @ R.T
        tau = I_W @ (self._kp_r * np.array(rotation_error(self._R_ref_rows, R_rows)) - self._kd_r * w)
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._index
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(tau, f)
        output.set_value([force])
