"""Baselines and batch criteria: hand-worked cases, and batch path == per-sample loop ==
LeafSystem on the same series."""

import numpy as np
import pytest

from handover_drake.criterion import batch as cr
from handover_drake.criterion import stats
from handover_drake.evaluation.recording_evaluation import simulate_recording_modes

NAN = np.nan
RATE = 100.0  # ticks per second of the Drake replays below


def as_poses(r):
    """Pose rows whose position is (r, 0, 0): the distance to an object at the origin is r."""
    r = np.asarray(r, dtype=float)
    poses = np.zeros((r.size, 7))
    poses[:, 0] = r
    poses[:, 3] = 1.0
    return poses


def drake_modes(r, criterion):
    """The criterion as LeafSystems (RecordingSource -> estimator -> selector), aligned to r."""
    r = np.asarray(r, dtype=float)
    origin = as_poses(np.zeros(r.size))
    return simulate_recording_modes(origin, as_poses(r), RATE, criterion)


def all_paths(r, criterion):
    """Mode series by the batch path, the per-sample loop and the Drake systems."""
    return criterion.modes(np.asarray(r, dtype=float)), cr.modes_loop(r, criterion), drake_modes(r, criterion)


# ------------------------------------------------------------------------------------------
# Hand-worked cases (delta = 1 m; expected modes traced by hand in the comments)


def test_debounce_hand_case():
    # k = 2.  counts (in, out) after each sample:
    # 2:(0,1) F | 0:(1,0) F | NaN: unchanged F | 0:(2,0) -> C | 2:(0,1) C | 0:(1,0) C | 2:(0,1) C
    # | 2:(0,2) -> F | 0:(1,0) F
    r = [2, 0, NAN, 0, 2, 0, 2, 2, 0]
    expected = [0, 0, 0, 1, 1, 1, 1, 0, 0]
    crit = cr.Criterion("debounce", dict(contact_distance=1.0, samples=2))
    for modes in all_paths(r, crit):
        np.testing.assert_array_equal(modes, expected)
    # k = 1 is the threshold rule (NaN holds)
    one = cr.Criterion("debounce", dict(contact_distance=1.0, samples=1))
    np.testing.assert_array_equal(one.modes(np.array(r, float)), [0, 1, 1, 1, 0, 1, 0, 0, 1])


def test_dwell_hand_case():
    # min_dwell 0.03 s at 100 Hz: m = 3 ticks.  h (ticks since the switch) starts at m.
    # t0 r=0: h=3 want C -> C, h=0 | t1 2: h=1 blocked | t2 2: h=2 blocked | t3 2: h=3 -> F, h=0
    # | t4 0: h=1 blocked | t5 NaN: h=2 | t6 0: h=3 -> C, h=0 | t7 2: h=1 blocked | t8 0: stays C
    # | t9 0: C
    r = [0, 2, 2, 2, 0, NAN, 0, 2, 0, 0]
    expected = [1, 1, 1, 0, 0, 0, 1, 1, 1, 1]
    crit = cr.Criterion("dwell", dict(contact_distance=1.0, min_dwell=0.03, period=1 / RATE))
    for modes in all_paths(r, crit):
        np.testing.assert_array_equal(modes, expected)
    # the plain threshold rule on the same series differs (so the dwell is what is tested)
    assert not np.array_equal(cr.threshold_modes(np.array(r, float), 1.0), expected)


def test_cusum_hand_case():
    # drift 0.1, h = 0.5.  Free: g += 1 - r - 0.1; contact: g += r - 1 - 0.1; g >= 0.
    # 1.5: -0.6 -> g=0 F | 0.8: g=0.1 | 0.7: g=0.3 | 0.6: g=0.6 > 0.5 -> C, g=0 | NaN: C
    # | 1.2: g=0.1 | 1.4: g=0.4 | 1.5: g=0.8 -> F, g=0 | 0.9: g=max(0, 0.0) F
    r = [1.5, 0.8, 0.7, 0.6, NAN, 1.2, 1.4, 1.5, 0.9]
    expected = [0, 0, 0, 1, 1, 1, 1, 0, 0]
    crit = cr.Criterion("cusum", dict(contact_distance=1.0, drift=0.1, threshold=0.5))
    for modes in all_paths(r, crit):
        np.testing.assert_array_equal(modes, expected)


