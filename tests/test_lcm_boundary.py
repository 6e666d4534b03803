"""The LCM boundary: message bindings, the boundary's systems, faults, and the loopback hand-over.

Everything runs on in-process ``memq://`` buses; the loopback hand-over runs with
``DRAKE_ALLOW_NETWORK=none``.
"""

import dataclasses
import math
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator

from handover_drake import handover
from handover_drake.hardware import lcm_messages
from handover_drake.hardware.command_guard import CommandGuard
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.gravity_torques import GravityTorques
from handover_drake.hardware.iiwa_status_monitor import IiwaStatusMonitor
from handover_drake.hardware.optitrack_box_receiver import OptitrackBoxReceiver
from handover_drake.hardware.optitrack_frame_sender import OptitrackFrameSender
from handover_drake.hardware.optitrack_hand_receiver import OptitrackHandReceiver
from handover_drake.scene import iiwa_facts
from handover_drake.scene.controller_plant import make_arms_plant
from handover_drake.scene.plant import SceneConfig


# --- messages -------------------------------------------------------------------------------


def test_generated_optitrack_messages_have_the_wire_format_of_plain_lcm_gen(tmp_path):
    ours = lcm_messages.optitrack()
    lcm_messages.generate(tmp_path, package_prefix=None)
    sys.path.insert(0, str(tmp_path))
    try:
        import optitrack as plain  # noqa: the plain lcm-gen output, as a real driver would use it
    finally:
        sys.path.remove(str(tmp_path))
    for name in ("optitrack_frame_t", "optitrack_rigid_body_t", "optitrack_marker_set_t"):
        assert getattr(ours, name)._get_packed_fingerprint() == getattr(plain, name)._get_packed_fingerprint()
    frame = ours.optitrack_frame_t()
    frame.utime = 123
    assert plain.optitrack_frame_t.decode(frame.encode()).utime == 123


def _frame_from(sender, pose, markers, t, hand=None):
    context = sender.CreateDefaultContext()
    context.SetTime(t)
    sender.GetInputPort("box_pose_measured").FixValue(context, pose)
    sender.GetInputPort("marker_positions_measured").FixValue(context, markers)
    if hand is not None:
        sender.GetInputPort("hand_position_measured").FixValue(context, hand)
    return sender.get_output_port().Eval(context)


def _receive(receiver, frames_by_time, outputs=("box_pose_measured", "marker_positions_measured", "mocap_ok")):
    """Step the receiver over (t, frame) pairs; returns its outputs after each tick."""
    context = receiver.CreateDefaultContext()
    context.SetTime(0.5 / 240)  # between two ticks: each AdvanceTo below crosses exactly one
    simulator = Simulator(receiver, context)
    out = []
    for t, frame in frames_by_time:
        encoded = type(frame).decode(frame.encode())  # across the wire
        receiver.get_input_port().FixValue(simulator.get_mutable_context(), AbstractValue.Make(encoded))
        simulator.AdvanceTo(t + 1e-6)
        c = simulator.get_context()
        out.append(tuple(receiver.GetOutputPort(n).Eval(c).copy()
                         for n in outputs))
    return out


def test_a_box_frame_crosses_the_wire_in_float32_precision_and_a_lost_one_is_missing():
    sender = OptitrackFrameSender(rigid_body_id=7, rate=240.0)
    receiver = OptitrackBoxReceiver(rigid_body_id=7, rate=240.0, timeout=0.05)
    q = np.array([0.9, 0.1, -0.3, 0.2])
    pose = np.concatenate([q / np.linalg.norm(q), [0.51, -0.02, 0.36]])
    markers = np.array([0.5, 0.15, 0.36, 0.52, -0.19, 0.35])
    good = _frame_from(sender, pose, markers, 1 / 240)
    lost = _frame_from(sender, np.full(7, np.nan), np.full(6, np.nan), 2 / 240)
    assert lost.rigid_bodies[0].params & 1 == 0
    (p1, m1, ok1), (p2, m2, ok2), (p3, m3, ok3) = _receive(
        receiver, [(1 / 240, good), (2 / 240, lost), (3 / 240, lost)])
    np.testing.assert_allclose(p1, pose, atol=1e-7)  # float32 on the wire
    np.testing.assert_allclose(m1, markers, atol=1e-7)
    assert ok1[0] == 1.0
    assert np.all(np.isnan(p2)) and np.all(np.isnan(m2)) and ok2[0] == 1.0  # still fresh: 4 ms old
    assert np.all(np.isnan(p3))


