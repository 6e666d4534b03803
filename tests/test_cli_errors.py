"""Bad input on the command line: one line on stderr, ``handover-drake COMMAND: error: ...``,
naming the file or the field, exit status 2, no traceback; ``--debug`` adds the traceback; a
real bug is not dressed up as bad input.

Most cases run ``cli.main`` in this process (fast: Drake is imported once); a few run the real
``python -m handover_drake.cli`` to check the exit status and stderr of the process itself.
"""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from handover_drake import cli, handover, scenario_file
from handover_drake.cli import run as run_command
from handover_drake.contact.config import SOLVERS
from handover_drake.errors import InputError
from handover_drake.handover.scenario import field_limits

DATA = Path(__file__).parent / "data" / "kth-handover-sample"
OBJECT = DATA / "baton_pose_saved.csv"
HAND = DATA / "taker_RHand_pose_saved.csv"


def _error_line(capsys, *argv) -> str:
    """Run ``handover-drake ARGV`` in-process; check the one-line error; return that line."""
    try:
        code = cli.main(list(argv))
    except SystemExit as exit:  # argparse's errors
        code = exit.code
    err = capsys.readouterr().err
    assert code == 2, f"exit status {code}, stderr: {err}"
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"not one line: {err!r}"
    command = next(a for a in argv if not a.startswith("-"))
    assert lines[0].startswith(f"handover-drake {command}: error: "), lines[0]
    return lines[0]


def _write(tmp_path, text, name="bad.yaml") -> str:
    path = tmp_path / name
    path.write_bytes(text) if isinstance(text, bytes) else path.write_text(text)
    return str(path)


# ---- run: every kind of bad scenario file ------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("mocap: {rate: 0}\n", "mocap.rate must be > 0, got 0.0"),  # was a ZeroDivisionError
    ("mocap: {dropout_probability: 1.5}\n", "mocap.dropout_probability must be in [0, 1), got 1.5"),
    ("carrier: {start_position: [1.0, 0.0]}\n", "carrier.start_position must be 3 values"),
    ("duration: -2\n", "duration must be > 0, got -2"),
    ("estimator: {window_size: 1}\n", "estimator.window_size (T_k) must be an integer >= 2, got 1"),
    ("selector: !ConfidenceSelector {confidence: 1.0}\n", "selector.confidence (delta_p) must be in (0, 1), got 1.0"),
    ("contact: {solver: magic}\n", f"contact.solver must be one of {', '.join(map(repr, SOLVERS))}, got 'magic'"),
    ("mocap: {bogus: 1}\n", "unknown field 'mocap.bogus'"),
    ("mocap: {rat: 240}\n", "unknown field 'mocap.rat'; did you mean 'rate'?"),
    ("mocap: {rate: fast}\n", "mocap.rate: expected a number, got 'fast'"),
    ("seed: 1.5\n", "seed: expected an integer, got 1.5"),
    ("scene: {gravity: maybe}\n", "scene.gravity: expected true or false, got 'maybe'"),
    ("carrier: 5\n", "carrier: expected a mapping of fields, got 5"),
    ("mocap: {forced_dropouts: [[0.5, x]]}\n", "mocap.forced_dropouts[0][1]: expected a number, got 'x'"),
    ("selector: !TeleportSelector {}\n", "unknown component '!TeleportSelector' for 'selector'; valid: !ConfidenceSelector"),
    ("duration: [1\n", "malformed YAML at line 2, column 1"),
    ("- 1\n- 2\n", "the top level: expected a mapping of fields, got a list"),
    ("", "the file is empty"),
])
def test_run_names_the_file_and_the_field(capsys, tmp_path, text, expected):
    path = _write(tmp_path, text)
    line = _error_line(capsys, "run", path, "--quiet")
    assert f"error: {path}: " in line
    assert expected in line


def test_run_missing_file_lists_the_packaged_scenarios(capsys, tmp_path):
    line = _error_line(capsys, "run", str(tmp_path / "nope.yaml"))
    assert "nope.yaml: scenario file not found" in line and "handover.yaml" in line


