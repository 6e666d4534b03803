"""RecordingSource: replays a recorded pose series (e.g. motion capture) into a diagram."""

from __future__ import annotations

import math

import numpy as np

from handover_drake.leaf_system import LeafSystem


class RecordingSource(LeafSystem):
    """Zero-order hold of a pose series sampled at a fixed rate.

    Sample k (row k of ``poses``: x, y, z, q0, q1, q2, q3) is output for
    t in [start_time + k / rate, start_time + (k + 1) / rate); before the first sample the first
    row is held, after the last the last one.  The outputs are computed from the Context's time
    (no state), so a system sampling at t_k = start_time + k / rate reads row k at that tick,
    with no latency.  NaN entries (lost markers) pass through as NaN, which the estimator treats
    as a missing sample.

    Output ports:
        ``pose`` (7): x, y, z [m], q0..q3 (the quaternion as recorded; q0 is the first column).
        ``position`` (3): x, y, z [m].

    Parameters:
        poses: array (N, 7), N >= 1.
        rate: sample rate [Hz] (> 0).
        start_time: time of row 0 [s].
    """

    def __init__(self, poses, rate: float, start_time: float = 0.0):
        super().__init__()
        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 7 or poses.shape[0] < 1:
            raise ValueError(f"RecordingSource: poses must have shape (N >= 1, 7), got {poses.shape}")
        if not (rate > 0 and math.isfinite(rate)):
            raise ValueError(f"RecordingSource: rate must be a positive finite number, got {rate!r}")
        self._poses = poses.copy()
        self._rate = float(rate)
        self._start = float(start_time)
        self.DeclareVectorOutputPort("pose", 7, self._calc_pose)
        self.DeclareVectorOutputPort("position", 3, self._calc_position)

    @classmethod
    def from_csv(cls, path, rate: float, start_time: float = 0.0) -> "RecordingSource":
        """A source replaying a pose CSV file (see :func:`handover_drake.sensing.recording.load_pose_csv`)."""
        from handover_drake.sensing.recording import load_pose_csv

        return cls(load_pose_csv(path, rate).poses, rate, start_time)

    @property
    def num_samples(self) -> int:
        return self._poses.shape[0]

    @property
    def rate(self) -> float:
        return self._rate

    @property
    def duration(self) -> float:
        """Time of the last sample relative to ``start_time`` [s]."""
        return (self.num_samples - 1) / self._rate

    def sample_index(self, t: float) -> int:
        """Row held at time t (the 1e-9 guard absorbs rounding of t = k / rate)."""
        k = math.floor((t - self._start) * self._rate + 1e-9)
        return min(max(k, 0), self.num_samples - 1)

    def _calc_pose(self, context, output):
        output.SetFromVector(self._poses[self.sample_index(context.get_time())])

    def _calc_position(self, context, output):
        output.SetFromVector(self._poses[self.sample_index(context.get_time()), :3])
