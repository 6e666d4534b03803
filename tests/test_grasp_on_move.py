"""Grasp on the move (issue 23 item 1): the approach closes in on a box that keeps moving.

The failure it fixes: a hand swaying 2 cm at 0.9 Hz (peak 11 cm/s) kept the paddles hovering at
the pre-grasp for the whole run, the gate's relative speed never under its 5 cm/s.  Cause: at the
old filter bandwidth (8 rad/s) the box estimate's velocity and acceleration lag the sway by
70-105 degrees, and the virtual object, fed forward with them, overshot it twice over (4 cm at
-34 degrees against the box's 2 cm), so each paddle moved +-2 cm against its face.

Unit level: the gate's low-pass (hand-computed), the planner with ideal arms on a swaying box
(old settings never close, the scenario's do, and follow the sway).  Closed loop: the swaying
hand-over on three seeds, and the recorded KTH giver (still moving ~0.16 m/s at the grip).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from conftest import run_planner_with_ideal_arms
from handover_drake.errors import InputError
from handover_drake.free_space.normal_approach import (
    CLOSE,
    NormalApproach,
    NormalApproachParameters,
    smooth_relative_velocity,
)
from handover_drake.free_space.virtual_object_planner import VirtualObjectPlanner
from handover_drake.handover.builder import build_handover
from handover_drake.handover.scenario import HandoverScenario
from handover_drake.scene.plant import build_scene
from handover_drake.scenario_file import load_scenario

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
X_I = np.array([0.55, 0.0, 0.45])
BOX_HALF_Y = 0.1825  # the grasp faces are the box's +-y faces
SWAY, FREQUENCY = 0.02, 0.9  # the failing case: 2 cm at 0.9 Hz, peak 11 cm/s


# ---------------------------------------------------------------------------------------------
# The gate's low-pass


def test_relative_velocity_low_pass_matches_the_hand_computed_step():
    # A 1 m/s step in x from rest, tick 10 ms, time constant 50 ms: k = 1 - exp(-0.2) = 0.181269.
    w = [0.0, 0.0, 0.0]
    w = smooth_relative_velocity(w, [1.0, 0.0, -2.0], 0.01, 0.05)
    assert w == pytest.approx([0.181269247, 0.0, -0.362538494], abs=1e-9)
    # The second tick closes the same fraction of what is left: 0.181269 + 0.818731 x 0.181269.
    w = smooth_relative_velocity(w, [1.0, 0.0, -2.0], 0.01, 0.05)
    assert w[0] == pytest.approx(0.329679954, abs=1e-9)
    # No filter value yet, or no filtering: the input itself.
    assert smooth_relative_velocity(None, [0.3, 0.2, 0.1], 0.01, 0.05) == [0.3, 0.2, 0.1]
    assert smooth_relative_velocity([5.0, 5.0, 5.0], [0.3, 0.2, 0.1], 0.01, 0.0) == [0.3, 0.2, 0.1]


def test_relative_speed_time_is_checked():
    NormalApproachParameters(relative_speed_time=0.05).validate()
    for bad in (-0.01, 1.5, math.nan):
        with pytest.raises(InputError, match="relative_speed_time"):
            NormalApproachParameters(relative_speed_time=bad).validate()


# ---------------------------------------------------------------------------------------------
# The planner alone, ideal arms, on a swaying box


@pytest.fixture(scope="module")
def scene():
    return build_scene(DiagramBuilder())


def _sway_path(t):
    """The box at x_I swaying along the grasp axis from the start (the worst direction for the
    gate: each face moves towards and away from its paddle)."""
    w = 2.0 * math.pi * FREQUENCY
    y, vy = SWAY * math.sin(w * t), SWAY * w * math.cos(w * t)
    return X_I + np.array([0.0, y, 0.0]), np.array([0.0, vy, 0.0])


def _run_planner(scene, config, duration, path=_sway_path):
    """The planner fed ``path(t) -> (position, velocity)`` with ideal arms
    (:func:`conftest.run_planner_with_ideal_arms`), its intercept point at X_I.  Returns per
    tick: t, box, paddles (N, 2, 3), approach state."""
    offsets = tuple(f.GetFixedPoseInBodyFrame() for f in (scene.grasp_left, scene.grasp_right))
    config = dataclasses.replace(config, intercept_point=X_I.tolist())
    planner = VirtualObjectPlanner(config.planner_parameters(scene), offsets)
    return run_planner_with_ideal_arms(planner, config, path, duration)


def _scenario_free_space():
    return load_scenario(HandoverScenario, DIAGRAMS / "handover.yaml").free_space


def test_old_settings_never_close_on_a_swaying_box(scene):
    """The known failure at the unit level: filter 8 rad/s, object gain 8, unfiltered gate."""
    config = _scenario_free_space()
    config = dataclasses.replace(config, filter_bandwidth=8.0, object_gain=8.0,
                                 approach=dataclasses.replace(config.approach, relative_speed_time=0.0))
    run = _run_planner(scene, config, duration=6.0)
    assert not np.any(run["approach"][:, 0] == CLOSE)
    # Why: the paddles swing against the box (the gap to each face by ~+-2 cm), so their speed
    # relative to it exceeds the gate's 5 cm/s most of the time.
    late = run["t"] > 3.0
    gap = run["paddle"][late, 0, 1] - run["box"][late, 1] - BOX_HALF_Y
    assert np.ptp(gap) > 0.03
    assert np.mean(run["approach"][late, 9] > config.approach.speed_tolerance) > 0.5


def test_scenario_settings_close_on_a_swaying_box_and_follow_it(scene):
    config = _scenario_free_space()
    p = config.approach
    run = _run_planner(scene, config, duration=6.0)
    phase = run["approach"][:, 0]
    assert np.any(phase == CLOSE)
    close = np.flatnonzero(phase == CLOSE)[0]
    assert run["t"][close] < 3.0  # aligned within the first two sway periods of hovering
    assert np.all(phase[close:] == CLOSE)  # and never backed off
    # Before closing, the paddles hover at the pre-grasp within a few mm while the box sways 2 cm.
    hover = (run["t"] > 1.5) & (phase == 0.0)
    gap = run["paddle"][:, 0, 1] - run["box"][:, 1] - BOX_HALF_Y
    assert np.all(np.abs(gap[hover] - p.pregrasp_standoff) < 0.008)
    # Closed, they hold the standoff on the faces swinging +-2 cm within 8 mm (the filter's
    # residual overshoot at 0.9 Hz: ~6 mm; ~25 mm with the old settings).
    closed = run["t"] > run["t"][close] + 1.5
    assert np.all(np.abs(gap[closed] - config.standoff) < 0.008)


# ---------------------------------------------------------------------------------------------
# Closed loop: the hand-over


def _swaying_scenario(amplitude=SWAY, frequency=FREQUENCY):
    s = load_scenario(HandoverScenario, DIAGRAMS / "handover.yaml")
    return dataclasses.replace(s, carrier=dataclasses.replace(s.carrier, sway_amplitude=amplitude,
                                                              sway_frequency=frequency))


def _assert_handed_over(m):
    assert m["switches_to_contact"] == 1, m
    assert m["handed_over"] and not m["dropped"], m
    assert m["false_contact_s"] == 0.0, m
    assert m["detection_delay_s"] is not None and m["detection_delay_s"] < 0.1, m
    assert m["peak_free_space_force_n"] < 60.0, m


@pytest.fixture(scope="module")
def swaying_handover():
    return build_handover(_swaying_scenario())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_swaying_hand_is_taken_over_on_the_move(swaying_handover, seed):
    m = swaying_handover.run(seed).metrics
    _assert_handed_over(m)
    # On the move: the grasp comes within a few sway periods of the hand's arrival (3 s).
    assert m["first_contact_time_s"] < 6.0, m


def test_recorded_kth_giver_is_taken_over():
    s = load_scenario(HandoverScenario, DIAGRAMS / "handover_kth.yaml")
    _assert_handed_over(build_handover(s).run(0).metrics)
