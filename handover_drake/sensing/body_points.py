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
        self._pose = self.DeclareVectorInputPort("pose", 7)
        self.DeclareVectorOutputPort("points", points.size, self._calc, {self._pose.ticket()})

    def points(self, pose) -> np.ndarray:
        """The stacked world points for a pose [qw qx qy qz x y z] (NaN if it holds a NaN)."""
        pose = np.asarray(pose, dtype=float)
        q = pose[:4]
        norm = float(np.sqrt(q @ q))
        if not norm > 0:  # NaN or zero: no pose
            return np.full(self._points_B.size, np.nan)
        rotation = np.reshape(quaternion_to_rotation(q), (3, 3))  # normalises q itself
        return (self._points_B @ rotation.T + pose[4:7]).ravel()

    def _calc(self, context, output):
        output.SetFromVector(self.points(self._pose.Eval(context)))
