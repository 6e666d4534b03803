"""The control-loop bench: a recorded loopback session replayed to the controller alone, tick by tick."""

import dataclasses
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from handover_drake.evaluation import control_loop_bench as clb
from handover_drake.handover.scenario import load_handover


@pytest.fixture(scope="module")
def short_session():
    scenario = dataclasses.replace(load_handover(), duration=0.3)
    return scenario, clb.record_session(scenario)


def test_a_replayed_session_gives_the_recorded_commands_bit_for_bit(short_session):
    """The same status and frames at the same ticks give the same commands: the replay's inputs
    are those the controller had in the session (a message a tick early or late would change
    the torques)."""
    scenario, session = short_session
    channels = {m[1] for m in session.station}
    assert channels == {"IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT", "OPTITRACK_FRAMES"}
    run = clb.replay_ticks(scenario, session, paced=False)
    assert run["ticks"].size == 300 and np.all(run["ticks"] > 0)
    assert {c: len(m) for c, m in run["commands"].items()} == {c: len(m) for c, m in session.commands.items()}
    assert clb.command_difference(session.commands, run["commands"]) == 0.0
    # A session shifted by one tick is not the same: the comparison can fail.
    shifted = dataclasses.replace(session, station=[(t + 1e-3, c, b) for t, c, b in session.station])
    moved = clb.replay_ticks(scenario, shifted, paced=False)
    assert clb.command_difference(session.commands, moved["commands"]) > 1e-6


def test_tick_figures_are_percentiles_and_deadline_counts():
    ticks = np.array([100.0] * 990 + [1500.0] * 9 + [2500.0])
    f = clb.tick_figures(ticks)
    assert f["tick_us_p50"] == 100.0 and f["tick_us_max"] == 2500.0 and f["ticks"] == 1000
    assert f["ticks_over_1ms"] == 10 and f["ticks_over_2ms"] == 1
    assert f["tick_us_p99"] == pytest.approx(np.percentile(ticks, 99))
    assert clb.tick_figures([], "contact_") == {"contact_ticks": 0}
    assert math.isinf(clb.command_difference({"A": [b"x"]}, {"A": []}))


def _cli(*args, cwd):
    env = dict(os.environ, DRAKE_ALLOW_NETWORK="none")  # the loopback is in process: no network at all
    return subprocess.run([sys.executable, "-m", "handover_drake.cli", *args], capture_output=True, text=True,
                          env=env, cwd=cwd)


def test_a_logged_loopback_session_replays_to_the_same_commands(tmp_path):
    """run --lcm-loopback --lcm-log writes the session as an LCM log; replay-log re-runs the
    controller on it and finds each command channel identical (to the bit)."""
    log = tmp_path / "session.lcmlog"
    out = _cli("run", "--lcm-loopback", "--duration", "0.3", "--lcm-log", str(log), "--json", "--quiet", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["lcm_log"] == str(log) and log.stat().st_size > 0
    out = _cli("replay-log", str(log), "--json", "--quiet", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    replay = json.loads(out.stdout)
    assert replay["command_max_difference"] == {"IIWA_COMMAND_LEFT": 0.0, "IIWA_COMMAND_RIGHT": 0.0}
    assert replay["ticks"] == 300 and replay["duration_s"] == pytest.approx(0.3)
    out = _cli("replay-log", str(tmp_path / "missing.lcmlog"), cwd=tmp_path)
    assert out.returncode == 2 and "LCM log not found" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_tick_only_handles_its_status_and_publishes_the_updates_run_between_ticks(short_session):
    """After the first, each tick is the status's message (one unrestricted update) and the
    command (one publish): every discrete update, the 1 kHz ones and each 240 Hz event
    (including those that meet the 1 kHz clock, 25 ms apart), runs between ticks."""
    from pydrake.lcm import DrakeLcm
    from pydrake.systems.analysis import Simulator

    from handover_drake.hardware.controller import build_controller
    from handover_drake.hardware.status_paced_loop import advance_between_ticks

    scenario, session = short_session
    lcm = DrakeLcm("memq://")
    simulator = Simulator(build_controller(scenario, lcm).diagram)
    simulator.Initialize()
    messages, index = session.station, 0
    between = np.zeros(3, dtype=int)

    def counts():
        return np.array([simulator.get_num_discrete_updates(), simulator.get_num_unrestricted_updates(),
                         simulator.get_num_publishes()])

    for k in range(299):
        t = (k + 1) * 1e-3
        while index < len(messages) and messages[index][0] <= t - 1e-3 + 1e-9:
            lcm.Publish(messages[index][1], messages[index][2])
            index += 1
        before = counts()
        simulator.AdvanceTo(t)
        after = counts()
        if k > 0:  # the first also runs the updates pending from Initialize
            assert tuple(after - before) == (0, 1, 1), f"tick {k}"
        while index < len(messages) and messages[index][0] <= t - 1e-9:
            lcm.Publish(messages[index][1], messages[index][2])
            index += 1
        advance_between_ticks(simulator, (k + 2) * 1e-3)
        between += counts() - after
    # One update per status period (299) and the 240 Hz events of [1 ms, 300 ms) (71); the 11 of
    # them that fall on a tick's time merge with its update, unless rounding puts them an ulp off.
    assert 299 + 71 - 11 <= between[0] <= 299 + 71
    assert between[2] == 0  # no command is published between ticks
