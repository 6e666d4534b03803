"""Real recording (KTH Handovers@RPL sample, copied into tests/data): the criteria against the
grip-force ground truth, the RecordingSource replay, the loaders and the command."""

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from handover_drake.evaluation import recording_evaluation as rec
from handover_drake.sensing import recording
from handover_drake.cli import evaluate_recording as command
from handover_drake.errors import InputError

DATA = Path(__file__).parent / "data" / "kth-handover-sample"
OBJECT = DATA / "baton_pose_saved.csv"
RIGHT = DATA / "taker_RHand_pose_saved.csv"
LEFT = DATA / "taker_LHand_pose_saved.csv"
WRENCH = DATA / "Wrench_taker_saved.csv"


@pytest.fixture(scope="module")
def report():
    obj = recording.load_pose_csv(OBJECT)
    hands = [recording.load_pose_csv(RIGHT), recording.load_pose_csv(LEFT)]
    return rec.evaluate_recording(obj, hands, recording.load_wrench_csv(WRENCH))


def test_ground_truth_from_grip_force(report):
    (start, end), = report["ground_truth"]["intervals"]  # one grip after merging the flicker
    assert start == pytest.approx(3.21, abs=0.01)
    assert end == pytest.approx(5.98, abs=0.03)


def test_noise_is_estimated_from_the_still_segment(report):
    right = report["hands"][0]
    assert right["noise_std_source"].startswith("estimated")
    # independent check: the first difference over the same still second gives the same scale
    r = recording.hand_object_distance(recording.load_pose_csv(RIGHT), recording.load_pose_csv(OBJECT))[:120]
    first_diff = np.std(np.diff(r)) / np.sqrt(2)
    assert right["noise_std"] == pytest.approx(first_diff, rel=0.25)
    assert right["noise_std"] < 0.01 * report["contact_distance"]


def test_confidence_finds_one_contact_at_the_grip(report):
    right = report["hands"][0]["criteria"]
    onset = report["ground_truth"]["intervals"][0][0]
    conf = right[f"confidence-{rec.DEFAULT_MODE}"]
    assert len(conf["intervals"]) == 1
    assert abs(conf["intervals"][0][0] - onset) <= 0.3
    (event,) = conf["make_events"]
    assert event["error"] == pytest.approx(conf["intervals"][0][0] - onset)
    # the threshold on the same signal and delta switches more
    assert right["threshold"]["switches"] > conf["switches"]
    assert len(right["threshold"]["intervals"]) > 1


def test_left_hand_never_touches(report):
    left = report["hands"][1]["criteria"]
    for name, res in left.items():
        assert res["intervals"] == [], name
        assert res["switches"] == 0, name


def test_every_confidence_mode_gives_one_interval(report):
    right = report["hands"][0]["criteria"]
    onset = report["ground_truth"]["intervals"][0][0]
    for mode in ("normal", "chi", "exact"):
        intervals = right[f"confidence-{mode}"]["intervals"]
        assert len(intervals) == 1 and abs(intervals[0][0] - onset) <= 0.3, mode


def test_recording_source_replay_equals_batch_on_kth():
    """The Drake diagram (RecordingSource x2 -> estimator -> selector) == the batch path."""
    obj = recording.load_pose_csv(OBJECT)
    hand = recording.load_pose_csv(RIGHT)
    r = recording.hand_object_distance(hand, obj)
    sigma = rec.estimate_noise_std(r, obj.rate)
    for crit in rec.criteria_by_name(["threshold", "confidence", "cusum"], contact_distance=0.22,
                                     noise_std=sigma, rate=obj.rate):
        drake = rec.simulate_recording_modes(obj.poses, hand.poses, obj.rate, crit)
        np.testing.assert_array_equal(drake, crit.modes(r), err_msg=crit.name)


def test_recording_source_zero_order_hold():
    from pydrake.systems.analysis import Simulator

    from handover_drake.sensing.recording_source import RecordingSource

    poses = np.arange(21, dtype=float).reshape(3, 7)
    source = RecordingSource(poses, rate=10.0)
    context = source.CreateDefaultContext()
    for time, row in ((0.0, 0), (0.0999, 0), (0.1, 1), (0.25, 2), (5.0, 2)):
        context.SetTime(time)
        np.testing.assert_array_equal(source.GetOutputPort("pose").Eval(context), poses[row])
        np.testing.assert_array_equal(source.GetOutputPort("position").Eval(context), poses[row, :3])
    with pytest.raises(ValueError):
        RecordingSource(np.zeros((3, 6)), 10.0)
    from_file = RecordingSource.from_csv(OBJECT, 120.0)
    assert from_file.num_samples == 801
    Simulator(from_file).AdvanceTo(0.1)


def test_loader_checks_columns_and_reads_missing_cells(tmp_path):
    good = tmp_path / "p.csv"
    good.write_text("q0,q1,q2,q3,x,y,z\n1,0,0,0,0.1,0.2,0.3\n1,0,0,0,,0.2,0.3\n")
    pose = recording.load_pose_csv(good, rate=100.0)
    np.testing.assert_array_equal(pose.position[0], [0.1, 0.2, 0.3])  # columns found by name
    assert np.isnan(pose.position[1, 0])
    np.testing.assert_allclose(pose.t, [0.0, 0.01])
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="missing column"):
        recording.load_pose_csv(bad)


def test_command_json(capsys):
    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers())
    args = parser.parse_args(["evaluate-recording", "--object", str(OBJECT), "--hand", str(RIGHT),
                              "--wrench", str(WRENCH), "--criterion", "confidence", "--criterion", "threshold",
                              "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    res = out["hands"][0]["criteria"]
    assert set(res) == {"confidence-chi", "threshold"}
    for name in res:
        assert {"intervals", "switches", "make_events", "break_events"} <= set(res[name])
    assert out["ground_truth"]["intervals"]
    bad = parser.parse_args(["evaluate-recording", "--object", str(OBJECT), "--hand", str(RIGHT),
                             "--criterion", "nonsense"])
    with pytest.raises(InputError, match="unknown criterion"):  # cli.main prints it as one line
        bad.func(bad)
