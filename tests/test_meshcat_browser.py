"""The hand-over's Meshcat view in a real browser (headless Chromium, software WebGL).

A short seeded hand-over is recorded once (module fixture); the saved replay is opened in
Chromium, driven over the DevTools protocol on a pipe (``handover_drake.handover.replay_browser``),
seeked to chosen animation times and screenshotted.  Only loopback is used: the replay is a local
file, and the live test's Meshcat serves on localhost.

Chromium is Debian's ``chromium`` (``.ci/run`` installs it).  Without it these tests skip, loudly,
except under CI (``$CI`` set), where they fail.
"""

import dataclasses
import os
import time
import warnings

import numpy as np
import pytest

from handover_drake import handover
from handover_drake.handover.meshcat_view import BAR_POSITION, PAUSE_BUTTON
from handover_drake.handover.replay_browser import ReplayBrowser, find_chromium

CHROMIUM = find_chromium()
if CHROMIUM is None:
    _reason = ("Chromium not found: the real-browser Meshcat tests did NOT run "
               "(apt-get install -y chromium, or set $CHROMIUM)")
    if os.environ.get("CI"):
        raise RuntimeError(_reason + " - required under CI")
    warnings.warn(_reason)
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="CHROMIUM MISSING: real-browser Meshcat test skipped (apt-get install -y chromium)")

DURATION = 5.5
"""Long enough for the contact switch (~3.2 s with the approach along the normals), the end of the
release (~4.2 s) and the withdrawal."""
DROPOUT = (1.0, 1.1)
"""A forced motion-capture blackout [s] while the box is still far: the markers must vanish."""
BAR_HEIGHT = 0.5


def _scenario():
    scenario = dataclasses.replace(handover.load_handover(), duration=DURATION)
    scenario.mocap.forced_dropouts = [list(DROPOUT)]
    return scenario


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """(path of the saved replay, the recorded run's result)."""
    path = tmp_path_factory.mktemp("replay") / "handover_replay.html"
    result = handover.simulate_handover(_scenario(), record=str(path), show_progress=False)
    return path, result


@pytest.fixture(scope="module")
def times(replay):
    """Animation times: free mode (box on its way), contact mode (person still holding), the
    contact switch, the end of the release, from the recorded run's logs."""
    _, result = replay
    t, mode, released = result.t, result.logs["mode"][0], result.logs["carrier_released"][0]
    switch = float(t[np.flatnonzero(mode >= 0.5)[0]])
    release_end = float(t[np.flatnonzero(released >= 0.5)[0]])
    return {"free": 1.5, "switch": switch, "contact": switch + 0.6, "released": release_end}


@pytest.fixture(scope="module")
def browser(replay):
    path, _ = replay
    with ReplayBrowser(path) as page:
        yield page


def _sample(result, name, t):
    """The logged signal ``name`` at time t (the last sample at or before t)."""
    i = int(np.searchsorted(result.t, t + 1e-9)) - 1
    return result.logs[name][:, i]


def _changed(a, b, tolerance=8):
    """Pixels that differ between two screenshots (any channel by more than ``tolerance``)."""
    return np.any(np.abs(a.astype(int) - b.astype(int)) > tolerance, axis=2)


def test_recording_does_not_change_the_run(replay):
    # The overlay only reads (no push button without live controls): the recorded run equals a
    # run without Meshcat, sample for sample.
    _, recorded = replay
    plain = handover.simulate_handover(_scenario(), show_progress=False)
    for name in ("box_state", "mode", "contact_probability", "markers_measured"):
        np.testing.assert_array_equal(recorded.logs[name], plain.logs[name], err_msg=name)


def test_times_are_in_the_modes_they_are_named_after(replay, times):
    _, result = replay
    assert _sample(result, "mode", times["free"])[0] == 0.0
    assert _sample(result, "mode", times["contact"])[0] == 1.0
    assert times["contact"] < times["released"] < DURATION - 0.3


