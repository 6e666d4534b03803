"""The robustness matrix (issue 11 item 4), the burst dropouts of the motion capture, the peak
free-space force metric, and Dask runs equal to serial ones (issue 12 item 5)."""

import dataclasses
import hashlib
import json
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from handover_drake.cli.main import main
from handover_drake.evaluation import robustness as rb
from handover_drake.handover.handover_supervisor import Phase
from handover_drake.handover.metrics import handover_metrics
from handover_drake.handover.scenario import DEFAULT_SCENARIO, HandoverScenario, load_handover
from handover_drake.scenario_file import load_scenario
from handover_drake.sensing.config import MocapConfig
from handover_drake.sensing.mocap_sensor import MocapSensor

from conftest import mocap_without_dropouts

MARKERS = [[0.0, 0.0125, 0.0], [0.0, -0.0125, 0.0]]
GRASPS = [[0.0, 0.1825, 0.0], [0.0, -0.1825, 0.0]]
BOX_STATE = np.array([1.0, 0, 0, 0, 0.5, 0.1, 0.4] + [0.0] * 6)
FAR = [0.5, 0.9, 0.4, 0.5, -0.7, 0.4]
HALF_OCCLUDED = [0.5, 0.1 + 0.1825 + 0.05, 0.4, 0.5, 0.1 - 0.1825 - 0.05, 0.4]


def _run_mocap(paddles, duration, seed=0, **kwargs):
    """The sensor alone on a still box; returns (valid flags, markers) per 240 Hz sample."""
    builder = DiagramBuilder()
    mocap = builder.AddSystem(MocapSensor(mocap_without_dropouts(**kwargs), MARKERS, GRASPS, seed=seed))
    box = builder.AddSystem(ConstantVectorSource(BOX_STATE))
    paddle_source = builder.AddSystem(ConstantVectorSource(np.asarray(paddles, dtype=float)))
    builder.Connect(box.get_output_port(), mocap.GetInputPort("box_state"))
    builder.Connect(paddle_source.get_output_port(), mocap.GetInputPort("paddle_positions"))
    valid = LogVectorOutput(mocap.GetOutputPort("valid"), builder, 1 / 240)
    markers = LogVectorOutput(mocap.GetOutputPort("marker_positions_measured"), builder, 1 / 240)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return mocap, valid.FindLog(context).data()[0], markers.FindLog(context).data()


def _runs(flags):
    """(start, length) of every run of True."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return starts, ends - starts


# --------------------------------------------------------------------------------------------
# Burst dropouts


def test_mocap_without_bursts_is_unchanged_bit_for_bit():
    """The burst model is off by default and draws nothing then: the lost samples and the
    measured markers of a seeded run with every other imperfection on are those recorded before
    the model existed."""
    _, valid, markers = _run_mocap(HALF_OCCLUDED, 3.0, seed=5, dropout_probability=0.02,
                                   occluded_dropout_probability=0.3, outlier_probability=0.02)
    lost = np.flatnonzero(valid == 0).tolist()
    assert len(lost) == 121
    assert hashlib.sha256(str(lost).encode()).hexdigest()[:16] == "78ce87773f5ea1e9"
    assert float(np.nansum(markers)) == pytest.approx(1200.2519297431322, rel=1e-13)
    np.testing.assert_allclose(markers[:, 100], [0.5007762016167305, 0.11369887321484771, 0.40278367449286834,
                                                 0.5007125342457979, 0.08858182480070091, 0.4031932511685483],
                               rtol=1e-13)


def test_burst_dropouts_follow_the_two_state_model():
    """Over 200 s (48 000 samples): the fraction lost is the configured one, every burst lasts
    5-24 samples (20-100 ms at 240 Hz) with the uniform law's mean, and the seen runs between
    bursts are geometric with the model's p (mean 1/p, P(run = 1) = p)."""
    fraction = 0.3
    mocap, valid, markers = _run_mocap(FAR, 200.0, seed=1, burst_dropout_fraction=fraction,
                                       burst_duration=[0.02, 0.1])
    assert mocap.burst_samples == (5, 24)
    p = mocap.burst_start_probability()
    flags = valid[1:] == 0  # the first log entry precedes the first sample
    # Standard errors of an alternating renewal process with these laws: ~0.007 on the fraction.
    assert np.mean(flags) == pytest.approx(fraction, abs=0.03)
    starts, lengths = _runs(flags)
    assert len(lengths) > 800
    assert lengths.min() == 5 and lengths.max() == 24
    assert lengths.mean() == pytest.approx(14.5, abs=0.6)
    seen_starts, seen = _runs(~flags)
    seen = seen[(seen_starts > 0) & (seen_starts + seen < flags.size)]  # whole runs between bursts
    assert seen.min() >= 1  # a burst is always followed by a seen sample: bursts never merge
    assert seen.mean() == pytest.approx(1 / p, rel=0.12)
    assert np.mean(seen == 1) == pytest.approx(p, abs=0.015)
    assert np.all(np.isnan(markers[:, 1:][:, flags]))


