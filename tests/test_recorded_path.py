"""RecordedPath: a recorded giver's hand path, smoothed and differentiated, against paths whose
derivatives are known in closed form; its input errors; the shipped KTH giver.

The synthetic path is part of a minimum-jerk reach plus a slow sine, sampled at 120 Hz with
0.3 mm of white noise (about the KTH sample's sample-to-sample jitter at rest); the recording
starts and stops while the hand moves, like a hand-over recording that stops at the grip.
Tolerances in the middle of the path (more than 0.5 s from either end, where the filter sees
data on both sides) are bias + 5 standard deviations of the filtered noise, each from the
module's cutoff fc and order n = 2, not from its output:

- bias: the zero-phase Butterworth's response is 1 / (1 + (f / fc)^4) = 1 - (f / fc)^4 + ...,
  i.e. it subtracts about x^(4) / (2 pi fc)^4 from a smooth signal x (x^(4): its 4th time
  derivative), so the bias of the k-th derivative is about max |x^(k+4)| / (2 pi fc)^4; we
  allow 1.5 times that for the higher terms;
- noise: white noise of std sigma at rate fs has a one-sided density 2 sigma^2 / fs; the filter
  multiplies it by its squared response, the k-th derivative by (2 pi f)^(2k): the std is the
  square root of the integral.

The ends only have data on one side: there the test asks for what a feed-forward needs (1 mm,
0.02 m/s: an eighth of the 0.16 m/s the hand still moves at), not the middle's accuracy.
"""

import csv
import fnmatch
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from handover_drake.errors import InputError
from handover_drake.handover import recorded_path as rp
from handover_drake.handover.recorded_path import (RecordedPath, RecordedPathConfig, ReachRegion, load_path_csv,
                                                   resolve_path_file)

REPO = Path(__file__).resolve().parent.parent
GIVER = REPO / "diagrams" / "givers" / "kth_baton.csv"
KTH = Path(__file__).parent / "data" / "kth-handover-sample"

RATE = 120.0
NOISE = 0.3e-3
DURATION = 2.6
REACH_START, REACH_TIME = -0.4, 3.5  # the recording covers s = 0.11 to 0.86 of the reach
START = np.array([0.9, 0.2, 0.3])
TRAVEL = np.array([-0.8, 0.45, 0.3])
MINIMUM_JERK = np.array([0, 0, 0, 10, -15, 6])  # coefficients of the profile in s = (t - start) / time
SWAY, SWAY_FREQUENCY, SWAY_PHASE = 0.01, 0.8, np.array([3.0, 1.0, 2.0])  # phases: both ends move
MIDDLE = (0.5, DURATION - 0.5)


def derivative(t, order: int) -> np.ndarray:
    """The ``order``-th time derivative (N, 3) of the synthetic path, in closed form."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s = (t - REACH_START) / REACH_TIME
    assert np.all((s > 0) & (s < 1)), "only inside the reach is the path one smooth polynomial"
    profile = np.polynomial.polynomial.polyder(MINIMUM_JERK, order) if order else MINIMUM_JERK
    reach = np.polynomial.polynomial.polyval(s, profile) / REACH_TIME**order
    w = 2 * math.pi * SWAY_FREQUENCY
    sway = SWAY * w**order * np.sin(w * t[:, None] + SWAY_PHASE + order * math.pi / 2)
    return (START if order == 0 else 0.0) + reach[:, None] * TRAVEL + sway


def analytic(t):
    """Positions, velocities and accelerations (N, 3) of the synthetic path."""
    return tuple(derivative(t, k) for k in range(3))


def recorded(seed=0, rate=RATE, duration=DURATION):
    """The synthetic path sampled at ``rate`` with NOISE: times (N,), positions (N, 3)."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    noise = np.random.default_rng(seed).normal(0.0, NOISE, (t.size, 3))
    return t, derivative(t, 0) + noise


def filtered_noise_std(order: int) -> float:
    """Std of white NOISE at RATE after the module's zero-phase low-pass, for its ``order``-th derivative."""
    f = np.linspace(0.0, RATE / 2, 200001)
    gain_squared = 1.0 / (1.0 + (f / rp.CUTOFF_FREQUENCY) ** (2 * rp.FILTER_ORDER))
    density = 2 * NOISE**2 / RATE * gain_squared**2 * (2 * math.pi * f) ** (2 * order)
    return math.sqrt(np.trapezoid(density, f))


