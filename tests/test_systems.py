"""The detection systems as Drake LeafSystems: ports, seeding, and agreement with the stats core."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from handover_drake.criterion import stats
from handover_drake.slots import connect_inputs_by_name, require_ports
from handover_drake.criterion.confidence_selector import ConfidenceSelector
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.criterion.hysteresis_selector import HysteresisSelector
from handover_drake.criterion.mode_switch import ModeSwitch
from handover_drake.sensing.noisy_sensor import NoisySensor
from handover_drake.criterion.threshold_selector import ThresholdSelector

PERIOD = 1e-3


def _run_sensor(seed, steps=200, dropout=0.0, std=0.01):
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.array([1.0, 2.0, 3.0])))
    sensor = builder.AddSystem(NoisySensor(3, PERIOD, std, dropout_probability=dropout))
    builder.Connect(source.get_output_port(), sensor.get_input_port())
    measured = LogVectorOutput(sensor.GetOutputPort("measured"), builder, PERIOD)
    valid = LogVectorOutput(sensor.GetOutputPort("valid"), builder, PERIOD)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    sensor.set_seed(sensor.GetMyMutableContextFromRoot(context), seed)
    simulator.AdvanceTo((steps - 0.5) * PERIOD)
    return measured.FindLog(context).data(), valid.FindLog(context).data()


def test_noisy_sensor_is_reproducible_and_seeded_from_context():
    a, _ = _run_sensor(seed=5)
    b, _ = _run_sensor(seed=5)
    c, _ = _run_sensor(seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[:, 5:], c[:, 5:])


def test_noisy_sensor_statistics_and_hold():
    data, valid = _run_sensor(seed=1, steps=3000, std=0.01)
    samples = data[:, 2:]  # from the first held sample on
    assert np.all(valid[0, 2:] == 1.0)
    residual = samples - np.array([[1.0], [2.0], [3.0]])
    assert np.mean(residual) == pytest.approx(0.0, abs=0.001)
    assert np.std(residual) == pytest.approx(0.01, rel=0.05)


def test_noisy_sensor_dropout_gives_nan_and_invalid_flag():
    data, valid = _run_sensor(seed=2, steps=4000, dropout=0.25)
    lost = valid[0, 2:] == 0.0
    assert np.mean(lost) == pytest.approx(0.25, abs=0.03)
    assert np.all(np.isnan(data[:, 2:][:, lost]))
    assert not np.any(np.isnan(data[:, 2:][:, ~lost]))


def test_noisy_sensor_rejects_bad_parameters():
    with pytest.raises(ValueError, match="noise_std"):
        NoisySensor(3, PERIOD, -0.1)
    with pytest.raises(ValueError, match="period"):
        NoisySensor(3, 0.0, 0.1)
    with pytest.raises(ValueError, match="dropout_probability"):
        NoisySensor(3, PERIOD, 0.1, dropout_probability=1.0)


def _estimator_on_a_noisy_stream(builder, estimator):
    """Add ``estimator`` (d = 6) to ``builder``, fed a robot at the origin and the grasp points
    0.156 m away (stacked norm, inside delta = 0.17) through a NoisySensor (4 mm, 10 % dropout)."""
    target = np.array([0.0, 0.0, 0.11, 0.0, 0.0, -0.11])
    robot = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    truth = builder.AddSystem(ConstantVectorSource(target))
    sensor = builder.AddSystem(NoisySensor(6, PERIOD, 0.004, dropout_probability=0.1))
    builder.AddSystem(estimator)
    builder.Connect(truth.get_output_port(), sensor.get_input_port())
    builder.Connect(robot.get_output_port(), estimator.GetInputPort("system_position"))
    builder.Connect(sensor.GetOutputPort("measured"), estimator.GetInputPort("agent_position"))
    return estimator


def test_estimator_ticks_equal_the_batch_path():
    """Feed the estimator a noisy approach through a NoisySensor; compare every tick."""
    params = stats.CriterionParameters(6, 15, 0.17, 0.004, mode="normal")
    builder = DiagramBuilder()
    estimator = _estimator_on_a_noisy_stream(builder, ContactProbabilityEstimator(params, PERIOD))
    logs = {
        name: LogVectorOutput(estimator.GetOutputPort(name), builder, PERIOD)
        for name in ("contact_probability", "separation_probability", "distance_measured", "distance_mean")
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(0.3995)
    data = {name: log.FindLog(context).data()[0] for name, log in logs.items()}
    # distance_measured at log k is the sample the estimator pushed at tick k-1.
    r = data["distance_measured"]
    assert np.isnan(r).mean() > 0.05
    contact, separation = stats.contact_probability_batch(r[1:], params)
    np.testing.assert_allclose(data["contact_probability"][1:], contact, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(data["separation_probability"][1:], separation, rtol=1e-9, atol=1e-12)
    assert not np.any(np.isnan(data["contact_probability"]))
    assert data["contact_probability"][-1] > 0.99  # held 14 mm inside delta, sigma 4 mm


def _selector_modes(selector, inputs: dict):
    """Run a selector on piecewise-constant inputs (one value per tick) and log its mode."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    builder = DiagramBuilder()
    builder.AddSystem(selector)
    steps = len(next(iter(inputs.values())))
    times = np.arange(steps + 1) * PERIOD
    for name, values in inputs.items():
        values = np.append(values, values[-1])
        source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, values.reshape(1, -1))))
        builder.Connect(source.get_output_port(), selector.GetInputPort(name))
    log = LogVectorOutput(selector.GetOutputPort("mode"), builder, PERIOD)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo((steps + 0.5) * PERIOD)
    # Mode logged at tick k+1 is the decision on the input at tick k.
    return log.FindLog(simulator.get_context()).data()[0][1 : steps + 1]


