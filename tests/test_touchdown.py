"""The hand-over's touchdown detected (``touchdown.detect``): LOWER ends when the criterion says
the box's bottom is on the table, judged against Drake's contact results; the timed version
beside it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from handover_drake.handover.builder import build_handover
from handover_drake.handover.handover_supervisor import Phase
from handover_drake.handover.metrics import _bottom_gap
from handover_drake.handover.scenario import load_handover
from handover_drake.sensing.body_points import BodyPoints


@pytest.fixture(scope="module")
def runs():
    """Seeds 0-2 of the default scenario, detected (the default) and timed, on two diagrams."""
    scenario = load_handover()
    assert scenario.touchdown.detect
    timed = dataclasses.replace(scenario, touchdown=dataclasses.replace(scenario.touchdown, detect=False))
    detected_diagram, timed_diagram = build_handover(scenario), build_handover(timed)
    return {seed: (detected_diagram.run(seed), timed_diagram.run(seed)) for seed in range(3)}


def test_lower_ends_at_the_detected_touchdown_not_by_the_clock(runs):
    """Detected: LOWER ends within a motion-capture sample or two before and 40 ms after the box
    first touches the table (a bottom within delta = 2 mm is down), with the box on it; the
    timed LOWER runs its 1.5 s and ends about 0.25 s after the touch."""
    for seed, (detected, timed) in runs.items():
        d, t = detected.metrics, timed.metrics
        for m in (d, t):
            assert m["handed_over"] and not m["dropped"] and m["placed_error_m"] < 0.005, seed
        assert d["touchdown_detected"] and not t["touchdown_detected"]
        assert -2.5 / 240 <= d["touchdown_delay_s"] <= 0.040, (seed, d["touchdown_delay_s"])
        assert d["touchdown_gap_m"] <= detected.scenario.touchdown.contact_distance
        assert t["touchdown_delay_s"] > 0.15
        # Placing takes less time: the release is commanded earlier.
        assert _first(detected, Phase.RELEASE) < _first(timed, Phase.RELEASE) - 0.1


def test_the_detection_switches_only_near_the_table(runs):
    """The touchdown criterion's mode rises only with the box's true bottom within delta of the
    table: at the start (the box on the table), and at the touchdown; never while carried."""
    detected, _ = runs[0]
    logs, scenario = detected.logs, detected.scenario
    assert "touchdown_mode" in logs
    mode = logs["touchdown_mode"][0] >= 0.5
    gaps = np.array([_bottom_gap(logs["box_state"][:7, k], scenario) for k in np.flatnonzero(mode)])
    assert gaps.max() <= scenario.touchdown.contact_distance + 1e-9
    phase = logs["phase"][0]
    carried = (phase == Phase.CARRY) | (phase == Phase.HOLD)
    assert not np.any(mode & carried)


def test_peak_table_force_is_no_higher_than_timed(runs):
    """The table's largest normal force on the box, from LOWER to RETREAT: at most the timed
    version's in each seed but for a few per cent (the same descent, shorter), and well below
    its worst (the timed LOWER presses on through bounces)."""
    for seed, (detected, timed) in runs.items():
        assert detected.metrics["peak_table_force_n"] <= 1.1 * timed.metrics["peak_table_force_n"], seed
    assert max(d.metrics["peak_table_force_n"] for d, _ in runs.values()) <= max(
        t.metrics["peak_table_force_n"] for _, t in runs.values())


def test_body_points_follow_the_pose():
    pose = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.5, -0.1, 0.3])
    q = pose.rotation().ToQuaternion()
    vector = np.array([2 * q.w(), 2 * q.x(), 2 * q.y(), 2 * q.z(), *pose.translation()])  # off unit length
    points_B = [[0.0, 0.0, -0.125], [0.1, 0.2, 0.0]]
    system = BodyPoints(points_B)
    np.testing.assert_allclose(system.points(vector), np.concatenate([pose.multiply(p) for p in points_B]),
                               atol=1e-14)
    assert np.isnan(system.points(np.full(7, math.nan))).all()
    with pytest.raises(ValueError, match="points_in_body must be k x 3"):
        BodyPoints([[0.0, 0.0]])


def test_bad_touchdown_settings_name_their_field(tmp_path):
    from handover_drake.errors import InputError

    path = tmp_path / "bad.yaml"
    path.write_text("touchdown: {mode: chi}\n")
    with pytest.raises(InputError, match=r"touchdown.mode must be one of"):
        load_handover(path).validate()


def _first(result, phase) -> float:
    return float(result.t[np.flatnonzero(result.logs["phase"][0] == phase)[0]])