def test_burst_dropouts_are_seeded_and_reach_the_sensor_from_the_scenario():
    a = _run_mocap(FAR, 20.0, seed=3, burst_dropout_fraction=0.05)[1]
    b = _run_mocap(FAR, 20.0, seed=3, burst_dropout_fraction=0.05)[1]
    c = _run_mocap(FAR, 20.0, seed=4, burst_dropout_fraction=0.05)[1]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    from handover_drake.handover.builder import build_handover

    scenario = load_handover()
    scenario.mocap.burst_dropout_fraction = 0.01
    sensor = build_handover(scenario).systems["mocap"]
    assert sensor.burst_samples == (5, 24)
    assert sensor.burst_start_probability() == pytest.approx(0.01 / (14.5 * 0.99))
    assert build_handover(load_handover()).systems["mocap"].burst_start_probability() == 0.0
    with pytest.raises(ValueError, match="burst_duration"):
        MocapSensor(MocapConfig(burst_duration=[0.1, 0.02]), MARKERS, GRASPS)


# --------------------------------------------------------------------------------------------
# The peak free-space force metric and the success rule


def _synthetic_logs():
    """10 samples: free 0-3 (pads touch at 2-3), contact 4-6, release commanded from 5, free 7-9."""
    n = 10
    t = np.arange(n) * 0.1
    mode = np.array([0, 0, 0, 0, 1, 1, 1, 0, 0, 0], float)
    phase = np.full(n, float(Phase.CARRY))
    phase[5:] = float(Phase.RELEASE)
    touching = np.zeros((2, n))
    touching[:, 2:7] = 1.0
    force = np.zeros((2, n))
    force[0, 2], force[1, 3] = 35.0, 48.0  # free, before the release: counts
    force[:, 4:7] = 500.0  # contact mode: u1 squeezes, not counted
    force[1, 8] = 900.0  # free again but after the release command: not counted
    box = np.zeros((13, n))
    box[0] = 1.0
    box[4:7] = np.array([0.5, 0.0, 0.127])[:, None]
    paddles = np.zeros((6, n))
    paddles[:3], paddles[3:] = np.array([0.5, -0.14, 0.127])[:, None], np.array([0.5, 0.14, 0.127])[:, None]
    logs = {"box_state": box, "paddle_positions": paddles, "mode": mode[None], "phase": phase[None],
            "paddle_in_contact": touching,
            "paddle_normal_force": force, "box_on_support": np.ones((1, n)), "carrier_released": np.ones((1, n))}
    return t, logs


def test_peak_free_space_force_counts_free_mode_before_the_release_only():
    t, logs = _synthetic_logs()
    metrics = handover_metrics(t, logs, HandoverScenario())
    assert metrics["peak_free_space_force_n"] == 48.0
    logs["paddle_normal_force"][:, :4] = 0.0
    assert handover_metrics(t, logs, HandoverScenario())["peak_free_space_force_n"] == 0.0


def test_peak_free_space_force_from_the_per_step_peak_covers_the_steps_before_the_switch():
    t, logs = _synthetic_logs()
    peak = np.zeros((2, len(t)))
    peak[0, 3] = 40.0  # free
    peak[1, 4] = 61.0  # the first contact sample: its steps ran before the switch, under u2
    peak[:, 5:7] = 500.0  # contact: u1 squeezes
    peak[1, 8] = 900.0  # after the release command
    logs["paddle_normal_force_peak"] = peak
    assert handover_metrics(t, logs, HandoverScenario())["peak_free_space_force_n"] == 61.0
    peak[1, 4] = 0.0
    assert handover_metrics(t, logs, HandoverScenario())["peak_free_space_force_n"] == 40.0


GOOD = dict(handed_over=True, dropped=False, gave_up=False, placed_error_m=0.01, tilt_deg=1.0,
            switches_to_contact=1, switches_to_free=1, false_contact_s=0.0)


