"""Issue 23 item 2, "never drop the box": a person whose hand sways while the robots hold.

The mechanism (docs/design.md, "Holding a moving box"): a stiff hold at the pose of detection
fights the person's 400 N/m hand; a sway along the grasp axis must then be resisted by unequal pad
forces (40 N against 25 N), the weaker paddle tilts onto its edge spheres, the estimator's
window distance creeps past delta, the selector declares separation and u2, which does not
squeeze, lets the box fall.  The fix: a compliant hold while the person holds (the supervisor's
``impedance_scale`` on u1), re-anchored stiff once the person has let go, and a carry that waits
for the :class:`GraspMonitor` to call the grasp stable.

The unit tests run no plant; the hand-overs (two runs of one built diagram, ~30 s each) are the
3 cm, 0.5 Hz sway of the issue.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from handover_drake.errors import InputError
from handover_drake.handover.config import GraspMonitorConfig, HoldConfig, TaskConfig
from handover_drake.handover.grasp_monitor import GraspMonitor
from handover_drake.handover.handover_supervisor import HandoverSupervisor, Phase

RATE = 240.0
HALF_WIDTH = 0.1825  # the box's grasp faces at y = +-0.1825 m (models/box.sdf)
CENTRES = [[0.0, HALF_WIDTH, 0.0], [0.0, -HALF_WIDTH, 0.0]]
NORMALS = [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]  # outward
BOX = np.array([1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.45])


def _run_monitor(paddles, mode_on: float, end: float, box_noise: float = 0.0, seed: int = 0,
                 config: GraspMonitorConfig | None = None):
    """Drive a GraspMonitor with the paddle points ``paddles(t)`` (6) for the upright box BOX
    (plus ``box_noise`` per axis on its measured position, like the motion capture's), contact
    mode from ``mode_on``; returns (t, stable, slip, measures) at the monitor's ticks."""
    period = 1.0 / RATE
    times = np.arange(0.0, end + period, period)
    rng = np.random.default_rng(seed)
    poses = np.tile(BOX[:, None], (1, times.size))
    poses[4:] += box_noise * rng.standard_normal((3, times.size))
    points = np.array([paddles(t) for t in times]).T
    builder = DiagramBuilder()
    monitor = builder.AddSystem(GraspMonitor(config or GraspMonitorConfig(), CENTRES, NORMALS, period))
    pose = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, poses)))
    pads = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, points)))
    mode = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, mode_on, end + 1.0], np.array([[0.0, 1.0, 1.0]]))))
    distance = builder.AddSystem(ConstantVectorSource([np.sqrt(2.0) * 0.17]))
    builder.Connect(pose.get_output_port(), monitor.GetInputPort("box_pose_measured"))
    builder.Connect(pads.get_output_port(), monitor.GetInputPort("paddle_positions"))
    builder.Connect(mode.get_output_port(), monitor.GetInputPort("mode"))
    builder.Connect(distance.get_output_port(), monitor.GetInputPort("distance_mean"))
    # Logged half a tick after each update (the update at k/RATE has then been applied).
    logs = [LogVectorOutput(monitor.GetOutputPort(name), builder, period)
            for name in ("grasp_stable", "slip", "grasp_measures")]
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(end)
    context = simulator.get_context()
    t = logs[0].FindLog(context).sample_times()
    stable, slip, measures = (log.FindLog(context).data() for log in logs)
    return t, stable[0], slip[0], measures


def _grasp_points(t, left_drift=(0.0, 0.0, 0.0), drift_start=np.inf, x_offset=0.009):
    """Paddle points 1 mm inside the faces, 9 mm off-centre in x (the issue's grasp); the left
    one drifts at ``left_drift`` [m/s] (box axes) from ``drift_start``."""
    drift = np.asarray(left_drift) * max(0.0, t - drift_start)
    left = BOX[4:] + np.array([x_offset, HALF_WIDTH - 0.001, 0.0]) + drift
    right = BOX[4:] + np.array([x_offset, -HALF_WIDTH + 0.001, 0.0])
    return np.concatenate([left, right])


