"""The criteria on recorded motion capture, against grip-force ground truth.

The readers are in :mod:`handover_drake.sensing.recording`; here are an honest noise estimate, grip-force ground truth and the evaluation
that :mod:`handover_drake.cli.evaluate_recording` prints.  Everything here is numpy only,
except :func:`simulate_recording_modes` and :func:`selector_from_criterion` which import Drake
when called (the same criteria as ``LeafSystem`` s replaying the files through
:class:`~handover_drake.sensing.recording_source.RecordingSource`).

Choices (defaults of the command line, see :func:`evaluate_recording`):

- delta = offset + tolerance.  The KTH sample's hand frame is a skeleton segment that never
  reaches the baton's centre: holding, the distance is 0.20-0.22 m.  The default offset 0.20 m
  is the lower end of that (where the hand frame sits when wrapped round the baton) and the
  tolerance 0.02 m the slack of a grip, so delta = 0.22 m.  The distance is between two 3-D
  points, so d = 3.
- sigma~ is *estimated*, not tuned: the standard deviation of the second difference of r over
  a still segment (default the first second, before anyone moves), divided by sqrt(6) (for
  white noise e, Var(e[k+1] - 2 e[k] + e[k-1]) = 6 Var(e)).  Far from the object the noise of r
  is the per-axis noise along the line of sight, so this estimates sigma~ directly.  The plain
  standard deviation is used, not a robust one, because the residual has heavy tails and those
  are exactly the samples that fool a threshold (the MAD would say about half as much).
- Ground truth: in contact while the grip force -Fz exceeds 2 N; intervals separated by less
  than 0.05 s are merged (the force flickers around the threshold for a few samples at onset
  and release).
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.criterion import batch as cr
from handover_drake.sensing.recording import DEFAULT_RATE, PoseRecording, WrenchRecording, hand_object_distance

DEFAULT_OFFSET = 0.20
DEFAULT_TOLERANCE = 0.02
DEFAULT_FORCE_THRESHOLD = 2.0
DEFAULT_MERGE_GAP = 0.05
DEFAULT_STILL = (0.0, 1.0)
DEFAULT_WINDOW = 15
"""T_k = 15 as in the paper (at 120 Hz a window of 125 ms)."""
DEFAULT_MODE = "chi"
"""d * T_k = 45 < 50, the paper's small-sample case, hence the chi law."""
DEFAULT_CONFIDENCE = 0.99


def estimate_noise_std(r, rate: float, still=DEFAULT_STILL) -> float:
    """sigma~ from the second difference of r over the still segment [still[0], still[1]) s.

    See the module docstring for why.  Missing samples are dropped before differencing only
    within runs (a difference across a gap is not used).
    """
    r = np.asarray(r, dtype=float)
    t = np.arange(r.size) / rate
    seg = r[(t >= still[0]) & (t < still[1])]
    d2 = seg[2:] - 2 * seg[1:-1] + seg[:-2]
    d2 = d2[~np.isnan(d2)]
    if d2.size < 10:
        raise ValueError(f"still segment {still} s holds too few valid samples to estimate the noise")
    return float(np.std(d2) / math.sqrt(6.0))


def ground_truth_mask(force, threshold: float = DEFAULT_FORCE_THRESHOLD, rate: float = DEFAULT_RATE,
                      merge_gap: float = DEFAULT_MERGE_GAP) -> np.ndarray:
    """In contact while force > threshold, with gaps shorter than ``merge_gap`` s filled."""
    mask = np.asarray(force, dtype=float) > threshold
    gap = int(round(merge_gap * rate))
    if gap > 0 and mask.any():
        idx = np.flatnonzero(mask)
        for a, b in zip(idx[:-1], idx[1:]):
            if 1 < b - a <= gap + 1:
                mask[a:b] = True
    return mask


def events(interval_list):
    """(make times, break times) of an interval list from :func:`handover_drake.criterion.batch.intervals`."""
    makes = [a for a, _ in interval_list]
    breaks = [b for _, b in interval_list if b is not None]
    return makes, breaks