def test_run_unreadable_files(capsys, tmp_path):
    line = _error_line(capsys, "run", str(tmp_path))  # a directory
    assert line.endswith(f"{tmp_path}: Is a directory")
    binary = _write(tmp_path, b"\xff\xfe\x00garbage", "binary.yaml")
    assert f"{binary}: not a YAML text file" in _error_line(capsys, "run", binary)


def test_run_command_line_values(capsys):
    assert "duration must be > 0, got -1.0" in _error_line(capsys, "run", "--duration", "-1", "--quiet")
    assert "seed must be an integer >= 0, got -3" in _error_line(capsys, "run", "--seed", "-3", "--quiet")
    assert "argument --duration: invalid float value: 'soon'" in _error_line(capsys, "run", "--duration", "soon")
    for flag in (["--paced-by-status"], ["--realtime-rate", "1"], ["--lcm-log", "x.lcmlog"]):
        assert f"{flag[0]} needs --lcm-loopback" in _error_line(capsys, "run", *flag, "--quiet")
    assert "--realtime-rate must be >= 0, got -1.0" in _error_line(capsys, "run", "--lcm-loopback", "--realtime-rate",
                                                                   "-1", "--quiet")
    assert "--lcm-log is not available with --paced-by-status" in _error_line(
        capsys, "run", "--lcm-loopback", "--paced-by-status", "--lcm-log", "x.lcmlog", "--quiet")


# ---- the other commands ----------------------------------------------------------------------

def test_example_1d(capsys, tmp_path):
    assert "period must be > 0, got 0.0" in _error_line(capsys, "example-1d", "--scenario", _write(tmp_path, "period: 0\n"))
    line = _error_line(capsys, "example-1d", "--scenario", _write(tmp_path, "selector: !MagicSelector {}\n"))
    assert "unknown component '!MagicSelector'" in line and "!ThresholdSelector" in line
    hysteresis = "selector: !HysteresisSelector {enter_distance: 0.03, exit_distance: 0.02}\n"
    line = _error_line(capsys, "example-1d", "--scenario", _write(tmp_path, hysteresis))
    assert "selector.exit_distance must exceed selector.enter_distance (0.03), got 0.02" in line
    assert "system_noise_std (sigma) must be >= 0, got -1.0" in _error_line(capsys, "example-1d", "--noise", "-1")
    assert "nope.yaml: scenario file not found" in _error_line(capsys, "example-1d", "--scenario", "nope.yaml")
    assert "invalid choice: 'magic'" in _error_line(capsys, "example-1d", "--selector", "magic")


def test_draw_reports_against_the_schema_the_file_was_written_for(capsys, tmp_path):
    one_d = _write(tmp_path, "period: 0.001\nsystem_nosie_std: 0.01\n")
    line = _error_line(capsys, "draw", one_d, "--out", str(tmp_path / "x.dot"))
    assert "unknown field 'system_nosie_std'; did you mean 'system_noise_std'?" in line
    hand_over = _write(tmp_path, "mocap: {rate: 0}\n", "h.yaml")
    assert "mocap.rate must be > 0" in _error_line(capsys, "draw", hand_over)
    assert "malformed YAML" in _error_line(capsys, "draw", _write(tmp_path, "a: [\n", "m.yaml"))
    assert "scenario file not found" in _error_line(capsys, "draw", str(tmp_path / "nope.yaml"))


def test_evaluate_recording(capsys, tmp_path):
    base = ["evaluate-recording", "--object", str(OBJECT), "--hand"]
    line = _error_line(capsys, *base, str(tmp_path / "none.csv"))
    assert "none.csv" in line and "not found" in line
    bad_number = _write(tmp_path, "x,y,z,q0,q1,q2,q3\n0,0,0,1,0,0,0\n0,zero,0,1,0,0,0\n", "hand.csv")
    assert f"{bad_number}:3:" in _error_line(capsys, *base, bad_number)  # file and line
    no_column = _write(tmp_path, "x,y\n1,2\n", "cols.csv")
    assert f"{no_column}: missing column" in _error_line(capsys, *base, no_column)
    assert "unknown criterion" in _error_line(capsys, *base, str(HAND), "--criterion", "nonsense")
    assert "argument --still: invalid T0:T1 segment value: '2:1'" in _error_line(capsys, *base, str(HAND), "--still", "2:1")


