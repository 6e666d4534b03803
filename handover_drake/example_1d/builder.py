"""The paper's 1-D example (eqs. 10-11, Fig. 2) as a Drake Diagram.

Plant x' = x + u, x(0) = 0.1; agent x^e' = 0.1, x^e(0) = 0.  Contact controller
u1 = -10 x + 9 x^e + 0.1 (it pulls x onto x^e), free controller u2 = -2 x + x^e (x follows x^e
about 0.1 behind).  Under u2 the true distance |x - x^e| = |0.2 e^-t - 0.1| falls below
delta = 0.02 at t = ln(10/6) = 0.511 s, and would rise above it again at t = ln(5/2) = 0.916 s.

Choices the paper leaves open (stated here and in ``diagrams/example_1d.yaml``):

- sample time 1 ms for the sensors, the estimator and the selector;
- delta_p = 0.99, reachable because the estimator's spread is the standard error of the window
  mean (see :mod:`handover_drake.criterion.stats`);
- the controllers act on the *true* states; only the transition rule sees the noisy
  measurements (sigma = sigma^e = 0.007, a standard deviation).  That is why the paper's
  Fig. 2d shows smooth inputs under its criterion while Fig. 2c chatters.

The selector, the estimator and the sensors sit in named slots (see :func:`build_example_1d`),
so any of them can be swapped, by the scenario file or in Python.  The run's settings are
:class:`~handover_drake.example_1d.scenario.Example1dScenario`.
"""


import dataclasses

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, LogVectorOutput, Multiplexer

from handover_drake.example_1d.scenario import Example1dScenario
from handover_drake.slots import check_slot_names, connect_inputs_by_name, pick, ports, require_ports
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.example_1d.first_order_system import FirstOrderSystem
from handover_drake.criterion.mode_switch import ModeSwitch
from handover_drake.sensing.noisy_sensor import NoisySensor

SLOTS = ("system_sensor", "agent_sensor", "estimator", "selector", "switch")
"""Replaceable components of the 1-D diagram."""


@dataclasses.dataclass
class Example1dDiagram:
    """The built diagram and the systems a caller needs to reach."""

    diagram: object
    plant: FirstOrderSystem
    agent: FirstOrderSystem
    system_sensor: object
    agent_sensor: object
    estimator: object
    selector: object
    switch: object
    loggers: dict
    """VectorLogSinks by signal name: x, x_e, u, mode, contact_probability, distance_measured."""


def build_example_1d(scenario: Example1dScenario, replace: dict | None = None) -> Example1dDiagram:
    """Build the 1-D example's Diagram.

    ``replace`` maps a slot name in :data:`SLOTS` to a system used instead of the one the
    scenario describes.  Ports a replacement must have:
    sensors: input ``value`` (1), output ``measured`` (1); estimator: inputs
    ``system_position``/``agent_position`` (1); selector: output ``mode`` (1) and inputs named
    after estimator outputs; switch: inputs ``u_contact``, ``u_free``, ``mode``, output ``u``.
    """
    check_slot_names(replace, SLOTS)
    scenario.validate()
    s = scenario
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", FirstOrderSystem(a=1.0, b=1.0, c=0.0, x0=0.1))
    agent = builder.AddNamedSystem("agent", FirstOrderSystem(a=0.0, b=0.0, c=0.1, x0=0.0))

    # Controllers on the true states [x, x^e]; see the module docstring.
    states = builder.AddNamedSystem("true_states", Multiplexer([1, 1]))
    builder.Connect(plant.GetOutputPort("x"), states.get_input_port(0))
    builder.Connect(agent.GetOutputPort("x"), states.get_input_port(1))
    u1 = builder.AddNamedSystem("u1_contact", _static_affine([[-10.0, 9.0]], [0.1]))
    u2 = builder.AddNamedSystem("u2_free", _static_affine([[-2.0, 1.0]], [0.0]))
    builder.Connect(states.get_output_port(), u1.get_input_port())
    builder.Connect(states.get_output_port(), u2.get_input_port())

    def sensor(slot, std, seed):
        system = pick(slot, replace, lambda: NoisySensor(1, s.period, std, seed=seed))
        builder.AddNamedSystem(slot, system)
        require_ports(slot, system, inputs={"value": 1}, outputs={"measured": 1})
        return system

    system_sensor = sensor("system_sensor", s.system_noise_std, 2 * s.seed)
    agent_sensor = sensor("agent_sensor", s.agent_noise_std, 2 * s.seed + 1)
    builder.Connect(plant.GetOutputPort("x"), system_sensor.GetInputPort("value"))
    builder.Connect(agent.GetOutputPort("x"), agent_sensor.GetInputPort("value"))

    criterion = s.estimator.parameters(dimension=1, default_noise_std=s.difference_noise_std)
    estimator = pick("estimator", replace, lambda: ContactProbabilityEstimator(criterion, s.period))
    builder.AddNamedSystem("estimator", estimator)
    require_ports("estimator", estimator, inputs={"system_position": 1, "agent_position": 1})
    builder.Connect(system_sensor.GetOutputPort("measured"), estimator.GetInputPort("system_position"))
    builder.Connect(agent_sensor.GetOutputPort("measured"), estimator.GetInputPort("agent_position"))

    selector = pick(
        "selector",
        replace,
        lambda: s.selector.build(
            contact_distance=s.estimator.contact_distance, period=s.period, noise_std=criterion.noise_std
        ),
    )
    builder.AddNamedSystem("selector", selector)
    require_ports("selector", selector, outputs={"mode": 1})
    estimator_outputs = ports(estimator, "output")
    connect_inputs_by_name(builder, "selector", selector, estimator_outputs)

    switch = pick("switch", replace, lambda: ModeSwitch(1))
    builder.AddNamedSystem("switch", switch)
    require_ports("switch", switch, inputs={"u_contact": 1, "u_free": 1, "mode": 1}, outputs={"u": 1})
    builder.Connect(u1.get_output_port(), switch.GetInputPort("u_contact"))
    builder.Connect(u2.get_output_port(), switch.GetInputPort("u_free"))
    builder.Connect(selector.GetOutputPort("mode"), switch.GetInputPort("mode"))
    builder.Connect(switch.GetOutputPort("u"), plant.GetInputPort("u"))

    signals = {
        "x": plant.GetOutputPort("x"),
        "x_e": agent.GetOutputPort("x"),
        "u": switch.GetOutputPort("u"),
        "mode": selector.GetOutputPort("mode"),
    }
    for name in ("contact_probability", "distance_measured"):
        if name in estimator_outputs:
            signals[name] = estimator_outputs[name]
    loggers = {}
    for name, port in signals.items():
        loggers[name] = LogVectorOutput(port, builder, s.period)
        loggers[name].set_name(f"log_{name}")
    diagram = builder.Build()
    diagram.set_name("example_1d")
    return Example1dDiagram(diagram, plant, agent, system_sensor, agent_sensor, estimator, selector, switch, loggers)


