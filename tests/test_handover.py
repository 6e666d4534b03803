"""The hand-over end to end (paper Section IV), seeded.

The long runs are shared by module-scoped fixtures and spread over two processes.
"""

import base64
import dataclasses
import re
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from handover_drake import handover
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.criterion.stats import CriterionParameters
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.handover.handover_supervisor import Phase

SEEDS = [0, 1, 2, 3, 4]


def _run(job):
    """(scenario file, seed, overrides) -> (metrics, a few logs); runs in a worker process."""
    path, seed, overrides = job
    scenario = handover.load_handover(path)
    scenario = dataclasses.replace(scenario, seed=seed)
    for dotted, value in overrides.items():
        section, name = dotted.split(".")
        setattr(getattr(scenario, section), name, value)
    result = handover.simulate_handover(scenario, show_progress=False)
    keep = {name: result.logs[name] for name in ("mode", "phase", "paddle_in_contact", "box_state")}
    return result.metrics, result.t, keep


def _run_all(jobs):
    with ProcessPoolExecutor(max_workers=2) as pool:
        return list(pool.map(_run, jobs))


DEFAULT = str(DIAGRAMS_DIR / "handover.yaml")
THRESHOLD = str(DIAGRAMS_DIR / "handover_threshold.yaml")


@pytest.fixture(scope="module")
def default_runs():
    return _run_all([(DEFAULT, seed, {}) for seed in SEEDS])


@pytest.fixture(scope="module")
def other_runs(default_runs):
    """Threshold rule on the same seeds, a push during the carry, and the fault case."""
    _, t, logs = default_runs[0]
    touching = logs["paddle_in_contact"]
    t_touch = float(t[np.flatnonzero((touching[0] > 0.5) | (touching[1] > 0.5))[0]])
    faults = {"mocap.forced_dropouts": [[t_touch - 0.02, t_touch + 0.08]], "mocap.outlier_probability": 0.01}
    jobs = [(THRESHOLD, seed, {}) for seed in SEEDS]
    jobs += [(DEFAULT, 0, {"carrier.push_force": [0.0, 20.0, 0.0]})]
    jobs += [(DEFAULT, 0, faults), (DEFAULT, 3, faults)]
    # A 1.5 s walk from 1.0 m at -50 deg (behind the right arm; robustness.yaml's
    # fast_side_az-50_1.0m): without the dodge its box hit the waiting right paddle at ~290 N.
    jobs += [(DEFAULT, 5, {"carrier.approach_duration": 1.5, "carrier.start_position": [1.189566, -0.762205, 0.35]})]
    runs = _run_all(jobs)
    n = len(SEEDS)
    return {"threshold": runs[:n], "push": runs[n], "faults": runs[n + 1:n + 3], "fast_side": runs[n + 3],
            "t_touch": t_touch}


def _assert_good_handover(metrics, t, logs, label):
    assert metrics["placed_error_m"] < 0.03, label
    assert metrics["tilt_deg"] < 5.0, label
    assert metrics["handed_over"] and not metrics["dropped"], label
    assert metrics["switches_to_contact"] == 1 and metrics["switches_to_free"] == 1, label
    assert metrics["false_contact_s"] == 0.0, label
    assert 0.0 <= metrics["detection_delay_s"] < 0.3, label
    # Issue 11: u2 never presses harder than 60 N (3x the 20.4 N hold), read at every plant step.
    assert 0.0 < metrics["peak_free_space_force_n"] < 60.0, label
    # The switch back to free comes after the box was put down and the release commanded.
    mode, phase = logs["mode"][0], logs["phase"][0]
    back_to_free = np.flatnonzero((mode[1:] < 0.5) & (mode[:-1] >= 0.5)) + 1
    assert phase[back_to_free[0] - 1] >= Phase.RELEASE, label


def test_default_scenario_five_seeds(default_runs):
    for seed, (metrics, t, logs) in zip(SEEDS, default_runs):
        _assert_good_handover(metrics, t, logs, f"seed {seed}: {metrics}")
        assert metrics["detection_delay_s"] <= 0.1, f"seed {seed}: {metrics}"


def test_threshold_rule_chatters_on_the_same_seeds(other_runs, default_runs):
    for seed, (metrics, _, _), (default, _, _) in zip(SEEDS, other_runs["threshold"], default_runs):
        assert metrics["switches"] > 3, f"seed {seed}: {metrics}"
        assert metrics["switches"] > default["switches"]


