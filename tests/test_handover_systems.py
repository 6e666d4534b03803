"""MocapSensor, HumanCarrier and the contact monitor on their own."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from handover_drake.handover.human_carrier import HumanCarrier, minimum_jerk
from handover_drake.handover.config import CarrierConfig
from handover_drake.sensing.config import MocapConfig
from handover_drake.sensing.mocap_sensor import MocapSensor

from conftest import contact_truth, mocap_without_dropouts

MARKERS = [[0.0, 0.0125, 0.0], [0.0, -0.0125, 0.0]]
GRASPS = [[0.0, 0.1825, 0.0], [0.0, -0.1825, 0.0]]
BOX_STATE = np.array([1.0, 0, 0, 0, 0.5, 0.1, 0.4] + [0.0] * 6)


def _run_mocap(paddles, duration=2.0, seed=0, **kwargs):
    builder = DiagramBuilder()
    mocap = builder.AddSystem(MocapSensor(mocap_without_dropouts(**kwargs), MARKERS, GRASPS, seed=seed))
    box = builder.AddSystem(ConstantVectorSource(BOX_STATE))
    paddle_source = builder.AddSystem(ConstantVectorSource(np.asarray(paddles, dtype=float)))
    builder.Connect(box.get_output_port(), mocap.GetInputPort("box_state"))
    builder.Connect(paddle_source.get_output_port(), mocap.GetInputPort("paddle_positions"))
    logs = {name: LogVectorOutput(mocap.GetOutputPort(name), builder, 1 / 240) for name in ("marker_positions_measured", "valid", "box_pose_measured")}
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return {name: log.FindLog(context) for name, log in logs.items()}


FAR = [0.5, 0.9, 0.4, 0.5, -0.7, 0.4]
TOUCHING = [0.5, 0.1 + 0.1825, 0.4, 0.5, 0.1 - 0.1825, 0.4]


def test_mocap_markers_are_inside_the_box_with_independent_noise():
    logs = _run_mocap(FAR, noise_std=0.002)
    markers = logs["marker_positions_measured"].data()[:, 2:]
    truth = np.array([0.5, 0.1125, 0.4, 0.5, 0.0875, 0.4])[:, None]
    error = markers - truth
    assert np.abs(error.mean(axis=1)).max() < 0.0005
    assert np.std(error, axis=1) == pytest.approx(np.full(6, 0.002), rel=0.12)
    # Each marker is triangulated on its own: the two markers' errors are uncorrelated ...
    assert abs(np.corrcoef(error[1], error[4])[0, 1]) < 0.1
    # ... and the pose fit's position error is their mean.
    pose = logs["box_pose_measured"].data()[4:, 2:]
    np.testing.assert_allclose(pose - BOX_STATE[4:7, None], 0.5 * (error[:3] + error[3:]), atol=1e-12)
    assert np.all(logs["valid"].data()[0, 2:] == 1.0)


def test_mocap_dropouts_rise_near_the_paddles_and_forced_windows_blank():
    kwargs = dict(dropout_probability=0.01, occluded_dropout_probability=0.4, occlusion_distance=0.1)
    far = _run_mocap(FAR, duration=4.0, **kwargs)["valid"].data()[0, 2:]
    near = _run_mocap(TOUCHING, duration=4.0, **kwargs)["valid"].data()[0, 2:]
    assert np.mean(far == 0) == pytest.approx(0.01, abs=0.01)
    assert np.mean(near == 0) == pytest.approx(0.4, abs=0.05)
    logs = _run_mocap(FAR, duration=1.0, forced_dropouts=[[0.5, 0.6]])
    t = logs["valid"].sample_times()
    blank = (t > 0.51) & (t < 0.6)
    assert np.all(logs["valid"].data()[0, blank] == 0)
    assert np.all(np.isnan(logs["marker_positions_measured"].data()[:, blank]))
    assert np.all(logs["valid"].data()[0, (t > 0.62)] == 1)


def test_mocap_outliers_are_far_and_rare():
    logs = _run_mocap(FAR, duration=4.0, noise_std=0.001, outlier_probability=0.05, outlier_magnitude=0.05)
    markers = logs["marker_positions_measured"].data()[:, 2:].reshape(2, 3, -1)
    truth = np.array([[0.5, 0.1125, 0.4], [0.5, 0.0875, 0.4]])[:, :, None]
    error = np.linalg.norm(markers - truth, axis=1)  # per marker
    wrong = error > 0.03
    assert np.mean(wrong.any(axis=0)) == pytest.approx(0.05, abs=0.015)
    assert not np.any(wrong.all(axis=0)), "an outlier hits one marker"
    assert np.all(np.abs(error[wrong] - 0.05) < 0.006)


def test_mocap_takes_its_numbers_from_the_config():
    """One place for each default: a sensor built from ``MocapConfig()`` loses samples with the
    config's probabilities (far, and with both paddles on their grasp points), and a bad field is
    refused with its path, by the config's own check."""
    config = MocapConfig()
    sensor = MocapSensor(config, MARKERS, GRASPS)
    context = sensor.CreateDefaultContext()
    p_box = BOX_STATE[4:7]
    for paddles, expected in ((FAR, config.dropout_probability), (TOUCHING, config.occluded_dropout_probability)):
        sensor.GetInputPort("paddle_positions").FixValue(context, paddles)
        assert sensor.dropout_probability(context, np.eye(3), p_box) == pytest.approx(expected, abs=1e-12)
    assert (config.dropout_probability, config.occluded_dropout_probability) == (0.005, 0.05)
    with pytest.raises(ValueError, match=r"^mocap\.occlusion_distance must be > 0, got 0\.0$"):
        MocapSensor(MocapConfig(occlusion_distance=0.0), MARKERS, GRASPS)


