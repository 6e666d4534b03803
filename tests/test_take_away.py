"""The take-away's people and detector on their own (paper Fig. 4 h): the taker's hand
(HumanTaker) and the TakeDetector that tells a take from a push."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import BodyIndex, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from handover_drake.errors import InputError
from handover_drake.handover.config import TakeDetectorConfig, TakerConfig
from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.handover.human_taker import HumanTaker
from handover_drake.handover.recorded_path import RecordedPath, RecordedPathConfig
from handover_drake.handover.take_detector import TakeDetector

DIAGRAMS = Path(__file__).parents[1] / "diagrams"
BOX = np.array([1.0, 0.0, 0.0, 0.0, 0.55, 0.0, 0.45])
MASS = 2.0


def _taker_against_a_fixed_box(duration=5.0, recorded_path=None, **fields):
    """The taker's outputs every 10 ms with the box held fixed at BOX and presented from t = 0."""
    builder = DiagramBuilder()
    taker = builder.AddSystem(HumanTaker(TakerConfig(**fields), BodyIndex(1), MASS, recorded_path=recorded_path))
    box = builder.AddSystem(ConstantVectorSource(np.concatenate([BOX, np.zeros(6)])))
    presenting = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(box.get_output_port(), taker.GetInputPort("box_state"))
    builder.Connect(presenting.get_output_port(), taker.GetInputPort("presenting"))
    names = ("hand_position", "hand_target", "gripping", "pulling", "hand_force")
    logs = {name: LogVectorOutput(taker.GetOutputPort(name), builder, 0.01) for name in names}
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return logs["gripping"].FindLog(context).sample_times(), {n: log.FindLog(context).data() for n, log in logs.items()}


