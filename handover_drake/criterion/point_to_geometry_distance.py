"""PointToGeometryDistance: the signed distance from measured points to a shape (paper Fig. 1).

The paper's Fig. 1 detects contact "by measuring the distance between the robot's end-effector
and the surface".  This system is that measurement for the shapes a work cell has: a half-space
(a table top, a wall: the plane of point-to-plane), a box, a cylinder, a sphere.  Its output is
the estimator's ``distance`` input (``ContactProbabilityEstimator(inputs="distance")``).

Signed distance, as Drake's ``QueryObject.ComputeSignedDistanceToPoint`` defines it (and as the
tests hold it to): positive outside the shape, negative inside, the distance to the nearest
point of the surface, in the shape's frame G:

- half-space: its boundary is G's z = 0 plane, its inside z < 0 (Drake's ``HalfSpace``): z;
- sphere of radius R: |p| - R;
- box of sizes (a, b, c) about G's origin, q = |p| - (a, b, c)/2 per axis:
  |max(q, 0)| + min(max_i q_i, 0);
- cylinder of radius R and length L along G's z: the same on (sqrt(x^2 + y^2) - R, |z| - L/2).

With several points (a paddle's two pads, a box's corners) ``reduce`` says which contact is
asked about: ``"all"`` (the largest distance: every point touches, as a two-paddle grasp) or
``"any"`` (the smallest: the first point that touches, as a box put down on a table).

How the noise enters (what the estimator's ``noise_model="signed"`` assumes,
:mod:`handover_drake.criterion.stats`): near a face the signed distance is the projection of the
point on the face's normal, so a per-axis normal noise sigma on the point (or on the shape's
position) gives r = D + N(0, sigma^2), unbiased: exactly for a plane and a box face, to first
order in sigma over the radius for a sphere or a cylinder's side.  Near a box's edge or corner
the nearest feature is an edge or a corner and the distance is a norm again (biased upward,
like the paper's r).  Orientation noise of a measured shape moves a face by its lever arm: 1
degree at 0.1 m from the shape's origin is 1.7 mm.  With two points, the largest of two noisy
distances is biased upward by about 0.56 sigma when they are equal (the "all" reduction errs
towards "not yet in contact"), the smallest downward.

Input ports:
    ``points`` (3k): the k points in world, stacked [m] (NaN: a missing sample).
    ``geometry_pose`` (7, only without a known ``pose``): the shape's pose in world, [qw qx qy
        qz x y z] (a floating body's layout, as the motion capture gives a rigid body's).
Output ports:
    ``distance`` (1): the reduced signed distance minus ``offset`` [m]; NaN if any input is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from handover_drake.leaf_system import LeafSystem

SHAPES = ("half_space", "box", "cylinder", "sphere")
REDUCTIONS = ("all", "any")


@dataclass(frozen=True)
class Shape:
    """A shape in its frame G: ``kind`` one of :data:`SHAPES`; ``size`` the box's (a, b, c),
    the cylinder's (radius, length), the sphere's (radius,), the half-space's ()."""

    kind: str
    size: tuple = ()

    SIZES = {"half_space": 0, "box": 3, "cylinder": 2, "sphere": 1}

    def __post_init__(self):
        if self.kind not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.kind!r}")
        size = tuple(float(x) for x in self.size)
        if len(size) != self.SIZES[self.kind] or not all(x > 0 and math.isfinite(x) for x in size):
            raise ValueError(f"a {self.kind} takes {self.SIZES[self.kind]} sizes > 0, got {self.size!r}")
        object.__setattr__(self, "size", size)

    def signed_distance(self, p_G) -> float:
        """The signed distance of the point ``p_G`` (in G) to the shape's surface [m]."""
        x, y, z = (float(v) for v in p_G)
        if self.kind == "half_space":
            return z
        if self.kind == "sphere":
            return math.sqrt(x * x + y * y + z * z) - self.size[0]
        if self.kind == "box":
            q = (abs(x) - 0.5 * self.size[0], abs(y) - 0.5 * self.size[1], abs(z) - 0.5 * self.size[2])
        else:  # cylinder
            q = (math.hypot(x, y) - self.size[0], abs(z) - 0.5 * self.size[1])
        outside = math.sqrt(sum(v * v for v in q if v > 0.0))
        return outside + min(max(q), 0.0)


