"""The command line: the JSON it promises, the files it writes, the errors it gives."""

import json
import math
import re
import subprocess
import sys

import pytest

from handover_drake import cli
from handover_drake.paths import DIAGRAMS_DIR

CLARABEL_SOLUTION_TOLERANCE = 1e-4
"""Largest relative difference allowed between the dedicated solver's internal wrench and
Clarabel's on the same program: ten times Clarabel's own error near the cones' edges (~1e-5
relative; see tests/test_contact_solver.py), far below any wrong solution."""


def _run(*args):
    return subprocess.run([sys.executable, "-m", "handover_drake.cli", *args], capture_output=True, text=True)


def test_example_1d_json_has_the_metrics():
    out = _run("example-1d", "--selector", "threshold", "--seed", "4", "--duration", "1.0", "--json")
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout)
    for key in ("switches", "first_contact_time", "false_contact_time", "time_in_contact", "control_total_variation"):
        assert key in metrics
    assert metrics["selector"] == "ThresholdSelector"
    assert metrics["switches"] >= 10
    assert metrics["time_in_contact"] <= 1.0


def test_example_1d_noise_override_and_plot(tmp_path):
    plot = tmp_path / "run.png"
    out = _run("example-1d", "--noise", "0", "--plot", str(plot), "--json")
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout)
    assert metrics["switches"] == 1 and metrics["noise_std"] == 0.0
    assert plot.stat().st_size > 10_000


def test_unknown_selector_is_refused():
    with pytest.raises(SystemExit):
        cli.main(["example-1d", "--selector", "magic"])


def test_bench_estimator_times_estimators_that_computed_the_criterion():
    """The timed estimators saw their inputs (the window mean is the constant r = sqrt(0.02) m of
    the bench's grasp points) and the compiled and the Python tick gave the same probability;
    the ratios are of the figures printed beside them."""
    out = _run("bench", "estimator", "--quick", "--json")
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout)
    for key in ("estimator_us", "passthrough_us", "batch_samples_per_s"):
        assert figures[key] > 0
    assert figures["estimator_distance_mean"] == pytest.approx(math.sqrt(0.02), rel=1e-12)
    assert figures["estimator_python_tick_probability"] == figures["estimator_probability"]
    assert 0.0 <= figures["estimator_probability"] <= 1.0
    assert figures["estimator_over_passthrough"] == pytest.approx(figures["estimator_us"] / figures["passthrough_us"])
    assert figures["batch_samples_per_s"] == figures["batch_normal_samples_per_s"]


def test_bench_controllers_times_controllers_that_agree_with_their_references():
    # Each of the benchmark's functions must run to the end (one of them once failed on a name
    # its shared setup no longer defined, and nothing ran it); every figure is a positive time,
    # and what was timed computed the right thing: eq. (18) in Python gave Drake's C++ torques
    # (to the 1e-8 of tests/test_free_space.py), the Clarabel controller solved one fresh
    # program per tick (quick: 200 timed + 20 warm-up ticks, none served from the cache), and
    # the dedicated solver solved each of them as Clarabel did.
    result = _run("bench", "controllers", "--quick", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    for key in ("joint_impedance_us", "inverse_dynamics_controller_us", "centralized_ik_us",
                "virtual_object_planner_us", "projected_id_us_median", "projected_id_clarabel_us_median",
                "contact_program_us", "contact_program_clarabel_us"):
        assert figures[key] > 0.0, key
    assert figures["contact_program_speedup"] == pytest.approx(
        figures["contact_program_clarabel_us"] / figures["contact_program_us"])
    assert figures["joint_impedance_max_difference"] <= 1e-8
    assert figures["contact_programs"] == 220
    assert figures["contact_programs_solved_by_both"] == 220
    assert figures["contact_program_max_solution_difference"] <= CLARABEL_SOLUTION_TOLERANCE


def test_demo_writes_the_figure_and_reproduces_fig2(tmp_path):
    """The printed rows are the paper's Fig. 2: without noise both rules switch once, and not
    before the true distance falls below delta (t = ln(10/6) s: the window lags a falling
    distance); with noise the threshold rule chatters and the confidence rule still switches
    once, never early."""
    out = _run("demo", "--skip-handover", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "fig2.png").stat().st_size > 10_000
    rows = {}
    for line in out.stdout.splitlines():
        found = re.match(r"(.+?)\s+switches\s+(\d+)\s+first contact ([\d.]+) s\s+false contact ([\d.]+) s", line)
        if found:
            label, switches, first, false = found.groups()
            rows[label] = (int(switches), float(first), float(false))
    assert len(rows) == 4, out.stdout
    crossing = math.log(10 / 6)
    for label, (switches, first, false) in rows.items():
        if label.startswith("noise-free") or "confidence" in label:
            assert switches == 1 and false == 0.0 and first >= round(crossing, 3), (label, rows[label])
    noisy_threshold = next(row for label, row in rows.items() if label.startswith("noisy") and "threshold" in label)
    assert noisy_threshold[0] >= 10 and noisy_threshold[2] > 0.0


def test_draw_writes_the_handover_block_diagram(tmp_path):
    out = tmp_path / "handover.dot"
    result = _run("draw", str(DIAGRAMS_DIR / "handover.yaml"), "--out", str(out))
    assert result.returncode == 0, result.stderr
    dot = out.read_text()
    assert dot.startswith("digraph")
    for system in ("estimator", "selector", "mocap", "free_space", "contact", "switch"):
        assert system in dot


def test_speed_figures_name_the_malloc_they_ran_on(tmp_path):
    import glob
    import os

    from handover_drake.evaluation.benchmarks import malloc_in_use

    maps = tmp_path / "maps"
    maps.write_text("7f0 r-xp 00000000 08:01 1 /usr/lib/x86_64-linux-gnu/libjemalloc.so.2\n")
    assert malloc_in_use(str(maps)) == "jemalloc"
    maps.write_text("7f0 r-xp 00000000 08:01 1 /usr/lib/x86_64-linux-gnu/libc.so.6\n")
    assert malloc_in_use(str(maps)) == "system"
    assert malloc_in_use(str(tmp_path / "missing")) == "system"
    # In a real process: what LD_PRELOAD loads is what it reports.
    probe = [sys.executable, "-c", "from handover_drake.evaluation.benchmarks import malloc_in_use; print(malloc_in_use())"]
    plain = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    assert subprocess.run(probe, env=plain, capture_output=True, text=True).stdout.strip() == "system"
    libraries = glob.glob("/usr/lib/*/libjemalloc.so.2")
    if libraries:
        preloaded = {**plain, "LD_PRELOAD": libraries[0]}
        assert subprocess.run(probe, env=preloaded, capture_output=True, text=True).stdout.strip() == "jemalloc"
