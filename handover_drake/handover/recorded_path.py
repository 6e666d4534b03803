"""A recorded giver's hand path as a smooth path the simulated person can follow (pure numpy/scipy).

People hand over on the move (issue #23): instead of a scripted minimum-jerk approach, the
person can replay how a real giver brought an object to the hand-over point.  This module reads
such a recording (:func:`load_path_csv`), cleans and smooths it, and serves position, velocity
and acceleration at any time (:class:`RecordedPath`) for the hand's impedance and feed-forward.
It builds no Drake system; :class:`~handover_drake.handover.human_carrier.HumanCarrier` is meant
to call :meth:`RecordedPath.at`.

What :class:`RecordedPath` does to the samples, in order:

1. Gaps.  A row with a NaN position is a gap, and so is a *held frame*: a row that repeats the
   previous position exactly.  Motion capture noise never repeats a position to the last digit,
   so a repeat means the capture ran slower than the logger (39 of the 386 rows of the KTH giver
   at 120 Hz repeat the row before); keeping it would put a one-tick stall into the velocity.  Gaps at either
   end are dropped (nothing to interpolate between); inner gaps are filled by a cubic fitted by
   least squares to the valid samples around each gap (noise-robust, unlike an interpolant through
   the two neighbours).  Non-uniform times are then resampled onto a uniform grid at the median
   rate.
2. Smoothing.  A 2nd-order Butterworth low-pass at :data:`CUTOFF_FREQUENCY` (4 Hz), run forward
   and backward: zero phase (no lag), 4th-order roll-off, -6 dB at the cutoff.  A hand's reach
   and hand-over carry little above 2-3 Hz, while differentiating twice amplifies the noise as
   f^2 per derivative; 4 Hz keeps 98 % of what lies below 1.5 Hz.  Each end is first extended
   by the local quadratic trend (fitted over the last :data:`END_FIT_WINDOW` s) plus the residual
   reflected through the end sample, so the ends keep their position, velocity and acceleration:
   the filter's default odd reflection would force the acceleration at the ends to zero, and the
   speed at the last sample (the grip instant of a hand-over) is a figure we report.
3. Derivatives.  A quintic interpolating spline through the smoothed samples gives the
   position, velocity and acceleration at any time, consistent with one another (C^4).
4. Time and place.  ``time_scale`` stretches time (2: half as fast: v / 2, a / 4).
   ``align="auto"`` turns the path about the vertical through its last sample so that the
   start lies on the +x side of the end (the person's side of the hand-over point in this
   scene, see :class:`~handover_drake.handover.scenario.CarrierConfig`), then moves it so the
   last sample is at ``handover_position``; ``align="none"`` keeps the recorded frame.

Errors about the input are one-line :class:`~handover_drake.errors.InputError` messages naming
the file or the field.
"""

# No ``from __future__ import annotations``: RecordedPathConfig is read by yaml_load_typed
# (as ``carrier.path``), which needs its field types as types, not strings.
import bisect
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline
from scipy.signal import butter, sosfiltfilt

from handover_drake.errors import InputError

TIME_COLUMN = "t"
POSITION_COLUMNS = ("x", "y", "z")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")

MIN_RATE = 30.0
"""Lowest sample rate accepted [Hz]: below it a hand's reach is too coarsely sampled to smooth."""
MIN_DURATION = 2.0
"""Shortest span of valid samples accepted [s]: the smoothing needs room beyond its ends' fits."""
CUTOFF_FREQUENCY = 4.0
"""Cutoff of the zero-phase Butterworth low-pass [Hz] (see the module docstring)."""
FILTER_ORDER = 2
"""Order of the Butterworth design; run forward and backward it acts as order 4."""
END_FIT_WINDOW = 0.2
"""Span of samples at each end whose quadratic trend extends the path before filtering [s]."""
GAP_CONTEXT = 0.1
"""Valid samples within this time either side of a gap (at least the gap's length) fit its cubic [s]."""
ALIGN_CHOICES = ("auto", "none")
_MIN_HORIZONTAL_TRAVEL = 1e-3  # [m]: below this the approach direction is undefined for align="auto"