def test_the_taker_reaches_grips_hesitates_and_pulls():
    c = TakerConfig()
    t, logs = _taker_against_a_fixed_box()
    grip_point = BOX[4:] + np.array(c.grip_point)
    arrive = c.start_delay + c.reach_duration
    k = np.searchsorted(t, arrive - 0.005)
    np.testing.assert_allclose(logs["hand_position"][:, 0], c.start_position)  # waits at the start ...
    np.testing.assert_allclose(logs["hand_position"][:, k], grip_point, atol=1e-4)  # ... reaches the grip point
    assert np.all(logs["hand_force"][:, t < arrive] == 0.0)  # nothing before the grip
    # The grip ramps in over grip_duration, the pull starts after the hesitation.
    gripping, pulling = logs["gripping"][0], logs["pulling"][0]
    full = t[np.flatnonzero(gripping == 1.0)[0]]
    assert full == pytest.approx(arrive + c.grip_duration, abs=0.011)
    onset = t[np.flatnonzero(pulling)[0]]
    assert onset == pytest.approx(arrive + c.grip_duration + c.hesitation, abs=0.011)
    assert np.all(logs["hand_force"][:, (t > arrive) & (t < onset)] == 0.0)  # the box sits where gripped
    # Against a box that does not move, the pull's force is the hand's impedance on its
    # minimum-jerk target plus the feed-forward (pull acceleration, the weight taken so far).
    u = np.array(c.pull_direction) / np.linalg.norm(c.pull_direction)
    damping = 2 * math.sqrt(c.stiffness * MASS)
    for time in (onset + 0.2, onset + 0.5, onset + 2.0):
        k = np.searchsorted(t, time - 1e-9)
        s, ds, dds = minimum_jerk((t[k] - onset) / c.pull_duration)
        L, T = c.pull_distance, c.pull_duration
        expected = (c.stiffness * L * s + damping * L * ds / T + MASS * L * dds / T**2) * u + [0, 0, MASS * 9.81 * s]
        np.testing.assert_allclose(logs["hand_force"][:, k], expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(logs["hand_target"][:, k], grip_point + L * s * u, atol=1e-12)
        np.testing.assert_allclose(logs["hand_position"][:, k], grip_point, atol=1e-12)  # on the (fixed) box


def test_a_taker_who_lets_go_again_and_a_pushing_one():
    c = TakerConfig(action="grip_and_let_go")
    t, logs = _taker_against_a_fixed_box(**vars(c))
    arrive = c.start_delay + c.reach_duration
    gripping = logs["gripping"][0]
    assert gripping.max() == 1.0 and not np.any(logs["pulling"])
    held = t[gripping > 0]
    assert held[0] == pytest.approx(arrive, abs=0.011)
    assert held[-1] == pytest.approx(arrive + 2 * c.grip_duration + c.let_go_after, abs=0.011)
    np.testing.assert_allclose(logs["hand_position"][:, -1], c.start_position, atol=1e-9)  # back where it came from
    c = TakerConfig(action="push", push_force=[0.0, 30.0, 0.0], push_duration=0.3)
    t, logs = _taker_against_a_fixed_box(**vars(c))
    pushing = np.flatnonzero(np.any(logs["hand_force"] != 0.0, axis=0))
    assert t[pushing[-1]] - t[pushing[0]] == pytest.approx(0.3, abs=0.021)  # two 10 ms samples
    np.testing.assert_array_equal(logs["hand_force"][:, pushing], np.tile([[0.0], [30.0], [0.0]], pushing.size))
    assert not np.any(logs["gripping"])


def test_a_gripped_free_box_follows_the_pull_and_hangs_in_the_hand():
    """A free-floating box (no robots) gripped and pulled: it follows the hand's target, and with
    gravity on the taker carries its weight at the end (the weight feed-forward)."""
    c = TakerConfig(start_delay=0.0, reach_duration=0.2, hesitation=0.1, pull_distance=0.3, pull_duration=1.0)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 1e-3)
    body = plant.AddRigidBody("box", SpatialInertia(MASS, np.zeros(3), UnitInertia.SolidBox(0.265, 0.365, 0.25)))
    plant.Finalize()
    taker = builder.AddSystem(HumanTaker(c, body.index(), MASS))
    presenting = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(plant.get_state_output_port(plant.GetModelInstanceByName("DefaultModelInstance")),
                    taker.GetInputPort("box_state"))
    builder.Connect(presenting.get_output_port(), taker.GetInputPort("presenting"))
    builder.Connect(taker.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(BOX[4:]))
    # Gravity waits for the grip: until then something else (the robots) holds the box.
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.25)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -9.81])
    simulator.AdvanceTo(4.0)
    u = np.array(c.pull_direction) / np.linalg.norm(c.pull_direction)
    final = plant.EvalBodyPoseInWorld(plant_context, body).translation()
    np.testing.assert_allclose(final, BOX[4:] + c.pull_distance * u, atol=2e-3)


KTH_TAKE = DIAGRAMS / "givers" / "kth_take.csv"


@pytest.mark.parametrize("align", ["auto", "none"])
def test_a_recorded_take_follows_the_kth_path_from_the_grip(align):
    """taker.path = the real KTH take (the baton after the taker's grip).  ``auto``: from the
    pull's onset the hand's target is the grip point plus the recording's displacement, turned
    about the vertical so that its first 0.3 s head along pull_direction (lengths and heights
    kept); ``none``: the recorded world positions.  Held to the raw CSV (the path is smoothed:
    within 3 mm)."""
    c = TakerConfig(path=RecordedPathConfig(file=str(KTH_TAKE), align=align), pull_direction=[0.0, -1.0, 0.2])
    path = RecordedPath.from_config(dataclasses.replace(c.path, align="none"), prefix="taker.path.")
    t, logs = _taker_against_a_fixed_box(duration=7.0, recorded_path=path, **vars(c))
    raw = np.loadtxt(KTH_TAKE, delimiter=",", skiprows=1)
    onset = t[np.flatnonzero(logs["pulling"][0])[0]]
    grip_point = BOX[4:] + np.array(c.grip_point)
    hand = logs["hand_target"]
    for tau in (0.0, 0.3, 0.8, 1.5, raw[-1, 0]):
        k = np.searchsorted(t, onset + tau - 1e-9)
        recorded = raw[np.argmin(np.abs(raw[:, 0] - (t[k] - onset))), 1:4]
        if align == "none":
            np.testing.assert_allclose(hand[:, k], recorded, atol=3e-3)
            continue
        moved, expected = hand[:, k] - grip_point, recorded - raw[0, 1:4]
        assert np.linalg.norm(moved[:2]) == pytest.approx(np.linalg.norm(expected[:2]), abs=3e-3)
        assert moved[2] == pytest.approx(expected[2], abs=3e-3)
        if tau == 0.3:  # the recording heads along +y; the pull direction is -y: turned half a turn
            heading = math.atan2(moved[1], moved[0])
            assert heading == pytest.approx(-math.pi / 2, abs=1e-6)
    if align == "auto":
        np.testing.assert_allclose(hand[:, np.searchsorted(t, onset)], grip_point, atol=1e-9)