class PointToGeometryDistance(LeafSystem):
    """The signed distance of ``num_points`` measured points to ``shape`` (module docstring).

    Parameters:
        shape: the :class:`Shape`.
        num_points: k, the points on the ``points`` input (>= 1).
        pose: the shape's known pose in world (a ``RigidTransform``); None: measured, read from
            the ``geometry_pose`` input.
        reduce: ``"all"`` (largest distance) or ``"any"`` (smallest), for k > 1.
        offset: subtracted from the distance [m] (e.g. a marker's height above the face it
            stands for, or a plane believed off by it).

    The output is computed when read (it depends on the inputs only), so it is the distance of
    the samples the estimator ticks on; a NaN input is a missing sample.
    """

    noise_model = "signed"
    """How the measurement noise enters the distance (:mod:`handover_drake.criterion.stats`)."""

    def __init__(self, shape: Shape, num_points: int = 1, pose: RigidTransform | None = None,
                 reduce: str = "all", offset: float = 0.0):
        super().__init__()
        if isinstance(num_points, bool) or not (isinstance(num_points, (int, np.integer)) and num_points >= 1):
            raise ValueError(f"PointToGeometryDistance: num_points must be an integer >= 1, got {num_points!r}")
        if reduce not in REDUCTIONS:
            raise ValueError(f"PointToGeometryDistance: reduce must be one of {REDUCTIONS}, got {reduce!r}")
        if not math.isfinite(offset):
            raise ValueError(f"PointToGeometryDistance: offset must be finite, got {offset!r}")
        self.shape = shape
        self._k = int(num_points)
        self._reduce = max if reduce == "all" else min
        self._offset = float(offset)
        self._points = self.DeclareVectorInputPort("points", 3 * self._k)
        self._pose = None
        if pose is None:
            self._pose = self.DeclareVectorInputPort("geometry_pose", 7)
            prerequisites = {self._points.ticket(), self._pose.ticket()}
        else:
            inverse = pose.inverse()
            self._X_GW = _floats_of(inverse)
            prerequisites = {self._points.ticket()}
        self.DeclareVectorOutputPort("distance", 1, self._calc, prerequisites)

    def distance(self, points_W, pose_WG: RigidTransform | None = None) -> float:
        """The output for stacked world points ``points_W`` (3k) and, when measured, the shape's
        pose ``pose_WG``: the reduced signed distance minus the offset (NaN if any is NaN)."""
        X_GW = self._X_GW if pose_WG is None else _floats_of(pose_WG.inverse())
        return self._distance_floats(np.asarray(points_W, dtype=float).ravel().tolist(), X_GW)

    def _distance_floats(self, points_W: list, X_GW) -> float:
        """:meth:`distance` on a list of floats, with ``X_GW`` as :func:`_floats_of` gives it
        (scalar arithmetic: numpy's per-call cost on 3-vectors would be most of a sample's work)."""
        (r00, r01, r02, r10, r11, r12, r20, r21, r22), (px, py, pz) = X_GW
        distances = []
        for i in range(0, len(points_W), 3):
            x, y, z = points_W[i], points_W[i + 1], points_W[i + 2]
            p_G = (r00 * x + r01 * y + r02 * z + px, r10 * x + r11 * y + r12 * z + py, r20 * x + r21 * y + r22 * z + pz)
            if p_G[0] != p_G[0] or p_G[1] != p_G[1] or p_G[2] != p_G[2]:
                return math.nan
            distances.append(self.shape.signed_distance(p_G))
        return self._reduce(distances) - self._offset

    def _calc(self, context, output):
        if self._pose is None:
            output.SetAtIndex(0, self._distance_floats(self._points.Eval(context).tolist(), self._X_GW))
            return
        x = self._pose.Eval(context)
        if np.isnan(x).any():
            output.SetAtIndex(0, math.nan)
            return
        output.SetAtIndex(0, self._distance_floats(self._points.Eval(context).tolist(),
                                                   _floats_of(pose_from_vector(x).inverse())))


def _floats_of(X: RigidTransform):
    """(R row by row as 9 floats, p as 3 floats) of a RigidTransform."""
    return X.rotation().matrix().ravel().tolist(), X.translation().tolist()


def pose_from_vector(x) -> RigidTransform:
    """[qw qx qy qz x y z] -> RigidTransform (the quaternion normalised: a measured one drifts)."""
    from pydrake.common.eigen_geometry import Quaternion

    q = np.asarray(x[:4], dtype=float)
    norm = float(np.linalg.norm(q))
    if not norm > 0:
        raise ValueError(f"a pose's quaternion must not be zero, got {q}")
    return RigidTransform(Quaternion(q / norm), np.asarray(x[4:7], dtype=float))