def test_an_old_frame_is_not_a_new_sample_and_mocap_goes_stale_after_the_timeout():
    sender = OptitrackFrameSender(rigid_body_id=1, rate=240.0)
    receiver = OptitrackBoxReceiver(rigid_body_id=1, rate=240.0, timeout=0.05)
    frame = _frame_from(sender, np.array([1.0, 0, 0, 0, 0.5, 0, 0.3]), np.zeros(6), 1 / 240)
    ticks = [(k / 240, frame) for k in range(1, 20)]  # the same frame, never replaced
    outputs = _receive(receiver, ticks)
    assert not np.any(np.isnan(outputs[0][0]))
    assert all(np.all(np.isnan(o[0])) for o in outputs[1:])
    fresh = [o[2][0] for o in outputs]
    assert fresh[0] == 1.0 and fresh[-1] == 0.0  # 18 ticks = 75 ms without a sample
    assert fresh.index(0.0) == 12  # 12 ticks after it (50 ms + 1 µs), the sample is too old


def test_a_frame_without_the_box_body_is_a_missing_sample():
    sender = OptitrackFrameSender(rigid_body_id=3, rate=240.0)
    receiver = OptitrackBoxReceiver(rigid_body_id=4, rate=240.0, timeout=0.05)
    frame = _frame_from(sender, np.array([1.0, 0, 0, 0, 0.5, 0, 0.3]), np.zeros(6), 1 / 240)
    assert np.all(np.isnan(_receive(receiver, [(1 / 240, frame)])[0][0]))


def test_the_takers_hand_is_a_second_rigid_body_and_a_lost_hand_is_missing():
    sender = OptitrackFrameSender(rigid_body_id=1, rate=240.0, hand_rigid_body_id=2)
    hand = OptitrackHandReceiver(rigid_body_id=2, rate=240.0)
    box = OptitrackBoxReceiver(rigid_body_id=1, rate=240.0, timeout=0.05)
    pose, markers = np.array([1.0, 0, 0, 0, 0.5, 0, 0.3]), np.zeros(6)
    seen = _frame_from(sender, pose, markers, 1 / 240, hand=[0.68, 0.01, 0.46])
    lost = _frame_from(sender, pose, markers, 2 / 240, hand=[np.nan] * 3)
    assert [b.id for b in seen.rigid_bodies] == [1, 2] and seen.num_rigid_bodies == 2
    (h1,), (h2,) = _receive(hand, [(1 / 240, seen), (2 / 240, lost)], outputs=("position_measured",))
    np.testing.assert_allclose(h1, [0.68, 0.01, 0.46], atol=1e-7)
    assert np.all(np.isnan(h2))
    np.testing.assert_allclose(_receive(box, [(1 / 240, lost)])[0][0], pose, atol=1e-7)  # the box is still seen
    with pytest.raises(ValueError, match="must differ"):
        OptitrackFrameSender(rigid_body_id=1, rate=240.0, hand_rigid_body_id=1)


# --- gravity, torque mode -------------------------------------------------------------------


def test_gravity_compensation_is_drakes_inverse_dynamics_at_rest_and_the_two_sides_cancel():
    arms = make_arms_plant(SceneConfig())
    plant = arms.plant
    remove, add = GravityTorques(arms, -1.0), GravityTorques(arms, +1.0)
    rng = np.random.default_rng(3)
    context = plant.CreateDefaultContext()
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 14)
        tau = rng.normal(0, 20, 14)
        state = np.concatenate([q, rng.normal(0, 1, 14)])
        plant.SetPositions(context, q)
        plant.SetVelocities(context, np.zeros(14))
        # Oracle: the torque that holds the arms still, from Drake's inverse dynamics with the
        # plant's force elements (gravity) applied.
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, forces)
        hold = plant.CalcInverseDynamics(context, np.zeros(14), forces)
        assert np.abs(hold).max() > 1.0  # gravity matters in these poses
        np.testing.assert_allclose(remove.gravity_compensation(q), hold, atol=1e-9)
        sent = _eval(remove, tau=tau, arm_state=state)
        np.testing.assert_allclose(sent, tau - hold, atol=1e-9)
        np.testing.assert_allclose(_eval(add, tau=sent, arm_state=state), tau, atol=1e-9)