@dataclasses.dataclass
class RecordedPathConfig:
    """Which recorded path the person follows and how (``carrier.path`` in a scenario)."""

    file: str = ""
    """CSV of the hand path (:func:`load_path_csv`); a relative name is also looked up in the
    packaged ``diagrams/`` folder (e.g. ``givers/kth_baton.csv``)."""
    align: str = "auto"
    """``auto``: end at the hand-over position, approach from +x; ``none``: as recorded."""
    time_scale: float = 1.0
    """Stretch of time: 2 replays the path half as fast [-]."""

    def validate(self, prefix: str = "carrier.path.") -> None:
        """Raise InputError naming the first bad field, e.g. ``carrier.path.time_scale must be > 0, got -1``."""
        if not isinstance(self.file, str) or not self.file.strip():
            raise InputError(f"{prefix}file must name a CSV file, got {self.file!r}")
        if self.align not in ALIGN_CHOICES:
            raise InputError(f"{prefix}align must be one of {', '.join(map(repr, ALIGN_CHOICES))}, got {self.align!r}")
        scale = self.time_scale
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (math.isfinite(scale) and scale > 0):
            raise InputError(f"{prefix}time_scale must be > 0, got {scale!r}")


# ----------------------------------------------------------------------------------------------
# Reading and checking the samples.

def load_path_csv(file) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Read a recorded hand path: ``(t, p, q)``.

    The CSV's header names at least ``t,x,y,z`` (seconds, metres), optionally ``qw,qx,qy,qz``
    (a unit quaternion); other columns are ignored.  Rows are in time order at any rate from
    30 Hz up; an empty or NaN cell makes that row a gap.  Returns the times (N,), the positions
    (N, 3) and the quaternions (N, 4), or None without quaternion columns.  Raises a one-line
    :class:`InputError` naming the file for a missing file, a missing column, a cell that is not
    a number, a time that does not increase, a rate below 30 Hz, less than 2 s of samples, or
    no valid sample at all.
    """
    path = Path(file)
    if not path.is_file():
        raise InputError(f"{path}: recorded path file not found")
    with path.open(newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        try:
            header = [name.strip() for name in next(reader)]
        except StopIteration:
            raise InputError(f"{path}: empty file; the first row must name the columns t,x,y,z") from None
        for name in (TIME_COLUMN,) + POSITION_COLUMNS:
            if name not in header:
                raise InputError(f"{path}: no column '{name}' (the header must name t,x,y,z; "
                                 f"it names {','.join(header)})")
        present = [name for name in QUATERNION_COLUMNS if name in header]
        if present and len(present) < len(QUATERNION_COLUMNS):
            missing = [name for name in QUATERNION_COLUMNS if name not in header]
            raise InputError(f"{path}: has {','.join(present)} but no column {','.join(missing)} "
                             "(a quaternion needs qw,qx,qy,qz)")
        columns = (TIME_COLUMN,) + POSITION_COLUMNS + (QUATERNION_COLUMNS if present else ())
        index = [header.index(name) for name in columns]
        rows = []
        for line_number, row in enumerate(reader, start=2):
            if not any(cell.strip() for cell in row):
                continue  # a blank line (e.g. at the end of the file)
            values = []
            for name, i in zip(columns, index):
                cell = row[i].strip() if i < len(row) else ""
                try:
                    values.append(float(cell) if cell else math.nan)
                except ValueError:
                    raise InputError(f"{path}:{line_number}: column '{name}' is not a number: {cell!r}") from None
            rows.append(values)
    if not rows:
        raise InputError(f"{path}: no data rows after the header")
    data = np.array(rows, dtype=float)
    t, p = data[:, 0], data[:, 1:4]
    q = data[:, 4:8] if present else None
    check_path_samples(t, p, str(path))
    return t, p, q


def check_path_samples(t, p, where: str = "recorded path") -> np.ndarray:
    """Check times ``t`` (N,) and positions ``p`` (N, 3) as :func:`load_path_csv` promises.

    Returns the mask of valid rows (finite position, not a held frame).  Raises a one-line
    :class:`InputError` starting with ``where`` otherwise.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(p, dtype=float)
    if t.ndim != 1 or p.shape != (t.size, 3):
        raise InputError(f"{where}: need times (N,) and positions (N, 3), got {t.shape} and {p.shape}")
    if t.size < 2:
        raise InputError(f"{where}: {t.size} sample(s); a recorded path needs at least 2 s of samples")
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(f"{where}: sample {k} has no time (t = {t[k]}); only positions may be missing")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(f"{where}: time must increase, but sample {k + 1} (t = {t[k + 1]:g} s) "
                         f"follows t = {t[k]:g} s")
    rate = 1.0 / float(np.median(steps))
    if rate < MIN_RATE:
        raise InputError(f"{where}: sample rate {rate:.3g} Hz is below the {MIN_RATE:g} Hz minimum")
    valid = _valid_rows(p)
    if not np.any(valid):
        raise InputError(f"{where}: every row is a gap (NaN position): no path to follow")
    first, last = np.flatnonzero(valid)[[0, -1]]
    span = t[last] - t[first]
    if span < MIN_DURATION:
        raise InputError(f"{where}: only {span:.2f} s of samples (t = {t[first]:g} to {t[last]:g} s); "
                         f"a recorded path needs at least {MIN_DURATION:g} s")
    return valid