@pytest.mark.parametrize("change, reason", [
    ({}, None),
    ({"handed_over": False}, "not handed over"),
    ({"dropped": True}, "dropped"),  # handed over, then lost: never a success
    ({"gave_up": True, "handed_over": False, "placed_error_m": 0.3, "switches_to_contact": 0, "switches_to_free": 0},
     "gave up"),  # the person keeps the box: placing and switching do not apply ...
    ({"gave_up": True, "handed_over": False, "placed_error_m": 0.3, "false_contact_s": 0.01},
     "gave up; false contact"),  # ... safety does
    ({"placed_error_m": 0.03}, "placed off target"),
    ({"tilt_deg": 5.0}, "tilted"),
    ({"switches_to_contact": 2}, "switch count"),
    ({"switches_to_free": 0}, "switch count"),
    ({"false_contact_s": 0.004}, "false contact"),
])
def test_success_rule(change, reason):
    assert rb.failure_reasons({**GOOD, **change}) == ([] if reason is None else reason.split("; "))


def test_summary_of_rows():
    def row(name, seed, success, delay, release, force, false_s=0.0, dropped=False, gave_up=False, touch=None,
            slips=0):
        return {"condition": name, "seed": seed, "success": success, "failures": "" if success else "tilted",
                "detection_delay_s": delay, "release_delay_s": release, "peak_free_space_force_n": force,
                "false_contact_s": false_s, "dropped": dropped, "gave_up": gave_up, "box_speed_at_touch_mps": touch,
                "slip_events": slips}

    rows = [row("a", 0, True, 0.05, 0.2, 30.0, touch=0.1),
            row("a", 1, False, 0.15, None, 70.0, false_s=0.01, dropped=True, touch=0.3, slips=2),
            row("a", 2, True, 0.10, 0.4, 10.0, touch=0.2, slips=1), row("b", 0, False, None, None, 5.0, gave_up=True),
            row("b", 1, False, None, None, 5.0, gave_up=True, dropped=True)]
    a, b = rb.summarize(rows)
    assert a == {"name": "a", "runs": 3, "success_rate": pytest.approx(2 / 3), "detection_delay_p50_s": 0.10,
                 "detection_delay_p95_s": pytest.approx(0.145), "release_delay_p95_s": pytest.approx(0.39),
                 "peak_free_space_force_n": 70.0, "false_contact_runs": 1, "dropped_runs": 1, "gave_up_runs": 0,
                 "clean_give_up_runs": 0, "box_speed_at_touch_p95_mps": pytest.approx(0.29), "slip_events": 3}
    assert b["detection_delay_p50_s"] is None and b["success_rate"] == 0.0
    # Two give-ups, one of them not clean (the box fell); no touch, so no touch speed.
    assert (b["gave_up_runs"], b["clean_give_up_runs"], b["box_speed_at_touch_p95_mps"]) == (2, 1, None)
    table = rb.format_table([a, b], rows)
    assert "| a | 3 | 67% | 0.10 / 0.14 |" in table.replace("0.15 |", "0.14 |") and "tilted ×1" in table


# --------------------------------------------------------------------------------------------
# The matrix file


def test_default_matrix_has_the_issue_conditions():
    conditions = {c.name: c for c in rb.load_matrix()}
    base = load_handover()
    centre = np.asarray(base.scene.handover_zone_centre)
    assert np.linalg.norm(np.asarray(base.carrier.start_position) - centre) == pytest.approx(0.56, abs=0.005)
    loaded = {name: load_scenario(HandoverScenario, data=c.scenario_yaml) for name, c in conditions.items()}
    assert loaded["nominal"] == base
    for duration in (1.2, 1.5, 2.0, 4.0):
        s = loaded[f"approach_{duration}s"]
        assert s.carrier.approach_duration == duration
        s.carrier.approach_duration = base.carrier.approach_duration
        assert s == base  # nothing else changed
    for azimuth in (-50, -25, 25, 50):
        start = np.asarray(loaded[f"start_az{azimuth:+d}"].carrier.start_position) - centre
        assert np.linalg.norm(start) == pytest.approx(0.8, abs=1e-5)
        assert math.degrees(math.atan2(start[1], start[0])) == pytest.approx(azimuth, abs=1e-4)
    for name, height in (("start_up_0.15", 0.15), ("start_down_0.15", -0.15)):
        start = np.asarray(loaded[name].carrier.start_position) - centre
        assert start[2] == pytest.approx(height) and start[1] == 0.0
        assert 0.6 <= np.linalg.norm(start) <= 1.0
    assert np.linalg.norm(np.asarray(loaded["start_far_1.0m"].carrier.start_position) - centre) == pytest.approx(1.0)
    sway = loaded["sway_2cm_0.5Hz"].carrier
    assert (sway.sway_amplitude, sway.sway_frequency) == (0.02, 0.5)
    bursts = loaded["mocap_bursts_1pct"].mocap
    assert bursts.burst_dropout_fraction == 0.01 and bursts.burst_duration == [0.02, 0.1]
    assert bursts.dropout_probability == base.mocap.dropout_probability