def _eval(system, port="tau", **inputs):
    context = system.CreateDefaultContext()
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    return system.GetOutputPort(port).Eval(context)


# --- status monitor -------------------------------------------------------------------------


def _monitor_run(samples, timeout=0.05):
    """Feed (time, stamp, q, v, tau) per 1 ms tick; returns (state, status_ok, rejected) after each."""
    q0 = np.full(7, 0.1)
    monitor = IiwaStatusMonitor("test", LcmBoundaryConfig(status_timeout=timeout), 1e-3, q0)
    context = monitor.CreateDefaultContext()
    context.SetTime(0.5e-3)  # between two ticks: each AdvanceTo below crosses exactly one
    simulator = Simulator(monitor, context)
    out = []
    for t, stamp, q, v, tau in samples:
        c = simulator.get_mutable_context()
        for name, value in (("time_measured", [stamp]), ("position_measured", q), ("velocity_estimated", v),
                            ("torque_measured", tau)):
            monitor.GetInputPort(name).FixValue(c, np.asarray(value, dtype=float))
        simulator.AdvanceTo(t + 1e-6)
        c = simulator.get_context()
        out.append(tuple(monitor.GetOutputPort(n).Eval(c).copy() for n in ("state", "status_ok", "rejected")))
    return out


def test_status_monitor_starts_at_the_initial_position_not_ok_and_accepts_a_valid_status():
    q = np.linspace(-0.5, 0.5, 7)
    out = _monitor_run([(0.001, 0.0, np.zeros(7), np.zeros(7), np.zeros(7)),   # nothing yet (stamp 0)
                        (0.002, 0.002, q, np.full(7, 0.2), np.full(7, 3.0))])
    np.testing.assert_array_equal(out[0][0][:7], np.full(7, 0.1))
    assert out[0][1][0] == 0.0
    np.testing.assert_array_equal(out[1][0], np.concatenate([q, np.full(7, 0.2)]))
    assert out[1][1][0] == 1.0


@pytest.mark.parametrize("bad", ["nan", "position", "velocity", "torque"])
def test_status_monitor_rejects_a_non_finite_or_out_of_range_status(bad):
    q, v, tau = np.zeros(7), np.zeros(7), np.zeros(7)
    bad_q, bad_v, bad_tau = q.copy(), v.copy(), tau.copy()
    if bad == "nan":
        bad_q[3] = np.nan
    elif bad == "position":
        bad_q[1] = iiwa_facts.position_limits()[1][1] + 0.2
    elif bad == "velocity":
        bad_v[0] = -2.0 * iiwa_facts.velocity_limits()[0]
    else:
        bad_tau[6] = 2.0 * iiwa_facts.effort_limits()[6]
    out = _monitor_run([(0.001, 0.001, q + 0.3, v, tau), (0.002, 0.002, bad_q, bad_v, bad_tau)])
    np.testing.assert_array_equal(out[1][0], out[0][0])  # the last good status is kept
    assert out[1][2][0] == 1.0 and np.all(np.isfinite(out[1][0]))


def test_status_monitor_goes_stale_when_no_new_status_arrives():
    q = np.zeros(7)
    samples = [(0.001, 0.001, q, q, q)] + [(k * 1e-3, 0.001, q, q, q) for k in range(2, 60)]
    ok = [o[1][0] for o in _monitor_run(samples)]
    assert ok[0] == 1.0 and ok[-1] == 0.0
    assert ok.index(0.0) == 50  # t = 52 ms: the status of t = 1 ms is more than 50 ms old


# --- command guard --------------------------------------------------------------------------


