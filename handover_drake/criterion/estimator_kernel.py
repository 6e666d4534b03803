"""The estimator's tick compiled with Numba: distance, window push and probabilities in one call.

:class:`~handover_drake.criterion.contact_probability_estimator.ContactProbabilityEstimator`
calls :func:`estimator_tick` once per tick in the ``normal`` and ``chi`` modes.  It is the same
arithmetic, operation for operation, as :meth:`RunningWindow.push` followed by
:func:`~handover_drake.criterion.stats.probabilities`, which stay the readable statement (and
the ``exact`` mode, whose noncentral chi-square CDF is scipy's); the tests hold the two paths to
each other on random sample streams with missing samples and outliers, and both to scipy.

Two things stay in Python, as rare branches: the window's exact refresh (every
``refresh_every`` pushes, and when an outlier leaves the window; numpy's summation order there
is not a loop's), for which the kernel returns ``NEEDS_REFRESH`` after the push; and the
``exact`` mode.

Why compiled: a Drake tick of the estimator is two input reads, one state write and a few dozen
float operations.  On Python floats those operations cost as much as the reads and the write
together (the tick was 2.2x a pass-through system); compiled, they cost about as much as the
call.  The kernels follow :mod:`handover_drake.kernel_mode`'s pattern (``HANDOVER_DRAKE_KERNELS=reference``
runs these statements uncompiled): the chi law's caps come in ``params`` with the rest.
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.criterion.stats import CHI_X_CAP, CHI_Y_CAP, CriterionParameters, RunningWindow
from handover_drake.kernel_mode import kernel

DONE = 0
""":func:`estimator_tick` wrote the window and the outputs."""
NEEDS_REFRESH = 1
"""It pushed the sample, but the window's sums must be recomputed (in Python) before the outputs."""

MODE_CODES = {"normal": 0, "chi": 1}
"""The modes the kernel computes (``exact`` is scipy's and stays in Python)."""

_SQRT1_2 = math.sqrt(0.5)
_HALF_GAMMA = math.gamma(1.5)


def pack_parameters(p: CriterionParameters, refresh_every: int) -> np.ndarray:
    """The kernel's ``params``: [min_valid, sigma, noise_var, standard_error (0/1), delta, the
    bias of r per sigma (m_d for a norm, 0 for a signed distance; the chi law's mean in the chi
    mode, which only a norm has), s_d, d, mode code, window size, refresh_every, the chi law's
    caps on x and on y = x^2 / 2 (:data:`~handover_drake.criterion.stats.CHI_X_CAP`, ``CHI_Y_CAP``)]."""
    if p.mode not in MODE_CODES:
        raise ValueError(f"the compiled tick handles modes {tuple(MODE_CODES)}, not {p.mode!r}")
    return np.array([p.min_valid, p.noise_std, p._noise_var, 1.0 if p.spread == "standard_error" else 0.0,
                     p.contact_distance, p._bias, p._chi_std, p.dimension, MODE_CODES[p.mode],
                     p.window_size, refresh_every, CHI_X_CAP, CHI_Y_CAP], dtype=float)


@kernel
def _chi_sf(x, d, x_cap, y_cap):
    """stats._chi_sf on a float (the same caps, series and order)."""
    x = min(x if x > 0.0 else 0.0, x_cap)
    y = min(0.5 * x * x, y_cap)
    k, odd = divmod(d, 2)
    series = 0.0
    if odd:
        term = math.sqrt(y) / _HALF_GAMMA
        total = math.erfc(math.sqrt(y))
        for j in range(k):
            series = series + term
            term = term * y / (j + 1.5)
    else:
        term = 1.0 + 0.0 * y
        total = 0.0
        for j in range(k):
            series = series + term
            term = term * y / (j + 1.0)
    return total + math.exp(-y) * series


@kernel
def estimator_tick(system, agent, state, params) -> int:
    """One tick: r = ||system - agent|| (NaN if either holds a NaN), then :func:`distance_tick`."""
    total = 0.0
    for i in range(system.size):
        diff = system[i] - agent[i]
        total += diff * diff
    return distance_tick(math.sqrt(total), state, params)


@kernel
def distance_tick(r, state, params) -> int:
    """One tick on a measured distance r (NaN: missing), pushed into the window at
    ``state[:HEADER + T_k]``; then the outputs [contact, separation, r, mean, spread] at
    ``state[HEADER + T_k:HEADER + T_k + 5]``.  Returns ``DONE``, or ``NEEDS_REFRESH`` with only r
    written of the outputs (then refresh the window and compute the others in Python)."""
    size = int(params[9])
    first = 6 + size
    state[first + 2] = r
    refresh_every = params[10]
    # RunningWindow.push
    head, count, s1, s2, shift, since = state[0], state[1], state[2], state[3], state[4], state[5]
    slot = 6 + int(head)
    old = state[slot]
    cancelled = False
    if old == old:
        dev = old - shift
        count -= 1.0
        s1 -= dev
        s2 -= dev * dev
        cancelled = dev * dev > 1e6 * abs(s2)
    if r == r:
        if count == 0.0:
            shift, s1, s2 = r, 0.0, 0.0
        else:
            dev = r - shift
            s1 += dev
            s2 += dev * dev
        count += 1.0
    state[slot] = r
    head = head + 1.0 if head + 1.0 < size else 0.0
    state[0], state[1], state[2], state[3], state[4], state[5] = head, count, s1, s2, shift, since + 1.0
    if cancelled or since + 1.0 >= refresh_every:
        return NEEDS_REFRESH
    # RunningWindow._stats
    n = count
    if n == 0.0:
        mean, var = math.nan, math.nan
    else:
        dev_mean = s1 / n
        var = max((s2 - s1 * dev_mean) / (n - 1.0), 0.0) if n > 1.0 else math.nan
        mean = shift + dev_mean
    # stats.probabilities (normal and chi)
    if n < params[0]:
        contact, separation = 0.0, 0.0
    else:
        sigma, noise_var = params[1], params[2]
        s2_eff = var if var > noise_var else noise_var
        if params[3] != 0.0:
            s2_eff /= n
        s = math.sqrt(s2_eff) if s2_eff > 0.0 else 1e-300
        z_contact = (mean - params[4]) / s
        z_separation = z_contact - sigma * params[5] / s
        if params[8] == 0.0:
            contact = 0.5 * math.erfc(z_contact * _SQRT1_2)
            separation = 0.5 * math.erfc(-z_separation * _SQRT1_2)
        else:
            d, m_d, s_d = int(params[7]), params[5], params[6]
            x_cap, y_cap = params[11], params[12]
            contact = _chi_sf(m_d + s_d * z_contact, d, x_cap, y_cap)
            separation = 1.0 - _chi_sf(m_d + s_d * z_separation, d, x_cap, y_cap)
    state[first] = contact
    state[first + 1] = separation
    state[first + 3] = mean
    state[first + 4] = math.sqrt(var) if var == var else math.nan
    return DONE


assert RunningWindow.HEADER == 6, "the kernel's state layout follows RunningWindow's"