def _timing(detected, truth):
    """Each detected event paired with the nearest ground-truth event of its kind."""
    out = []
    for time in detected:
        if truth:
            nearest = min(truth, key=lambda g: abs(g - time))
            out.append({"time": time, "truth": nearest, "error": time - nearest})
        else:
            out.append({"time": time, "truth": None, "error": None})
    return out


def criteria_by_name(names, *, contact_distance, noise_std, rate, window_size=DEFAULT_WINDOW,
                     mode=DEFAULT_MODE, confidence=DEFAULT_CONFIDENCE, release=False) -> list[cr.Criterion]:
    """The toolbox's criteria (:func:`handover_drake.criterion.batch.default_criteria`, d = 3) by name.

    Names: threshold, hysteresis, debounce, dwell, cusum, confidence-normal, confidence-chi,
    confidence-exact, and ``confidence`` for the confidence criterion in ``mode``.  None or an
    empty list: all of them.
    """
    everything = cr.default_criteria(contact_distance, noise_std, 1.0 / rate, 3, window_size, confidence, release)
    by_name = {c.name: c for c in everything}
    by_name["confidence"] = by_name[f"confidence-{mode}"]
    if not names:
        return everything
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"unknown criterion {unknown}; valid: {', '.join(by_name)}")
    return [by_name[n] for n in names]


def evaluate_recording(
    obj: PoseRecording,
    hands: list[PoseRecording],
    wrench: WrenchRecording | None = None,
    *,
    criteria: list[str] | None = None,
    offset: float = DEFAULT_OFFSET,
    tolerance: float = DEFAULT_TOLERANCE,
    noise_std: float | None = None,
    still=DEFAULT_STILL,
    window_size: int = DEFAULT_WINDOW,
    mode: str = DEFAULT_MODE,
    confidence: float = DEFAULT_CONFIDENCE,
    release: bool = False,
    force_threshold: float = DEFAULT_FORCE_THRESHOLD,
    merge_gap: float = DEFAULT_MERGE_GAP,
) -> dict:
    """Run the criteria on each hand-object distance and compare with the grip force.

    Returns a JSON-ready dict: the settings (delta, sigma~ and how it was obtained), the ground
    truth intervals (if ``wrench``), and per hand, per criterion: the contact intervals, the
    number of switches, and every make/break event with its signed timing error against the
    nearest ground-truth event of the same kind (detected - truth, seconds).  The ground truth
    applies to every hand given (the KTH wrench belongs to one hand; a hand that never touches
    simply has no events to time).
    """
    rate = obj.rate
    delta = offset + tolerance
    report = {
        "rate": rate,
        "contact_distance": delta,
        "offset": offset,
        "tolerance": tolerance,
        "window_size": window_size,
        "mode": mode,
        "confidence": confidence,
        "release": release,
        "hands": [],
    }
    truth_intervals = None
    if wrench is not None:
        mask = ground_truth_mask(wrench.grip_force, force_threshold, wrench.rate, merge_gap)
        truth_intervals = cr.intervals(mask, wrench.t)
        report["ground_truth"] = {
            "force_threshold": force_threshold,
            "merge_gap": merge_gap,
            "intervals": truth_intervals,
        }
    truth_makes, truth_breaks = events(truth_intervals or [])
    for hand in hands:
        r = hand_object_distance(hand, obj)
        t = np.arange(r.size) / rate
        if noise_std is None:
            sigma = estimate_noise_std(r, rate, still)
            how = f"estimated: std of the second difference of r over t in [{still[0]}, {still[1]}) s, / sqrt(6)"
        else:
            sigma, how = float(noise_std), "given"
        entry = {"hand": hand.path, "noise_std": sigma, "noise_std_source": how, "criteria": {}}
        for crit in criteria_by_name(criteria, contact_distance=delta, noise_std=sigma, rate=rate,
                                     window_size=window_size, mode=mode, confidence=confidence, release=release):
            modes = crit.modes(r)
            found = cr.intervals(modes == cr.CONTACT, t)
            makes, breaks = events(found)
            result = {"intervals": found, "switches": int(cr.switch_count(modes)), "params": crit.params}
            if truth_intervals is not None:
                result["make_events"] = _timing(makes, truth_makes)
                result["break_events"] = _timing(breaks, truth_breaks)
            entry["criteria"][crit.name] = result
        report["hands"].append(entry)
    return report