ARMS = make_arms_plant(SceneConfig())


def _guard(inputs_by_tick, hold_stiffness=100.0):
    guard = CommandGuard(ARMS.plant, LcmBoundaryConfig(command_period=1e-3, hold_stiffness=hold_stiffness))
    context = guard.CreateDefaultContext()
    context.SetTime(-0.5e-3)  # each AdvanceTo below crosses exactly one tick, the first at t = 0
    simulator = Simulator(guard, context)
    out = []
    for k, inputs in enumerate(inputs_by_tick):
        c = simulator.get_mutable_context()
        for name, value in inputs.items():
            guard.GetInputPort(name).FixValue(c, np.asarray(value, dtype=float))
        simulator.AdvanceTo(k * 1e-3 + 1e-6)
        c = simulator.get_context()
        out.append((guard.GetOutputPort("tau").Eval(c).copy(), guard.GetOutputPort("holding").Eval(c)[0]))
    return out


LIMITS = np.tile(iiwa_facts.effort_limits(), 2)


def _inputs(tau, mode=0.0, status=(1.0, 1.0), mocap=1.0, q=None, v=None):
    q = np.zeros(14) if q is None else q
    v = np.zeros(14) if v is None else v
    return {"tau": tau, "mode": [mode], "status_ok": list(status), "mocap_ok": [mocap],
            "arm_state": np.concatenate([q, v])}


def test_guard_passes_fresh_commands_clamped_to_the_effort_limits():
    tau = np.linspace(-500, 500, 14)
    (out, holding), = _guard([_inputs(tau)])
    np.testing.assert_array_equal(out, np.clip(tau, -LIMITS, LIMITS))
    assert holding == 0.0 and np.any(np.abs(tau) > LIMITS)


def test_guard_in_contact_keeps_the_last_squeeze_when_mocap_is_lost():
    squeeze = np.full(14, 12.0)
    out = _guard([_inputs(squeeze, mode=1.0), _inputs(squeeze, mode=1.0),
                  _inputs(np.full(14, -40.0), mode=1.0, mocap=0.0), _inputs(np.full(14, -40.0), mode=1.0, mocap=0.0),
                  _inputs(np.full(14, 3.0), mode=1.0)])
    np.testing.assert_array_equal(out[2][0], squeeze)
    np.testing.assert_array_equal(out[3][0], squeeze)
    assert out[3][1] == 1.0
    np.testing.assert_array_equal(out[4][0], np.full(14, 3.0))  # fresh again: the hold ends
    assert out[4][1] == 0.0


def test_guard_in_free_space_holds_position_and_without_status_sends_zero():
    q_hold = np.linspace(0.1, 1.4, 14)
    moved = q_hold + 0.01
    v = np.full(14, 0.05)
    out = _guard([_inputs(np.ones(14), q=q_hold),
                  _inputs(np.ones(14), mocap=0.0, q=q_hold),          # hold begins here, at q_hold
                  _inputs(np.ones(14), mocap=0.0, q=moved, v=v),      # pulled back to q_hold
                  _inputs(np.ones(14), status=(0.0, 1.0), mocap=0.0, q=moved, v=v)])
    context = ARMS.plant.CreateDefaultContext()
    ARMS.plant.SetPositions(context, moved)
    expected = ARMS.plant.CalcMassMatrix(context) @ (100.0 * (q_hold - moved) - 20.0 * v)
    np.testing.assert_allclose(out[2][0], expected, rtol=1e-12)
    np.testing.assert_array_equal(out[3][0][:7], np.zeros(7))         # left status lost: zero torque
    np.testing.assert_allclose(out[3][0][7:], expected[7:], rtol=1e-12)


def test_guard_never_sends_a_non_finite_command():
    nan = np.full(14, np.nan)
    out = _guard([_inputs(np.ones(14), mode=1.0), _inputs(nan, mode=1.0), _inputs(nan, mode=0.0),
                  _inputs(np.full(14, np.inf), mode=0.0, q=np.full(14, np.nan))])
    for tau, _ in out:
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= LIMITS)
    np.testing.assert_array_equal(out[1][0], np.ones(14))  # contact: the last good command
    assert out[1][1] == 1.0