def test_a_taker_path_is_found_beside_its_scenario(tmp_path):
    """taker.path.file named relative to the scenario's folder is resolved on loading; a name
    found nowhere is a one-line error naming the file."""
    from handover_drake.handover.scenario import load_handover

    (tmp_path / "take.csv").write_text(KTH_TAKE.read_text())
    text = (DIAGRAMS / "handover_take.yaml").read_text()
    text = text.replace("  action: take ", "  path: {file: take.csv}\n  action: take ", 1)
    (tmp_path / "s.yaml").write_text(text)
    assert load_handover(tmp_path / "s.yaml").taker.path.file == str((tmp_path / "take.csv").resolve())
    (tmp_path / "s.yaml").write_text(text.replace("take.csv", "missing.csv"))
    with pytest.raises(InputError, match=r"taker\.path\.file 'missing.csv' not found"):
        load_handover(tmp_path / "s.yaml")


# --------------------------------------------------------------------------------------------
# The detector


def _detect(box_offset, hand=None, probability=None, armed=1.0, duration=2.0, config=None):
    """Run the detector alone at 240 Hz: the measured box at the desired position plus
    ``box_offset(t)`` (3), the separation probability ``probability(t)`` (default: 1 while the
    offset exceeds 1 cm, else 0), the hand at ``hand(t)`` (None: no hand markers).  Returns the
    time the take was latched (None: never)."""
    period = 1 / 240
    times = np.arange(0.0, duration + period, period)
    offsets = np.array([box_offset(t) for t in times]).T
    desired = np.array([0.55, 0.0, 0.45])
    if probability is None:
        probability = lambda t: float(np.linalg.norm(box_offset(t)) > 0.01)  # noqa: E731
    builder = DiagramBuilder()
    detector = builder.AddSystem(TakeDetector(config or TakeDetectorConfig(), period))

    def source(values):
        return builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, np.atleast_2d(values))))

    builder.Connect(source(desired[:, None] + offsets).get_output_port(), detector.GetInputPort("box_position_measured"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(desired)).get_output_port(),
                    detector.GetInputPort("box_position_desired"))
    builder.Connect(source([probability(t) for t in times]).get_output_port(),
                    detector.GetInputPort("separation_probability"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([armed])).get_output_port(), detector.GetInputPort("armed"))
    if hand is not None:
        hands = np.array([hand(t) for t in times]).T
        builder.Connect(source(desired[:, None] + hands).get_output_port(), detector.GetInputPort("hand_position_measured"))
    log = LogVectorOutput(detector.GetOutputPort("take"), builder, period)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    data = log.FindLog(simulator.get_context())
    taken = np.flatnonzero(data.data()[0] > 0.5)
    return float(data.sample_times()[taken[0]]) if taken.size else None


def _pull(t, start=1.0, direction=(1.0, 0.0, 0.2)):
    """A 0.3 m minimum-jerk pull over 1 s from ``start``."""
    u = np.array(direction) / np.linalg.norm(direction)
    return 0.3 * minimum_jerk(t - start)[0] * u


def _push(t, start=1.0, force=(0.0, 30.0, 0.0)):
    """The displacement of a 0.3 s push against an 800 N/m hold (up while pushed, decaying after)."""
    if t < start:
        return np.zeros(3)
    grown = 1.0 - math.exp(-(min(t, start + 0.3) - start) / 0.17)
    decay = math.exp(-max(0.0, t - start - 0.3) / 0.17)
    return np.array(force) / 800.0 * grown * decay


