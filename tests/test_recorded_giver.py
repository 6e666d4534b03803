"""The person replaying a recorded giver (``carrier.path``): HumanCarrier's hand target and force
on the path, the scenario's errors about it, and a short closed-loop run of
``diagrams/handover_kth.yaml``.

The paths are read from this repository's ``diagrams/`` folder by explicit paths (the installed
package's data folder may be another checkout's).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from handover_drake import cli
from handover_drake.errors import InputError
from handover_drake.handover.builder import build_handover
from handover_drake.handover.config import CarrierConfig
from handover_drake.handover.human_carrier import HumanCarrier, recorded_path, start_position
from handover_drake.handover.recorded_path import RecordedPath, RecordedPathConfig
from handover_drake.handover.scenario import load_handover

REPO = Path(__file__).resolve().parent.parent
GIVER = REPO / "diagrams" / "givers" / "kth_baton.csv"
KTH_SCENARIO = REPO / "diagrams" / "handover_kth.yaml"
HANDOVER = np.array([0.55, 0.0, 0.45])
MASS, GRAVITY = 2.5, 9.81
BOX_AT = np.array([0.9, 0.02, 0.2])  # a box held still here, upright


def _carrier_with_path(start_time=0.4, sway_amplitude=0.0, time_scale=1.0):
    config = CarrierConfig(start_time=start_time, sway_amplitude=sway_amplitude,
                           path=RecordedPathConfig(file=str(GIVER), align="auto", time_scale=time_scale))
    path = recorded_path(config, HANDOVER)
    carrier = HumanCarrier(config, BodyIndex(1), MASS, HANDOVER, gravity=GRAVITY, recorded_path=path)
    builder = DiagramBuilder()
    builder.AddSystem(carrier)
    box = builder.AddSystem(ConstantVectorSource(np.concatenate([[1.0, 0, 0, 0], BOX_AT, np.zeros(6)])))
    mode = builder.AddSystem(ConstantVectorSource(np.zeros(1)))
    builder.Connect(box.get_output_port(), carrier.GetInputPort("box_state"))
    builder.Connect(mode.get_output_port(), carrier.GetInputPort("mode"))
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    return config, path, carrier, carrier.GetMyMutableContextFromRoot(root), root


def test_the_hand_target_is_the_recorded_path_from_start_time():
    config, path, carrier, context, _ = _carrier_with_path(start_time=0.4, time_scale=1.5)
    assert path.duration == pytest.approx(1.5 * 3.208333, rel=1e-6)
    for t in np.linspace(0.0, 0.4 + path.duration + 1.0, 41):
        expected = path.at(t - 0.4)
        for got, want in zip(carrier.hand_path(context, t), expected):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # Before start_time the first sample, after the end the last, both still.
    p, v, a = carrier.hand_path(context, 0.1)
    np.testing.assert_allclose(p, path.start_position, atol=1e-12)
    assert not np.any(v) and not np.any(a)
    p, v, a = carrier.hand_path(context, 0.4 + path.duration + 2.0)
    np.testing.assert_allclose(p, HANDOVER, atol=1e-12)  # align: auto ends at the hand-over point
    assert not np.any(v) and not np.any(a)


def test_the_force_feeds_forward_the_paths_acceleration():
    config, path, carrier, context, root = _carrier_with_path(start_time=0.4)
    k, d = config.stiffness, 2.0 * math.sqrt(config.stiffness * MASS)
    accelerations = []
    for t in (0.4 + 2.1, 0.4 + 2.8, 0.4 + 3.1):  # the reach and the slowing to the grip
        root.SetTime(t)
        p, v, a = path.at(t - 0.4)
        accelerations.append(np.linalg.norm(a))
        expected = k * (p - BOX_AT) + d * v + MASS * (a + [0.0, 0.0, GRAVITY])  # the box is still
        np.testing.assert_allclose(carrier.GetOutputPort("hand_force").Eval(context), expected, rtol=1e-12, atol=1e-9)
    assert min(accelerations) > 0.9, "these instants test the feed-forward only if the path accelerates"


def test_sway_is_added_on_top_of_the_path():
    config, path, carrier, context, _ = _carrier_with_path(start_time=0.4, sway_amplitude=0.01)
    t = 2.0
    w = 2 * math.pi * config.sway_frequency
    p, _, _ = carrier.hand_path(context, t)
    sway = 0.01 * np.array([0.0, math.sin(w * t), 0.5 * math.sin(0.7 * w * t)])
    np.testing.assert_allclose(p, path.at(t - 0.4)[0] + sway, atol=1e-12)


def test_the_start_is_the_paths_first_sample_for_every_seed():
    config, path, carrier, context, _ = _carrier_with_path()
    for seed in (0, 7):
        carrier.set_seed(context, seed)
        np.testing.assert_array_equal(carrier.start_position(context), path.start_position)
        np.testing.assert_array_equal(start_position(config, seed, path), path.start_position)
    with pytest.raises(ValueError, match="recorded path"):
        start_position(config, 0)  # without the path it cannot be placed
    # Without a recorded path: the seeded minimum-jerk start, as before.
    plain = CarrierConfig()
    assert not plain.has_recorded_path() and recorded_path(plain, HANDOVER) is None
    assert not np.allclose(start_position(plain, 0), start_position(plain, 5))


def test_the_path_is_given_exactly_when_the_config_names_one():
    config, path, _, _, _ = _carrier_with_path()
    with pytest.raises(ValueError, match="recorded_path exactly when"):
        HumanCarrier(config, BodyIndex(1), MASS, HANDOVER)
    with pytest.raises(ValueError, match="recorded_path exactly when"):
        HumanCarrier(CarrierConfig(), BodyIndex(1), MASS, HANDOVER, recorded_path=path)


# ---- the scenario's errors -----------------------------------------------------------------------

def _scenario(tmp_path, path_yaml: str, name="giver.yaml") -> str:
    file = tmp_path / name
    file.write_text(f"duration: 1.0\ncarrier:\n  sway_amplitude: 0.0\n  path: {path_yaml}\n")
    return str(file)


def _cli_error(capsys, *argv) -> str:
    code = cli.main(list(argv))
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    lines = err.rstrip("\n").splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_a_bad_time_scale_is_one_line_naming_the_field(tmp_path, capsys):
    file = _scenario(tmp_path, f"{{file: {GIVER}, time_scale: 0}}")
    with pytest.raises(InputError) as caught:
        load_handover(file)
    assert str(caught.value) == f"{file}: carrier.path.time_scale must be > 0, got 0.0"
    assert _cli_error(capsys, "run", file, "--quiet") == (
        f"handover-drake run: error: {file}: carrier.path.time_scale must be > 0, got 0.0")
    file = _scenario(tmp_path, f"{{file: {GIVER}, align: sideways}}", "align.yaml")
    with pytest.raises(InputError, match=r"carrier\.path\.align must be one of 'auto', 'none', got 'sideways'"):
        load_handover(file)


def test_a_missing_file_is_one_line_naming_it(tmp_path, capsys):
    file = _scenario(tmp_path, "{file: givers/no_such_giver.csv}")
    with pytest.raises(InputError) as caught:
        load_handover(file)
    message = str(caught.value)
    assert message.startswith(f"{file}: carrier.path.file 'givers/no_such_giver.csv' not found (looked for ")
    assert str(tmp_path / "givers" / "no_such_giver.csv") in message and "\n" not in message
    line = _cli_error(capsys, "run", file, "--quiet")
    assert line.startswith(f"handover-drake run: error: {file}: carrier.path.file 'givers/no_such_giver.csv' not found")


def test_no_path_checks_nothing_and_a_relative_file_is_found_beside_the_scenario(tmp_path):
    # Without a file the other path fields are not checked (they are unused).
    assert load_handover(_scenario(tmp_path, "{file: '', time_scale: -1}")).carrier.has_recorded_path() is False
    (tmp_path / "mine.csv").write_text(GIVER.read_text())
    scenario = load_handover(_scenario(tmp_path, "{file: mine.csv}", "beside.yaml"))
    assert scenario.carrier.path.file == str((tmp_path / "mine.csv").resolve())


def test_the_kth_scenario_reads_as_written():
    carrier = load_handover(KTH_SCENARIO).carrier
    assert carrier.path == RecordedPathConfig(file=str(GIVER.resolve()), align="auto", time_scale=1.0)
    assert carrier.sway_amplitude == 0.0


# ---- closed loop -----------------------------------------------------------------------------------

def test_the_box_follows_the_recorded_path_in_the_handover_diagram():
    scenario = dataclasses.replace(load_handover(KTH_SCENARIO), duration=3.0)
    built = build_handover(scenario)
    path = RecordedPath.from_config(scenario.carrier.path, built.scene.handover_zone_centre)
    result = built.run()
    t = result.t
    box = result.logs["box_state"][4:7]
    paddles = result.logs["paddle_positions"]
    np.testing.assert_allclose(box[:, 0], path.start_position, atol=1e-3)  # starts in the hand
    # While the person holds it and the paddles are still far from it (more than 25 cm from the
    # box centre, whose faces are 12.5 cm out), the box is where the path is.
    far = np.array([min(np.linalg.norm(paddles[3 * i:3 * i + 3, k] - box[:, k]) for i in range(2))
                    for k in range(t.size)]) > 0.25
    assert np.all(result.logs["mode"][0][far] == 0)  # free space: the person alone moves the box
    target = path.sample(t - scenario.carrier.start_time)[0].T
    error = np.linalg.norm(box - target, axis=0)
    assert far[t < 2.5].all(), "the test needs the paddles away from the box over most of the path"
    # 3 mm seen, at start_time: the recording's first sample already moves (0.12 m/s).
    assert error[far].max() < 0.01, error[far].max()
    # The box really travelled: most of the 0.5 m reach is inside the checked span.
    assert np.linalg.norm(box[:, far][:, -1] - box[:, 0]) > 0.3