def test_mocap_is_reproducible_per_seed():
    a = _run_mocap(FAR, seed=3)["marker_positions_measured"].data()
    b = _run_mocap(FAR, seed=3)["marker_positions_measured"].data()
    c = _run_mocap(FAR, seed=4)["marker_positions_measured"].data()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_minimum_jerk_profile():
    assert minimum_jerk(0.0) == (0.0, 0.0, 0.0) and minimum_jerk(1.0) == (1.0, 0.0, 0.0)
    s = np.linspace(0, 1, 2001)
    values = np.array([minimum_jerk(x) for x in s])
    np.testing.assert_allclose(np.gradient(values[:, 0], s), values[:, 1], atol=1e-3)
    np.testing.assert_allclose(np.gradient(values[:, 1], s)[1:-1], values[1:-1, 2], atol=1e-2)


def test_carrier_releases_only_after_steady_contact_mode():
    from pydrake.multibody.tree import BodyIndex

    person = CarrierConfig(start_position=[1.0, 0, 0.3], start_jitter=0.0, start_time=0.0, release_delay=0.2,
                           release_duration=0.5, sway_amplitude=0.0)
    carrier = HumanCarrier(person, BodyIndex(1), 2.5, [0.5, 0, 0.45])
    builder = DiagramBuilder()
    builder.AddSystem(carrier)
    box = builder.AddSystem(ConstantVectorSource(np.array([1.0, 0, 0, 0, 0.5, 0, 0.45] + [0.0] * 6)))
    builder.Connect(box.get_output_port(), carrier.GetInputPort("box_state"))
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    # Contact mode flickers (0.1 s on) at 3.0 s, then holds from 3.5 s.
    times = [0.0, 3.0, 3.1, 3.5, 10.0]
    modes = np.array([[0.0, 1.0, 0.0, 1.0, 1.0]])
    mode = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, modes)))
    builder.Connect(mode.get_output_port(), carrier.GetInputPort("mode"))
    released = LogVectorOutput(carrier.GetOutputPort("released"), builder, 0.01)
    force = LogVectorOutput(carrier.GetOutputPort("hand_force"), builder, 0.01)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(5.0)
    context = simulator.get_context()
    t = released.FindLog(context).sample_times()
    rel = released.FindLog(context).data()[0]
    fz = force.FindLog(context).data()[2]
    # Holding at the hand-over point: the person carries the weight.
    assert fz[np.searchsorted(t, 3.05)] == pytest.approx(2.5 * 9.81, rel=1e-6)
    # Release starts 0.2 s after 3.5 s and lasts 0.5 s: released from 4.2 s on.
    assert np.all(rel[t < 4.19] == 0) and np.all(rel[t > 4.21] == 1)
    assert fz[np.searchsorted(t, 3.95)] == pytest.approx(0.5 * 2.5 * 9.81, rel=0.03)
    assert np.all(fz[t > 4.21] == 0)