def _valid_rows(p: np.ndarray) -> np.ndarray:
    """Rows with a finite position that do not repeat the previous row exactly (held frames)."""
    finite = np.all(np.isfinite(p), axis=1)
    held = np.zeros_like(finite)
    held[1:] = np.all(p[1:] == p[:-1], axis=1)
    return finite & ~held


def resolve_path_file(file: str, base_dir=None, prefix: str = "carrier.path.") -> Path:
    """The CSV that ``file`` names: as given (absolute, or relative to ``base_dir`` if given, else
    to the working directory), else relative to the packaged ``diagrams/`` folder."""
    given = Path(file)
    candidates = [given] if given.is_absolute() else (
        ([Path(base_dir) / given] if base_dir is not None else []) + [given])
    if not given.is_absolute():
        from handover_drake.paths import DIAGRAMS_DIR  # lazy: the package data are found at import

        candidates.append(DIAGRAMS_DIR / given)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise InputError(f"{prefix}file {file!r} not found (looked for {', '.join(map(str, candidates))})")


# ----------------------------------------------------------------------------------------------
# Where the path may go.

@dataclasses.dataclass(frozen=True)
class ReachRegion:
    """Where the hand may go: a sphere (``radius`` a number) or an axis-aligned box (``radius`` the
    half-size, a number or one per axis) about ``centre`` [m], world frame."""

    centre: tuple
    radius: float | tuple
    shape: str = "sphere"

    def excess(self, points) -> np.ndarray:
        """How far each point (N, 3) lies outside the region [m]; <= 0 inside."""
        offset = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(self.centre, dtype=float)
        if self.shape == "sphere":
            return np.linalg.norm(offset, axis=1) - float(self.radius)
        if self.shape == "box":
            beyond = np.abs(offset) - np.asarray(self.radius, dtype=float)
            outside = np.linalg.norm(np.maximum(beyond, 0.0), axis=1)  # distance to the box
            return np.where(outside > 0, outside, beyond.max(axis=1))
        raise ValueError(f"ReachRegion.shape must be 'sphere' or 'box', got {self.shape!r}")

    def describe(self) -> str:
        """E.g. ``sphere of radius 0.8 m about [0.5, 0, 0.3]``."""
        centre = ", ".join(f"{c:g}" for c in np.asarray(self.centre, dtype=float))
        size = np.atleast_1d(np.asarray(self.radius, dtype=float))
        what = "radius" if self.shape == "sphere" else "half-size"
        return f"{self.shape} of {what} {', '.join(f'{s:g}' for s in size)} m about [{centre}]"