def test_monitor_calls_a_still_grasp_stable_through_motion_capture_noise():
    """A still, slightly off-centre grasp seen through 1.4 mm of box-position noise: never a
    slip, stable from stable_time after contact mode began, not before, and never before contact."""
    t, stable, slip, measures = _run_monitor(_grasp_points, mode_on=0.2, end=1.5, box_noise=0.0014, seed=3)
    assert not np.any(stable[t < 0.2]), "no grasp is stable before contact mode"
    assert not np.any(slip), f"false slip: measures peaked at {measures.max(axis=1)}"
    assert np.all(stable[t > 0.2 + GraspMonitorConfig().stable_time + 2 / RATE])
    assert np.all(stable[(t > 0.2) & (t < 0.2 + GraspMonitorConfig().stable_time - 2 / RATE)] == 0)
    lateral, gap = measures[0, -1], measures[1, -1]
    assert lateral == pytest.approx(0.009, abs=0.001) and gap == pytest.approx(-0.001, abs=0.001)


def test_monitor_flags_a_paddle_sliding_along_its_face():
    """The left paddle slides down the face at 2 cm/s from 0.6 s: slip within (5 mm + filter
    lag) / 2 cm/s of the start, the grasp no longer stable, and the drift measured."""
    t, stable, slip, measures = _run_monitor(
        lambda s: _grasp_points(s, left_drift=(0.0, 0.0, -0.02), drift_start=0.6), mode_on=0.2, end=1.4)
    before = t < 0.6
    assert not np.any(slip[before & (t > 0.2)]) and np.all(stable[before & (t > 0.35)])
    first = t[np.flatnonzero(slip)[0]]
    # 5 mm of drift at 2 cm/s is 0.25 s, the 50 ms filter adds ~0.05 s.
    assert 0.6 + 0.22 < first < 0.6 + 0.36, first
    assert not np.any(stable[t > first + 1 / RATE])
    assert measures[2, -1] == pytest.approx(0.02 * (1.4 - 0.6), abs=0.003)


def test_monitor_flags_a_paddle_lifting_off_its_face_and_an_edge_grasp():
    """A paddle whose contact point backs 1 cm out of its face (tilted onto its edge spheres) is
    a failed gap check; a grasp 4 cm off the face centres a failed lateral check."""
    _, _, slip, measures = _run_monitor(
        lambda s: _grasp_points(s, left_drift=(0.0, 0.02, 0.0), drift_start=0.4), mode_on=0.2, end=1.2)
    assert slip[-1] == 1.0 and measures[1, -1] > 0.006 and measures[2, -1] < 0.001  # a gap, no slide
    _, stable, slip, measures = _run_monitor(lambda s: _grasp_points(s, x_offset=0.04), mode_on=0.2, end=0.8)
    assert np.all(slip[-50:] == 1.0) and not np.any(stable) and measures[0, -1] > 0.03


def test_monitor_and_hold_configs_reject_bad_values():
    with pytest.raises(InputError, match=r"^hold\.monitor\.max_slip "):
        GraspMonitorConfig(max_slip=0.0).validate()
    with pytest.raises(InputError, match=r"^hold\.translational_compliance "):
        HoldConfig(translational_compliance=[0.1, 1.5, 0.1]).validate()
    with pytest.raises(ValueError, match="face_centres"):
        GraspMonitor(GraspMonitorConfig(), [[0, 0, 0]], NORMALS, 1 / RATE)


RAMP = 0.05


