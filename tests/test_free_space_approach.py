"""The approach along the grasp normals (free_space/normal_approach.py, issue 11 items 1-2).

Unit level: the state machine alone, the keep-out rule, and the virtual-object planner on its own
fed a box pose trajectory, with ideal arms (each tick the end-effectors are where the planner
commanded them).  Closed loop: the hand-over on hard conditions, with Drake's contact results as
the oracle for which robot geometry touches the box.
"""

import dataclasses
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from conftest import run_planner_with_ideal_arms
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.normal_approach import (
    CLOSE,
    PREGRASP,
    NormalApproach,
    NormalApproachParameters,
    dodge_offset,
    keep_out_offset,
)
from handover_drake.free_space.virtual_object_planner import VirtualObjectPlanner
from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.scene.plant import build_scene

STANDOFF = -0.004
X_I = np.array([0.55, 0.0, 0.45])
BOX_HALF = np.array([0.1325, 0.1825, 0.125])


# ---------------------------------------------------------------------------------------------
# The state machine alone


def _errors(gap, lateral=0.0, speed=0.0, tangential=0.0):
    return [(gap, lateral, 0.0, speed, tangential)] * 2


def test_closes_only_after_the_dwell_and_backs_off_when_misaligned():
    p = NormalApproachParameters()
    approach = NormalApproach(p, STANDOFF)
    state = approach.initial_state(p.pregrasp_standoff)
    h, t = 1e-3, 0.0
    # Misaligned laterally (2 cm): stays in PREGRASP at the pre-grasp offset.
    for _ in range(500):
        approach.step(state, t, h, _errors(p.pregrasp_standoff, lateral=0.02), 0.0, 1.0, p.pregrasp_standoff, 0.0)
        t += h
    assert state[0] == PREGRASP and state[2] == pytest.approx(p.pregrasp_standoff, abs=1e-9)
    # Aligned: CLOSE comes after align_dwell, not before.
    start = t
    while state[0] == PREGRASP:
        approach.step(state, t, h, _errors(state[2]), 0.0, 1.0, p.pregrasp_standoff, 0.0)
        t += h
        assert t - start < p.align_dwell + 0.01
    assert t - start >= p.align_dwell - 1e-9
    # Closing: never faster than closing_speed; touch_speed through the touch zone; stops at
    # the standoff.
    rates, offsets = [], []
    for _ in range(3000):
        approach.step(state, t, h, _errors(state[2]), 0.0, 1.0, p.pregrasp_standoff, 0.0)
        t += h
        offsets.append(state[2])
        rates.append(state[3])
    rates, offsets = np.array(rates), np.array(offsets)
    assert state[0] == CLOSE
    assert rates.min() >= -p.closing_speed - 1e-9
    in_zone = np.abs(offsets) < 1e-3  # the face is at c = 0
    assert in_zone.any()
    np.testing.assert_allclose(-rates[in_zone], p.touch_speed, rtol=0.02)
    assert offsets[-1] == pytest.approx(STANDOFF, abs=2e-4)
    assert state[2] == pytest.approx(state[4])  # the pair closes together
    # The box slides 4 cm sideways: back off to the pre-grasp.
    approach.step(state, t, h, _errors(state[2], lateral=0.04), 0.0, 1.0, p.pregrasp_standoff, 0.0)
    assert state[0] == PREGRASP
    for _ in range(2000):
        approach.step(state, t, h, _errors(state[2], lateral=0.04), 0.0, 1.0, p.pregrasp_standoff, 0.0)
        t += h
    assert state[2] == pytest.approx(p.pregrasp_standoff, abs=1e-4)