def test_sweep(capsys):
    assert "trials and chunk must be >= 1" in _error_line(capsys, "sweep", "--trials", "0", "--quiet")
    assert "mode must be one of" in _error_line(capsys, "sweep", "--modes", "bogus", "--trials", "1", "--workers", "1",
                                                "--quiet")
    assert "invalid comma list of numbers value: 'a,b'" in _error_line(capsys, "sweep", "--sigmas", "a,b")


def test_bench_demo_show_scene(capsys, tmp_path):
    assert "invalid choice: 'nosuch'" in _error_line(capsys, "bench", "nosuch")
    a_file = _write(tmp_path, "", "taken")
    assert f"{a_file}: File exists" in _error_line(capsys, "demo", "--out", a_file, "--skip-handover")
    assert "argument --duration: invalid float value: 'x'" in _error_line(capsys, "show-scene", "--duration", "x")


# ---- the mechanism -----------------------------------------------------------------------------

def _process(*argv):
    return subprocess.run([sys.executable, "-m", "handover_drake.cli", *argv], capture_output=True, text=True)


def test_the_process_exits_2_with_one_line_and_debug_adds_the_traceback(tmp_path):
    path = _write(tmp_path, "mocap: {rate: 0}\n")
    plain = _process("run", path, "--quiet")
    assert plain.returncode == 2 and plain.stdout == ""
    assert plain.stderr == f"handover-drake run: error: {path}: mocap.rate must be > 0, got 0.0\n"
    for argv in (("--debug", "run", path), ("run", path, "--debug")):  # before or after the command
        debug = _process(*argv)
        assert debug.returncode == 2
        assert "Traceback (most recent call last)" in debug.stderr and "InputError" in debug.stderr
        assert debug.stderr.rstrip().splitlines()[-1] == f"handover-drake run: error: {path}: mocap.rate must be > 0, got 0.0"


@pytest.mark.parametrize("bug", [ZeroDivisionError("float division by zero"), ValueError("shapes differ"),
                                 RuntimeError("solver failed")])
def test_a_bug_keeps_its_traceback(monkeypatch, bug):
    def broken(args):
        raise bug
    monkeypatch.setattr(run_command, "run", broken)  # register() reads the module's `run` at parse time
    with pytest.raises(type(bug)):
        cli.main(["run"])


@pytest.mark.parametrize("file", ["handover.yaml", "handover_take.yaml"])
def test_every_limit_is_wired_to_its_field(file):
    """Each range check of the hand-over's entries (their ``LIMITS``, gathered by field_limits:
    the selector's, the estimator's and the nested configs' too) rejects a bad value at its own
    path (no stale paths)."""
    candidates = [math.nan, [], "not-a-choice", -1]
    load = lambda: handover.load_handover(handover.DEFAULT_SCENARIO.parent / file)  # noqa: E731
    limits = field_limits(load())
    assert {"mocap.rate", "contact.solver", "task.carry_duration", "free_space.approach.dodge_horizon",
            "estimator.window_size (T_k)", "selector.confidence (delta_p)", "hold.monitor.stable_time"} <= set(limits)
    if file == "handover_take.yaml":
        assert {"taker.pull_duration", "take.mode", "take.detector.cone_deg"} <= set(limits)
    for key, limit in limits.items():
        path = key.split(" (")[0]
        scenario = load()
        *parents, name = path.split(".")
        owner = scenario
        for parent in parents:
            owner = getattr(owner, parent)
        assert hasattr(owner, name), f"LIMITS names a field that does not exist: {path}"
        bad = next(value for value in candidates if limit.problem(value) is not None)
        setattr(owner, name, bad)
        with pytest.raises(InputError) as caught:
            scenario.validate()
        assert str(caught.value).startswith(f"{key} "), (key, str(caught.value))


def test_a_python_caller_still_gets_a_value_error(tmp_path):
    # InputError is a ValueError: code that caught the loader's ValueError keeps working.
    with pytest.raises(ValueError, match=r"mocap\.rate"):
        handover.load_handover(_write(tmp_path, "mocap: {rate: 0}\n"))
    with pytest.raises(InputError, match=r"<string>: unknown field 'bogus'"):
        scenario_file.load_scenario(handover.HandoverScenario, data="bogus: 1\n")