def test_contact_monitor_peak_sees_every_plant_step_and_holds_the_logged_steps():
    """The logged free-space force is the per-step peak, and the contact outputs hold the plant
    step of the latest 240 Hz instant: both against a brute-force read of the plant's contact
    results and the mode at every 1 ms plant step, through the default run's first touch and the
    switch to contact mode (after which the monitor stops reading for the peak)."""
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.scenario import load_handover

    built = build_handover(load_handover())
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    monitor, selector = built.systems["monitor"], built.systems["selector"]
    plant = built.scene.plant
    assert not plant.has_sampled_output_ports()  # contact results come from the current state
    root = simulator.get_context()
    context = monitor.GetMyContextFromRoot(root)
    plant_context = plant.GetMyContextFromRoot(root)
    box = plant.GetBodyByName("box", built.scene.box).index()
    paddles = [frame.body().index() for frame in built.scene.paddle_frames]
    first_step = 3120  # ms; seed 0's paddles touch at about 3.17 s and it switches at about 3.2 s
    truth, held, net, peak, contact_mode = [], [], [], [], []
    for k in range(first_step, first_step + 160):
        simulator.AdvanceTo(k * 1e-3)  # exactly the plant's step times, before that step's updates
        # What the step at k * 1 ms reads: the contact results of the current state.
        truth.append(contact_truth(plant, plant_context, box, paddles))
        held.append(monitor.GetOutputPort("contact_summary").Eval(context).copy())
        net.append(monitor.GetOutputPort("paddle_force_on_box").Eval(context).copy())
        # The one-port summary the hand-over logs is the four outputs stacked.
        np.testing.assert_array_equal(held[-1], np.concatenate(
            [monitor.GetOutputPort(name).Eval(context) for name in ("paddle_in_contact", "paddle_normal_force",
                                                                    "box_on_support", "support_normal_force")]))
        peak.append(monitor.GetOutputPort("paddle_normal_force_peak").Eval(context).copy())
        contact_mode.append(selector.GetOutputPort("mode").Eval(selector.GetMyContextFromRoot(root))[0] >= 0.5)
    truth, held, net, peak, contact_mode = (np.array(a) for a in (truth, held, net, peak, contact_mode))
    truth, truth_net = truth[:, :6], truth[:, 6:]
    assert np.abs(truth_net).max() > 1.0  # the paddles push the box: a net force to hold to
    force = truth[:, 2:4]
    assert force[~contact_mode].max() > 10.0  # the window holds the touch before the switch
    assert contact_mode[-1] and not contact_mode[0]
    assert truth[:, 0:2].max() == 1.0
    # The update at step j records what was read there, as zero when it saw contact mode (Drake
    # applies all of a step's discrete updates at once, so it sees the mode read before them).
    free_force = np.where(contact_mode[:, None], 0.0, force)
    window = 6  # the 4.17 ms of a 240 Hz log period, in 1 ms steps, plus the one it starts in
    for k in range(window, len(force)):
        # After AdvanceTo(k ms) the ring holds steps k - 6 ... k - 1.
        np.testing.assert_allclose(peak[k], free_force[k - window:k].max(axis=0), rtol=1e-12, atol=1e-12)
        # The held summary is the reading of the latest step j < k that is the last step before
        # a multiple of 1/240 s: one in (j, j + 1] ms.
        steps = first_step + np.arange(k)
        last_before_instant = np.floor(steps * 0.24 + 1e-9) + 1 <= (steps + 1) * 0.24 + 1e-9
        j = np.flatnonzero(last_before_instant)[-1]
        np.testing.assert_allclose(held[k], truth[j], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(net[k], truth_net[j], rtol=1e-12, atol=1e-12)  # read with it
    assert np.all(peak[-window:] == 0.0)  # held by u1: not read
    assert held[-1][2:4].min() > 10.0  # ... but the summary still is
    # What the hand-over's 240 Hz logs recorded: at each instant s, the reading of the last step
    # before it, the one at t with t < s <= t + 1 ms, also when s falls on a step (every 25 ms;
    # Drake publishes there before that step's updates).
    context_root = simulator.get_context()
    logged = {name: built.loggers[name].FindLog(context_root) for name in
              ("paddle_in_contact", "paddle_normal_force", "box_on_support", "support_normal_force")}
    times = logged["paddle_in_contact"].sample_times()
    recorded = np.vstack([log.data() for log in logged.values()])
    checked = on_a_step = 0
    for column, s in enumerate(times):
        step = int(np.ceil(s * 1e3 - 1e-9)) - 1  # the step at t = step ms, t < s <= t + 1 ms
        if first_step <= step < first_step + len(truth) - 1:
            np.testing.assert_allclose(recorded[:, column], truth[step - first_step], rtol=1e-12, atol=1e-12)
            checked += 1
            on_a_step += abs(s * 1e3 - round(s * 1e3)) < 1e-6
    assert checked >= 35 and on_a_step >= 5


def test_release_planner_holds_the_commanded_paddles_from_the_tick_the_release_is_seen():
    """GraspReleasePlanner: passes the planner's targets through; in the tick where
    release_command is first seen (its stage not latched yet, which the IK's simultaneous tick
    reads) its outputs are already the release's start: the commanded positions and
    orientations, zero velocity, the damped feedback -2 g xdot as acceleration, not the
    planner's (stale: the planner idles while u1 holds the box); the latched stage gives the same
    at that instant, then opens along -z."""
    from handover_drake.handover.grasp_release_planner import GraspReleasePlanner
    from handover_drake.handover.config import TaskConfig

    rng = np.random.default_rng(5)
    period, gain = 1.0 / 240.0, 10.0
    planner = GraspReleasePlanner(np.zeros(6), TaskConfig(opening=0.06), period=period, gain=gain)
    context = planner.CreateDefaultContext()
    stale = {"grasp_position_desired": rng.uniform(-1, 1, 6), "grasp_orientation_desired": np.tile([1.0, 0, 0, 0], 2),
             "grasp_velocity_desired": rng.uniform(-1, 1, 12), "grasp_acceleration_desired": rng.uniform(-1, 1, 12)}
    for name, value in stale.items():
        planner.GetInputPort(name).FixValue(context, value)
    ee_p, ee_v = rng.uniform(-1, 1, 6), rng.uniform(-0.1, 0.1, 6)
    ee_q = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])  # half turns about x, y: both paddle z = -world z
    planner.GetInputPort("end_effector_position").FixValue(context, ee_p)
    planner.GetInputPort("end_effector_velocity").FixValue(context, ee_v)
    planner.GetInputPort("end_effector_orientation").FixValue(context, ee_q)
    planner.GetInputPort("retreat_command").FixValue(context, [0.0])
    release = planner.GetInputPort("release_command")
    release.FixValue(context, [0.0])
    out = lambda name: planner.GetOutputPort(name).Eval(context).copy()  # noqa: E731
    for name, value in stale.items():
        np.testing.assert_array_equal(out(name), value)
    # The planner is needed before the release, except while the IK follows the measured arms.
    assert out("planner_idle")[0] == 0.0
    planner.GetInputPort("track_measured").FixValue(context, [1.0])
    assert out("planner_idle")[0] == 1.0
    planner.GetInputPort("track_measured").FixValue(context, [0.0])

    context.SetTime(1.0)
    release.FixValue(context, [1.0])
    expected = {"grasp_position_desired": ee_p, "grasp_orientation_desired": ee_q,
                "grasp_velocity_desired": np.zeros(12)}
    a = np.zeros(12)
    a[3:6], a[9:12] = -2.0 * gain * ee_v[:3], -2.0 * gain * ee_v[3:]
    expected["grasp_acceleration_desired"] = a
    for name, value in expected.items():
        np.testing.assert_allclose(out(name), value, rtol=0, atol=1e-12)
    # Latch (the periodic update in this tick): the same outputs at the same instant.
    state = planner.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)
    for name, value in expected.items():
        np.testing.assert_allclose(out(name), value, rtol=0, atol=1e-12)
    # From the release on, nothing reads the planner again, even if the command dropped.
    release.FixValue(context, [0.0])
    assert out("planner_idle")[0] == 1.0
    # Half-way through the opening the paddles have backed off along their -z axes.
    context.SetTime(1.5)
    away = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0])  # each paddle's -z
    np.testing.assert_allclose(out("grasp_position_desired") - ee_p, 0.5 * 0.06 * away, atol=1e-12)