@needs_chromium
def test_two_animation_times_look_different(browser, times):
    browser.seek(times["free"])
    free = browser.screenshot()
    browser.seek(times["contact"])
    contact = browser.screenshot()
    browser.seek(times["free"])
    again = browser.screenshot()
    assert free.shape == (800, 1280, 3)
    share = _changed(free, contact).mean()
    print(f"free (t = {times['free']} s) and contact (t = {times['contact']:.2f} s) frames differ in {share:.1%} of the pixels")
    assert share > 0.02, f"free and contact frames differ in only {share:.1%} of the pixels"
    # ... while the same time renders the same picture (the difference is the animation's).
    assert _changed(free, again).mean() < 0.001


@needs_chromium
def test_work_cell_fills_the_frame_with_the_arms_apart(browser, times):
    browser.seek(times["contact"])
    browser.set_visible("/handover", False)
    try:
        everything = browser.screenshot()
        browser.set_visible("/drake", False)
        background = browser.screenshot()
        arm_masks = {}
        for arm, other in (("left_arm", "right_arm"), ("right_arm", "left_arm")):
            browser.set_visible("/drake", True)
            for hidden in (other, "box", "table"):
                browser.set_visible(f"/drake/visualizer/{hidden}", False)
            arm_masks[arm] = _changed(browser.screenshot(), background)
            for hidden in (other, "box", "table"):
                browser.set_visible(f"/drake/visualizer/{hidden}", True)
    finally:
        browser.set_visible("/drake", True)
        browser.set_visible("/handover", True)
    share = _changed(everything, background).mean()
    print(f"work cell (arms, box, table) fills {share:.1%} of the 1280x800 frame")
    assert share >= 0.15
    left, right = arm_masks["left_arm"], arm_masks["right_arm"]
    for arm, mask in arm_masks.items():
        assert mask.mean() > 0.01, f"{arm} hardly visible ({mask.mean():.2%} of the frame)"
    overlap = (left & right).sum() / min(left.sum(), right.sum())
    print(f"arms overlap in {overlap:.1%} of the smaller arm's pixels")
    assert overlap < 0.2, f"the arms overlap in {overlap:.0%} of the smaller one's pixels"
    columns = np.arange(left.shape[1])
    gap = abs(columns @ left.sum(axis=0) / left.sum() - columns @ right.sum(axis=0) / right.sum())
    assert gap > 0.15 * left.shape[1], f"arm centroids only {gap:.0f} px apart"


def _pad_colour(browser, t):
    """Mean RGB of the pixels the pad covers occupy at time t (where hiding them changes the frame)."""
    browser.seek(t)
    with_pads = browser.screenshot()
    browser.set_visible("/handover/pads", False)
    without = browser.screenshot()
    browser.set_visible("/handover/pads", True)
    mask = _changed(with_pads, without, tolerance=20)
    assert mask.mean() > 0.0005, f"pads hardly visible at t = {t}"
    return with_pads[mask].mean(axis=0)


@needs_chromium
def test_pad_colour_shows_the_mode(browser, times):
    free = _pad_colour(browser, times["free"])
    contact = _pad_colour(browser, times["contact"])
    print(f"pad colour (mean RGB) free {np.round(free)}, contact {np.round(contact)}")
    assert np.argmax(free) == 2, f"free pads should look blue, got RGB {free}"
    assert np.argmax(contact) == 0, f"contact pads should look red, got RGB {contact}"
    assert np.linalg.norm(free - contact) > 100


@needs_chromium
def test_markers_vanish_while_dropped(browser, replay):
    _, result = replay
    for t, expect_visible in ((DROPOUT[0] - 0.1, True), (0.5 * sum(DROPOUT), False), (DROPOUT[1] + 0.1, True)):
        assert np.all(np.isfinite(_sample(result, "markers_measured", t))) == expect_visible
        browser.seek(t)
        for side in ("left", "right"):
            assert browser.property_of(f"/handover/markers/{side}", "visible") is expect_visible, (side, t)
    # Where it is shown, a marker sphere sits at the measured position (three.js world frame is
    # Drake's with z up turned to y up, so compare the group's local position, set in world).
    t = DROPOUT[1] + 0.2
    browser.seek(t)
    measured = _sample(result, "markers_measured", t)[:3]
    shown = np.array(browser.property_of("/handover/markers/left", "position.toArray()"))
    np.testing.assert_allclose(shown, measured, atol=0.01)


