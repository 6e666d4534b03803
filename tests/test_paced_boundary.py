"""The controller paced by the arms' status (as ``handover-drake control`` runs it on real arms),
with the station as a second Simulator and a faulty bus between them: statuses late, jittered,
duplicated or out of order, motion-capture frames late (``hardware/paced_loopback.py``)."""

from __future__ import annotations

import dataclasses
import json

import pytest

from handover_drake import cli
from handover_drake.errors import InputError
from handover_drake.handover.scenario import load_handover
from handover_drake.hardware.faulty_link import LinkFault
from handover_drake.hardware.paced_loopback import simulate_paced_loopback


def _bounded(metrics) -> None:
    """Every command the controller sent was finite and within the effort limits."""
    assert metrics["commands"] >= 2 * metrics["ticks"] > 0
    assert metrics["commands_finite"] and metrics["command_torque_max_ratio"] <= 1.0 + 1e-12


@pytest.fixture(scope="module")
def clean():
    return simulate_paced_loopback(load_handover()).metrics


def test_paced_by_status_hands_over_as_in_process(clean):
    """No fault: one tick per status, none stale or late, the box handed over and placed."""
    assert clean["handed_over"] and not clean["dropped"] and clean["placed_error_m"] < 0.005
    assert clean["ticks"] == 14000 and clean["stale_status"] == 0 and clean["late_status"] == 0
    assert clean["late_ticks"] == 0 and clean["status_gap_ms_max"] == pytest.approx(1.0)
    _bounded(clean)


def test_short_faults_at_the_boundary_leave_the_hand_over_as_it_was(clean):
    """Stalls of 2 ms (free space) and 5 ms (at the first touch), ±0.3 ms jitter through the
    grasp, 0.5 s of duplicated statuses and 0.5 s of swapped pairs: the duplicates and the
    overtaken statuses run no tick (exactly one stale status each), no status is late enough
    for a hold, and the hand-over succeeds as without faults."""
    faults = [LinkFault("IIWA_STATUS", 2.0, 2.05, delay=0.002), LinkFault("IIWA_STATUS", 3.25, 3.30, delay=0.005),
              LinkFault("IIWA_STATUS", 3.5, 4.5, jitter=0.0003), LinkFault("IIWA_STATUS", 6.0, 6.5, duplicate=True),
              LinkFault("IIWA_STATUS", 7.0, 7.5, reorder=True)]
    m = simulate_paced_loopback(load_handover(), faults=faults, resolution=1e-4).metrics
    assert m["handed_over"] and not m["dropped"] and m["false_contact_s"] == 0.0
    assert abs(m["placed_error_m"] - clean["placed_error_m"]) < 0.002
    assert m["stale_status"] == 500 + 250
    assert m["status_gap_ms_max"] == pytest.approx(6.0, abs=0.7)  # the 5 ms stall, jitter aside
    assert 5.0 <= m["status_latency_ms_max"] <= 5.0 + 0.7 and m["late_ticks"] == 0
    _bounded(m)


def test_twenty_ms_late_status_in_free_space_and_late_frames_at_the_grasp_are_ridden_out():
    """Statuses 20 ms late for 0.2 s of the approach: the guard holds while they are late
    (``max_status_latency``), then the approach resumes; frames 20 ms late through the first
    touch: the criterion reads them late.  The hand-over still succeeds."""
    faults = [LinkFault("IIWA_STATUS", 2.0, 2.2, delay=0.02), LinkFault("OPTITRACK", 3.2, 3.4, delay=0.02)]
    m = simulate_paced_loopback(load_handover(), faults=faults).metrics
    assert m["status_latency_ms_max"] == pytest.approx(20.0, abs=0.1)
    assert 190 <= m["late_ticks"] <= 230 and m["late_status"] >= 1
    assert m["handed_over"] and not m["dropped"] and m["placed_error_m"] < 0.005
    _bounded(m)


def test_twenty_ms_late_status_while_carrying_keeps_the_commands_bounded():
    """The hard case (a known limit, docs/design.md): statuses 20 ms late for 0.2 s of the
    carry.  The guard holds (the last command) for as long; the commands stay finite and within
    the effort limits, whatever the arms do after it."""
    scenario = dataclasses.replace(load_handover(), duration=5.6)
    m = simulate_paced_loopback(scenario, faults=[LinkFault("IIWA_STATUS", 5.0, 5.2, delay=0.02)]).metrics
    assert 190 <= m["late_ticks"] <= 230
    _bounded(m)


def test_a_bad_link_fault_is_a_one_line_error():
    with pytest.raises(InputError, match=r"LinkFault on IIWA_STATUS: end must be > start, got \[2.0, 1.0\]"):
        LinkFault("IIWA_STATUS", 2.0, 1.0)


def test_run_lcm_loopback_paced_by_status_reports_the_loop(capsys):
    """``run --lcm-loopback --paced-by-status --json``: the controller's loop summary (ticks,
    deadline misses, tick times) beside the hand-over's metrics, one tick per status."""
    assert cli.main(["run", "--lcm-loopback", "--paced-by-status", "--duration", "0.3", "--json", "--quiet"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["ticks"] == 300 and metrics["stale_status"] == 0
    assert 0 <= metrics["missed_deadlines"] <= metrics["ticks"]
    assert 0 < metrics["tick_us_p50"] <= metrics["tick_us_p99"] <= metrics["tick_us_max"]
    assert metrics["realtime_factor"] > 0