def _run_supervisor(stable_from: float, end: float = 1.2):
    """A supervisor fed a moving measured pose, contact mode from 0.1 s, the person let go at
    0.3 s, and grasp_stable 1 from ``stable_from``; returns (t, phase, scale, reference)."""
    task = TaskConfig(place_position=[0.5, 0.0, 0.3], load_delay=0.1, carry_duration=0.2, lower_duration=0.2,
                      settle_duration=0.1)
    hold = HoldConfig(translational_compliance=[0.2, 0.1, 0.3], compliance_ramp=RAMP)
    supervisor = HandoverSupervisor(task, [0.55, 0.0, 0.45], period=1.0 / RATE, hold=hold)
    builder = DiagramBuilder()
    builder.AddSystem(supervisor)
    mode = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, 0.1, end + 1.0], np.array([[0.0, 1.0, 1.0]]))))
    released = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, 0.3, end + 1.0], np.array([[0.0, 1.0, 1.0]]))))
    stable = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        [0.0, stable_from, end + 1.0], np.array([[0.0, 1.0, 1.0]])))) if stable_from > 0 else \
        builder.AddSystem(ConstantVectorSource([1.0]))
    # The person carries the box 4 cm along +y between 0.1 s and 0.3 s (the compliant hold lets it go).
    poses = np.tile(BOX[:, None], (1, 4))
    poses[5] += [0.0, 0.0, 0.04, 0.04]
    pose = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 0.1, 0.3, end + 1.0], poses)))
    builder.Connect(mode.get_output_port(), supervisor.GetInputPort("mode"))
    builder.Connect(released.get_output_port(), supervisor.GetInputPort("carrier_released"))
    builder.Connect(stable.get_output_port(), supervisor.GetInputPort("grasp_stable"))
    builder.Connect(pose.get_output_port(), supervisor.GetInputPort("box_pose_measured"))
    logs = [LogVectorOutput(supervisor.GetOutputPort(name), builder, 1.0 / RATE)
            for name in ("phase", "impedance_scale", "box_pose_desired")]
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(end)
    context = simulator.get_context()
    t = logs[0].FindLog(context).sample_times()
    phase, scale, reference = (log.FindLog(context).data() for log in logs)
    return t, phase[0], scale, reference


def test_supervisor_holds_compliantly_then_stiffly_where_the_box_is():
    """HOLD is compliant (the configured factors, rotation kept stiff) until the person has let go,
    ramped in from the switch and out from the let-go, stiff in every other phase; at the let-go
    the reference jumps to the measured position, 4 cm from where contact was detected."""
    t, phase, scale, reference = _run_supervisor(stable_from=0.0)
    hold = phase == Phase.HOLD
    compliant = hold & (t > 0.1 + RAMP + 2 / RATE) & (t < 0.3 - 2 / RATE)
    assert compliant.sum() > 30
    expected = np.array([1.0, 1.0, 1.0, 0.2, 0.1, 0.3])
    np.testing.assert_array_equal(scale[:, compliant], np.tile(expected[:, None], (1, compliant.sum())))
    assert np.all(scale[:, ~hold] == 1.0) and np.all(scale[:, hold & (t > 0.3 + RAMP + 2 / RATE)] == 1.0)
    np.testing.assert_array_equal(scale[:3], 1.0)
    ramp_in = hold & (t < 0.1 + RAMP)
    assert np.all(np.diff(scale[4, ramp_in]) <= 0) and 0.1 < scale[4, ramp_in].min() < 1.0  # gradually softer
    ramp_out = hold & (t > 0.3) & (t < 0.3 + RAMP + 2 / RATE)
    assert np.all(np.diff(scale[4, ramp_out]) >= 0) and 0.1 < np.median(scale[4, ramp_out]) < 1.0
    # Before the let-go the reference is the pose of detection; from it, the measured pose.
    assert reference[5, compliant].max() < BOX[5] + 0.002
    after = hold & (t > 0.3 + 2 / RATE)
    np.testing.assert_allclose(reference[5, after], BOX[5] + 0.04, atol=1e-3)
    assert phase[-1] >= Phase.CARRY


def test_supervisor_does_not_carry_an_unstable_grasp():
    """With the grasp unstable until 0.8 s the carry waits for it (load_delay alone would start it
    at 0.4 s), then starts at the first tick it is stable."""
    t, phase, _, _ = _run_supervisor(stable_from=0.8)
    carry = t[np.flatnonzero(phase >= Phase.CARRY)[0]]
    assert 0.8 - 1e-9 <= carry <= 0.8 + 2.5 / RATE, carry
    t, phase, _, _ = _run_supervisor(stable_from=0.0)
    assert t[np.flatnonzero(phase >= Phase.CARRY)[0]] == pytest.approx(0.4, abs=2.5 / RATE)


