"""Batch path of every transition criterion: distance series in, mode series out (numpy only).

Each function maps a measured-distance series ``r`` of shape (..., steps) (e.g. trials x steps;
NaN = missing sample) to a mode array of the same shape (0 = free, 1 = contact; int8).  Entry k is
the mode the selector holds *after its tick k*, having received sample r[k] at that tick: the
selector's own rule applied to the series it receives.  In a Drake diagram the selector receives
the estimator's state outputs, which lag one tick (sample k reaches the selector at tick k + 1),
so there the logged mode lags this array by that latency; the tests align the two.

Every rule starts in free mode, and a missing sample changes nothing (it holds the mode and
every counter), exactly as the ``LeafSystem`` selectors in :mod:`handover_drake.criterion` do:

=================  =====================================================  ====================
criterion           rule                                                   LeafSystem
=================  =====================================================  ====================
threshold           contact iff r <= delta (paper eq. 2)                   ThresholdSelector
hysteresis          make at r <= enter, break at r > exit (enter < exit)   HysteresisSelector
debounce            make after k consecutive valid r <= delta, break       DebounceSelector
                    after k consecutive valid r > delta
dwell               threshold rule, but a mode is held >= m ticks          DwellSelector
cusum               Page's CUSUM towards contact / towards separation      CusumSelector
confidence          P(D <= delta) > delta_p, optional release on           ContactProbability-
                    P(D > delta) > release_confidence (paper eq. 9)        Estimator + Confidence-
                                                                           Selector
=================  =====================================================  ====================

Rules whose state is "the last event" (threshold, hysteresis, debounce, confidence) are fully
vectorised (a forward fill of the last make/break event); the sequential ones (dwell, CUSUM)
loop over time, vectorised across trials.  :func:`modes_loop` is the plain per-sample Python
reference used for the speed comparison.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from handover_drake.criterion import stats

FREE = 0
CONTACT = 1


# --------------------------------------------------------------------------------------------
# Building blocks


def latch(make, brk, initial: int = FREE):
    """Mode series of a two-event state machine: ``make`` switches free -> contact, ``brk``
    contact -> free, neither holds.  Boolean arrays (..., steps).

    When no tick carries both events the mode after tick k is just the last event so far (a
    vectorised forward fill).  Where both can occur at one tick the answer depends on the mode
    (free + both -> contact, contact + both -> free), so it falls back to a loop over time.
    """
    make = np.asarray(make, dtype=bool)
    brk = np.asarray(brk, dtype=bool)
    if np.any(make & brk):
        return _latch_loop(make, brk, initial)
    steps = make.shape[-1]
    idx = np.arange(steps)
    event = make | brk
    last = np.maximum.accumulate(np.where(event, idx, -1), axis=-1)
    value = np.take_along_axis(make, np.maximum(last, 0), axis=-1)
    return np.where(last >= 0, value, bool(initial)).astype(np.int8)


def _latch_loop(make, brk, initial):
    mode = np.full(make.shape[:-1], bool(initial))
    out = np.empty(make.shape, dtype=np.int8)
    for k in range(make.shape[-1]):
        mode = np.where(mode, ~brk[..., k], make[..., k])
        out[..., k] = mode
    return out


def run_lengths(condition, valid):
    """Consecutive valid samples ending at each tick for which ``condition`` holds.

    Missing samples (``valid`` False) neither extend nor reset a run, so the count at a missing
    tick equals the count at the last valid one.
    """
    condition = np.asarray(condition, dtype=bool) & valid
    breaker = valid & ~condition
    count = np.cumsum(valid, axis=-1)
    last_break = np.maximum.accumulate(np.where(breaker, count, 0), axis=-1)
    return count - last_break


# --------------------------------------------------------------------------------------------
# The criteria


def threshold_modes(r, contact_distance: float):
    """Paper eq. (2): contact iff r <= delta; a missing sample holds the mode."""
    r = np.asarray(r, dtype=float)
    with np.errstate(invalid="ignore"):
        return latch(r <= contact_distance, r > contact_distance)


def hysteresis_modes(r, enter_distance: float, exit_distance: float):
    """Make when r <= enter, break when r > exit (enter < exit); NaN holds."""
    if not exit_distance > enter_distance:
        raise ValueError(f"exit_distance ({exit_distance}) must exceed enter_distance ({enter_distance})")
    r = np.asarray(r, dtype=float)
    return latch(r <= enter_distance, r > exit_distance)


def debounce_modes(r, contact_distance: float, samples: int):
    """Make after ``samples`` consecutive valid r <= delta, break after as many r > delta.

    Missing samples are skipped: they neither count nor interrupt a run.  ``samples`` = 1 is the
    threshold rule.
    """
    if samples < 1:
        raise ValueError(f"samples (k) must be >= 1, got {samples!r}")
    r = np.asarray(r, dtype=float)
    valid = ~np.isnan(r)
    inside = np.where(valid, r <= contact_distance, False)
    n_in = run_lengths(inside, valid)
    n_out = run_lengths(valid & ~inside, valid)
    return latch(n_in >= samples, n_out >= samples)


def dwell_ticks(min_dwell: float, period: float) -> int:
    """The minimum dwell in ticks: round(min_dwell / period), at least 1 (1 = threshold rule)."""
    if not min_dwell >= 0:
        raise ValueError(f"min_dwell must be >= 0, got {min_dwell!r}")
    if not period > 0:
        raise ValueError(f"period must be > 0, got {period!r}")
    return max(1, int(round(min_dwell / period)))


def dwell_modes(r, contact_distance: float, min_dwell_ticks: int):
    """Threshold rule, but a mode, once entered, is held at least ``min_dwell_ticks`` ticks.

    State: the mode and h, the ticks since the last switch (clamped at m, starting at m so the
    first switch is free).  Each tick: h <- min(h + 1, m); if the threshold rule wants the other
    mode and h >= m, switch and set h = 0.  So a switch at tick j allows the next one at tick
    j + m at the earliest.  A missing sample wants no change (h still advances: dwell is time).
    """
    m = int(min_dwell_ticks)
    if m < 1:
        raise ValueError(f"min_dwell_ticks must be >= 1, got {min_dwell_ticks!r}")
    r = np.asarray(r, dtype=float)
    with np.errstate(invalid="ignore"):
        want_contact = r <= contact_distance
        want_free = r > contact_distance
    mode = np.zeros(r.shape[:-1], dtype=bool)
    held = np.full(r.shape[:-1], m)
    out = np.empty(r.shape, dtype=np.int8)
    for k in range(r.shape[-1]):
        held = np.minimum(held + 1, m)
        switch = (held >= m) & np.where(mode, want_free[..., k], want_contact[..., k])
        mode = mode ^ switch
        held = np.where(switch, 0, held)
        out[..., k] = mode
    return out


def cusum_modes(r, contact_distance: float, drift: float, threshold: float):
    """Page's CUSUM on r, one statistic per mode.

    In free mode g <- max(0, g + (delta - r) - drift) accumulates evidence that r sits below
    delta; when g > threshold (h) the mode turns to contact and g restarts at 0.  In contact
    mode g <- max(0, g + (r - delta) - drift) and g > h breaks contact.  A missing sample leaves
    g unchanged.  ``drift`` (nu >= 0) and ``threshold`` (h > 0) are in metres; the selectors'
    defaults are nu = 0.5 sigma and h = 5 sigma (see :class:`~handover_drake.criterion.
    cusum_selector.CusumSelector`).
    """
    if not drift >= 0:
        raise ValueError(f"drift must be >= 0, got {drift!r}")
    if not threshold > 0:
        raise ValueError(f"threshold (h) must be > 0, got {threshold!r}")
    r = np.asarray(r, dtype=float)
    valid = ~np.isnan(r)
    step_in = np.where(valid, contact_distance - r - drift, 0.0)  # free-mode increment
    step_out = np.where(valid, r - contact_distance - drift, 0.0)  # contact-mode increment
    mode = np.zeros(r.shape[:-1], dtype=bool)
    g = np.zeros(r.shape[:-1])
    out = np.empty(r.shape, dtype=np.int8)
    for k in range(r.shape[-1]):
        g_new = np.maximum(0.0, g + np.where(mode, step_out[..., k], step_in[..., k]))
        g = np.where(valid[..., k], g_new, g)
        alarm = g > threshold
        mode = mode ^ alarm
        g = np.where(alarm, 0.0, g)
        out[..., k] = mode
    return out


def confidence_modes_from_probabilities(
    contact, separation, confidence: float, release: bool = False, release_confidence: float | None = None
):
    """Paper eq. (9) with its intended sign: make when P(D <= delta) > delta_p; latched, or with
    ``release`` break when P(D > delta) > release_confidence (default: ``confidence``)."""
    stats.check_confidence(confidence)
    contact = np.asarray(contact, dtype=float)
    make = contact > confidence
    if not release:
        return latch(make, np.zeros_like(make))
    rc = stats.check_confidence(confidence if release_confidence is None else release_confidence, "release_confidence")
    return latch(make, np.asarray(separation, dtype=float) > rc)


def confidence_modes(
    r, parameters: stats.CriterionParameters, confidence: float, release: bool = False, release_confidence=None
):
    """The estimator (modes normal/chi/exact) and the confidence rule on a distance series.

    P at tick k is the window ending at sample k (:func:`handover_drake.criterion.stats.contact_probability_batch`),
    so entry k is the selector's decision on the estimator's tick-k output.
    """
    contact, separation = stats.contact_probability_batch(r, parameters)
    return confidence_modes_from_probabilities(contact, separation, confidence, release, release_confidence)


# --------------------------------------------------------------------------------------------
# A criterion as a value: name + parameters, evaluated on series


@dataclasses.dataclass(frozen=True)
class Criterion:
    """One configured criterion.

    ``kind`` is one of :data:`KINDS`; ``params`` holds its parameters (metres, seconds):

    - threshold: contact_distance
    - hysteresis: enter_distance, exit_distance
    - debounce: contact_distance, samples
    - dwell: contact_distance, min_dwell, period
    - cusum: contact_distance, drift, threshold
    - confidence: contact_distance, noise_std, dimension, window_size, mode, spread, confidence,
      release, release_confidence (None: = confidence), min_valid
    """

    kind: str
    params: dict
    label: str = ""

    def modes(self, r):
        """Mode array (same shape as ``r``) of this criterion on distance series ``r``."""
        p = self.params
        if self.kind == "threshold":
            return threshold_modes(r, p["contact_distance"])
        if self.kind == "hysteresis":
            return hysteresis_modes(r, p["enter_distance"], p["exit_distance"])
        if self.kind == "debounce":
            return debounce_modes(r, p["contact_distance"], p["samples"])
        if self.kind == "dwell":
            return dwell_modes(r, p["contact_distance"], dwell_ticks(p["min_dwell"], p["period"]))
        if self.kind == "cusum":
            return cusum_modes(r, p["contact_distance"], p["drift"], p["threshold"])
        if self.kind == "confidence":
            return confidence_modes(
                r, self.criterion_parameters(), p["confidence"], p.get("release", False), p.get("release_confidence")
            )
        raise ValueError(f"unknown criterion kind {self.kind!r}; valid: {KINDS}")

    def criterion_parameters(self) -> stats.CriterionParameters:
        """The estimator's parameters (confidence criteria only)."""
        p = self.params
        return stats.CriterionParameters(
            dimension=int(p["dimension"]),
            window_size=int(p["window_size"]),
            contact_distance=float(p["contact_distance"]),
            noise_std=float(p["noise_std"]),
            mode=p.get("mode", "normal"),
            spread=p.get("spread", "standard_error"),
            min_valid=int(p.get("min_valid", 2)),
        )

    @property
    def name(self) -> str:
        """The label, or the kind (plus the estimator mode for a confidence criterion)."""
        if self.label:
            return self.label
        if self.kind == "confidence":
            return f"confidence-{self.params.get('mode', 'normal')}"
        return self.kind


