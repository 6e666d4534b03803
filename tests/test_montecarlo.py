"""Monte Carlo harness: metric definitions, the paper's 6-D setting, seeds under parallelism."""

import math

import numpy as np
import pytest

from handover_drake.evaluation import montecarlo as mc


def test_trial_metrics_hand_case():
    t = np.arange(10) * 0.1
    D = np.array([5, 4, 3, 0.5, 0.5, 0.5, 0.5, 3, 4, 5], float)  # contact ticks 3..6, off at 7
    modes = np.array([
        [0, 0, 0, 0, 1, 1, 1, 1, 0, 0],  # clean: delay 0.1, break delay 0.1, 2 switches
        [0, 1, 0, 0, 0, 1, 1, 0, 0, 0],  # premature make at tick 1 (D > delta): false contact
        [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # missed
        [0, 0, 0, 1, 1, 1, 1, 1, 1, 1],  # latched: no release
    ])
    m = mc.trial_metrics(modes, D, t, contact_distance=1.0)
    np.testing.assert_array_equal(m["false_contact"], [False, True, False, False])
    np.testing.assert_array_equal(m["missed"], [False, False, True, False])
    np.testing.assert_allclose(m["delay"][[0, 1, 3]], [0.1, 0.2, 0.0])
    assert math.isnan(m["delay"][2])
    np.testing.assert_array_equal(m["switches"], [2, 4, 0, 1])
    np.testing.assert_allclose(m["break_delay"][[0, 1, 2]], [0.1, 0.0, 0.0])
    assert math.isnan(m["break_delay"][3])
    s = mc.summarize(m)
    assert s["false_contact_rate"] == 0.25 and s["missed_rate"] == 0.25
    assert s["released_rate"] == 0.75


def test_paper_setting_6d_confidence_beats_threshold():
    """d = 6, T_k = 15, delta_p = 0.99 (paper Section IV): few false contacts, fewer switches."""
    config = mc.SweepConfig(trials=300, base_seed=7, sigmas=(0.002,), speeds=(0.1,), window_sizes=(15,),
                            confidences=(0.99,), modes=("normal",), chunk=100)
    rows = mc.sweep(config, executor="serial", quiet=True)
    by = {(r["family"], r["value"]): r for r in rows}
    conf = by[("confidence-normal", 0.99)]
    thr = by[("threshold", 1.0)]
    assert conf["trials"] == 300
    assert conf["false_contact_rate"] <= 0.01
    assert conf["missed_rate"] == 0.0
    assert conf["switches_mean"] < thr["switches_mean"]
    assert thr["false_contact_rate"] > 0.5  # the threshold rule does fire early at this noise
    # the price: a detection delay longer than the threshold's, but finite and below the window
    # lag plus the time to pass 3 sigma of margin at 0.1 m/s
    assert thr["delay_median"] < conf["delay_median"] < 15 / 240 + 3 * 0.002 / 0.1 + 0.05
    assert conf["delay_p95"] >= conf["delay_median"]


def test_sweep_parallel_equals_serial_and_chunking_does_not_matter():
    config = mc.SweepConfig(trials=240, base_seed=3, sigmas=(0.002, 0.004), speeds=(0.2,), window_sizes=(15,),
                            confidences=(0.99,), chunk=60)
    serial = mc.sweep(config, executor="serial", quiet=True)
    parallel = mc.sweep(config, workers=2, quiet=True)  # a 2-process pool
    assert parallel == serial
    rechunked = mc.sweep(mc.SweepConfig(**{**config.__dict__, "chunk": 47}), executor="serial", quiet=True)
    assert rechunked == serial
    other_seed = mc.sweep(mc.SweepConfig(**{**config.__dict__, "base_seed": 4}), executor="serial", quiet=True)
    assert other_seed != serial


def test_trial_rng_is_per_trial():
    a = mc.trial_rng(1, 5).standard_normal(3)
    np.testing.assert_array_equal(a, mc.trial_rng(1, 5).standard_normal(3))
    assert not np.array_equal(a, mc.trial_rng(1, 6).standard_normal(3))
    assert not np.array_equal(a, mc.trial_rng(2, 5).standard_normal(3))


def test_approach6d_geometry():
    s = mc.Approach6d(sigma=0.0, speed=0.1)
    t, D = s.true_distance()
    assert D[0] == pytest.approx(0.10) and D.min() == pytest.approx(0.005)
    _, _, r = s.measured([mc.trial_rng(0, 0)])
    np.testing.assert_allclose(r[0], D, atol=1e-12)  # no noise: r is the stacked norm
    noisy = mc.Approach6d(sigma=0.003, speed=0.1)
    _, D, r = noisy.measured([mc.trial_rng(0, i) for i in range(50)])
    hold = D == D.min()
    # in the hold r^2 = D^2 + chi^2_6 sigma^2 on average
    assert np.mean(r[:, hold] ** 2) == pytest.approx(D.min() ** 2 + 6 * 0.003**2, rel=0.05)


def test_example1d_offline_matches_its_closed_form():
    s = mc.Example1d()
    t, D = s.true_distance()
    inside = t[D <= 0.02]
    assert inside[0] == pytest.approx(math.log(10 / 6), abs=1e-3)
    assert inside[-1] == pytest.approx(math.log(5 / 2), abs=1e-3)
    rows = mc.sweep(mc.SweepConfig(scenario="example1d", trials=60, sigmas=(0.007,), window_sizes=(30,),
                                   confidences=(0.99,), modes=("chi",)), executor="serial", quiet=True)
    by = {(r["family"], r["value"]): r for r in rows}
    assert by[("confidence-chi", 0.99)]["false_contact_rate"] < by[("threshold", 1.0)]["false_contact_rate"]


def test_closed_loop_1d_parallel_equals_serial():
    serial = mc.run_1d_closed_loop(4, base_seed=11, executor="serial")
    parallel = mc.run_1d_closed_loop(4, base_seed=11, workers=2)
    assert serial == parallel
    assert len({m["first_contact_time"] for m in serial}) > 1  # the seeds differ per trial


def test_bench_evaluation_times_the_same_work_on_every_path():
    """The rates are of agreeing runs: the pool's trials gave the serial ones' metrics, the batch
    path the per-sample loop's modes (each flag computed from the timed runs themselves)."""
    result = mc.bench_evaluation(quick=True)
    for key in ("mc_1d_trials_per_s_serial", "mc_1d_trials_per_s_parallel", "batch_speedup_vs_loop"):
        assert result[key] > 0
    assert result["batch_equals_loop"] is True
    assert result["parallel_equals_serial"] is True