def test_supervisor_phase_flags_are_state_and_follow_the_phase():
    """phase, release_command and retreat_command are state output ports (served by Drake, no
    Python call) and agree with the phase at every logged tick through the whole sequence."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from handover_drake.handover.handover_supervisor import HandoverSupervisor, Phase
    from handover_drake.handover.config import TaskConfig

    task = TaskConfig(place_position=[0.5, 0.0, 0.3], load_delay=0.1, carry_duration=0.2, lower_duration=0.2,
                      settle_duration=0.1)
    supervisor = HandoverSupervisor(task, reach_centre=[0.4, 0.0, 0.5])
    builder = DiagramBuilder()
    builder.AddSystem(supervisor)
    # Contact mode from 0.1 s to 1.5 s; the person has let go from 0.3 s.
    mode = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, 0.1, 1.5, 3.0], np.array([[0.0, 1.0, 0.0, 0.0]]))))
    released = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, 0.3, 3.0], np.array([[0.0, 1.0, 1.0]]))))
    pose = builder.AddSystem(ConstantVectorSource(np.array([1.0, 0, 0, 0, 0.4, 0.0, 0.5])))
    builder.Connect(mode.get_output_port(), supervisor.GetInputPort("mode"))
    builder.Connect(released.get_output_port(), supervisor.GetInputPort("carrier_released"))
    builder.Connect(pose.get_output_port(), supervisor.GetInputPort("box_pose_measured"))
    logs = {name: LogVectorOutput(supervisor.GetOutputPort(name), builder, 1e-3)
            for name in ("phase", "release_command", "retreat_command")}
    references = {name: LogVectorOutput(supervisor.GetOutputPort(name), builder, 1e-3)
                  for name in ("box_reference", "box_pose_desired", "box_velocity_desired", "box_acceleration_desired")}
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(2.0)
    context = simulator.get_context()
    phase, release, retreat = (logs[name].FindLog(context).data()[0] for name in logs)
    # box_reference (what the hand-over wires to u1) is the three reference outputs stacked, at
    # every logged tick of every phase, the moving segments included.
    reference, *three = (references[name].FindLog(context).data() for name in references)
    np.testing.assert_array_equal(reference, np.vstack(three))
    assert np.ptp(reference[11:13], axis=1).max() > 0.1  # the reference moved (carry and lower)
    assert phase[0] == Phase.APPROACH and phase[-1] == Phase.RETREAT
    # Every phase of a placing hand-over visited (GAVE_UP ends an approach that never made
    # contact; PRESENT replaces the placing when the task ends by presenting).
    assert set(np.unique(phase)) == set(float(p) for p in Phase if p not in (Phase.GAVE_UP, Phase.PRESENT))
    np.testing.assert_array_equal(release, (phase >= Phase.RELEASE).astype(float))
    np.testing.assert_array_equal(retreat, (phase == Phase.RETREAT).astype(float))
    sub = supervisor.GetMyContextFromRoot(context)
    assert supervisor.phase(sub) == Phase.RETREAT
    assert [supervisor.GetOutputPort(name).Eval(sub)[0] for name in logs] == [6.0, 1.0, 1.0]


_COMPILE_THEN_RUN = """
import dataclasses, json, sys
from handover_drake.cli.main import main
from handover_drake.contact import active_set_kernel, fast_path_kernel, projected_id_kernel
from handover_drake.criterion import estimator_kernel
from handover_drake.free_space import ik_kernel, normal_approach, planner_kernel
from handover_drake.scene import arms_dynamics_kernel
from handover_drake.sensing import tick_generator
from handover_drake.handover.builder import simulate_handover
from handover_drake.handover.scenario import load_handover

