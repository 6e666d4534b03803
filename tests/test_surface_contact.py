"""Contact with a surface (paper Fig. 1, ``diagrams/surface_contact.yaml``): the paddle comes down
onto the table, the criterion on its signed distance switches to the force controller, which
presses and wipes, lifts off, and the criterion confirms the break; all judged against Drake's
contact results."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from handover_drake import cli
from handover_drake.errors import InputError
from handover_drake.surface.builder import build_surface_contact
from handover_drake.surface.config import load_surface
from handover_drake.surface.surface_task_planner import SurfacePhase


@pytest.fixture(scope="module")
def built():
    return build_surface_contact(load_surface())


@pytest.fixture(scope="module")
def seed0(built):
    return built.run(0)


def test_the_pad_comes_down_presses_wipes_and_lifts_off(seed0):
    """One switch each way; the make within 40 ms after the touch (or before it, with the pad
    within delta: the force controller then lands it); the landing's peak force at most 1.5 x
    the 15 N commanded (approach 5 cm/s); the wipe's 20 cm pressed at the commanded force
    (RMS error under 2 N, no plant step without contact); the break confirmed within 70 ms of
    the pad leaving; never in contact mode with the pad farther than delta."""
    m = seed0.metrics
    assert m["success"] and m["switches"] == 2 and m["false_contact_s"] == 0.0
    assert m["make_delay_s"] <= 0.040
    assert m["impact_ratio"] <= 1.5
    assert abs(m["wipe_force_mean_n"] - 15.0) < 1.0 and m["wipe_force_rms_error_n"] < 2.0
    phase, touching = seed0.logs["phase"][0], seed0.logs["contact"][0] > 0.5
    assert touching[phase == SurfacePhase.WIPE].all()
    assert m["wipe_length_m"] >= 0.18
    assert 0.0 < m["break_delay_s"] <= 0.070
    assert m["lifted"] and seed0.logs["pad_position"][2, -1] > 0.07


def test_the_phases_follow_the_criterion_not_the_clock(seed0):
    """The force controller takes over at the selector's switch and gives back at its switch
    back: PRESS starts in the tick after contact mode first appears, LIFT after it ends."""
    t, logs = seed0.t, seed0.logs
    mode, phase = logs["mode"][0] >= 0.5, logs["phase"][0]
    first_contact = t[np.flatnonzero(mode)[0]]
    press = t[np.flatnonzero(phase == SurfacePhase.PRESS)[0]]
    assert 0.0 <= press - first_contact <= 0.0021
    back_to_free = t[np.flatnonzero(mode)[-1] + 1]
    lift = t[np.flatnonzero(phase == SurfacePhase.LIFT)[0]]
    assert 0.0 <= lift - back_to_free <= 0.0021


def test_one_diagram_reruns_seeds_bit_for_bit(built, seed0):
    """Another seed differs (its noise), and running seed 0 again on the same diagram gives the
    same logs to the bit."""
    other = built.run(1)
    assert not np.array_equal(other.logs["distance_measured"], seed0.logs["distance_measured"], equal_nan=True)
    again = built.run(0)
    for name, values in seed0.logs.items():
        np.testing.assert_array_equal(again.logs[name], values, err_msg=name)


def test_a_measured_table_and_a_believed_offset():
    """The table's pose measured by motion capture (its own noise per sample): as known.  Known
    but believed 2 mm low (inside delta = 3 mm): still a success.  Believed 5 mm low: the pad on
    the table reads 5 mm > delta, so the criterion never claims contact (no switch, no false
    contact): a belief off by more than delta is a missed make, not a false one."""
    scenario = load_surface()

    def run(**mocap):
        changed = dataclasses.replace(scenario, mocap=dataclasses.replace(scenario.mocap, **mocap))
        return build_surface_contact(changed).run(0).metrics

    m = run(surface_pose="measured")
    assert m["success"] and m["false_contact_s"] == 0.0 and m["make_delay_s"] <= 0.040
    m = run(surface_error=-0.002)
    assert m["success"] and m["false_contact_s"] == 0.0
    m = run(surface_error=-0.005)
    assert m["switches"] == 0 and m["false_contact_s"] == 0.0 and not m["success"]


def test_run_prints_the_surface_metrics(capsys, tmp_path):
    from handover_drake.paths import DIAGRAMS_DIR

    plot = tmp_path / "surface.png"
    assert cli.main(["run", str(DIAGRAMS_DIR / "surface_contact.yaml"), "--json", "--quiet", "--plot", str(plot),
                     "--duration", "4.5"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert {"make_delay_s", "break_delay_s", "peak_impact_force_n", "false_contact_s"} <= set(metrics)
    assert metrics["make_delay_s"] is not None and plot.stat().st_size > 10_000


@pytest.mark.parametrize("text, expected", [
    ("surface: true\ntask: {contact_point: [1.5, 0.35]}\n", "task.contact_point: the working arm cannot reach"),
    ("surface: true\ntask: {wipe_direction: [0, 0, 1]}\n", "task.wipe_direction must not be vertical or zero"),
    ("surface: true\nestimator: {measurement: !PointToGeometryDistance {}}\n",
     "estimator.measurement must be !PointToPlaneDistance here"),
    ("surface: true\nmocap: {surface_pose: guessed}\n", "mocap.surface_pose must be one of"),
])
def test_bad_surface_scenarios_are_one_line_errors(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        build_surface_contact(load_surface(path))
    assert expected in str(error.value)


def test_the_surface_matrix_runs_through_robustness(capsys, tmp_path):
    """``handover-drake robustness diagrams/surface_robustness.yaml --json``: a surface matrix's
    summary has its own columns; the threshold rule (eq. 2) beside the criterion switches on
    the noise and falsely, the criterion once each way."""
    from handover_drake.paths import DIAGRAMS_DIR

    assert cli.main(["robustness", str(DIAGRAMS_DIR / "surface_robustness.yaml"), "--seeds", "1", "--workers", "1",
                     "--condition", "nominal", "--condition", "threshold_rule", "--out", str(tmp_path), "--json",
                     "--quiet"]) == 0
    conditions = {c["name"]: c for c in json.loads(capsys.readouterr().out)["conditions"]}
    nominal, threshold = conditions["nominal"], conditions["threshold_rule"]
    assert set(nominal) == {"name", "runs", "success_rate", "make_delay_p50_s", "make_delay_p95_s",
                            "break_delay_p95_s", "peak_impact_force_n", "impact_ratio_max", "false_contact_runs"}
    assert nominal["success_rate"] == 1.0 and nominal["false_contact_runs"] == 0
    assert threshold["success_rate"] == 0.0 and threshold["false_contact_runs"] == 1
    assert (tmp_path / "robustness.png").stat().st_size > 10_000