def test_threshold_and_hysteresis_hand_case():
    r = [2, 0.9, 1.1, 0.4, 1.1, 1.6, NAN, 0.9]
    thr = cr.Criterion("threshold", dict(contact_distance=1.0))
    hys = cr.Criterion("hysteresis", dict(enter_distance=0.5, exit_distance=1.5))
    for modes in all_paths(r, thr):
        np.testing.assert_array_equal(modes, [0, 1, 0, 1, 0, 0, 0, 1])
    for modes in all_paths(r, hys):
        np.testing.assert_array_equal(modes, [0, 0, 0, 1, 1, 0, 0, 0])


def test_latch_with_simultaneous_events_toggles():
    make = np.array([[1, 1, 0, 1, 1]], bool)
    brk = np.array([[0, 1, 1, 1, 0]], bool)
    # F -> make C | both in C -> F | brk in F: F | both in F -> C | make: C
    np.testing.assert_array_equal(cr.latch(make, brk), [[1, 0, 0, 1, 1]])


def test_run_lengths_skip_missing():
    valid = np.array([1, 1, 0, 1, 1, 1], bool)
    cond = np.array([1, 1, 0, 1, 0, 1], bool)
    np.testing.assert_array_equal(cr.run_lengths(cond, valid), [1, 2, 2, 3, 0, 1])


# ------------------------------------------------------------------------------------------
# Batch == loop == LeafSystem on a noisy series near delta, per criterion


def noisy_series(seed, steps=300, delta=0.05, sigma=0.01, dropout=0.05):
    """A distance that falls through delta, holds inside, and leaves again, plus noise/NaNs."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, steps)
    true = delta * (1.8 - 1.4 * np.exp(-((t - 0.5) / 0.22) ** 2))
    r = np.abs(true + sigma * rng.standard_normal(steps))
    r[rng.random(steps) < dropout] = np.nan
    return r


def criteria_under_test(delta=0.05, sigma=0.01):
    crits = cr.default_criteria(delta, sigma, 1 / RATE, 3, window_size=10, confidence=0.95, release=True)
    crits += cr.default_criteria(delta, sigma, 1 / RATE, 3, window_size=10, confidence=0.95, release=False)[5:]
    crits += [
        cr.Criterion("debounce", dict(contact_distance=delta, samples=3)),
        cr.Criterion("dwell", dict(contact_distance=delta, min_dwell=0.04, period=1 / RATE)),
        cr.Criterion("cusum", dict(contact_distance=delta, drift=0.2 * sigma, threshold=2 * sigma)),
    ]
    return crits


@pytest.mark.parametrize("index", range(len(criteria_under_test())))
def test_batch_equals_loop_equals_leafsystem(index):
    crit = criteria_under_test()[index]
    for seed in (1, 2):
        r = noisy_series(seed)
        batch, loop, drake = all_paths(r, crit)
        np.testing.assert_array_equal(batch, loop, err_msg=f"{crit.name}: batch vs loop")
        np.testing.assert_array_equal(batch, drake, err_msg=f"{crit.name}: batch vs LeafSystem")
        assert batch.max() == 1, f"{crit.name} never made contact: the comparison would be vacuous"
        if crit.params.get("release", True):
            assert cr.switch_count(batch) >= 2, f"{crit.name}: no break on this series"


def test_batch_is_vectorised_across_trials():
    crits = criteria_under_test()
    rows = np.stack([noisy_series(s) for s in range(5)])
    for crit in crits:
        together = crit.modes(rows)
        for i in range(rows.shape[0]):
            np.testing.assert_array_equal(together[i], crit.modes(rows[i]), err_msg=crit.name)


def test_threshold_chatters_where_confidence_does_not():
    r = noisy_series(3, dropout=0.0)
    thr = cr.threshold_modes(r, 0.05)
    p = stats.CriterionParameters(3, 10, 0.05, 0.01, mode="chi")
    conf = cr.confidence_modes(r, p, 0.99, release=True)
    assert cr.switch_count(thr) > 2 * cr.switch_count(conf) >= 2


def test_intervals_and_switches():
    t = np.arange(6) * 0.5
    mask = np.array([0, 1, 1, 0, 1, 1], bool)
    assert cr.intervals(mask, t) == [(0.5, 1.5), (2.0, None)]
    assert cr.switch_count(mask.astype(int)) == 3
    assert cr.switch_count(np.array([1, 1, 0])) == 2  # entering contact at tick 0 is a switch
