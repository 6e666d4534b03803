"""A person on the move: the hand's drift, stop-and-go and sway; the approach timeout (give up,
back off, go home, the person keeps the box); the on-the-move metrics."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from handover_drake.errors import InputError
from handover_drake.handover.config import CarrierConfig, TaskConfig
from handover_drake.handover.handover_supervisor import HandoverSupervisor, Phase
from handover_drake.handover.human_carrier import HumanCarrier
from handover_drake.handover.metrics import SLIP_DISTANCE_M, slip_events

HANDOVER = np.array([0.55, 0.0, 0.45])


def _hand(**fields):
    carrier = HumanCarrier(CarrierConfig(**fields), BodyIndex(1), 1.0, HANDOVER)
    return carrier, carrier.CreateDefaultContext()


def _path(carrier, context, times):
    p, v, a = zip(*(carrier.hand_path(context, t) for t in times))
    return np.array(p), np.array(v), np.array(a)


def _assert_consistent(times, p, v, a):
    """Velocity and acceleration are the position's derivatives (central differences)."""
    h = times[1] - times[0]
    np.testing.assert_allclose((p[2:] - p[:-2]) / (2 * h), v[1:-1], atol=2e-6)
    np.testing.assert_allclose((v[2:] - v[:-2]) / (2 * h), a[1:-1], atol=5e-3)  # jerk steps at the legs' ends


# --------------------------------------------------------------------------------------------
# The hand's motions


@pytest.mark.parametrize("drift", [[0.0, 0.15, 0.0], [-0.1, 0.0, 0.05]])
def test_a_drifting_hand_passes_the_handover_point_and_keeps_moving(drift):
    carrier, context = _hand(drift_velocity=drift, sway_amplitude=0.0)
    c = CarrierConfig()
    arrive = c.start_time + c.approach_duration
    times = np.arange(0.0, arrive + 3.0, 1e-3)
    p, v, a = _path(carrier, context, times)
    _assert_consistent(times, p, v, a)
    np.testing.assert_allclose(p[0], carrier.start_position(context), atol=1e-12)  # the box starts in the hand
    np.testing.assert_allclose(v[0], 0.0, atol=1e-12)  # at rest
    k = np.searchsorted(times, arrive)
    np.testing.assert_allclose(p[k], HANDOVER, atol=1e-9)  # through the hand-over point ...
    np.testing.assert_allclose(v[k:], np.tile(drift, (len(times) - k, 1)), atol=1e-9)  # ... and on, unstopped
    np.testing.assert_allclose(p[-1], HANDOVER + np.array(drift) * (times[-1] - arrive), atol=1e-9)


def test_stop_and_go_stops_on_the_way_for_the_pause():
    carrier, context = _hand(pause_fraction=0.6, pause_duration=1.0, sway_amplitude=0.0)
    plain, plain_context = _hand(sway_amplitude=0.0)
    c = CarrierConfig()
    times = np.arange(0.0, c.start_time + c.approach_duration + 2.0, 1e-3)
    p, v, a = _path(carrier, context, times)
    _assert_consistent(times, p, v, a)
    start = carrier.start_position(context)
    stop_at = c.start_time + 0.6 * c.approach_duration
    pausing = (times > stop_at + 1e-9) & (times < stop_at + 1.0 - 1e-9)
    np.testing.assert_allclose(p[pausing], np.tile(start + 0.6 * (HANDOVER - start), (pausing.sum(), 1)), atol=1e-12)
    assert np.abs(v[pausing]).max() == 0.0
    np.testing.assert_allclose(p[-1], HANDOVER, atol=1e-12)  # arrives, one pause late
    assert times[np.flatnonzero(np.linalg.norm(v, axis=1) > 0)[-1]] == pytest.approx(stop_at + 1.0 + 0.4 * 3.0, abs=2e-3)
    # Each leg takes its share of the time: the same peak speed as the walk without a stop.
    peak = np.linalg.norm(v, axis=1).max()
    assert peak == pytest.approx(np.linalg.norm(_path(plain, plain_context, times)[1], axis=1).max(), rel=1e-3)