def middle_tolerances():
    """(position, velocity, acceleration) tolerances per axis in the middle of the path."""
    assert rp.FILTER_ORDER == 2, "the bias bound is for a response 1 - (f / fc)^4 + ..."
    times = np.linspace(*MIDDLE, 500)
    corner = (2 * math.pi * rp.CUTOFF_FREQUENCY) ** 4
    return [1.5 * np.abs(derivative(times, k + 4)).max() / corner + 5 * filtered_noise_std(k) for k in range(3)]


def errors(path, times, scale=1.0):
    """Largest per-axis errors of position, velocity and acceleration against the analytic path."""
    got = path.sample(np.asarray(times) * scale)
    truth = analytic(times)
    return [np.abs(got[k] - truth[k] / scale**k).max() for k in range(3)]


def write_csv(path: Path, header: str, rows) -> Path:
    lines = [header] + [",".join("nan" if (isinstance(v, float) and math.isnan(v)) else repr(float(v)) for v in row)
                        for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


# --- following the path ---------------------------------------------------------------------

def test_position_velocity_and_acceleration_match_the_analytic_path():
    t, p = recorded()
    path = RecordedPath(t, p)
    times = np.linspace(*MIDDLE, 500)
    tolerance = middle_tolerances()
    assert tolerance[0] < 0.5e-3 and tolerance[1] < 0.01 and tolerance[2] < 0.2  # a tight test
    got = errors(path, times)
    for name, error, limit in zip(("position", "velocity", "acceleration"), got, tolerance):
        assert error < limit, f"{name} off by {error:.3g} (tolerance {limit:.3g})"


def test_without_noise_the_error_is_the_predicted_bias():
    # The noise-free path checks the bias term alone: within 1.5 times its leading-order value.
    t = np.arange(int(round(DURATION * RATE)) + 1) / RATE
    path = RecordedPath(t, derivative(t, 0))
    times = np.linspace(*MIDDLE, 500)
    corner = (2 * math.pi * rp.CUTOFF_FREQUENCY) ** 4
    for k, error in enumerate(errors(path, times)):
        predicted = np.abs(derivative(times, k + 4)).max() / corner
        assert error < 1.5 * predicted, f"derivative {k}: {error:.3g} vs {predicted:.3g} predicted"


def test_the_ends_keep_position_and_velocity():
    t, p = recorded()
    path = RecordedPath(t, p)
    assert path.duration == pytest.approx(DURATION)
    for time in (0.0, DURATION):
        (position, velocity, _), truth = path.at(time), analytic(time)
        assert np.linalg.norm(truth[1][0]) > 0.1  # the recording starts and stops mid-motion
        assert np.linalg.norm(position - truth[0][0]) < 1e-3
        assert np.linalg.norm(velocity - truth[1][0]) < 0.02


def test_before_the_start_and_after_the_end_the_hand_holds_still():
    t, p = recorded()
    path = RecordedPath(t, p)
    first, last = path.at(0.0)[0], path.at(path.duration)[0]
    for time, held in ((-1.0, first), (-1e-6, first), (path.duration + 1e-6, last), (100.0, last)):
        position, velocity, acceleration = path.at(time)
        np.testing.assert_allclose(position, held, atol=1e-12)
        assert not velocity.any() and not acceleration.any()


def test_velocity_and_acceleration_are_the_derivatives_of_the_position():
    # The path is one spline: finite differences of at()'s position give at()'s velocity.
    t, p = recorded()
    path = RecordedPath(t, p)
    h = 1e-4
    for time in (0.3, 1.1, 2.0, 2.4):
        p_minus, p_mid, p_plus = (path.at(time + d)[0] for d in (-h, 0.0, h))
        _, v, a = path.at(time)
        np.testing.assert_allclose((p_plus - p_minus) / (2 * h), v, atol=1e-6)
        np.testing.assert_allclose((p_plus - 2 * p_mid + p_minus) / h**2, a, atol=2e-3)


def test_gaps_are_filled():
    t, p = recorded(seed=1)
    gappy = p.copy()
    gaps = [(100, 101), (150, 155), (210, 222), (300, 303)]  # 1, 5, 12 (0.1 s) and 3 rows
    for start, stop in gaps:
        gappy[start:stop] = np.nan
    gappy[240, 1] = np.nan  # one coordinate missing makes the row a gap too
    path = RecordedPath(t, gappy)
    got = errors(path, np.linspace(*MIDDLE, 500))
    for name, error, limit in zip(("position", "velocity", "acceleration"), got, middle_tolerances()):
        assert error < limit, f"{name} off by {error:.3g} with gaps (tolerance {limit:.3g})"
    for start, stop in gaps:  # inside each gap in particular
        inside = t[start:stop]
        assert np.abs(path.sample(inside)[0] - analytic(inside)[0]).max() < middle_tolerances()[0]


def test_leading_and_trailing_gaps_are_dropped():
    t, p = recorded(seed=2)
    p[:12] = np.nan
    p[-6:] = np.nan
    path = RecordedPath(t, p)
    assert path.duration == pytest.approx(t[-7] - t[12])
    np.testing.assert_allclose(path.at(0.0)[0], analytic(t[12])[0][0], atol=1e-3)


def test_held_frames_do_not_stall_the_path():
    # Every fifth row repeats the one before (the capture ran slower than the logger; the KTH
    # giver has one in ten).  A repeat is a stale sample, up to v / 120 = 5 mm behind here.
    t, p = recorded(seed=3)
    held = p.copy()
    held[5::5] = held[4::5][: held[5::5].shape[0]]
    path = RecordedPath(t, held)
    got = errors(path, np.linspace(*MIDDLE, 500))
    for name, error, limit in zip(("position", "velocity", "acceleration"), got, middle_tolerances()):
        assert error < limit, f"{name} off by {error:.3g} with held frames (tolerance {limit:.3g})"


def test_a_lower_rate_and_uneven_times_still_follow_the_path():
    # 40 Hz with +-10 % jitter in the sample times: resampled onto a uniform grid.
    rng = np.random.default_rng(4)
    t = np.arange(0, DURATION + 1e-9, 1 / 40.0)
    t[1:-1] += rng.uniform(-0.1, 0.1, t.size - 2) / 40.0
    p = analytic(t)[0] + rng.normal(0.0, NOISE, (t.size, 3))
    path = RecordedPath(t, p)
    position, velocity, _ = errors(path, np.linspace(*MIDDLE, 500))
    assert position < 1e-3 and velocity < 0.02


# --- time and place -------------------------------------------------------------------------

def test_time_scale_two_halves_velocity_and_quarters_acceleration():
    t, p = recorded()
    normal = RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="none"))
    slow = RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="none", time_scale=2.0))
    assert slow.duration == pytest.approx(2 * normal.duration)
    for time in (0.0, 0.7, 1.5, 2.2, DURATION):
        p1, v1, a1 = normal.at(time)
        p2, v2, a2 = slow.at(2 * time)
        np.testing.assert_allclose(p2, p1, atol=1e-12)
        np.testing.assert_allclose(v2, v1 / 2, atol=1e-12)
        np.testing.assert_allclose(a2, a1 / 4, atol=1e-12)
    # The end is the end at any scale (duration / time_scale is rounded): still moving there.
    odd = RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="none", time_scale=1.3))
    np.testing.assert_allclose(odd.at(odd.duration)[1], normal.at(normal.duration)[1] / 1.3, atol=1e-12)
    # and against the analytic path, slowed down
    got = errors(slow, np.linspace(*MIDDLE, 200), scale=2.0)
    for error, limit, k in zip(got, middle_tolerances(), range(3)):
        assert error < limit / 2**k


