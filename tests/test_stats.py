"""The statistics core against scipy.stats and brute-force recomputation."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats as sps

from handover_drake.criterion import stats


@pytest.mark.parametrize("d", [1, 2, 3, 6, 7, 30])
def test_chi_moments_match_scipy(d):
    mean, var = stats.chi_moments(d)
    assert mean == pytest.approx(sps.chi.mean(d), rel=1e-12)
    assert var == pytest.approx(sps.chi.var(d), rel=1e-9)


def test_chi_moments_design_numbers():
    mean, var = stats.chi_moments(3)
    assert mean == pytest.approx(1.595769, abs=1e-6)
    assert var == pytest.approx(0.453521, abs=1e-6)


def test_statistics_module_does_not_import_drake():
    code = ("import sys, handover_drake.criterion.stats, handover_drake.criterion.batch; "
            "sys.exit('pydrake' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def _reference(n, mean, var, sum_sq, p):
    """The documented formulas, written with scipy.stats as the oracle."""
    if n < p.min_valid:
        return 0.0, 0.0
    d, delta, sigma = p.dimension, p.contact_distance, p.noise_std
    m_d = sps.chi.mean(d)
    s_d = sps.chi.std(d)
    if p.mode == "exact":
        lam = n * delta**2 / sigma**2
        cdf = sps.ncx2.cdf(sum_sq / sigma**2, n * d, lam)
        return 1.0 - cdf, cdf
    s2 = max(var if not math.isnan(var) else 0.0, sigma**2 * s_d**2)
    if p.spread == "standard_error":
        s2 /= n
    s = math.sqrt(s2)
    if p.mode == "normal":
        contact = sps.norm.cdf((delta - mean) / s)
        separation = sps.norm.sf((delta - (mean - sigma * m_d)) / s)
    else:
        contact = sps.chi.sf(m_d + s_d * (mean - delta) / s, d)
        separation = sps.chi.cdf(m_d + s_d * (mean - sigma * m_d - delta) / s, d)
    return contact, separation


CASES = [
    (mode, spread, d)
    for mode in stats.MODES
    for spread in stats.SPREADS
    for d in (1, 3, 6)
    if not (mode == "exact" and spread == "per_sample")
]


@pytest.mark.parametrize("mode,spread,d", CASES)
def test_probabilities_match_scipy(mode, spread, d):
    rng = np.random.default_rng(42)
    sigma = 0.007
    p = stats.CriterionParameters(d, 15, 0.02, sigma, mode=mode, spread=spread)
    checked = 0
    for _ in range(300):
        true_distance = rng.uniform(0.0, 0.05)
        direction = rng.normal(size=d)
        direction /= np.linalg.norm(direction)
        points = true_distance * direction + sigma * rng.normal(size=(15, d))
        r = np.linalg.norm(points, axis=1)
        n, mean, var, sum_sq = len(r), r.mean(), r.var(ddof=1), float(r @ r)
        got = stats.probabilities(n, mean, var, sum_sq, p)
        want = _reference(n, mean, var, sum_sq, p)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
        batch = stats.probabilities_batch(np.array([n]), np.array([mean]), np.array([var]), np.array([sum_sq]), p)
        np.testing.assert_allclose(np.ravel(batch), want, rtol=1e-9, atol=1e-12)
        checked += 0.01 < want[0] < 0.99
    assert checked > 10, "too few cases in the informative range"


def test_probability_is_zero_without_evidence():
    p = stats.CriterionParameters(6, 15, 0.17, 0.003, min_valid=3)
    assert stats.probabilities(2, 0.0, 0.0, 0.0, p) == (0.0, 0.0)
    contact, separation = stats.probabilities_batch(np.array([0.0, 2.0]), np.array([np.nan, 0.1]), np.array([np.nan, np.nan]), np.array([0.0, 0.02]), p)
    assert np.all(contact == 0.0) and np.all(separation == 0.0)


def test_probabilities_are_monotone_and_saturate():
    p = stats.CriterionParameters(6, 15, 0.17, 0.003)
    means = np.linspace(0.10, 0.25, 200)
    contact, separation = stats.probabilities_batch(np.full(200, 15.0), means, np.full(200, 1e-6), means**2 * 15, p)
    assert np.all(np.diff(contact) <= 0) and np.all(np.diff(separation) >= 0)
    assert contact[0] > 0.999999 and contact[-1] < 1e-6


def test_per_sample_spread_saturates_below_confidence_in_1d_contact():
    # docs/design.md, 'The spread: standard error or per sample': with the per-sample spread,
    # holding at the true distance 0 in the 1-D
    # example (r = |noise|) never reaches 0.99; the standard error does.
    sigma = 0.007 * math.sqrt(2)
    rng = np.random.default_rng(3)
    r = np.abs(sigma * rng.normal(size=(200, 30)))
    n, mean, var, sum_sq = np.full(200, 30.0), r.mean(1), r.var(1, ddof=1), (r * r).sum(1)
    per_sample = stats.CriterionParameters(1, 30, 0.02, sigma, mode="normal", spread="per_sample")
    standard_error = stats.CriterionParameters(1, 30, 0.02, sigma, mode="normal", spread="standard_error")
    p_ps, _ = stats.probabilities_batch(n, mean, var, sum_sq, per_sample)
    p_se, _ = stats.probabilities_batch(n, mean, var, sum_sq, standard_error)
    assert np.median(p_ps) < 0.99 and np.all(p_ps < 0.995)
    assert np.all(p_se > 0.99)


def test_running_window_matches_brute_force_with_nans():
    rng = np.random.default_rng(7)
    size = 30
    values = rng.normal(0.5, 0.01, 10_000)
    values[rng.random(values.size) < 0.2] = np.nan
    values[4000:4100] = np.nan  # a window with no valid sample at all
    values[6000:6010] += 100.0  # outliers far from the rest
    window = stats.RunningWindow(size, refresh_every=1024)
    history = []
    for k, value in enumerate(values):
        window.push(value)
        history.append(value)
        last = np.array(history[-size:])
        valid = last[~np.isnan(last)]
        n, mean, var, sum_sq = window.stats()
        assert n == valid.size
        if valid.size:
            assert mean == pytest.approx(valid.mean(), rel=1e-12, abs=1e-12)
            assert sum_sq == pytest.approx(float(valid @ valid), rel=1e-12, abs=1e-12)
        if valid.size > 1:
            assert var == pytest.approx(valid.var(ddof=1), rel=1e-12, abs=1e-15)


def test_batch_path_equals_per_sample_path():
    rng = np.random.default_rng(11)
    trials, steps, d = 4, 600, 6
    true_distance = np.linspace(0.3, 0.15, steps)
    for mode in stats.MODES:
        p = stats.CriterionParameters(d, 15, 0.17, 0.004, mode=mode)
        r = np.abs(true_distance + 0.004 * rng.normal(size=(trials, steps)))
        r[rng.random(r.shape) < 0.1] = np.nan
        contact_b, separation_b = stats.contact_probability_batch(r, p)
        for i in range(trials):
            window = stats.RunningWindow(p.window_size)
            for k in range(steps):
                window.push(r[i, k])
                contact, separation = stats.probabilities(*window.stats(), p)
                assert contact == pytest.approx(contact_b[i, k], rel=1e-9, abs=1e-12)
                assert separation == pytest.approx(separation_b[i, k], rel=1e-9, abs=1e-12)


def test_probability_never_nan_on_missing_samples():
    p = stats.CriterionParameters(6, 15, 0.17, 0.004)
    r = np.full((1, 100), np.nan)
    r[0, ::7] = 0.16
    contact, separation = stats.contact_probability_batch(r, p)
    assert not np.any(np.isnan(contact)) and not np.any(np.isnan(separation))


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(window_size=1), "window_size"),
        (dict(contact_distance=0.0), "contact_distance"),
        (dict(contact_distance=-1.0), "contact_distance"),
        (dict(noise_std=-0.1), "noise_std"),
        (dict(mode="gauss"), "mode"),
        (dict(spread="wide"), "spread"),
        (dict(dimension=0), "dimension"),
        (dict(mode="exact", noise_std=0.0), "noise_std"),
        (dict(min_valid=1), "min_valid"),
    ],
)
def test_bad_parameters_are_named(kwargs, name):
    base = dict(dimension=6, window_size=15, contact_distance=0.17, noise_std=0.003)
    base.update(kwargs)
    with pytest.raises(ValueError, match=name):
        stats.CriterionParameters(**base)


@pytest.mark.parametrize("value", [0.0, 1.0, -0.5, 1.5])
def test_bad_confidence_is_named(value):
    with pytest.raises(ValueError, match="delta_p"):
        stats.check_confidence(value)


def test_distances_dimension_mismatch():
    with pytest.raises(ValueError, match="shape"):
        stats.distances(np.zeros((3, 6)), np.zeros((3, 3)))


@pytest.mark.parametrize("dimension", [1, 2, 3, 6])
def test_chi_mode_without_noise_is_never_nan(dimension):
    """sigma~ = 0 and identical samples: the chi reading's z is infinite. The survival function
    is then 0 (found NaN: 0 * inf), in the per-tick path, the batch path and the compiled tick."""
    import math

    from handover_drake.criterion import estimator_kernel

    p = stats.CriterionParameters(dimension, 5, 0.05, 0.0, mode="chi")
    assert stats._chi_sf(math.inf, dimension, math) == 0.0
    assert stats._chi_sf(1e300, dimension, math) == 0.0
    np.testing.assert_array_equal(stats._chi_sf(np.array([np.inf, 1e300]), dimension, np), [0.0, 0.0])
    for distance, expected in ((0.08, (0.0, 1.0)), (0.02, (1.0, 0.0))):
        samples = np.full(5, distance)
        assert stats.probabilities(5, distance, 0.0, 5 * distance**2, p) == expected
        contact, separation = stats.contact_probability_batch(samples[None, :], p)
        assert (contact[0, -1], separation[0, -1]) == expected
        packed = estimator_kernel.pack_parameters(p, 1024)
        state = np.concatenate([stats.RunningWindow.initial_state(5), np.zeros(5)])
        agent = np.zeros(dimension)
        system = agent + distance / math.sqrt(dimension)
        for _ in range(5):
            estimator_kernel.estimator_tick(system, agent, state, packed)
        assert tuple(state[-5:-3]) == pytest.approx(expected, abs=1e-12)