def test_sway_axes_set_the_sway_of_each_axis():
    amplitude, frequency = 0.02, 0.8
    carrier, context = _hand(sway_amplitude=amplitude, sway_frequency=frequency, sway_axes=[1.0, 0.0, 0.5])
    times = np.arange(10.0, 40.0, 1e-3)  # after the approach: the sway alone
    p, v, a = _path(carrier, context, times)
    _assert_consistent(times, p, v, a)
    w = 2 * math.pi * frequency
    assert np.ptp(p[:, 1]) == 0.0  # no sway along y
    assert v[:, 0].max() == pytest.approx(amplitude * 1.3 * w, rel=1e-4)  # x at 1.3 f
    assert v[:, 2].max() == pytest.approx(0.5 * amplitude * 0.7 * w, rel=1e-4)  # z at 0.7 f, half the amplitude


@pytest.mark.parametrize("field, value, message", [
    ("pause_fraction", 1.0, "carrier.pause_fraction must be in [0, 1)"),
    ("drift_velocity", [0.1, 0.0], "carrier.drift_velocity must be 3 values"),
    ("sway_axes", [0.0, -1.0, 0.0], "carrier.sway_axes must be 3 values that each be >= 0"),
])
def test_bad_motion_fields_are_one_line_errors(field, value, message):
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        CarrierConfig(**{field: value}).validate()


# --------------------------------------------------------------------------------------------
# The approach timeout


def _supervise(task, box_x, mode_steps, duration=3.0):
    """Run the supervisor alone: the measured box at x = box_x(t) (piecewise linear samples
    [(t, x)]), the mode a zero-order hold of [(t, value)]; returns the logged (t, phase,
    release_command, retreat_command)."""
    supervisor = HandoverSupervisor(task, reach_centre=HANDOVER)
    builder = DiagramBuilder()
    builder.AddSystem(supervisor)
    times, xs = zip(*box_x)
    poses = np.array([[1.0, 0.0, 0.0, 0.0, x, HANDOVER[1], HANDOVER[2]] for x in xs]).T
    pose = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(list(times), poses)))
    mode_t, mode_v = zip(*mode_steps)
    mode = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(list(mode_t), np.array([mode_v]))))
    released = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0.0, duration], np.zeros((1, 2)))))
    builder.Connect(pose.get_output_port(), supervisor.GetInputPort("box_pose_measured"))
    builder.Connect(mode.get_output_port(), supervisor.GetInputPort("mode"))
    builder.Connect(released.get_output_port(), supervisor.GetInputPort("carrier_released"))
    logs = [LogVectorOutput(supervisor.GetOutputPort(name), builder, 1e-3)
            for name in ("phase", "release_command", "retreat_command")]
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return (logs[0].FindLog(context).sample_times(), *(log.FindLog(context).data()[0] for log in logs))


def test_the_supervisor_gives_up_at_the_timeout_after_the_box_entered_reach():
    task = TaskConfig(approach_timeout=1.0, reach_radius=0.25, opening_duration=0.5)
    # The box comes from 0.5 m away at 0.25 m/s: within 0.25 m at t = 1.0 s.  Contact at 2.5 s,
    # too late: the robots gave up at 2.0 s, and a give-up is final.
    t, phase, release, retreat = _supervise(task, [(0.0, 1.05), (2.0, 0.55), (3.0, 0.55)],
                                            [(0.0, 0.0), (2.5, 1.0), (3.0, 1.0)])
    gave_up = t[np.flatnonzero(phase == Phase.GAVE_UP)[0]]
    assert gave_up == pytest.approx(1.0 + 1.0, abs=2e-3)
    assert np.all(phase[t < gave_up - 2e-3] == Phase.APPROACH) and np.all(phase[t > gave_up + 2e-3] == Phase.GAVE_UP)
    # Back off (the release's opening) at once, home after the opening.
    assert t[np.flatnonzero(release)[0]] == pytest.approx(gave_up, abs=2e-3)
    assert t[np.flatnonzero(retreat)[0]] == pytest.approx(gave_up + 0.5, abs=2e-3)