# ----------------------------------------------------------------------------------------------
# The path.

class RecordedPath:
    """A recorded hand path, gap-filled, smoothed, differentiable, timed and placed.

    Parameters:
        t, p: the recorded times (N,) [s] and positions (N, 3) [m]; NaN rows are gaps (checked
            by :func:`check_path_samples`).
        config: :class:`RecordedPathConfig` (its ``align`` and ``time_scale``; ``file`` only
            names the source in messages).
        handover_position: where the path ends when ``align`` is ``"auto"`` [m].
        reach: an optional :class:`ReachRegion` the whole path must stay in
            (:meth:`check_reach`, at construction).
        cutoff_frequency: the low-pass cutoff [Hz].

    :meth:`at` serves ``(p, v, a)`` at a time measured from the path's start.
    """

    def __init__(self, t, p, config: RecordedPathConfig | None = None, handover_position=None,
                 reach: ReachRegion | None = None, cutoff_frequency: float = CUTOFF_FREQUENCY):
        config = config if config is not None else RecordedPathConfig(file="recorded path", align="none")
        config.validate()
        self.config = config
        self.source = config.file
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        valid = check_path_samples(t, p, self.source)
        grid, filled = _fill_gaps_on_uniform_grid(t, p, valid)
        self.rate = (grid.size - 1) / (grid[-1] - grid[0])
        """Rate of the uniform grid the path was smoothed on [Hz]."""
        if not 0 < cutoff_frequency < 0.5 * self.rate:
            raise ValueError(f"cutoff_frequency must be in (0, {0.5 * self.rate:g}) Hz (below Nyquist), "
                             f"got {cutoff_frequency!r}")
        smoothed = _zero_phase_low_pass(filled, self.rate, cutoff_frequency)
        self._start_time = grid[0]
        self._recorded_duration = grid[-1] - grid[0]
        self._position = make_interp_spline(grid - grid[0], smoothed, k=5)
        self._velocity = self._position.derivative(1)
        self._acceleration = self._position.derivative(2)
        self.time_scale = float(config.time_scale)

        self.yaw = 0.0
        """Rotation about the vertical applied to the recording [rad] (align="auto")."""
        self.translation = np.zeros(3)
        """Offset applied after the rotation [m]: placed = Rz(yaw) recorded + translation."""
        if config.align == "auto":
            if handover_position is None:
                raise ValueError("align='auto' needs the handover_position the path must end at")
            start, end = self._position(0.0), self._position(self._recorded_duration)
            travel = start[:2] - end[:2]
            if np.hypot(*travel) < _MIN_HORIZONTAL_TRAVEL:
                raise InputError(f"{self.source}: the path starts right above or below its end, so "
                                 "align 'auto' cannot tell the approach direction; use align 'none'")
            self.yaw = -math.atan2(travel[1], travel[0])  # turns the end->start direction onto +x
            self.translation = np.asarray(handover_position, dtype=float) - self._rotation() @ end
        self._rotation_matrix = self._rotation()
        # Taylor coefficients of each quintic piece at its left end (BSpline takes a knot's right piece).
        knots = np.unique(self._position.t)
        self._breaks = knots[:-1].tolist()
        coefficients = np.stack([self._position.derivative(j)(knots[:-1]) / math.factorial(j)
                                 if j else self._position(knots[:-1]) for j in range(5, -1, -1)], axis=1)
        self._pieces = np.ascontiguousarray(coefficients)
        self._pieces_velocity = np.ascontiguousarray(coefficients[:, :-1] * np.arange(5, 0, -1)[:, None])
        self._pieces_acceleration = np.ascontiguousarray(
            coefficients[:, :-2] * (np.arange(5, 1, -1) * np.arange(4, 0, -1))[:, None])
        self._ends = [self._rotation_matrix @ self._position(x) + self.translation
                      for x in (0.0, self._recorded_duration)]
        if reach is not None:
            self.check_reach(reach)

    def _rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    @classmethod
    def from_config(cls, config: RecordedPathConfig, handover_position=None, reach: ReachRegion | None = None,
                    base_dir=None, prefix: str = "carrier.path.") -> "RecordedPath":
        """Validate ``config``, read its file (:func:`resolve_path_file`, :func:`load_path_csv`) and build the path."""
        config.validate(prefix)
        file = resolve_path_file(config.file, base_dir, prefix)
        t, p, _ = load_path_csv(file)
        return cls(t, p, dataclasses.replace(config, file=str(file)), handover_position, reach)

    @property
    def recorded_start_time(self) -> float:
        """The recording's time of the path's start (its first valid sample) [s]."""
        return float(self._start_time)

    @property
    def duration(self) -> float:
        """Length of the path in (scaled) time [s]."""
        return self._recorded_duration * self.time_scale

    @property
    def start_position(self) -> np.ndarray:
        """Where the path starts (placed) [m]."""
        return self.at(0.0)[0]

    @property
    def end_position(self) -> np.ndarray:
        """Where the path ends (placed) [m]: the hand-over position with align="auto"."""
        return self.at(self.duration)[0]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration (3-vectors, world) at time ``t`` [s] from the path's
        start (its first valid sample).

        Before 0 the hand holds the first sample, after :attr:`duration` the last; both with
        zero velocity and acceleration.
        """
        recorded_time = float(t) / self.time_scale
        end = self._recorded_duration
        # A rounding error past the end (duration / time_scale) is still the end.
        if not 0.0 <= recorded_time <= end * (1 + 1e-12):
            held = self._ends[0] if recorded_time < 0.0 else self._ends[1]
            return held.copy(), np.zeros(3), np.zeros(3)
        # The quintic piece by piece: several times faster than three BSpline calls, and at()
        # runs at every step of a simulation.
        piece = min(max(bisect.bisect_right(self._breaks, recorded_time) - 1, 0), len(self._breaks) - 1)
        dt = min(recorded_time, end) - self._breaks[piece]
        powers = dt ** np.arange(5, -1, -1)
        p = powers @ self._pieces[piece]
        v = powers[1:] @ self._pieces_velocity[piece]
        a = powers[2:] @ self._pieces_acceleration[piece]
        rotation = self._rotation_matrix
        return rotation @ p + self.translation, rotation @ v / self.time_scale, rotation @ a / self.time_scale**2

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`at` for each of ``times``: positions, velocities, accelerations, each (N, 3)."""
        recorded_times = np.atleast_1d(np.asarray(times, dtype=float)) / self.time_scale
        end = self._recorded_duration
        moving = (recorded_times >= 0.0) & (recorded_times <= end * (1 + 1e-12))
        clamped = np.clip(recorded_times, 0.0, end)
        rotation_transposed = self._rotation_matrix.T
        positions = self._position(clamped) @ rotation_transposed + self.translation
        velocities = np.where(moving[:, None], self._velocity(clamped) @ rotation_transposed, 0.0)
        accelerations = np.where(moving[:, None], self._acceleration(clamped) @ rotation_transposed, 0.0)
        return positions, velocities / self.time_scale, accelerations / self.time_scale**2

    def _dense_times(self) -> np.ndarray:
        # Four points per recorded sample: between samples the quintic cannot stray far.
        count = int(math.ceil(self._recorded_duration * self.rate * 4)) + 1
        return np.linspace(0.0, self.duration, count)

    def speed_at(self, t: float) -> float:
        """Speed at time ``t`` [m/s]."""
        return float(np.linalg.norm(self.at(t)[1]))

    def peak_speed(self) -> tuple[float, float]:
        """The highest speed along the path and when [m/s, s]."""
        times = self._dense_times()
        speeds = np.linalg.norm(self.sample(times)[1], axis=1)
        k = int(np.argmax(speeds))
        return float(speeds[k]), float(times[k])

    def max_distance_from(self, centre) -> tuple[float, float]:
        """The farthest the path goes from ``centre`` and when [m, s]."""
        times = self._dense_times()
        distances = np.linalg.norm(self.sample(times)[0] - np.asarray(centre, dtype=float), axis=1)
        k = int(np.argmax(distances))
        return float(distances[k]), float(times[k])

    def check_reach(self, region: ReachRegion) -> None:
        """Raise InputError if the path leaves ``region``, saying by how much, when and where."""
        times = self._dense_times()
        positions = self.sample(times)[0]
        excess = region.excess(positions)
        k = int(np.argmax(excess))
        if excess[k] > 0:
            where = ", ".join(f"{c:.3f}" for c in positions[k])
            raise InputError(f"{self.source}: the path goes {excess[k]:.3f} m outside the reach "
                             f"{region.describe()} (at t = {times[k]:.2f} s, position [{where}])")