def test_threshold_selector_follows_eq2_and_holds_on_nan():
    r = np.array([0.05, 0.01, 0.03, np.nan, 0.02, 0.021, np.nan])
    np.testing.assert_array_equal(_selector_modes(ThresholdSelector(0.02, PERIOD), {"distance_measured": r}), [0, 1, 0, 0, 1, 0, 0])


def test_hysteresis_selector():
    r = np.array([0.05, 0.025, 0.019, 0.025, 0.029, 0.031, 0.025, 0.019])
    modes = _selector_modes(HysteresisSelector(0.02, 0.03, PERIOD), {"distance_measured": r})
    np.testing.assert_array_equal(modes, [0, 0, 1, 1, 1, 0, 0, 1])


def test_confidence_selector_latches_and_releases():
    pc = np.array([0.5, 0.995, 0.2, 0.0, 0.0, 0.0])
    ps = np.array([0.0, 0.0, 0.5, 0.995, 0.0, 0.0])
    latched = _selector_modes(ConfidenceSelector(0.99, PERIOD), {"contact_probability": pc, "separation_probability": ps})
    np.testing.assert_array_equal(latched, [0, 1, 1, 1, 1, 1])
    released = _selector_modes(
        ConfidenceSelector(0.99, PERIOD, release=True), {"contact_probability": pc, "separation_probability": ps}
    )
    np.testing.assert_array_equal(released, [0, 1, 1, 0, 0, 0])


def test_selector_parameter_errors():
    with pytest.raises(ValueError, match="delta_p"):
        ConfidenceSelector(1.0, PERIOD)
    with pytest.raises(ValueError, match="contact_distance"):
        ThresholdSelector(0.0, PERIOD)
    with pytest.raises(ValueError, match="exit_distance"):
        HysteresisSelector(0.03, 0.02, PERIOD)


def test_mode_switch_forwards_the_selected_input():
    switch = ModeSwitch(2)
    context = switch.CreateDefaultContext()
    switch.GetInputPort("u_contact").FixValue(context, [1.0, 2.0])
    switch.GetInputPort("u_free").FixValue(context, [3.0, 4.0])
    switch.GetInputPort("mode").FixValue(context, [1.0])
    np.testing.assert_array_equal(switch.GetOutputPort("u").Eval(context), [1.0, 2.0])
    switch.GetInputPort("mode").FixValue(context, [0.0])
    np.testing.assert_array_equal(switch.GetOutputPort("u").Eval(context), [3.0, 4.0])


def test_slot_checks_name_the_problem():
    with pytest.raises(ValueError, match=r"slot 'selector'.*no output port 'mode'"):
        require_ports("selector", ModeSwitch(1), outputs={"mode": 1})
    with pytest.raises(ValueError, match=r"'u_contact' is size 2, expected size 1"):
        require_ports("switch", ModeSwitch(2), inputs={"u_contact": 1})
    builder = DiagramBuilder()
    selector = builder.AddSystem(ThresholdSelector(0.02, PERIOD))
    with pytest.raises(ValueError, match=r"'distance_measured'.*has no source; available: \['contact_probability'\]"):
        source = builder.AddSystem(ConstantVectorSource([0.5]))
        connect_inputs_by_name(builder, "selector", selector, {"contact_probability": source.get_output_port()})