# --- closed loop over the bus ---------------------------------------------------------------

ENV = dict(os.environ, DRAKE_ALLOW_NETWORK="none")
SUITE_NETWORK_SETTING = os.environ.get("DRAKE_ALLOW_NETWORK")


def _no_network():
    """Worker initializer: the runs need no network at all (not even Meshcat).  Only workers
    set it: the test process keeps its setting for the Meshcat tests."""
    os.environ["DRAKE_ALLOW_NETWORK"] = "none"


def _workers(count=2):
    return ProcessPoolExecutor(max_workers=count, initializer=_no_network)


def _loopback(job):
    """(seed, duration, config overrides, mocap overrides) -> metrics and a few logs, in a worker."""
    from handover_drake.hardware.loopback import simulate_lcm_loopback

    seed, duration, config, mocap = job
    scenario = dataclasses.replace(handover.load_handover(), seed=seed, duration=duration)
    scenario.mocap = dataclasses.replace(scenario.mocap, **mocap)
    result = simulate_lcm_loopback(scenario, LcmBoundaryConfig(**config), show_progress=False)
    keep = ("holding", "mode", "box_state", "paddle_positions", "tau_command", "paddle_in_contact")
    return result.metrics, result.t, {k: result.logs[k] for k in keep}


def _in_process(seed):
    return handover.simulate_handover(dataclasses.replace(handover.load_handover(), seed=seed),
                                      show_progress=False).metrics


@pytest.fixture(scope="module")
def full_runs():
    """The default hand-over, seed 0, in process and over the LCM loopback, side by side."""
    with _workers() as pool:
        in_process = pool.submit(_in_process, 0)
        loopback = pool.submit(_loopback, (0, 14.0, {}, {}))
        return in_process.result(), loopback.result()


def test_the_loopback_hand_over_succeeds_and_matches_the_in_process_run(full_runs):
    reference, (metrics, _, logs) = full_runs
    assert metrics["transport"] == "lcm"
    assert metrics["handed_over"] and not metrics["dropped"]
    assert metrics["placed_error_m"] < 0.03 and metrics["tilt_deg"] < 5.0
    assert metrics["switches_to_contact"] == 1 and metrics["switches_to_free"] == 1
    assert metrics["false_contact_s"] == 0.0
    # Tolerances: the bus adds a sample of motion-capture latency (4.2 ms) and up to 2 ms of
    # status and command latency; detection and release move by at most two mocap samples.
    assert abs(metrics["detection_delay_s"] - reference["detection_delay_s"]) <= 2 / 240 + 1e-9
    assert abs(metrics["release_delay_s"] - reference["release_delay_s"]) <= 2 / 240 + 1e-9
    assert abs(metrics["first_contact_time_s"] - reference["first_contact_time_s"]) <= 2 / 240 + 1e-9
    assert abs(metrics["placed_error_m"] - reference["placed_error_m"]) <= 1e-3
    # A command is applied within one 1 kHz period after it is sent (plus the microsecond at
    # which the Simulator handles a message).
    assert 0.0 <= metrics["command_latency_ms"] <= 1.0 + 1e-6
    assert metrics["command_latency_max_ms"] <= 1.0 + 0.01
    # The only hold is the start, before the first status and frame arrive.
    assert metrics["holds"] == 1 and np.count_nonzero(logs["holding"][0] > 0.5) <= 3


def _hold_runs():
    """Short runs in free space with a fault at 0.4-0.5 s (the person is still walking)."""
    jobs = [(0, 0.8, {"station_status_blackouts": [[0.4, 0.5]]}, {}),
            (0, 0.8, {"station_status_nan_windows": [[0.4, 0.402]]}, {}),
            (0, 0.8, {}, {"forced_dropouts": [[0.4, 0.5]]})]
    with _workers() as pool:
        return list(pool.map(_loopback, jobs))


@pytest.fixture(scope="module")
def fault_runs():
    return dict(zip(("status_blackout", "nan_status", "mocap_blackout"), _hold_runs()))