@pytest.mark.parametrize("blocker", ["speed", "orientation", "coordination", "gap"])
def test_each_entry_limit_blocks_the_closing(blocker):
    p = NormalApproachParameters()
    approach = NormalApproach(p, STANDOFF)
    state = approach.initial_state(p.pregrasp_standoff)
    errors = _errors(p.pregrasp_standoff + (0.03 if blocker == "gap" else 0.0),
                     speed=0.08 if blocker == "speed" else 0.0)
    orientation = 0.12 if blocker == "orientation" else 0.0
    gamma = 0.9 if blocker == "coordination" else 1.0
    for k in range(1000):
        approach.step(state, k * 1e-3, 1e-3, errors, orientation, gamma, p.pregrasp_standoff, 0.0)
    assert state[0] == PREGRASP


def test_parameters_reject_a_short_standoff_and_missing_hysteresis():
    with pytest.raises(ValueError, match="pregrasp_standoff"):
        NormalApproachParameters(pregrasp_standoff=0.03).validate()
    with pytest.raises(ValueError, match="backoff_lateral"):
        NormalApproachParameters(backoff_lateral=0.005).validate()
    with pytest.raises(ValueError, match="dodge_speed"):
        NormalApproachParameters(dodge_speed=0.0).validate()
    with pytest.raises(ValueError, match="dodge_horizon"):
        NormalApproachParameters(dodge_speed=0.3, dodge_horizon=-1.0).validate()


def test_keep_out_holds_the_target_outside_the_face_the_paddle_is_nearest():
    half = (0.25, 0.23, 0.25)
    # Beside the box's -x face (inside the inflated box, shallowest along x): a target inside
    # the box is held at x = -0.25; y and z are free.
    shift = keep_out_offset((-0.24, 0.01, 0.0), (0.0, 0.2425, 0.0), half)
    assert shift == pytest.approx((-0.25, 0.0, 0.0))
    # A target already outside along that axis is not moved.
    assert keep_out_offset((-0.24, 0.01, 0.0), (-0.3, 0.0, 0.0), half) == (0.0, 0.0, 0.0)
    # Outside the inflated box: no shift.
    assert keep_out_offset((-0.26, 0.0, 0.0), (0.0, 0.0, 0.0), half) == (0.0, 0.0, 0.0)


def test_dodge_offset_clears_the_path_sideways():
    """A box (unrotated, half-extents 0.25 x 0.30 x 0.25 inflated) moving +x at 1 m/s, 0.4 s
    horizon: its path is x in (-0.25, 0.65), and across it the support is 0.30 along y."""
    axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    half, v, side = (0.25, 0.30, 0.25), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    # Ahead of the box, 0.2 m off its centre line in y: the target is held 0.30 m off, away from
    # the line (only across it; along the velocity it is free).
    shift = dodge_offset((0.5, 0.2, 0.0), (0.5, 0.2, 0.0), v, axes, half, 0.4, side)
    assert shift == pytest.approx((0.0, 0.1, 0.0))
    # The support across the path is the box's along that direction: 45 deg between y and z.
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    shift = dodge_offset(tuple(0.2 * n), tuple(0.2 * n), v, axes, half, 0.4, side)
    assert np.array(shift) == pytest.approx((np.dot(np.abs(n), half[:3] * np.array([0, 1, 1])) - 0.2) * n)
    # A target already clear across the path is not moved; nor is a paddle out of the path:
    # beside it, behind the box, or beyond the horizon.
    assert dodge_offset((0.5, 0.2, 0.0), (0.5, 0.35, 0.0), v, axes, half, 0.4, side) == (0.0, 0.0, 0.0)
    for paddle in ((0.5, 0.31, 0.0), (-0.26, 0.0, 0.0), (0.66, 0.0, 0.0)):
        assert dodge_offset(paddle, paddle, v, axes, half, 0.4, side) == (0.0, 0.0, 0.0)
    # Right on the centre line: it steps to ``side``.
    assert dodge_offset((0.3, 0.0, 0.0), (0.3, 0.0, 0.0), v, axes, half, 0.4, side) == pytest.approx((0.0, 0.3, 0.0))
    # A rotated box: the support follows its axes (yawed 90 deg, y across becomes its x).
    yawed = ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    shift = dodge_offset((0.3, 0.1, 0.0), (0.3, 0.1, 0.0), v, yawed, half, 0.4, side)
    assert shift == pytest.approx((0.0, 0.25 - 0.1, 0.0))