def test_default_matrix_has_the_on_the_move_rows():
    """Issue 23's rows: sway 1 / 2.5 / 4 cm x 0.4 / 0.8 / 1.2 Hz, drift 5 / 10 / 15 cm/s along x and
    y, stop-and-go, the KTH giver at three time scales, and the combination; each changes the
    person only (the combination also the motion capture)."""
    from handover_drake.handover.human_carrier import recorded_path

    conditions = {c.name: c for c in rb.load_matrix()}
    base = load_handover()
    loaded = {name: load_scenario(HandoverScenario, data=c.scenario_yaml) for name, c in conditions.items()}

    def only_the_person(name):
        s = loaded[name]
        assert dataclasses.replace(s, carrier=base.carrier) == base, name
        return s.carrier

    for amplitude, label in ((0.01, "1"), (0.025, "2.5"), (0.04, "4")):
        for frequency in (0.4, 0.8, 1.2):
            c = only_the_person(f"sway_{label}cm_{frequency}Hz")
            assert (c.sway_amplitude, c.sway_frequency) == (amplitude, frequency) and c.sway_axes[0] > 0  # x too
    for axis, k in (("x", 0), ("y", 1)):
        for speed in (5, 10, 15):
            c = only_the_person(f"drift_{axis}_{speed}cm_per_s")
            assert abs(c.drift_velocity[k]) == pytest.approx(speed / 100) and np.count_nonzero(c.drift_velocity) == 1
    c = only_the_person("stop_and_go")
    assert c.pause_fraction > 0 and c.pause_duration > 0
    for scale in (0.7, 1.0, 1.5):
        c = only_the_person(f"kth_baton_x{scale}")
        assert c.path.time_scale == scale
        path = recorded_path(c, base.scene.handover_zone_centre)  # the packaged file is found
        np.testing.assert_allclose(path.at(path.duration)[0], base.scene.handover_zone_centre, atol=1e-9)
    combined = loaded["sway_drift_bursts"]
    assert combined.carrier.sway_amplitude > 0 and any(combined.carrier.drift_velocity)
    assert combined.mocap.burst_dropout_fraction > 0


def _matrix(tmp_path, body):
    path = tmp_path / "matrix.yaml"
    path.write_text(f"scenario: {DEFAULT_SCENARIO}\nconditions:\n{body}\n")
    return path