AT_THE_BOX = lambda t: np.array([0.15, 0.0, 0.0])  # noqa: E731  the taker's hand on the box's +x face


def test_a_take_is_detected_once_the_box_leaves_towards_the_hand_at_it():
    leaves = next(t for t in np.arange(1.0, 2.0, 1 / 240) if np.linalg.norm(_pull(t)) > 0.01)
    taken = _detect(_pull, hand=lambda t: AT_THE_BOX(t) + _pull(t))
    assert taken == pytest.approx(leaves, abs=2 / 240)  # the hand was there long before
    # Without hand markers the departure must outlast a push.
    taken = _detect(_pull)
    assert taken == pytest.approx(leaves + TakeDetectorConfig().unmarked_dwell, abs=2 / 240)


@pytest.mark.parametrize("hand", [None, AT_THE_BOX], ids=["no hand markers", "hand at the box"])
def test_pushes_are_not_takes(hand):
    assert _detect(_push, hand=hand) is None  # sideways (Fig. 4 d-f), 30 N for 0.3 s
    assert _detect(lambda t: _push(t, force=(0.0, 0.0, -40.0)), hand=hand) is None  # down
    if hand is None:  # towards the taker but short: only the dwell tells it from a take
        assert _detect(lambda t: _push(t, force=(40.0, 0.0, 0.0))) is None


def test_no_take_without_the_hand_at_the_box_or_when_not_armed():
    far = lambda t: np.array([0.5, -0.3, -0.1])  # noqa: E731  the taker's hand still on its way
    assert _detect(_pull, hand=far) is None
    assert _detect(_pull, hand=AT_THE_BOX, armed=0.0) is None
    # A hand that arrives just as the box leaves must first stay grip_dwell.
    arrives = 1.15
    taken = _detect(_pull, hand=lambda t: AT_THE_BOX(t) if t >= arrives else np.array([0.6, 0.0, 0.0]))
    assert taken == pytest.approx(arrives + TakeDetectorConfig().grip_dwell, abs=2 / 240)