def test_impedance_scale_softens_only_the_box_impedance():
    """u1's ``impedance_scale``: a 2 cm error along y is resisted with the scaled stiffness (the
    predicted box wrench, weight included, follows), the compiled path agrees with the readable
    one, ones change nothing, and a factor outside [0, 1] is refused."""
    from handover_drake.contact.config import ContactControllerConfig
    from handover_drake.contact.grasp_ik import grasp_configuration
    from handover_drake.contact.min_jerk_pose_trajectory import pose_to_vector
    from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController
    from handover_drake.scene.plant import PoseConfig, SceneConfig

    scene_config = SceneConfig()
    scene_config.box_pose = PoseConfig(xyz=list(scene_config.handover_zone_centre))
    controller = ProjectedInverseDynamicsController(ContactControllerConfig(), scene_config)
    x = np.concatenate((grasp_configuration(scene_config, 0.0015), np.zeros(14)))
    box = pose_to_vector(scene_config.box_pose.to_rigid_transform())
    desired = box.copy()
    desired[5] -= 0.02
    zeros = np.zeros(6)
    scale = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    stiff = controller.evaluate(x, box, desired, zeros, zeros)
    soft = controller.evaluate(x, box, desired, zeros, zeros, scale)
    weight = -9.81 * controller.config.box_mass
    assert stiff.F_box[4] == pytest.approx(-800.0 * 0.02, rel=1e-6)
    assert soft.F_box[4] == pytest.approx(-0.1 * 800.0 * 0.02, rel=1e-6)
    assert soft.F_box[5] == pytest.approx(stiff.F_box[5]) == pytest.approx(-weight, rel=1e-6)
    tau, wrenches, _ = controller.evaluate_outputs(x, box, desired, zeros, zeros, scale)
    np.testing.assert_allclose(tau, soft.tau, rtol=0, atol=1e-9 * np.abs(soft.tau).max())
    np.testing.assert_allclose(controller.evaluate(x, box, desired, zeros, zeros, np.ones(6)).tau, stiff.tau,
                               rtol=0, atol=1e-12 * np.abs(stiff.tau).max())
    with pytest.raises(ValueError, match="impedance_scale"):
        controller.evaluate_outputs(x, box, desired, zeros, zeros, np.array([1.0, 1.0, 1.0, 0.1, -0.1, 0.1]))


# ---------------------------------------------------------------------------------------------
# The hand-over with a swaying person (one built diagram, two seeds).

SWAY_SEEDS = (7, 3)


@pytest.fixture(scope="module")
def sway_runs():
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover()
    scenario = dataclasses.replace(
        scenario, carrier=dataclasses.replace(scenario.carrier, sway_amplitude=0.03, sway_frequency=0.5))
    built = build_handover(scenario)
    return {seed: built.run(seed) for seed in SWAY_SEEDS}


@pytest.mark.parametrize("seed", SWAY_SEEDS)
def test_a_swaying_person_hands_over_without_a_drop(sway_runs, seed):
    """3 cm at 0.5 Hz along the grasp axis (seed 7 dropped the box before the compliant hold):
    handed over, not dropped, placed within 2 cm, one switch to contact and contact mode kept
    without a break from the switch until the release was commanded."""
    r = sway_runs[seed]
    m = r.metrics
    assert m["handed_over"] and not m["dropped"], m
    assert m["placed_error_m"] < 0.02, m
    assert m["switches_to_contact"] == 1 and m["switches"] == 2, m
    phase, mode = r.logs["phase"][0], r.logs["mode"][0]
    held = (phase >= Phase.HOLD) & (phase < Phase.RELEASE)
    assert np.all(mode[held] == 1.0), "the selector declared separation while the robots held the box"


@pytest.mark.parametrize("seed", SWAY_SEEDS)
def test_a_swaying_person_is_not_fought(sway_runs, seed):
    """While the person sways, the pads push about alike (no lateral fight: before the fix one
    pushed 40 N, the other 25 N), no slip is flagged in HOLD, and the carry began on a stable grasp."""
    r = sway_runs[seed]
    phase, force = r.logs["phase"][0], r.logs["paddle_normal_force"]
    hold = (phase == Phase.HOLD) & (r.logs["mode"][0] == 1.0)
    # After the squeeze's onset and the compliance's ramp-in (0.2 s), while the person sways.
    settled = hold & (r.t > r.t[np.flatnonzero(hold)[0]] + 0.3)
    assert np.abs(force[0, settled] - force[1, settled]).max() < 10.0
    assert not np.any(r.logs["grasp_slip"][0, settled] > 0.5)
    first_carry = np.flatnonzero(phase == Phase.CARRY)[0]
    assert r.logs["grasp_stable"][0, first_carry - 1] == 1.0