def test_a_push_during_the_carry_does_not_drop_the_box(other_runs):
    metrics, t, logs = other_runs["push"]
    _assert_good_handover(metrics, t, logs, f"push: {metrics}")
    # The box was held by the paddles through the whole carry, push included.
    phase, touching = logs["phase"][0], logs["paddle_in_contact"]
    carrying = (phase >= Phase.CARRY) & (phase <= Phase.SETTLE)
    assert np.all(touching[:, carrying] > 0.5)


def test_a_fast_walk_from_behind_an_arm_is_dodged(other_runs):
    metrics, t, logs = other_runs["fast_side"]
    _assert_good_handover(metrics, t, logs, f"fast side walk: {metrics}")


def test_dropout_at_touch_and_outliers(other_runs):
    for metrics, t, logs in other_runs["faults"]:
        _assert_good_handover(metrics, t, logs, f"faults: {metrics}")


@pytest.mark.parametrize("path", sorted(DIAGRAMS_DIR.glob("handover*.yaml")), ids=lambda p: p.name)
def test_every_handover_file_builds_and_runs_one_second(path):
    scenario = dataclasses.replace(handover.load_handover(path), duration=1.0)
    result = handover.simulate_handover(scenario, show_progress=False)
    assert result.t[-1] == pytest.approx(1.0, abs=0.01)
    assert result.logs["box_state"][4, -1] > 0.9  # the person has barely started walking


def test_unknown_component_and_wrong_port_size_fail_clearly(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("selector: !TeleportSelector {}\n")
    with pytest.raises(ValueError, match=r"unknown component '!TeleportSelector'.*ConfidenceSelector"):
        handover.load_handover(bad)
    scenario = handover.load_handover()
    three_d = ContactProbabilityEstimator(CriterionParameters(3, 15, 0.2, 0.002), 1 / 240)
    with pytest.raises(ValueError, match=r"slot 'estimator'.*'system_position' is size 3, expected size 6"):
        handover.build_handover(scenario, replace={"estimator": three_d})
    with pytest.raises(ValueError, match="unknown slot"):
        handover.build_handover(scenario, replace={"gripper": three_d})


def test_recorded_replay_is_self_contained_with_arms_and_box(tmp_path):
    out = tmp_path / "replay.html"
    scenario = dataclasses.replace(handover.load_handover(), duration=0.3)
    handover.simulate_handover(scenario, record=str(out), show_progress=False)
    html = out.read_text()
    assert not re.search(r"<script[^>]+src=[\"']https?://", html), "replay must not load remote scripts"
    blobs = b"".join(base64.b64decode(b) for b in re.findall(r"base64,([A-Za-z0-9+/=]+)", html))
    for name in (b"left_arm", b"right_arm", b"box", b"table"):
        assert name in blobs
    assert b"animation" in blobs


def test_the_release_hands_the_arms_back_to_u2_without_a_second_jump():
    """At the release the torque changes controller (u1 -> u2: one step, the two laws differ),
    and then stays smooth: the IK starts from the measured arms and the GraspReleasePlanner's
    release start (never the idle planner's targets), the joint impedance reads the IK's state
    moved to each 1 ms tick.  (Before, the IK's first ticks after the release solved on stale
    planner targets: two more steps of ~50 N m.)"""
    from pydrake.systems.analysis import Simulator

    scenario = dataclasses.replace(handover.load_handover(DEFAULT), seed=0, duration=9.4)
    built = handover.build_handover(scenario)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    root = simulator.get_context()
    switch, supervisor = built.systems["switch"], built.systems["supervisor"]
    u, release = switch.GetOutputPort("u"), supervisor.GetOutputPort("release_command")
    simulator.AdvanceTo(8.5)
    torques, released = [], []
    for k in range(1, 801):  # 8.5 .. 9.3 s, every plant step
        simulator.AdvanceTo(8.5 + 1e-3 * k)
        torques.append(u.Eval(switch.GetMyContextFromRoot(root)).copy())
        released.append(release.Eval(supervisor.GetMyContextFromRoot(root))[0] >= 0.5)
    steps = np.abs(np.diff(np.array(torques), axis=0)).max(axis=1)
    first = int(np.flatnonzero(released)[0])
    assert 0 < first < len(released) - 200, "no release in the window"
    print(f"torque steps per ms: before the release <= {steps[:first - 1].max():.2f} N m, at it "
          f"{steps[first - 1]:.2f}, the 200 ms after <= {steps[first:first + 200].max():.2f}")
    assert steps[:first - 1].max() < 5.0
    assert steps[first:first + 200].max() < 2.0  # no second jump once u2 has the arms