@needs_chromium
def test_bar_shows_the_contact_probability(browser, replay, times):
    _, result = replay
    for t in (times["free"], times["contact"]):
        browser.seek(t)
        height = browser.property_of("/handover/probability/fill", "scale.z")
        p = float(_sample(result, "contact_probability", t)[0])
        assert abs(height - max(p, 1e-3) * BAR_HEIGHT) < 0.05 * BAR_HEIGHT, (t, p, height)
    browser.seek(times["free"])
    low = browser.property_of("/handover/probability/fill", "scale.z")
    browser.seek(times["contact"])
    high = browser.property_of("/handover/probability/fill", "scale.z")
    assert low < 0.1 * BAR_HEIGHT < 0.9 * BAR_HEIGHT < high
    np.testing.assert_allclose(browser.property_of("/handover/probability/fill", "position.toArray()"),
                               BAR_POSITION, atol=1e-9)


@needs_chromium
def test_person_holds_the_box_then_withdraws(browser, replay, times):
    _, result = replay

    def hand_to_box(t):
        browser.seek(t)
        hand = np.array(browser.property_of("/handover/person", "position.toArray()"))
        return np.linalg.norm(hand - _sample(result, "box_state", t)[4:7])

    # While holding, the person's group is the box pose (the hand is drawn under the box).
    for t in (0.5, times["free"], times["contact"]):
        assert hand_to_box(t) < 0.01, t
    # After letting go the hand moves away from the box (0.35 m back, 0.2 m down in 1 s).
    assert hand_to_box(DURATION - 0.05) > 0.15


@needs_chromium
def test_live_buttons_push_the_box_and_pause(tmp_path):
    """The live page's buttons, clicked in the browser: the push moves the box; a run with the
    controls but no click equals a run without Meshcat; the pause button toggles the pause."""
    from pydrake.geometry import Meshcat
    from pydrake.systems.analysis import Simulator

    from handover_drake.handover.meshcat_view import MeshcatPause

    scenario = dataclasses.replace(handover.load_handover(), duration=0.8)
    meshcat = Meshcat()  # localhost only

    def box_y(built, simulator, click_at=None, page=None):
        ys = []
        context = simulator.get_context()
        plant = built.scene.plant
        box = plant.GetBodyByName("box", built.scene.box)
        for k in range(1, 9):
            # Click once the simulation has reached click_at (between two steps).
            if click_at is not None and abs((k - 1) * 0.1 - click_at) < 1e-9:
                before = meshcat.GetButtonClicks(built.systems["meshcat_push_button"].button)
                page.click_button(built.systems["meshcat_push_button"].button)
                page_deadline = 100
                while meshcat.GetButtonClicks(built.systems["meshcat_push_button"].button) == before:
                    page_deadline -= 1
                    assert page_deadline > 0, "the click never reached Meshcat"
                    time.sleep(0.05)
            simulator.AdvanceTo(k * 0.1)
            ys.append(box.EvalPoseInWorld(plant.GetMyContextFromRoot(context)).translation()[1])
        return np.array(ys)

    plain = handover.build_handover(scenario)
    plain_sim = Simulator(plain.diagram)
    plain_sim.Initialize()
    y_plain = box_y(plain, plain_sim)

    quiet = handover.build_handover(scenario, meshcat=meshcat, meshcat_controls=True)
    quiet_sim = Simulator(quiet.diagram)
    quiet_sim.Initialize()
    np.testing.assert_array_equal(box_y(quiet, quiet_sim), y_plain)

    pushed = handover.build_handover(scenario, meshcat=meshcat, meshcat_controls=True)
    pause = MeshcatPause(meshcat)
    with ReplayBrowser(meshcat.web_url(), replay=False) as page:
        pushed_sim = Simulator(pushed.diagram)
        pushed_sim.Initialize()
        y_pushed = box_y(pushed, pushed_sim, click_at=0.3, page=page)
        assert not pause.paused()
        page.click_button(PAUSE_BUTTON)
        for _ in range(100):
            if pause.paused():
                break
            time.sleep(0.05)
        assert pause.paused()
    np.testing.assert_array_equal(y_pushed[:3], y_plain[:3])  # identical up to the click at 0.3 s
    shift = np.max(np.abs(y_pushed[3:] - y_plain[3:]))
    print(f"the push moved the box by up to {shift * 1000:.0f} mm in y")
    assert shift > 0.01