@pytest.fixture(scope="module")
def contact_blackout_run(full_runs):
    """A 100 ms mocap blackout 0.7 s after the switch to contact (the person is letting go)."""
    _, (metrics, _, _) = full_runs
    start = round(metrics["first_contact_time_s"] + 0.7, 3)
    with _workers(1) as pool:
        return start, pool.submit(_loopback, (0, start + 0.5, {}, {"forced_dropouts": [[start, start + 0.1]]})).result()


def _hold_window(t, holding):
    held = t[holding[0] > 0.5]
    return held[held > 0.1]  # ignore the start-up hold


def test_a_status_blackout_makes_the_controller_hold_then_resume(fault_runs):
    metrics, t, logs = fault_runs["status_blackout"]
    held = _hold_window(t, logs["holding"])
    assert held.size and 0.449 <= held[0] <= 0.46 and held[-1] <= 0.51  # stale after 50 ms
    assert metrics["holds"] == 2 and metrics["status_rejected"] == 0
    # The arms stay put while nothing is commanded but gravity compensation (zero torque).
    paddles = logs["paddle_positions"]
    inside = (t >= held[0]) & (t <= held[-1])
    assert np.ptp(paddles[:, inside], axis=1).max() < 0.01


def test_a_nan_status_is_rejected_and_never_reaches_a_command(fault_runs):
    metrics, t, logs = fault_runs["nan_status"]
    assert metrics["status_rejected"] >= 2 * 2  # at least two bad statuses per arm, all rejected
    assert metrics["holds"] == 1  # two bad statuses in a row are not a 50 ms blackout
    assert np.all(np.isfinite(logs["tau_command"]))
    assert np.all(np.abs(logs["tau_command"]) <= LIMITS[:, None])


def test_a_mocap_blackout_makes_the_controller_hold_in_free_space(fault_runs):
    metrics, t, logs = fault_runs["mocap_blackout"]
    held = _hold_window(t, logs["holding"])
    assert held.size and 0.449 <= held[0] <= 0.46 and held[-1] <= 0.51
    assert metrics["holds"] == 2 and metrics["status_rejected"] == 0
    inside = (t >= held[0]) & (t <= held[-1])
    assert np.ptp(logs["paddle_positions"][:, inside], axis=1).max() < 0.005  # held in place


def test_a_mocap_blackout_in_contact_keeps_the_squeeze_and_the_box(contact_blackout_run, full_runs):
    start, (metrics, t, logs) = contact_blackout_run
    _, (_, t_nominal, nominal) = full_runs
    held = _hold_window(t, logs["holding"])
    # Stale 50 ms after the last frame sent before the blackout (the 240 Hz grid's last sample
    # before ``start``, which the run's contact time places anywhere within a period), seen
    # within three periods after that: the frame's hop over the bus, the controller's check of
    # its age at its next frame time, and the 240 Hz log.
    period = 1.0 / 240.0
    last_frame = (math.ceil(start / period - 1e-9) - 1) * period
    assert held.size and last_frame + 0.05 <= held[0] <= last_frame + 0.05 + 3.5 * period
    # ... and released once frames arrive again: the first after the blackout, within the same
    # periods.
    first_frame_after = math.ceil((start + 0.1) / period - 1e-9) * period
    assert held[-1] <= first_frame_after + 2.5 * period
    mode = logs["mode"][0]
    assert np.all(mode[(t >= start) & (t <= start + 0.2)] > 0.5)  # still in contact mode
    assert metrics["switches_to_contact"] == 1 and metrics["switches_to_free"] == 0
    # The box moves as it does without the blackout (it settles into the paddles as the person
    # lets go), and both paddles keep touching it.
    window = (t >= start - 0.05) & (t <= start + 0.5)
    nominal_z = np.interp(t[window], t_nominal, nominal["box_state"][6])
    assert np.abs(logs["box_state"][6][window] - nominal_z).max() < 0.002
    assert np.all(logs["paddle_in_contact"][:, window] > 0.5)
    assert metrics["status_rejected"] == 0