def _static_affine(gain, offset) -> AffineSystem:
    """y = gain @ u + offset, a memoryless affine map (an AffineSystem with no state)."""
    gain = np.asarray(gain, dtype=float)
    rows, cols = gain.shape
    return AffineSystem(
        np.zeros((0, 0)), np.zeros((0, cols)), np.zeros(0), np.zeros((rows, 0)), gain, np.asarray(offset, dtype=float)
    )


@dataclasses.dataclass
class Example1dResult:
    """Logged signals of one run (sampled every scenario.period) and their metrics."""

    t: np.ndarray
    x: np.ndarray
    x_e: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    contact_probability: np.ndarray | None
    distance_measured: np.ndarray | None
    metrics: dict
    scenario: Example1dScenario


def simulate_example_1d(scenario: Example1dScenario, replace: dict | None = None) -> Example1dResult:
    """Build, simulate ``scenario.duration`` seconds, and return the logs and metrics."""
    built = build_example_1d(scenario, replace)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    for sensor, stream in ((built.system_sensor, 2 * scenario.seed), (built.agent_sensor, 2 * scenario.seed + 1)):
        if isinstance(sensor, NoisySensor):
            sensor.set_seed(sensor.GetMyMutableContextFromRoot(context), stream)
    simulator.AdvanceTo(scenario.duration)
    logs = {name: log.FindLog(context) for name, log in built.loggers.items()}
    t = logs["x"].sample_times()

    def series(name):
        return logs[name].data()[0].copy() if name in logs else None

    result = Example1dResult(
        t=t,
        x=series("x"),
        x_e=series("x_e"),
        u=series("u"),
        mode=series("mode"),
        contact_probability=series("contact_probability"),
        distance_measured=series("distance_measured"),
        metrics={},
        scenario=scenario,
    )
    result.metrics = compute_metrics(result.t, np.abs(result.x - result.x_e), result.mode, result.u, scenario.estimator.contact_distance)
    return result


def compute_metrics(t, true_distance, mode, u, contact_distance: float) -> dict:
    """Switching metrics of a logged run (uniformly sampled ``t``).

    switches: number of mode changes; first_contact_time: first t in contact mode (None if
    never); false_contact_time: seconds in contact mode while the true distance > delta;
    time_in_contact: seconds in contact mode; control_total_variation: sum |u_{k+1} - u_k|.
    """
    t = np.asarray(t)
    mode = np.asarray(mode) >= 0.5
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    contact_indices = np.flatnonzero(mode)
    return {
        "switches": int(np.count_nonzero(mode[1:] != mode[:-1])),
        "first_contact_time": float(t[contact_indices[0]]) if contact_indices.size else None,
        "false_contact_time": float(np.count_nonzero(mode & (np.asarray(true_distance) > contact_distance)) * dt),
        "time_in_contact": float(np.count_nonzero(mode) * dt),
        "control_total_variation": float(np.sum(np.abs(np.diff(np.asarray(u))))),
    }