# ---------------------------------------------------------------------------------------------
# The planner alone, ideal arms


@pytest.fixture(scope="module")
def scene():
    return build_scene(DiagramBuilder())


def _run_planner(scene, approach, box_path, duration):
    """The planner fed ``box_path(t) -> (position, velocity)`` (upright box) at 240 Hz, with the
    end-effectors placed where it commanded them at the previous tick (its measurement and tick
    at the configured periods, 240 Hz both, driven by hand in the order of its one event: the
    measurement, then the tick).  Each sample shows the box one measurement period earlier, as
    the motion capture's sampler does when read at its own instants.  Returns per tick: time,
    box position, commanded paddle positions (2, 3) and velocities, the approach state."""
    config = FreeSpaceConfig(coordination_radius=0.08, coordination_sharpness=30.0, standoff=STANDOFF, approach=approach)
    offsets = tuple(f.GetFixedPoseInBodyFrame() for f in (scene.grasp_left, scene.grasp_right))
    planner = VirtualObjectPlanner(config.planner_parameters(scene), offsets)
    return run_planner_with_ideal_arms(planner, config, box_path, duration)


def _arrival(start, duration, t0=0.2):
    start = np.asarray(start, dtype=float)

    def path(t):
        s, ds, _ = minimum_jerk((t - t0) / duration)
        return start + s * (X_I - start), ds / duration * (X_I - start)

    return path


def _face_coordinates(run):
    """Per tick and paddle: (normal gap outside its face, lateral offset) for the upright box."""
    rel = run["paddle"] - run["box"][:, None, :]
    sign = np.array([1.0, -1.0])  # left paddle at the +y face
    gap = rel[:, :, 1] * sign - BOX_HALF[1]
    lateral = np.hypot(rel[:, :, 0], rel[:, :, 2])
    return gap, lateral


def test_planner_hovers_at_the_pregrasp_then_closes_along_the_normals(scene):
    p = NormalApproachParameters()
    run = _run_planner(scene, p, _arrival([1.1, 0.0, 0.45], 1.5), duration=4.0)
    gap, lateral = _face_coordinates(run)
    phase = run["approach"][:, 0]
    assert phase[-1] == CLOSE
    close = np.flatnonzero(phase == CLOSE)[0]
    # Until the closing starts, both paddles stay at least the pre-grasp standoff (less the
    # filter's transients, well under a centimetre) outside the faces' planes.
    assert gap[:close].min() >= p.pregrasp_standoff - 0.008
    # The closing starts aligned: within the lateral and speed limits, the box at rest.
    assert lateral[close].max() <= p.lateral_tolerance
    # Along the normal: the lateral offset stays small while closing, the gap ends at the standoff.
    assert lateral[close:].max() <= p.lateral_tolerance
    np.testing.assert_allclose(gap[-1], STANDOFF, atol=1e-3)
    # Closing speed along the normal, from the commanded velocities: never above closing_speed,
    # and touch_speed where the paddles reach the faces.
    dt = run["t"][1] - run["t"][0]
    closing = -np.diff(gap[close:], axis=0) / dt
    assert closing.max() <= p.closing_speed + 0.01
    at_face = np.flatnonzero(np.abs(gap[close:-1, 0]) < 5e-4)
    assert at_face.size
    np.testing.assert_allclose(closing[at_face], p.touch_speed, rtol=0.1)


def test_paper_planner_cuts_straight_at_the_grasp_points(scene):
    """The same arrival with the paper's approach: the paddles are within the pre-grasp standoff
    of the faces while still laterally off (what the approach along the normals prevents)."""
    run = _run_planner(scene, None, _arrival([1.1, 0.0, 0.45], 1.5), duration=3.0)
    gap, lateral = _face_coordinates(run)
    assert np.any((gap < 0.05) & (lateral > 0.03))