def test_unknown_field_fails_with_one_line_naming_condition_and_field(tmp_path, capsys):
    path = _matrix(tmp_path, "  - name: fast\n    overrides: {carrier: {aproach_duration: 1.5}}")
    with pytest.raises(ValueError, match=r"condition 'fast': unknown field 'carrier.aproach_duration'"):
        rb.load_matrix(path)
    assert main(["robustness", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "'fast'" in err and "carrier.aproach_duration" in err
    with pytest.raises(ValueError, match=r"condition 'odd': field 'selector': unknown component '!Foo'"):
        rb.load_matrix(_matrix(tmp_path, "  - name: odd\n    overrides: {selector: !Foo {}}"))
    with pytest.raises(ValueError, match=r"condition 'slow': .*carrier.approach_duration"):
        rb.load_matrix(_matrix(tmp_path, "  - name: slow\n    overrides: {carrier: {sway_amplitude: 0.01, "
                                         "approach_duration: fast}}"))
    with pytest.raises(ValueError, match=r"condition 'typo': unknown key 'overide'"):
        rb.load_matrix(_matrix(tmp_path, "  - name: typo\n    overide: {duration: 3.0}"))


def test_overrides_merge_into_tagged_components(tmp_path):
    path = _matrix(tmp_path, "\n".join([
        "  - name: same_tag",
        "    overrides: {selector: {confidence: 0.95}, mocap: {rate: 1.2e2}}",
        "  - name: other_tag",
        "    overrides: {selector: !ThresholdSelector {contact_distance: 0.3}}",
    ]))
    same, other = (load_scenario(HandoverScenario, data=c.scenario_yaml) for c in rb.load_matrix(path))
    assert type(same.selector).__name__ == "ConfidenceSelector"
    assert same.selector.confidence == 0.95 and same.selector.release is True  # merged, tag kept
    assert same.mocap.rate == 120.0  # a YAML 1.2 float, not the string "1.2e2"
    assert type(other.selector).__name__ == "ThresholdSelector" and other.selector.contact_distance == 0.3


# --------------------------------------------------------------------------------------------
# Runs: serial, Dask LocalCluster, a connected Dask client


@pytest.fixture(scope="module")
def cluster():
    """A 2-worker Dask LocalCluster on the loopback interface (the --scheduler path)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as local:
        yield local


def test_tiny_robustness_run_on_dask_equals_serial(tmp_path, capsys, cluster):
    """2 conditions x 2 seeds of a 4 s hand-over (through the switch, at 3.2 s with the normal approach): the CSV of a run on a
    connected Dask cluster is byte-identical to the serial one."""
    common = ["--seeds", "2", "--duration", "4.0", "--condition", "nominal", "--condition", "mocap_bursts_1pct",
              "--quiet", "--json"]
    assert main(["robustness", *common, "--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    serial = json.loads(capsys.readouterr().out)
    assert main(["robustness", *common, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask")]) == 0
    on_dask = json.loads(capsys.readouterr().out)
    serial_csv = (tmp_path / "serial" / "robustness.csv").read_text()
    assert serial_csv == (tmp_path / "dask" / "robustness.csv").read_text()
    assert on_dask["conditions"] == serial["conditions"]
    assert [c["name"] for c in serial["conditions"]] == ["nominal", "mocap_bursts_1pct"]
    for summary in serial["conditions"]:
        assert set(summary) == {"name", "runs", "success_rate", "detection_delay_p50_s", "detection_delay_p95_s",
                                "release_delay_p95_s", "peak_free_space_force_n", "false_contact_runs",
                                "dropped_runs", "gave_up_runs", "clean_give_up_runs", "box_speed_at_touch_p95_mps",
                                "slip_events", "touchdown_delay_p95_s", "peak_table_force_n",
                                "touchdown_detected_runs"}
        assert summary["touchdown_detected_runs"] == 0 and summary["touchdown_delay_p95_s"] is None  # 4 s: no LOWER
        assert summary["runs"] == 2
        assert summary["detection_delay_p50_s"] is not None  # the runs did reach the switch
        assert summary["peak_free_space_force_n"] > 0.0
    lines = serial_csv.splitlines()
    assert len(lines) == 5 and lines[0].startswith("condition,seed,success,failures,placed_error_m")
    assert "peak_free_space_force_n" in lines[0] and "tilt_deg" in lines[0]
    # seeds differ, and so do their numbers (the comparison above is not of constants)
    assert lines[1].split(",")[4] != lines[2].split(",")[4]
    assert (tmp_path / "serial" / "robustness.png").stat().st_size > 0
    # The CSV reads back to the same rows: rewritten it is the same file, and --from-csv
    # summarises it as the run did.
    assert rb.write_csv(rb.read_csv(tmp_path / "serial" / "robustness.csv"), tmp_path / "again.csv").read_text() == serial_csv
    assert main(["robustness", "--from-csv", str(tmp_path / "serial" / "robustness.csv"), "--json",
                 "--out", str(tmp_path / "redrawn")]) == 0
    assert json.loads(capsys.readouterr().out)["conditions"] == serial["conditions"]


def test_sweep_on_a_dask_local_cluster_equals_serial(tmp_path, capsys):
    """``sweep --executor dask`` starts its own 2-worker LocalCluster; its CSV is the serial one."""
    common = ["sweep", "--scenario", "approach6d", "--trials", "60", "--chunk", "15", "--sigmas", "0.002,0.004",
              "--speeds", "0.1", "--window-sizes", "15", "--confidences", "0.99", "--modes", "normal,exact", "--quiet"]
    assert main([*common, "--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    assert main([*common, "--executor", "dask", "--workers", "2", "--out", str(tmp_path / "dask")]) == 0
    capsys.readouterr()
    serial = (tmp_path / "serial" / "sweep_approach6d.csv").read_text()
    assert serial == (tmp_path / "dask" / "sweep_approach6d.csv").read_text()
    assert len(serial.splitlines()) > 10


def test_executor_options_fail_clearly(tmp_path, capsys):
    from handover_drake.evaluation import montecarlo as mc

    with pytest.raises(ValueError, match="needs the dask executor"):
        mc.make_executor(2, "processes", "tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="unknown executor"):
        mc.make_executor(2, "threads")
    with mc.open_executor("processes", workers=1) as executor:
        assert executor == "serial"
    code = main(["robustness", "--condition", "nope", "--out", str(tmp_path)])
    assert code == 2 and "unknown condition 'nope'" in capsys.readouterr().err