status = main(["compile"])
kernels = (projected_id_kernel.projected_id_terms, fast_path_kernel.solve_fast_path, ik_kernel.ik_acceleration,
           ik_kernel.tick_outputs,
           arms_dynamics_kernel.arms_terms, arms_dynamics_kernel.joint_impedance_torque,
           arms_dynamics_kernel.paddle_kinematics, arms_dynamics_kernel.paddle_positions,
           tick_generator.seed_sequence_words, estimator_kernel.estimator_tick,
           planner_kernel.planner_tick, planner_kernel.measure, normal_approach.approach_step,
           active_set_kernel.program_data, active_set_kernel.newton, active_set_kernel.certified,
           active_set_kernel.center_step)
prepared = [[str(sig) for sig in kernel.signatures] for kernel in kernels]
result = simulate_handover(dataclasses.replace(load_handover(), duration=4.0), show_progress=False)
after = [[str(sig) for sig in kernel.signatures] for kernel in kernels]
print(json.dumps({"status": status, "prepared": prepared, "after": after,
                  "switches_to_contact": result.metrics["switches_to_contact"]}))
"""


def test_compile_command_prepares_exactly_the_kernels_a_hand_over_runs():
    """``handover-drake compile`` runs each compiled kernel through its system, so a hand-over
    run afterwards (free space, the first contact and the hold) needs no new specialization:
    no compile mid-run; and it deletes every cache first, stale or not.  In a fresh interpreter:
    in this one, earlier tests have already used the kernels."""
    import json
    import os
    import subprocess
    import sys

    from handover_drake import kernel_mode

    # A cache file no kernel would check (no such kernel): the command deletes every cache first.
    stale = kernel_mode.PACKAGE / "__pycache__" / "rotations.no_such_kernel-1.py311.nbi"
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"")
    env = dict(os.environ, DRAKE_ALLOW_NETWORK="none")
    run = subprocess.run([sys.executable, "-c", _COMPILE_THEN_RUN], capture_output=True, text=True, env=env,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert "controller kernels ready" in lines[0]
    assert not stale.exists()
    report = json.loads(lines[-1])
    assert report["status"] == 0
    assert all(report["prepared"])
    assert report["switches_to_contact"] == 1  # the run reached the contact controller
    assert report["after"] == report["prepared"]


def test_contact_monitor_peak_shows_a_nan_wherever_it_is_in_the_ring():
    """The peak is NaN when any step in the window was (a diverging run shows as such), whatever
    the NaN's slot in the ring: Python's max alone would hide one that is not first."""
    from handover_drake.scene.paddle_contact_monitor import _max_or_nan

    for slot in range(6):
        ring = [1.0, 5.0, 2.0, 0.0, 3.0, 4.0]
        assert _max_or_nan(ring) == 5.0
        ring[slot] = float("nan")
        assert math.isnan(_max_or_nan(ring))
