"""MinimumJerkPoseTrajectory: a smooth rest-to-rest pose command (e.g. the box to carry)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from handover_drake.leaf_system import LeafSystem

__all__ = ["MinimumJerkPoseTrajectory", "pose_to_vector"]


def pose_to_vector(X: RigidTransform) -> np.ndarray:
    """``[qw, qx, qy, qz, x, y, z]``: the layout of a floating body's positions in Drake."""
    return np.concatenate((X.rotation().ToQuaternion().wxyz(), X.translation()))


class MinimumJerkPoseTrajectory(LeafSystem):
    """Pose, spatial velocity and acceleration moving from ``X_start`` to ``X_end`` along the
    minimum-jerk profile s(t) = 10 u^3 - 15 u^4 + 6 u^5, u = (t - t_start) / duration: the
    position along the straight line, the orientation along the geodesic (fixed axis), both
    at rest at the ends.  Before ``t_start`` it holds ``X_start``, after the end ``X_end``.

    Output ports (world frame, at the moving frame's origin):
        ``pose`` (7): ``[qw, qx, qy, qz, x, y, z]``.
        ``velocity`` (6): ``[omega; v]``.
        ``acceleration`` (6): ``[alpha; a]`` (the profile's own; the fixed axis makes
            alpha = axis * angle * s'').

    Parameters:
        X_start, X_end: end poses (``RigidTransform``).
        t_start: when the motion starts [s].
        duration: how long it takes [s] (> 0).
    """

    def __init__(self, X_start: RigidTransform, X_end: RigidTransform, t_start: float,
                 duration: float):
        super().__init__()
        if not duration > 0:
            raise ValueError(f"duration must be > 0, got {duration!r}")
        self._p0 = X_start.translation().copy()
        self._dp = X_end.translation() - self._p0
        self._R0 = X_start.rotation()
        aa = (X_end.rotation() @ X_start.rotation().inverse()).ToAngleAxis()
        self._axis = np.array(aa.axis())
        self._angle = float(aa.angle())
        self._t0, self._T = float(t_start), float(duration)
        self.DeclareVectorOutputPort("pose", 7, self._calc_pose, {self.time_ticket()})
        self.DeclareVectorOutputPort("velocity", 6, self._calc_velocity, {self.time_ticket()})
        self.DeclareVectorOutputPort("acceleration", 6, self._calc_acceleration,
                                     {self.time_ticket()})

    def _profile(self, t: float) -> tuple[float, float, float]:
        u = min(max((t - self._t0) / self._T, 0.0), 1.0)
        s = u**3 * (10 - 15 * u + 6 * u * u)
        inside = 0.0 < u < 1.0
        ds = 30 * u * u * (1 - u) ** 2 / self._T if inside else 0.0
        dds = 60 * u * (1 - u) * (1 - 2 * u) / self._T**2 if inside else 0.0
        return s, ds, dds

    def _calc_pose(self, context, output):
        s, _, _ = self._profile(context.get_time())
        R = RotationMatrix(_angle_axis_matrix(self._axis, s * self._angle)) @ self._R0
        X = RigidTransform(R, self._p0 + s * self._dp)
        output.SetFromVector(pose_to_vector(X))

    def _calc_velocity(self, context, output):
        _, ds, _ = self._profile(context.get_time())
        output.SetFromVector(np.concatenate((ds * self._angle * self._axis, ds * self._dp)))

    def _calc_acceleration(self, context, output):
        _, _, dds = self._profile(context.get_time())
        output.SetFromVector(np.concatenate((dds * self._angle * self._axis, dds * self._dp)))


def _angle_axis_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)