def test_planner_backs_off_when_the_box_is_taken_away(scene):
    p = NormalApproachParameters()
    arrive = _arrival([1.1, 0.0, 0.45], 1.5)
    away_start = 3.6  # closed by then (the box stops at 1.7 s)

    def path(t):
        position, velocity = arrive(t)
        s, ds, _ = minimum_jerk((t - away_start) / 0.6)
        move = np.array([0.25, 0.0, 0.0])  # the person takes it back 25 cm
        return position + s * move, velocity + ds / 0.6 * move

    run = _run_planner(scene, p, path, duration=5.0)
    phase = run["approach"][:, 0]
    t = run["t"]
    gap, _ = _face_coordinates(run)
    assert np.any(phase[t < away_start] == CLOSE)
    assert np.all(phase[t > away_start + 0.5] == PREGRASP)
    # Back at (or beyond) the pre-grasp standoff once the box is away.
    assert gap[-1].min() >= p.pregrasp_standoff - 0.005


def test_planner_keeps_the_paddles_out_of_a_box_arriving_from_the_side(scene):
    """A box from 50 degrees to the side, 1 m away: its path crosses where the left paddle
    waits.  With the approach, the commanded paddle points never enter the box grown by the
    paddle's half-width (the plate would touch it) before closing; the paper's planner, with the
    same ideal arms, lets the box run into the paddle."""
    start = X_I + 1.0 * np.array([math.cos(math.radians(50)), math.sin(math.radians(50)), 0.0])
    start[2] = 0.35

    def inside(run, until=None):
        rel = np.abs(run["paddle"] - run["box"][:, None, :])
        grown = BOX_HALF + np.array([0.075, 0.0, 0.075])
        hit = np.all(rel < grown, axis=2)
        return hit[:until] if until is not None else hit

    run = _run_planner(scene, NormalApproachParameters(), _arrival(start, 2.0), duration=4.0)
    phase = run["approach"][:, 0]
    assert phase[-1] == CLOSE
    close = np.flatnonzero(phase == CLOSE)[0]
    assert not inside(run, close).any()
    paper = _run_planner(scene, None, _arrival(start, 2.0), duration=2.4)
    assert inside(paper).any()


# ---------------------------------------------------------------------------------------------
# Closed loop: the hand-over on hard conditions