def _take(over_lcm):
    """diagrams/handover_take.yaml, seed 0, in process or over the loopback: the take's metrics
    and when the pull began and the take was detected."""
    from handover_drake.hardware.loopback import simulate_lcm_loopback
    from handover_drake.paths import DIAGRAMS_DIR

    scenario = handover.load_handover(DIAGRAMS_DIR / "handover_take.yaml")
    result = (simulate_lcm_loopback(scenario, show_progress=False) if over_lcm
              else handover.simulate_handover(scenario, show_progress=False))
    t, logs = result.t, result.logs
    first = lambda name: float(t[np.flatnonzero(logs[name][0] > 0.5)[0]])  # noqa: E731
    return result.metrics, first("pulling"), first("take")


def test_a_take_over_the_lcm_loopback_releases_on_the_pull_as_in_process():
    """The take-away across the boundary: the robots signal that they present on
    HANDOVER_PRESENTING, the taker's hand markers arrive as a second rigid body in
    OPTITRACK_FRAMES, and the controller releases on the pull as the in-process run does."""
    with _workers() as pool:
        in_process, (metrics, onset, detected) = pool.map(_take, (False, True))
    reference, reference_onset, reference_detected = in_process
    assert metrics["transport"] == "lcm" and metrics["taker_action"] == "take"
    assert metrics["taken"] and metrics["released"] and not metrics["false_release"] and not metrics["dropped"]
    assert onset < detected < onset + 0.5  # released on the pull, never before it
    # The bus adds a motion-capture sample of latency and up to 2 ms of status and command
    # latency: the detection and the release move by at most three samples.
    assert abs((detected - onset) - (reference_detected - reference_onset)) <= 3 / 240 + 1e-9
    assert abs(metrics["take_release_delay_s"] - reference["take_release_delay_s"]) <= 3 / 240 + 1e-9
    assert metrics["peak_resistance_n"] == pytest.approx(reference["peak_resistance_n"], abs=3.0)


def test_run_lcm_loopback_prints_the_transport_and_latency(tmp_path):
    out = subprocess.run([sys.executable, "-m", "handover_drake.cli", "run", "--lcm-loopback", "--duration", "0.3",
                          "--json", "--quiet"], capture_output=True, text=True, env=ENV, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    import json

    metrics = json.loads(out.stdout)
    assert metrics["transport"] == "lcm" and math.isfinite(metrics["command_latency_ms"])


@pytest.mark.parametrize("side", ["control", "station"])
def test_each_side_runs_alone_on_a_bus(side, tmp_path):
    # Alone on an in-process bus nobody else hears: the controller, paced by the arms' status,
    # never ticks and stops after its idle timeout; the station's arms stay in gravity
    # compensation.  A real bus is the same call with its URL.
    pacing = ["--idle-timeout", "0.2"] if side == "control" else ["--realtime-rate", "0"]
    out = subprocess.run([sys.executable, "-m", "handover_drake.cli", side, "--lcm", "memq://", "--duration", "0.05",
                          *pacing, "--quiet"], capture_output=True, text=True, env=ENV, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    import json

    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["side"] == side
    if side == "control":
        assert report["ticks"] == 0 and report["controller_time_s"] == 0.0 and "no arm status" in out.stderr
    else:
        assert report["sim_time_s"] == 0.05


def test_a_bad_boundary_setting_is_a_one_line_error(tmp_path):
    bad = tmp_path / "lcm.yaml"
    bad.write_text("status_timeout: 0\n")
    out = subprocess.run([sys.executable, "-m", "handover_drake.cli", "control", "--lcm", "memq://", "--lcm-config",
                          str(bad), "--duration", "0.01"], capture_output=True, text=True, env=ENV, cwd=tmp_path)
    assert out.returncode == 2
    line, = out.stderr.strip().splitlines()
    assert line == f"handover-drake control: error: {bad}: LcmBoundaryConfig.status_timeout must be > 0, got 0.0"


def test_the_test_process_keeps_its_network_setting(full_runs, fault_runs, contact_blackout_run):
    # The loopback workers set DRAKE_ALLOW_NETWORK=none for themselves only; the Meshcat tests
    # after this file need the suite's own setting.
    assert os.environ.get("DRAKE_ALLOW_NETWORK") == SUITE_NETWORK_SETTING