@pytest.mark.parametrize("fields, message", [
    ({"confidence": 1.0}, "take.detector.confidence must be in (0, 1)"),
    ({"take_direction": [0.0, 0.0, 0.0]}, "take.detector.take_direction must not be zero"),
    ({"cone_deg": 0.0}, "take.detector.cone_deg must be in (0, 180]"),
])
def test_bad_detector_settings_are_one_line_errors(fields, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")):
        TakeDetectorConfig(**fields).validate()


@pytest.mark.parametrize("fields, message", [
    ({"action": "wave"}, "taker.action must be one of"),
    ({"pull_direction": [0.0, 0.0, 0.0]}, "taker.pull_direction must not be zero"),
    ({"pull_duration": 0.0}, "taker.pull_duration must be > 0"),
])
def test_bad_taker_settings_are_one_line_errors(fields, message):
    with pytest.raises(InputError, match=message):
        TakerConfig(**fields).validate()


# --------------------------------------------------------------------------------------------
# The take's metrics


def _take_logs(release_at=30, leave_at=36, grip_until=None):
    """50 samples at 10 ms: presenting, the pull from sample 20, release commanded at
    ``release_at``, the last paddle leaving at ``leave_at``; the box follows the hand."""
    from handover_drake.handover.handover_supervisor import Phase

    n = 50
    t = np.arange(n) * 0.01
    phase = np.full(n, float(Phase.CARRY))
    phase[10:] = float(Phase.PRESENT)
    phase[release_at:] = float(Phase.RELEASE)
    phase[leave_at + 5:] = float(Phase.RETREAT)
    gripping = np.zeros((1, n))
    gripping[0, 15:grip_until] = 1.0
    pulling = np.zeros((1, n))
    pulling[0, 20:] = 1.0
    touching = np.zeros((2, n))
    touching[:, :leave_at] = 1.0
    touching[0, leave_at - 3] = 0.0  # a flicker before the last leave does not end the hold
    force = np.zeros((3, n))
    force[0, 20:leave_at] = -np.linspace(1.0, 12.0, leave_at - 20)  # resisting the pull along +x ...
    force[0, 10:20] = -50.0  # ... (before the pull: not counted)
    force[2, 20:leave_at] = 30.0  # across the pull: not resistance
    yaw = 0.3
    box = np.zeros((13, n))
    box[0], box[3] = math.cos(yaw / 2), math.sin(yaw / 2)
    box[4:7] = np.array([0.9, 0.0, 0.45])[:, None]
    grip = np.array([0.1325, 0.0, 0.0])
    hand = (box[4:7, -1] + np.array([math.cos(yaw), math.sin(yaw), 0.0]) * 0.1325)[:, None] * np.ones((1, n))
    paddles = np.tile(np.array([0.55, 0.3, 0.45, 0.55, -0.3, 0.45])[:, None], (1, n))
    logs = {"phase": phase[None], "gripping": gripping, "pulling": pulling, "paddle_in_contact": touching,
            "paddle_force_on_box": force, "box_state": box, "hand_target": hand, "paddle_positions": paddles}
    return t, logs, grip


def test_take_metrics_from_synthetic_logs():
    from handover_drake.handover.metrics import take_metrics

    t, logs, grip = _take_logs()
    m = take_metrics(t, logs, [1.0, 0.0, 0.0], grip)
    assert m == {"taken": True, "take_release_delay_s": pytest.approx(0.16), "peak_resistance_n": pytest.approx(12.0),
                 "released": True, "false_release": False, "dropped": False}
    # A release the taker did not hold: false, and the box fell.
    t, logs, grip = _take_logs(grip_until=25)
    logs["box_state"][6, 40:] = 0.127
    m = take_metrics(t, logs, [1.0, 0.0, 0.0], grip)
    assert m["false_release"] and m["dropped"] and not m["taken"]
    # Paddles not home, or the box away from the hand: not taken.
    t, logs, grip = _take_logs()
    logs["paddle_positions"][1, -1] += 0.05
    assert not take_metrics(t, logs, [1.0, 0.0, 0.0], grip)["taken"]
    t, logs, grip = _take_logs()
    logs["hand_target"][0, -1] += 0.05
    assert not take_metrics(t, logs, [1.0, 0.0, 0.0], grip)["taken"]


# --------------------------------------------------------------------------------------------
# The whole experiment


@pytest.mark.parametrize("action", ["take", "push"])
def test_the_whole_experiment_releases_to_a_taker_and_never_on_a_push(action):
    """diagrams/handover_take.yaml: brought, held, carried through a 30 N push, presented; a taker
    who pulls gets the box (the paddles leave it, the arms go home, the taker holds it, nothing
    fell); one who pushes instead does not (no release, the robots still hold it)."""
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.handover_supervisor import Phase
    from handover_drake.handover.scenario import load_handover
    from handover_drake.paths import DIAGRAMS_DIR

    scenario = load_handover(DIAGRAMS_DIR / "handover_take.yaml")
    scenario.taker.action = action
    result = build_handover(scenario).run(0)
    m, logs, t = result.metrics, result.logs, result.t
    assert m["handed_over"] and not m["dropped"] and not m["false_release"] and m["false_contact_s"] == 0.0
    assert np.any(np.abs(logs["box_state"][10:13]).max(axis=0) > 0.05)  # moved (carried, pushed)
    phase = logs["phase"][0]
    presented = np.flatnonzero(phase == Phase.PRESENT)
    assert presented.size and t[presented[0]] < scenario.duration - 5.0
    if action == "take":
        assert m["taken"] and m["switches"] == 2
        onset = t[np.flatnonzero(logs["pulling"][0] > 0.5)[0]]
        assert t[np.flatnonzero(logs["take"][0] > 0.5)[0]] > onset  # released on the pull, not before
        assert 0.0 < m["take_release_delay_s"] < 0.6 and 0.0 < m["peak_resistance_n"] < 60.0
    else:
        assert not m["taken"] and not np.any(logs["take"]) and phase[-1] == Phase.PRESENT
        assert np.all(logs["paddle_in_contact"][:, -1] == 1.0)  # still held
        assert m["take_release_delay_s"] is None


# --------------------------------------------------------------------------------------------
# The take's rows in the robustness matrix


TAKE_GOOD = dict(handed_over=True, switches_to_contact=1, false_contact_s=0.0, dropped=False, taken=True,
                 released=True, false_release=False, taker_action="take", placed_error_m=0.5)


@pytest.mark.parametrize("change, reasons", [
    ({}, []),  # placed far from the table's target: a presenting run is not placed
    ({"taken": False}, ["not taken"]),
    ({"false_release": True, "dropped": True}, ["dropped", "false release"]),
    ({"taker_action": "push", "taken": False, "released": False}, []),
    ({"taker_action": "grip_and_let_go", "taken": False}, ["released without a take"]),
])
def test_the_take_success_rule(change, reasons):
    from handover_drake.evaluation import robustness as rb

    assert rb.failure_reasons({**TAKE_GOOD, **change}) == reasons


def test_take_matrix_rows_and_columns():
    from handover_drake.evaluation import robustness as rb
    from handover_drake.handover.scenario import HandoverScenario
    from handover_drake.scenario_file import load_scenario

    every = {c.name: load_scenario(HandoverScenario, data=c.scenario_yaml) for c in rb.load_matrix()}
    conditions = {name: s for name, s in every.items() if s.taker is not None}
    assert len(conditions) >= 17 and all(s.task.finish == "present" for s in conditions.values())
    assert every["nominal"].taker is None and every["nominal"].task.finish == "place"
    assert {s.taker.action for s in conditions.values()} == {"take", "grip_and_let_go", "push"}
    assert not conditions["take_without_hand_markers"].take.hand_markers
    assert conditions["take_recorded_kth"].taker.has_recorded_path()
    # The hoists and horizontal pulls at about 0.3, 0.6 and 1.0 m/s of peak speed.
    for kind, direction in (("hoist", [0.0, 0.0, 1.0]), ("pull", [1.0, 0.0, 0.0])):
        for speed in (0.3, 0.6, 1.0):
            taker = conditions[f"take_{kind}_{speed}mps"].taker
            assert taker.pull_direction == direction
            assert 1.875 * taker.pull_distance / taker.pull_duration == pytest.approx(speed, rel=0.01)
    rows = [{"condition": "c", "seed": k, "success": True, "failures": "", "detection_delay_s": 0.01,
             "release_delay_s": 0.1, "peak_free_space_force_n": 20.0, "false_contact_s": 0.0, "dropped": False,
             "taken": True, "take_release_delay_s": 0.1 * (k + 1), "peak_resistance_n": 10.0 * (k + 1),
             "false_release": k == 2} for k in range(3)]
    summary, = rb.summarize(rows)
    assert summary["take_release_delay_p95_s"] == pytest.approx(0.29)
    assert summary["peak_resistance_p95_n"] == pytest.approx(29.0) and summary["false_release_runs"] == 1


@pytest.mark.parametrize("direction_time", [0.05, 0.0], ids=["smoothed", "latest sample"])
def test_a_noisy_box_returning_from_a_push_does_not_point_at_the_taker(direction_time):
    """After a sideways push the window still reads a departure while the box, back within a few
    mm, is seen through 1.4 mm of noise: one sample of it may point anywhere.  The smoothed
    direction says "sideways" throughout; the latest sample alone (direction_time 0) does not."""
    rng = np.random.default_rng(3)
    noise = {round(t, 6): rng.normal(0.0, 0.0014, 3) for t in np.arange(0.0, 2.0 + 1 / 240, 1 / 240)}
    offset = lambda t: _push(t) + noise[round(t, 6)]  # noqa: E731
    lagging = lambda t: float(1.0 <= t < 1.9)  # noqa: E731  the window's separation probability, lagging
    config = TakeDetectorConfig(direction_time=direction_time)
    taken = _detect(offset, hand=AT_THE_BOX, probability=lagging, config=config)
    assert (taken is None) == (direction_time > 0)