def test_align_auto_ends_at_the_handover_point_approaching_from_plus_x():
    t, p = recorded()
    handover = np.array([0.45, -0.05, 0.40])
    as_recorded = RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="none"))
    placed = RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="auto"), handover_position=handover)
    np.testing.assert_allclose(placed.end_position, handover, atol=1e-12)
    start_offset = placed.start_position - placed.end_position
    assert start_offset[0] > 0.1 and abs(start_offset[1]) < 1e-9  # the start lies at +x of the end
    times = np.linspace(0.0, DURATION, 57)
    before, after = as_recorded.sample(times), placed.sample(times)
    # A rotation about z and a shift: heights change by one constant, horizontal distances and
    # speeds are kept.
    np.testing.assert_allclose(after[0][:, 2] - before[0][:, 2], handover[2] - as_recorded.end_position[2], atol=1e-12)
    distances = lambda x: np.linalg.norm(x[:, None, :2] - x[None, :, :2], axis=2)  # noqa: E731
    np.testing.assert_allclose(distances(after[0]), distances(before[0]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(after[1], axis=1), np.linalg.norm(before[1], axis=1), atol=1e-12)
    np.testing.assert_allclose(after[1][:, 2], before[1][:, 2], atol=1e-12)
    # The recorded approach comes from (-0.5, 0.3) times -1 in xy: the yaw turns that onto +x.
    assert placed.yaw == pytest.approx(-math.atan2(-TRAVEL[1], -TRAVEL[0]), abs=0.05)


def test_align_auto_needs_the_handover_position():
    t, p = recorded()
    with pytest.raises(ValueError, match="handover_position"):
        RecordedPath(t, p, RecordedPathConfig(file="synthetic", align="auto"))


# --- reach ----------------------------------------------------------------------------------

def test_reach_sphere_names_how_far_out_the_path_goes():
    t, p = recorded()
    centre = START
    truth = analytic(np.linspace(0.0, DURATION, 2001))[0]
    farthest = np.linalg.norm(truth - centre, axis=1).max()
    path = RecordedPath(t, p)
    distance, _ = path.max_distance_from(centre)
    assert distance == pytest.approx(farthest, abs=1e-3)
    RecordedPath(t, p, reach=ReachRegion(tuple(centre), farthest + 0.01))  # inside: no error
    with pytest.raises(InputError) as error:
        RecordedPath(t, p, reach=ReachRegion(tuple(centre), farthest - 0.1))
    message = str(error.value)
    assert "\n" not in message and "outside the reach sphere" in message
    out_by = float(re.search(r"goes (\d+\.\d+) m outside", message).group(1))
    assert out_by == pytest.approx(0.1, abs=2e-3)


def test_reach_box_names_how_far_out_the_path_goes():
    t, p = recorded()
    truth = analytic(np.linspace(0.0, DURATION, 2001))[0]
    low, high = truth.min(axis=0), truth.max(axis=0)
    centre = (low + high) / 2
    half = (high - low) / 2
    half_short = half - np.array([0.0, 0.0, 0.05])  # 5 cm too low a ceiling (and floor)
    RecordedPath(t, p).check_reach(ReachRegion(tuple(centre), tuple(half + 0.01), "box"))
    with pytest.raises(InputError, match=r"goes 0\.05\d m outside the reach box") as error:
        RecordedPath(t, p).check_reach(ReachRegion(tuple(centre), tuple(half_short), "box"))
    assert "\n" not in str(error.value)


# --- errors ---------------------------------------------------------------------------------

def test_config_errors_name_the_field():
    with pytest.raises(InputError, match=r"^carrier\.path\.time_scale must be > 0, got -1$"):
        RecordedPathConfig(file="a.csv", time_scale=-1).validate()
    with pytest.raises(InputError, match=r"^carrier\.path\.align must be one of 'auto', 'none', got 'left'$"):
        RecordedPathConfig(file="a.csv", align="left").validate()
    with pytest.raises(InputError, match=r"^carrier\.path\.file must name a CSV file, got ''$"):
        RecordedPathConfig().validate()
    with pytest.raises(InputError, match=r"^person\.path\.time_scale must be > 0"):
        RecordedPathConfig(file="a.csv", time_scale=0.0).validate("person.path.")
    RecordedPathConfig(file="a.csv").validate()


def _rows(rate=RATE, duration=DURATION):
    t, p = recorded(rate=rate, duration=duration)
    return np.column_stack([t, p])


@pytest.mark.parametrize("case, pattern", [
    ("missing file", r"recorded path file not found"),
    ("missing column", r"no column 'z' \(the header must name t,x,y,z; it names t,x,y\)"),
    ("short", r"only 1\.50 s of samples .* needs at least 2 s"),
    ("time goes back", r"time must increase, but sample 11 \(t = 0\.075 s\) follows t = 0\.0833333 s"),
    ("low rate", r"sample rate 20 Hz is below the 30 Hz minimum"),
    ("all gaps", r"every row is a gap"),
    ("not a number", r":3: column 'y' is not a number: 'abc'"),
    ("half a quaternion", r"has qw,qx but no column qy,qz"),
])
def test_load_errors_are_one_line_and_name_the_file(tmp_path, case, pattern):
    rows = _rows()
    file = tmp_path / "path.csv"
    if case == "missing file":
        file = tmp_path / "nowhere.csv"
    elif case == "missing column":
        write_csv(file, "t,x,y", rows[:, :3])
    elif case == "short":
        write_csv(file, "t,x,y,z", rows[: int(1.5 * RATE) + 1])
    elif case == "time goes back":
        rows[11, 0] = rows[9, 0]  # sample 11 back at sample 9's time
        write_csv(file, "t,x,y,z", rows)
    elif case == "low rate":
        write_csv(file, "t,x,y,z", _rows(rate=20.0))
    elif case == "all gaps":
        rows[:, 1:] = np.nan
        write_csv(file, "t,x,y,z", rows)
    elif case == "not a number":
        write_csv(file, "t,x,y,z", rows)
        lines = file.read_text().splitlines()
        cells = lines[2].split(",")
        cells[2] = "abc"
        lines[2] = ",".join(cells)
        file.write_text("\n".join(lines) + "\n")
    elif case == "half a quaternion":
        write_csv(file, "t,x,y,z,qw,qx", np.column_stack([rows, np.ones((len(rows), 2))]))
    with pytest.raises(InputError) as error:
        load_path_csv(file)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(str(file))
    assert re.search(pattern, message), message


def test_loading_reads_times_positions_gaps_and_quaternions(tmp_path):
    rows = _rows()
    rows[40, 2] = np.nan
    quaternions = np.tile([1.0, 0.0, 0.0, 0.0], (len(rows), 1))
    file = write_csv(tmp_path / "path.csv", "t,x,y,z,qw,qx,qy,qz,extra",
                     np.column_stack([rows, quaternions, np.zeros(len(rows))]))
    t, p, q = load_path_csv(file)
    np.testing.assert_array_equal(t, rows[:, 0])
    np.testing.assert_array_equal(p, rows[:, 1:4])  # the NaN stays: RecordedPath fills it
    np.testing.assert_array_equal(q, quaternions)
    t, p, q = load_path_csv(write_csv(tmp_path / "bare.csv", "t,x,y,z", _rows()))
    assert q is None and p.shape == (len(t), 3)


def test_from_config_finds_a_packaged_giver_and_names_a_missing_one(monkeypatch, tmp_path):
    import handover_drake.paths

    # In a checkout the packaged folder is diagrams/ (a wheel: site-packages/handover_drake/diagrams).
    monkeypatch.setattr(handover_drake.paths, "DIAGRAMS_DIR", REPO / "diagrams")
    monkeypatch.chdir(tmp_path)
    assert resolve_path_file("givers/kth_baton.csv") == GIVER
    path = RecordedPath.from_config(RecordedPathConfig(file="givers/kth_baton.csv"), handover_position=[0.5, 0, 0.4])
    np.testing.assert_allclose(path.end_position, [0.5, 0, 0.4], atol=1e-12)
    with pytest.raises(InputError, match=r"^carrier\.path\.file 'givers/nobody\.csv' not found \(looked for "):
        RecordedPath.from_config(RecordedPathConfig(file="givers/nobody.csv"), handover_position=[0.5, 0, 0.4])


# --- the shipped giver ----------------------------------------------------------------------

def _source_rows(name):
    with (KTH / name).open(newline="") as f:
        return [list(map(float, row)) for row in list(csv.reader(f))[1:] if row]


def test_the_kth_giver_is_the_baton_path_up_to_the_grip():
    t, p, q = load_path_csv(GIVER)
    baton = np.array(_source_rows("baton_pose_saved.csv"))
    grip_force = -np.array(_source_rows("Wrench_taker_saved.csv"))[:, 2]
    last = len(t) - 1
    assert grip_force[last] > 2.0 and np.all(grip_force[:last] <= 2.0)  # ends at the grip instant
    assert t[-1] == pytest.approx(3.21, abs=0.01)  # as the sample's README says
    np.testing.assert_allclose(t, np.arange(len(t)) / 120.0, atol=1e-6)
    np.testing.assert_array_equal(p, baton[: last + 1, :3])
    np.testing.assert_array_equal(q, baton[: last + 1, [6, 3, 4, 5]])  # q0..q3 read as x, y, z, w


def test_the_kth_giver_moves_at_a_plausible_speed_at_the_grip():
    t, p, _ = load_path_csv(GIVER)
    path = RecordedPath(t, p, RecordedPathConfig(file=str(GIVER), align="none"))
    speed = path.speed_at(path.duration)
    assert 0.05 < speed < 0.3
    # Smoothing the whole recording sees past the grip; the one-sided end should agree with it.
    baton = np.array(_source_rows("baton_pose_saved.csv"))
    whole = RecordedPath(np.arange(len(baton)) / 120.0, baton[:, :3])
    assert speed == pytest.approx(whole.speed_at(t[-1]), abs=0.04)
    peak, when = path.peak_speed()
    assert 0.3 < peak < 1.5 and 2.0 < when < t[-1]  # the pass itself, from t = 2 s on


def test_the_givers_ship_in_the_package():
    data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    patterns = data["handover_drake.diagrams"]
    files = sorted((REPO / "diagrams" / "givers").iterdir())
    assert {f.name for f in files} >= {"kth_baton.csv", "LICENSE", "README.md"}
    for file in files:
        name = file.relative_to(REPO / "diagrams").as_posix()
        assert any(fnmatch.fnmatch(name, pattern) for pattern in patterns), f"{name} would not ship"
    assert "MIT License" in (REPO / "diagrams" / "givers" / "LICENSE").read_text()