# --------------------------------------------------------------------------------------------
# The same criteria as Drake systems (imports Drake when called)


def selector_from_criterion(criterion: cr.Criterion, period: float):
    """The ``LeafSystem`` selector of a batch :class:`~handover_drake.criterion.batch.Criterion`."""
    p = criterion.params
    kind = criterion.kind
    if kind == "threshold":
        from handover_drake.criterion.threshold_selector import ThresholdSelector

        return ThresholdSelector(p["contact_distance"], period)
    if kind == "hysteresis":
        from handover_drake.criterion.hysteresis_selector import HysteresisSelector

        return HysteresisSelector(p["enter_distance"], p["exit_distance"], period)
    if kind == "debounce":
        from handover_drake.criterion.debounce_selector import DebounceSelector

        return DebounceSelector(p["contact_distance"], period, p["samples"])
    if kind == "dwell":
        from handover_drake.criterion.dwell_selector import DwellSelector

        if abs(p["period"] - period) > 1e-12 * period:
            raise ValueError(f"dwell criterion period {p['period']} differs from the diagram's {period}")
        return DwellSelector(p["contact_distance"], period, p["min_dwell"])
    if kind == "cusum":
        from handover_drake.criterion.cusum_selector import CusumSelector

        return CusumSelector(p["contact_distance"], period, p["drift"], p["threshold"])
    if kind == "confidence":
        from handover_drake.criterion.confidence_selector import ConfidenceSelector

        return ConfidenceSelector(p["confidence"], period, release=p.get("release", False),
                                  release_confidence=p.get("release_confidence"))
    raise ValueError(f"unknown criterion kind {kind!r}")


LATENCY_TICKS = 2
"""Ticks between sample k leaving a RecordingSource and the logged mode showing the decision on
it: the estimator's state output (+1), and a logger publishing at t_k sees the state before
that tick's discrete update (+1)."""


def simulate_recording_modes(object_poses, hand_poses, rate: float, criterion: cr.Criterion,
                             noise_std: float | None = None, dimension: int = 3) -> np.ndarray:
    """Mode series of ``criterion`` as a Drake diagram replaying the two pose series.

    RecordingSource (hand) and RecordingSource (object) -> ContactProbabilityEstimator (d = 3) ->
    selector; the mode is logged every tick and shifted by :data:`LATENCY_TICKS`, so entry k is
    the selector's decision on sample k, comparable with :meth:`Criterion.modes`.  For
    non-confidence criteria the estimator only provides ``distance_measured`` (its criterion
    parameters then come from ``noise_std``, default 1e-3, and are unused by the selector).
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    from handover_drake.criterion import stats
    from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
    from handover_drake.sensing.recording_source import RecordingSource

    period = 1.0 / rate
    if criterion.kind == "confidence":
        params = criterion.criterion_parameters()
    else:
        params = stats.CriterionParameters(dimension, 2, 1.0, 1e-3 if noise_std is None else noise_std)
    n = min(len(object_poses), len(hand_poses))
    builder = DiagramBuilder()
    hand = builder.AddNamedSystem("hand", RecordingSource(np.asarray(hand_poses)[:n], rate))
    obj = builder.AddNamedSystem("object", RecordingSource(np.asarray(object_poses)[:n], rate))
    estimator = builder.AddNamedSystem("estimator", ContactProbabilityEstimator(params, period))
    selector = builder.AddNamedSystem("selector", selector_from_criterion(criterion, period))
    builder.Connect(hand.GetOutputPort("position"), estimator.GetInputPort("system_position"))
    builder.Connect(obj.GetOutputPort("position"), estimator.GetInputPort("agent_position"))
    for i in range(selector.num_input_ports()):
        port = selector.get_input_port(i)
        builder.Connect(estimator.GetOutputPort(port.get_name()), port)
    log = LogVectorOutput(selector.GetOutputPort("mode"), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo((n - 1 + LATENCY_TICKS) * period)
    data = log.FindLog(simulator.get_context()).data()[0]
    return data[LATENCY_TICKS:LATENCY_TICKS + n].astype(np.int8)