def test_no_give_up_when_contact_comes_in_time_or_the_box_never_comes():
    task = TaskConfig(approach_timeout=1.0, reach_radius=0.25)
    _, phase, _, _ = _supervise(task, [(0.0, 1.05), (2.0, 0.55), (3.0, 0.55)], [(0.0, 0.0), (1.9, 1.0), (3.0, 1.0)])
    assert Phase.GAVE_UP not in phase and phase[-1] == Phase.HOLD
    # The person stays 0.3 m away (out of reach): the robots wait.
    _, phase, _, _ = _supervise(task, [(0.0, 1.05), (1.0, 0.85), (3.0, 0.85)], [(0.0, 0.0), (3.0, 0.0)])
    assert np.all(phase == Phase.APPROACH)
    # Waiting for ever on request.
    task = TaskConfig(approach_timeout=math.inf, reach_radius=0.25)
    _, phase, _, _ = _supervise(task, [(0.0, 0.55), (3.0, 0.55)], [(0.0, 0.0), (3.0, 0.0)])
    assert np.all(phase == Phase.APPROACH)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, True])
def test_approach_timeout_must_be_positive(value):
    with pytest.raises(InputError, match="task.approach_timeout must be > 0"):
        TaskConfig(approach_timeout=value).validate()


def test_a_timed_out_approach_backs_off_goes_home_and_the_person_keeps_the_box():
    """The default hand-over with a timeout shorter than the approach needs: the robots give up
    while the paddles hover, back off, go home, and never touch the box, which stays in the hand."""
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover()
    scenario.task.approach_timeout = 0.3
    scenario.duration = 7.0
    built = build_handover(scenario)
    result = built.run(0)
    m, logs, t = result.metrics, result.logs, result.t
    assert m["gave_up"] and not m["handed_over"] and not m["dropped"]
    assert m["switches"] == 0 and m["false_contact_s"] == 0.0 and m["peak_free_space_force_n"] == 0.0
    assert m["box_speed_at_touch_mps"] is None and m["slip_events"] == 0
    phase = logs["phase"][0]
    gave_up = np.flatnonzero(phase == Phase.GAVE_UP)[0]
    assert np.all(phase[gave_up:] == Phase.GAVE_UP)
    assert np.all(logs["paddle_in_contact"] == 0.0)  # never touched
    assert np.all(logs["carrier_released"] == 0.0)  # the person never let go ...
    box = logs["box_state"][4:7]
    np.testing.assert_allclose(box[:, -1], built.scene.handover_zone_centre, atol=0.02)  # ... and holds it there
    paddles = logs["paddle_positions"]
    gap = lambda k: min(np.linalg.norm(paddles[:3, k] - box[:, k]), np.linalg.norm(paddles[3:, k] - box[:, k]))  # noqa: E731
    backed_off = np.searchsorted(t, t[gave_up] + scenario.task.opening_duration)
    assert gap(backed_off) > gap(gave_up) + 0.8 * scenario.task.opening  # backed off, away from the box
    np.testing.assert_allclose(paddles[:, -1], paddles[:, 0], atol=0.01)  # home: where the paddles started


# --------------------------------------------------------------------------------------------
# Metrics


def test_slip_events_count_moves_against_the_paddles_while_held():
    n = 40
    box = np.zeros((3, n))
    box[1] = np.linspace(0.0, 0.012, n)  # slides 12 mm along y against the paddles ...
    paddles = np.zeros((6, n))
    paddles[1], paddles[4] = -0.18, 0.18
    held = np.ones(n, bool)
    assert slip_events(box, paddles, held) == 2  # ... two events of 5 mm
    paddles[1] += box[1]
    paddles[4] += box[1]  # the paddles move with it: no slip
    assert slip_events(box, paddles, held) == 0
    box[1] = np.linspace(0.0, 0.008, n)  # 8 mm: one event in one held stretch ...
    paddles[1], paddles[4] = -0.18, 0.18
    assert slip_events(box, paddles, held) == 1
    held[n // 2] = False  # ... none in two stretches of 4 mm (a new grasp re-anchors)
    assert slip_events(box, paddles, held) == 0
    assert SLIP_DISTANCE_M == 0.005