KINDS = ("threshold", "hysteresis", "debounce", "dwell", "cusum", "confidence")

DEFAULT_DEBOUNCE_SAMPLES = 5
"""Debounce default k: 5 consecutive samples (about 20 ms at 240 Hz, 40 ms at 120 Hz)."""
DEFAULT_MIN_DWELL = 0.05
"""Dwell default: a mode is held at least 50 ms."""
DEFAULT_CUSUM_DRIFT_SIGMAS = 0.5
"""CUSUM default drift nu = 0.5 sigma: the classic half of a one-sigma shift to detect."""
DEFAULT_CUSUM_THRESHOLD_SIGMAS = 5.0
"""CUSUM default alarm h = 5 sigma: an in-control average run length of several hundred samples."""


def default_criteria(
    contact_distance: float,
    noise_std: float,
    period: float,
    dimension: int,
    window_size: int = 15,
    confidence: float = 0.99,
    release: bool = False,
    modes=stats.MODES,
) -> list[Criterion]:
    """One criterion of each kind with the toolbox defaults (the confidence one per ``modes``).

    Hysteresis uses a band of +-2 sigma around delta (enter delta - 2 sigma, exit
    delta + 2 sigma): noise rarely spans it, and it keeps the band centred on the true boundary.
    """
    delta, sigma = float(contact_distance), float(noise_std)
    out = [
        Criterion("threshold", dict(contact_distance=delta)),
        Criterion("hysteresis", dict(enter_distance=delta - 2 * sigma, exit_distance=delta + 2 * sigma)),
        Criterion("debounce", dict(contact_distance=delta, samples=DEFAULT_DEBOUNCE_SAMPLES)),
        Criterion("dwell", dict(contact_distance=delta, min_dwell=DEFAULT_MIN_DWELL, period=period)),
        Criterion(
            "cusum",
            dict(
                contact_distance=delta,
                drift=DEFAULT_CUSUM_DRIFT_SIGMAS * sigma,
                threshold=DEFAULT_CUSUM_THRESHOLD_SIGMAS * sigma,
            ),
        ),
    ]
    for mode in modes:
        out.append(
            Criterion(
                "confidence",
                dict(
                    contact_distance=delta,
                    noise_std=sigma,
                    dimension=dimension,
                    window_size=window_size,
                    mode=mode,
                    confidence=confidence,
                    release=release,
                ),
            )
        )
    return out


