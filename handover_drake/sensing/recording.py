"""Recorded motion capture (and grip force): CSV readers.

Pose CSV files have columns x, y, z, q0, q1, q2, q3, one row per sample at a fixed rate with
implicit timestamps (row k at t = k / rate); wrench CSV files have Fx, Fy, Fz, Tx, Ty, Tz.  An
empty cell is a missing sample (NaN).  Pure numpy.  The criteria run on recordings in
:mod:`handover_drake.evaluation.recording_evaluation`; Drake replays them through
:class:`~handover_drake.sensing.recording_source.RecordingSource`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

POSE_COLUMNS = ("x", "y", "z", "q0", "q1", "q2", "q3")
WRENCH_COLUMNS = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")

DEFAULT_RATE = 120.0
"""Sample rate of the KTH Handovers@RPL recordings [Hz]."""


@dataclasses.dataclass
class PoseRecording:
    """A pose series: ``poses`` (N, 7) = x, y, z, q0..q3; row k at t = k / rate."""

    poses: np.ndarray
    rate: float
    path: str = ""

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.poses.shape[0]) / self.rate

    @property
    def position(self) -> np.ndarray:
        return self.poses[:, :3]

    @property
    def quaternion(self) -> np.ndarray:
        return self.poses[:, 3:]


@dataclasses.dataclass
class WrenchRecording:
    """A wrench series: ``values`` (N, 6) = Fx, Fy, Fz [N], Tx, Ty, Tz [N m]."""

    values: np.ndarray
    rate: float
    path: str = ""

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.values.shape[0]) / self.rate

    @property
    def grip_force(self) -> np.ndarray:
        """-Fz, the grip force of the KTH baton's sensor [N]."""
        return -self.values[:, 2]


def _read_columns(path, columns) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"recording not found: {path}")
    with path.open(newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ValueError(f"{path}: empty file") from None
        missing = [c for c in columns if c not in header]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}; header is {header}")
        index = [header.index(c) for c in columns]
        rows = []
        for line_number, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            try:
                rows.append([float(row[i]) if i < len(row) and row[i].strip() else math.nan for i in index])
            except ValueError as error:
                raise ValueError(f"{path}:{line_number}: {error}") from None
    if not rows:
        raise ValueError(f"{path}: no data rows")
    return np.array(rows, dtype=float)


def load_pose_csv(path, rate: float = DEFAULT_RATE) -> PoseRecording:
    """Read a pose CSV (header with x,y,z,q0,q1,q2,q3; an empty cell is a missing sample)."""
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate!r}")
    return PoseRecording(_read_columns(path, POSE_COLUMNS), float(rate), str(path))


def load_wrench_csv(path, rate: float = DEFAULT_RATE) -> WrenchRecording:
    """Read a wrench CSV (header with Fx,Fy,Fz,Tx,Ty,Tz)."""
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate!r}")
    return WrenchRecording(_read_columns(path, WRENCH_COLUMNS), float(rate), str(path))


def hand_object_distance(hand: PoseRecording, obj: PoseRecording) -> np.ndarray:
    """r_k = ||p_hand - p_object|| over the common length (NaN where either is missing)."""
    n = min(len(hand.poses), len(obj.poses))
    return np.linalg.norm(hand.position[:n] - obj.position[:n], axis=1)