def _fill_gaps_on_uniform_grid(t: np.ndarray, p: np.ndarray, valid: np.ndarray):
    """The path from its first to its last valid sample on a uniform grid: ``(grid, positions)``."""
    first, last = np.flatnonzero(valid)[[0, -1]]
    t, p, valid = t[first:last + 1], p[first:last + 1].copy(), valid[first:last + 1]
    valid_times, valid_positions = t[valid], p[valid]
    for start, stop in _runs(~valid):
        # Least squares, not an interpolant through the gap's two neighbours: their noise would
        # set the slopes across the gap.
        context = max(GAP_CONTEXT, t[stop] - t[start - 1])
        near = (valid_times >= t[start - 1] - context) & (valid_times <= t[stop] + context)
        centre = 0.5 * (t[start - 1] + t[stop])
        degree = min(3, int(near.sum()) - 1)
        fit = np.polynomial.polynomial.polyfit(valid_times[near] - centre, valid_positions[near], degree)
        p[start:stop] = np.polynomial.polynomial.polyval(t[start:stop] - centre, fit).T
    steps = np.diff(t)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) <= 0.01 * step:
        return t, p  # already uniform (the usual case): keep the samples as they are
    grid = np.linspace(t[0], t[-1], int(round((t[-1] - t[0]) / step)) + 1)
    return grid, CubicSpline(t, p, axis=0)(grid)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` of each run of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def _zero_phase_low_pass(positions: np.ndarray, rate: float, cutoff_frequency: float) -> np.ndarray:
    """Butterworth low-pass, forward and backward, with trend-preserving extensions at both ends."""
    pad = int(math.ceil(rate))  # 1 s: the filter's start-up transient has died out well within it
    fit = max(5, int(round(END_FIT_WINDOW * rate)) + 1)
    extended = np.vstack([_extension(positions[::-1], pad, fit, rate)[::-1], positions,
                          _extension(positions, pad, fit, rate)])
    sections = butter(FILTER_ORDER, cutoff_frequency, fs=rate, output="sos")
    return sosfiltfilt(sections, extended, axis=0, padtype=None)[pad:-pad]


def _extension(positions: np.ndarray, count: int, fit: int, rate: float) -> np.ndarray:
    """``count`` samples past the last one: the quadratic trend of the last ``fit`` samples plus the
    residual reflected through the last sample (so the end keeps its value, slope and curvature).

    Needs more than ``count`` samples (the path's 2 s minimum exceeds the 1 s extension)."""
    before = (np.arange(fit) - (fit - 1)) / rate  # times of the fitted samples, 0 at the last
    trend = np.polynomial.polynomial.polyfit(before, positions[-fit:], 2)
    after = np.arange(1, count + 1) / rate
    mirrored = positions[-2:-2 - count:-1]  # the samples 1, 2, ... before the last
    residual = mirrored - np.polynomial.polynomial.polyval(-after, trend).T
    residual_at_end = positions[-1] - np.polynomial.polynomial.polyval(0.0, trend)
    return np.polynomial.polynomial.polyval(after, trend).T - (residual - residual_at_end)
