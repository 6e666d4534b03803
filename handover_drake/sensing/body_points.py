"""BodyPoints: fixed points of a rigid body, in world, from the body's measured pose."""

from __future__ import annotations

import numpy as np

from handover_drake.rotations import quaternion_to_rotation
from handover_drake.leaf_system import LeafSystem


class BodyPoints(LeafSystem):
    """Where points fixed on a body are, given the body's pose (as motion capture measures it).

    A tracked object's pose stands for any point of it: the bottom face of a box, a paddle's pad
    face behind its markers.  ``p_W = R(q) p_B + p`` for each body-frame point ``p_B``.

    Parameters:
        points_in_body: k x 3 body-frame points [m] (k >= 1).
    Input ports:
        ``pose`` (7): the body's pose in world, [qw qx qy qz x y z] (the quaternion normalised:
            a measured one drifts off unit length); NaN: a missing sample.
    Output ports:
        ``points`` (3k): the k points in world, stacked [m]; NaN when the pose is.
    """

    def __init__(self, points_in_body):
        super().__init__()
        points = np.asarray(points_in_body, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1 or not np.isfinite(points).all():
            raise ValueError(f"BodyPoints: points_in_body must be k x 3 finite values (k >= 1), got {points.tolist()!r}")
        self._points_B = points
        self._points_B_f = [tuple(p) for p in points.tolist()]  # as floats, for the per-sample path
        self._pose = self.DeclareVectorInputPort("pose", 7)
        self.DeclareVectorOutputPort("points", points.size, self._calc, {self._pose.ticket()})

    def points(self, pose) -> np.ndarray:
        """The stacked world points for a pose [qw qx qy qz x y z] (NaN if it holds a NaN)."""
        return np.array(self._points_floats(np.asarray(pose, dtype=float).tolist()))

    def _points_floats(self, pose: list) -> list:
        """:meth:`points` on a list of floats, as a list (a sample's path: numpy's per-call cost
        on 3-vectors is most of the work)."""
        qw, qx, qy, qz, x, y, z = pose
        if not qw * qw + qx * qx + qy * qy + qz * qz > 0:  # NaN or zero: no pose
            return [float("nan")] * (3 * len(self._points_B_f))
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = quaternion_to_rotation((qw, qx, qy, qz))  # normalises q
        out = []
        for bx, by, bz in self._points_B_f:
            out += (r00 * bx + r01 * by + r02 * bz + x, r10 * bx + r11 * by + r12 * bz + y,
                    r20 * bx + r21 * by + r22 * bz + z)
        return out

    def _calc(self, context, output):
        output.SetFromVector(self._points_floats(self._pose.Eval(context).tolist()))