def _handover_with_contact_oracle(overrides):
    """Run the default hand-over with ``overrides`` (dotted -> value), watching Drake's contact
    results at every step.  Returns (metrics, oracle): the oracle has ``bad_contacts`` (robot
    geometry on the box other than a pad on its own face, before the first switch to contact),
    ``touch_speed`` (per paddle, relative normal speed just before its first touch) and
    ``peak_force`` (per paddle, the largest normal force before the switch)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import EventStatus

    from handover_drake.handover import load_handover
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.metrics import handover_metrics

    scenario = load_handover()
    for dotted, value in overrides.items():
        section, name = dotted.split(".")
        if section == "seed":
            continue
        setattr(getattr(scenario, section), name, value)
    scenario = dataclasses.replace(scenario, seed=overrides.get("seed.seed", 0))
    built = build_handover(scenario)
    scene, plant = built.scene, built.scene.plant
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    selector = built.systems["selector"]
    selector_context = selector.GetMyContextFromRoot(context)
    inspector = scene.scene_graph.model_inspector()
    box = plant.GetBodyByName("box", scene.box)
    paddles = [int(f.body().index()) for f in scene.paddle_frames]
    robot = {int(i) for m in scene.arm_instances for i in plant.GetBodyIndices(m)}
    own_face = (1.0, -1.0)  # left paddle on the box's +y face
    oracle = dict(bad_contacts=[], touch_speed=[None, None], peak_force=[0.0, 0.0], switched=False,
                  speed=[0.0, 0.0])

    def monitor(ctx):
        if selector.GetOutputPort("mode").Eval(selector_context)[0] >= 0.5:
            oracle["switched"] = True
        if oracle["switched"]:
            return EventStatus.Succeeded()
        X_WB = box.EvalPoseInWorld(plant_context)
        V_WB = box.EvalSpatialVelocityInWorld(plant_context)
        R = X_WB.rotation().matrix()
        results = plant.get_contact_results_output_port().Eval(plant_context)
        force, touching = [0.0, 0.0], [False, False]
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if int(box.index()) not in (a, b):
                continue
            other = b if a == int(box.index()) else a
            if other not in robot:
                continue
            pair = info.point_pair()
            name = inspector.GetName(pair.id_B if a == int(box.index()) else pair.id_A)
            p_B = R.T @ (info.contact_point() - X_WB.translation())
            if other in paddles:
                i = paddles.index(other)
                touching[i] = True
                force[i] += abs(float(info.contact_force() @ pair.nhat_BA_W))
                if "pad_" in name and p_B[1] * own_face[i] > 0.17:
                    continue
            oracle["bad_contacts"].append((ctx.get_time(), name))
        for i, frame in enumerate(scene.paddle_frames):
            if touching[i] and oracle["touch_speed"][i] is None:
                oracle["touch_speed"][i] = oracle["speed"][i]
            oracle["peak_force"][i] = max(oracle["peak_force"][i], force[i])
            p = frame.CalcPoseInWorld(plant_context).translation()
            v = frame.CalcSpatialVelocityInWorld(plant_context).translational()
            v_box = V_WB.translational() + np.cross(V_WB.rotational(), p - X_WB.translation())
            oracle["speed"][i] = float((v - v_box) @ (-R[:, 1] * own_face[i]))
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
    logs, t = {}, None
    for name, logger in built.loggers.items():
        log = logger.FindLog(context)
        logs[name] = log.data().copy()
        t = log.sample_times().copy() if t is None else t
    return handover_metrics(t, logs, scenario), oracle


HARD = {
    "fast approach (1.5 s)": {"carrier.approach_duration": 1.5},
    "from the side (issue 11)": {"carrier.start_position": [1.0, 0.35, 0.35]},
}


@pytest.fixture(scope="module")
def hard_runs():
    with ProcessPoolExecutor(max_workers=2) as pool:
        return dict(zip(HARD, pool.map(_handover_with_contact_oracle, HARD.values())))


@pytest.mark.parametrize("name", list(HARD))
def test_hard_condition_hands_over_touching_only_with_the_pads(hard_runs, name):
    metrics, oracle = hard_runs[name]
    assert metrics["handed_over"] and not metrics["dropped"], name
    assert metrics["placed_error_m"] < 0.03 and metrics["tilt_deg"] < 5.0, name
    assert metrics["switches_to_contact"] == 1 and metrics["switches_to_free"] == 1, name
    assert metrics["false_contact_s"] == 0.0, name
    assert metrics["detection_delay_s"] is not None and metrics["detection_delay_s"] < 0.3, name
    assert oracle["bad_contacts"] == [], name
    touched = [s for s in oracle["touch_speed"] if s is not None]
    assert touched, name
    assert max(touched) <= 0.15, name


def test_the_packed_constants_sit_at_the_indices_the_kernels_read():
    """Each field of NormalApproachParameters that the approach's kernels read is at its named
    index of pack_approach_constants (distinct values, so a swapped pair would show)."""
    import dataclasses

    from handover_drake.free_space import normal_approach as na

    names = [f.name for f in dataclasses.fields(NormalApproachParameters)]
    fields = {name: 1.0 + 0.001 * k for k, name in enumerate(names) if name in na._PACKED}
    p = dataclasses.replace(NormalApproachParameters(), **fields)
    ap = na.pack_approach_constants(p, -0.004)
    assert ap.size == len(na._PACKED) + 1 and ap[na.STANDOFF] == -0.004
    for name, value in fields.items():
        assert ap[getattr(na, name.upper())] == value, name