# --------------------------------------------------------------------------------------------
# Per-sample reference loop (the speed baseline: what a naive offline evaluation would do)


def modes_loop(r_row, criterion: Criterion):
    """Mode series of one 1-D distance series by a plain per-sample Python loop.

    Same semantics as :meth:`Criterion.modes`; used to measure the batch path's speed-up and
    as a third independent implementation in the tests.
    """
    p = criterion.params
    kind = criterion.kind
    out = np.empty(len(r_row), dtype=np.int8)
    mode = FREE
    if kind == "confidence":
        cp = criterion.criterion_parameters()
        window = stats.RunningWindow(cp.window_size)
        rc = p.get("release_confidence") or p["confidence"]
    elif kind == "dwell":
        m = dwell_ticks(p["min_dwell"], p["period"])
        held = m
    n_in = n_out = 0
    g = 0.0
    for k, r in enumerate(r_row):
        r = float(r)
        missing = r != r
        if kind == "threshold":
            if not missing:
                mode = CONTACT if r <= p["contact_distance"] else FREE
        elif kind == "hysteresis":
            if not missing:
                if mode == FREE and r <= p["enter_distance"]:
                    mode = CONTACT
                elif mode == CONTACT and r > p["exit_distance"]:
                    mode = FREE
        elif kind == "debounce":
            if not missing:
                if r <= p["contact_distance"]:
                    n_in, n_out = n_in + 1, 0
                else:
                    n_in, n_out = 0, n_out + 1
            if mode == FREE and n_in >= p["samples"]:
                mode = CONTACT
            elif mode == CONTACT and n_out >= p["samples"]:
                mode = FREE
        elif kind == "dwell":
            held = min(held + 1, m)
            if not missing and held >= m:
                want = CONTACT if r <= p["contact_distance"] else FREE
                if want != mode:
                    mode, held = want, 0
        elif kind == "cusum":
            if not missing:
                step = (p["contact_distance"] - r) if mode == FREE else (r - p["contact_distance"])
                g = max(0.0, g + step - p["drift"])
                if g > p["threshold"]:
                    mode, g = 1 - mode, 0.0
        elif kind == "confidence":
            window.push(r)
            contact, separation = stats.probabilities(*window.stats(), cp)
            if mode == FREE:
                if contact > p["confidence"]:
                    mode = CONTACT
            elif p.get("release", False) and separation > rc:
                mode = FREE
        else:
            raise ValueError(f"unknown criterion kind {kind!r}")
        out[k] = mode
    return out


# --------------------------------------------------------------------------------------------
# Events and intervals of a mode series


def switch_count(modes):
    """Number of mode changes along the last axis (the initial free mode counts as the start)."""
    m = np.asarray(modes).astype(np.int8)
    first = m[..., :1] != FREE
    return np.count_nonzero(np.diff(m, axis=-1), axis=-1) + first[..., 0]


def intervals(mask, t):
    """Contact intervals [(start, end), ...] of one boolean series sampled at times ``t``.

    ``start`` is the time of the first tick in contact, ``end`` the time of the first tick out
    of it again (None when the series ends in contact).
    """
    mask = np.asarray(mask, dtype=bool)
    t = np.asarray(t, dtype=float)
    edges = np.diff(np.concatenate([[False], mask, [False]]).astype(np.int8))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return [(float(t[s]), float(t[e]) if e < len(t) else None) for s, e in zip(starts, ends)]


def _nan_stat(fn, values):
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(fn(values)) if values.size else math.nan
