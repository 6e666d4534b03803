"""The paper's 1-D example (eqs. 10-11, Fig. 2) as a Drake Diagram."""

import dataclasses

import numpy as np
import pytest

from handover_drake import example_1d
from handover_drake.criterion import config as scenario
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.criterion.hysteresis_selector import HysteresisSelector
from handover_drake.criterion.mode_switch import ModeSwitch

SEEDS = range(20)


def _scenario(selector, noise=0.007, seed=0):
    s = example_1d.load_example_1d()
    return dataclasses.replace(s, selector=selector, system_noise_std=noise, agent_noise_std=noise, seed=seed)


def test_noise_free_threshold_and_confidence_differ_only_by_a_delay():
    threshold = example_1d.simulate_example_1d(_scenario(scenario.ThresholdSelector(), noise=0.0))
    confidence = example_1d.simulate_example_1d(_scenario(scenario.ConfidenceSelector(), noise=0.0))
    s = confidence.scenario
    assert threshold.metrics["switches"] == 1 and confidence.metrics["switches"] == 1
    delay = confidence.metrics["first_contact_time"] - threshold.metrics["first_contact_time"]
    window = s.estimator.window_size * s.period
    assert 0.0 <= delay <= window
    # Before the first switch both run u2 on the same states.
    before = threshold.t < threshold.metrics["first_contact_time"]
    np.testing.assert_array_equal(threshold.x[before], confidence.x[before])
    # Afterwards the trajectories differ by no more than what the delay allows: |x'| * delay.
    x_dot = np.abs(confidence.x + confidence.u)
    assert np.max(np.abs(threshold.x - confidence.x)) <= x_dot.max() * delay
    assert abs(threshold.x[-1] - confidence.x[-1]) < 1e-4


def test_noisy_threshold_chatters_and_confidence_switches_once():
    threshold_switches, confidence_once = [], 0
    for seed in SEEDS:
        thr = example_1d.simulate_example_1d(_scenario(scenario.ThresholdSelector(), seed=seed))
        conf = example_1d.simulate_example_1d(_scenario(scenario.ConfidenceSelector(), seed=seed))
        threshold_switches.append(thr.metrics["switches"])
        confidence_once += conf.metrics["switches"] == 1
        assert conf.metrics["false_contact_time"] == 0.0, f"seed {seed}: contact while the true distance > delta"
    assert np.median(threshold_switches) >= 10
    assert confidence_once >= 19


def test_contact_under_the_confidence_rule_is_smooth():
    conf = example_1d.simulate_example_1d(_scenario(scenario.ConfidenceSelector(), seed=3))
    thr = example_1d.simulate_example_1d(_scenario(scenario.ThresholdSelector(), seed=3))
    assert conf.metrics["control_total_variation"] < 0.1 * thr.metrics["control_total_variation"]
    assert conf.metrics["time_in_contact"] > 1.0


def test_scenario_file_swaps_the_selector(tmp_path):
    text = (DIAGRAMS_DIR / "example_1d.yaml").read_text()
    assert "!ConfidenceSelector" in text
    swapped = tmp_path / "threshold.yaml"
    head = text[: text.index("\nselector: !ConfidenceSelector")]
    swapped.write_text(head + "\nselector: !ThresholdSelector {}\n")
    s = example_1d.load_example_1d(swapped)
    assert isinstance(s.selector, scenario.ThresholdSelector)
    built = example_1d.build_example_1d(s)
    assert type(built.selector).__name__ == "ThresholdSelector"


def test_unknown_selector_lists_the_valid_ones(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("selector: !MagicSelector {}\n")
    with pytest.raises(ValueError, match=r"unknown component '!MagicSelector'.*ConfidenceSelector.*ThresholdSelector"):
        example_1d.load_example_1d(path)


def test_bad_scenario_values_name_the_parameter(tmp_path):
    for text, name in [
        ("estimator: {window_size: 1}\n", "window_size"),
        ("estimator: {contact_distance: 0.0}\n", "contact_distance"),
        ("selector: !ConfidenceSelector {confidence: 1.5}\n", "delta_p"),
        ("system_noise_std: -0.1\n", "system_noise_std"),
    ]:
        path = tmp_path / "bad.yaml"
        path.write_text(text)
        with pytest.raises(ValueError, match=name):
            example_1d.build_example_1d(example_1d.load_example_1d(path))


def test_replacing_a_slot_in_python():
    s = _scenario(scenario.ConfidenceSelector(), seed=1)
    result = example_1d.simulate_example_1d(s, replace={"selector": HysteresisSelector(0.02, 0.03, s.period)})
    assert result.metrics["switches"] >= 1
    with pytest.raises(ValueError, match=r"slot 'switch'.*'u_contact' is size 2"):
        example_1d.build_example_1d(s, replace={"switch": ModeSwitch(2)})
    with pytest.raises(ValueError, match=r"unknown slot"):
        example_1d.build_example_1d(s, replace={"planner": ModeSwitch(1)})


def test_same_seed_same_run_bit_for_bit():
    a = example_1d.simulate_example_1d(_scenario(scenario.ThresholdSelector(), seed=9))
    b = example_1d.simulate_example_1d(_scenario(scenario.ThresholdSelector(), seed=9))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.mode, b.mode)