@pytest.mark.parametrize("mode,spread,dimension", [("normal", "standard_error", 6), ("normal", "per_sample", 3),
                                                   ("chi", "standard_error", 6), ("chi", "per_sample", 3),
                                                   ("chi", "standard_error", 1)])
def test_compiled_estimator_tick_equals_the_window_and_probabilities(mode, spread, dimension):
    """estimator_kernel.estimator_tick against RunningWindow.push + stats.probabilities (the
    statement) on a stream with missing samples, outliers leaving the window (its refresh in
    Python) and a short refresh period, in both chi parities."""
    from handover_drake.criterion import estimator_kernel

    rng = np.random.default_rng(7)
    params = stats.CriterionParameters(dimension, 12, 0.05, 0.004, mode=mode, spread=spread, min_valid=3)
    refresh_every = 40
    packed = estimator_kernel.pack_parameters(params, refresh_every)
    window = stats.RunningWindow(params.window_size, refresh_every=refresh_every)
    state = np.concatenate([stats.RunningWindow.initial_state(params.window_size), np.full(5, np.nan)])
    first = state.size - 5
    refreshes = 0
    for tick in range(600):
        system = rng.normal(0.0, 0.03, dimension)
        agent = system + rng.normal(0.0, 0.004, dimension) + (0.04 - 0.0001 * tick) / np.sqrt(dimension)
        if rng.random() < 0.1:
            agent[rng.integers(dimension)] = np.nan
        if rng.random() < 0.02:
            agent += 50.0  # an outlier: when it leaves the window, the sums are recomputed
        status = estimator_kernel.estimator_tick(system, agent, state, packed)
        r = float(np.sqrt(np.sum((system - agent) ** 2)))
        n, mean, var, sum_sq = window.push(r)
        expected_r = state[first + 2]
        assert (np.isnan(r) and np.isnan(expected_r)) or r == pytest.approx(expected_r, rel=1e-15)
        if status == estimator_kernel.NEEDS_REFRESH:
            # As the estimator does: the refresh in Python (the outputs then too: tested below).
            stats.RunningWindow(params.window_size, state=state, refresh_every=refresh_every).refresh()
        np.testing.assert_array_equal(state[:first], window.state)  # the same window, bit for bit
        if status == estimator_kernel.NEEDS_REFRESH:
            refreshes += 1
            continue
        contact, separation = stats.probabilities(n, mean, var, sum_sq, params)
        expected = [contact, separation, r, mean, np.sqrt(var) if var == var else np.nan]
        np.testing.assert_allclose(state[first:], expected, rtol=1e-14, atol=1e-300)
    assert refreshes >= 600 // refresh_every


@pytest.mark.parametrize("mode", ["normal", "chi"])
def test_estimator_compiled_and_python_ticks_agree_in_a_diagram(mode):
    """The estimator's compiled tick against its Python tick (the exact mode's path, forced), bit
    for bit, on the same noisy stream with dropouts, past the window's periodic refresh; and the
    ``estimate`` port is the five named outputs."""
    params = stats.CriterionParameters(6, 15, 0.17, 0.004, mode=mode)

    class PythonTick(ContactProbabilityEstimator):
        def _tick(self, context, discrete_state):
            self._tick_in_python(context, discrete_state.get_mutable_value(self._state))

    runs = []
    for cls in (ContactProbabilityEstimator, PythonTick):
        builder = DiagramBuilder()
        estimator = _estimator_on_a_noisy_stream(builder, cls(params, PERIOD))
        named = [LogVectorOutput(estimator.GetOutputPort(name), builder, PERIOD) for name in estimator.OUTPUTS]
        estimate = LogVectorOutput(estimator.GetOutputPort("estimate"), builder, PERIOD)
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(2.5)  # 2500 ticks: the window refreshes every 1024 pushes
        context = simulator.get_context()
        stacked = np.vstack([log.FindLog(context).data() for log in named])
        np.testing.assert_array_equal(estimate.FindLog(context).data(), stacked)
        runs.append(stacked)
    compiled, python = runs
    assert np.isnan(compiled[2]).mean() > 0.05
    np.testing.assert_array_equal(np.isnan(compiled), np.isnan(python))
    np.testing.assert_array_equal(compiled, python)  # the same arithmetic: bit for bit
