"""Speed figures of the detection pipeline and the whole hand-over (``handover-drake bench estimator``,
``handover-drake bench handover``).

Machines are noisy: every figure is the median of several repetitions, and each one sits next
to a reference measured in the same run, so the ratio is what to compare across machines.
"""

import dataclasses
import functools
import statistics
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from handover_drake.criterion import stats
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.leaf_system import LeafSystem

PERIOD = 1.0 / 240.0  # the motion-capture rate of the paper's experiment


def malloc_in_use(maps_path: str = "/proc/self/maps") -> str:
    """Which malloc this process runs on: ``jemalloc`` or ``tcmalloc`` when one is loaded (by
    ``LD_PRELOAD``; ``make`` preloads jemalloc where Debian's libjemalloc2 is installed), else
    ``system`` (glibc's, or wherever /proc is missing).  Drake allocates on every plant step and
    the hand-over takes ~16 % less wall time on jemalloc, so speed figures say which one they ran on."""
    try:
        with open(maps_path) as maps:
            text = maps.read()
    except OSError:
        return "system"
    for name in ("jemalloc", "tcmalloc"):
        if f"lib{name}" in text:
            return name
    return "system"


class PassThroughSampler(LeafSystem):
    """The cheapest useful Python LeafSystem: copies its input into its state every tick."""

    def __init__(self, size: int, period: float):
        super().__init__()
        self._input = self.DeclareVectorInputPort("value", size)
        state = self.DeclareDiscreteState(size)
        self.DeclareStateOutputPort("held", state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)

    def _tick(self, context, discrete_state):
        discrete_state.get_mutable_vector(0).SetFromVector(self._input.Eval(context))


class EstimatorPythonTick(ContactProbabilityEstimator):
    """The estimator ticking on its Python path (the statistics module's statement; the exact
    mode's path) instead of its compiled tick: what the compiled tick saves."""

    def _tick(self, context, discrete_state):
        self._tick_in_python(context, discrete_state.get_mutable_value(self._state))


def _one_run_us_per_tick(make_system, inputs: dict, ticks: int) -> tuple[float, dict]:
    """Wall time per tick [µs] of a Simulator running ``make_system()`` alone, fed by constant
    sources, and the system's outputs at the end of the run (name -> its first value: every
    output port here has size 1 or is read for its first entry)."""
    builder = DiagramBuilder()
    system = builder.AddSystem(make_system())
    for name, value in inputs.items():
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), system.GetInputPort(name))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(ticks * PERIOD)
    us = (time.perf_counter() - start) / ticks * 1e6
    context = system.GetMyContextFromRoot(simulator.get_context())
    outputs = {system.get_output_port(i).get_name(): float(system.get_output_port(i).Eval(context)[0])
               for i in range(system.num_output_ports())}
    return us, outputs


def _us_per_tick(candidates: dict, ticks: int, repeats: int) -> tuple[dict, dict]:
    """Median µs per tick of each ``name: (make_system, inputs)``, measured in turns (one run of
    each per round), so that a change of the machine's speed within the benchmark touches all
    of them alike; and each one's outputs at the end of its last run (see
    :func:`_one_run_us_per_tick`)."""
    samples = {name: [] for name in candidates}
    outputs = {}
    for _ in range(repeats):
        for name, (make_system, inputs) in candidates.items():
            us, outputs[name] = _one_run_us_per_tick(make_system, inputs, ticks)
            samples[name].append(us)
    return {name: statistics.median(values) for name, values in samples.items()}, outputs


def bench_estimator(quick: bool = False) -> dict:
    """µs per ContactProbabilityEstimator tick (d = 6, T_k = 15) next to a pass-through system
    measured in the same rounds, and samples per second of the batch path (normal mode; chi and
    exact reported too).

    What the timed estimators computed, at the end of their runs (the inputs are constant, the
    grasp points 0.1 m apart along z on each side, so r = sqrt(0.02) m at every tick):
    ``estimator_distance_mean`` (the compiled normal tick's window mean of r) and the contact
    probability of the compiled tick and of the Python tick (``estimator_probability``,
    ``estimator_python_tick_probability``: the same arithmetic, so the same number)."""
    ticks, repeats = (2000, 3) if quick else (20000, 7)
    rng = np.random.default_rng(0)
    inputs = {"system_position": np.zeros(6), "agent_position": np.array([0.0, 0.0, 0.1, 0.0, 0.0, -0.1])}
    candidates = {}
    for mode in stats.MODES:
        params = stats.CriterionParameters(6, 15, 0.17, 0.004, mode=mode)
        candidates[f"estimator_{mode}_us"] = (functools.partial(ContactProbabilityEstimator, params, PERIOD), inputs)
    normal = stats.CriterionParameters(6, 15, 0.17, 0.004)
    candidates["estimator_python_tick_us"] = (functools.partial(EstimatorPythonTick, normal, PERIOD), inputs)
    candidates["passthrough_us"] = (functools.partial(PassThroughSampler, 6, PERIOD),
                                    {"value": inputs["agent_position"]})
    figures, outputs = _us_per_tick(candidates, ticks, repeats)
    figures["estimator_distance_mean"] = outputs["estimator_normal_us"]["distance_mean"]
    figures["estimator_probability"] = outputs["estimator_normal_us"]["contact_probability"]
    figures["estimator_python_tick_probability"] = outputs["estimator_python_tick_us"]["contact_probability"]
    figures["estimator_us"] = figures["estimator_normal_us"]
    figures["estimator_over_passthrough"] = figures["estimator_us"] / figures["passthrough_us"]
    figures["estimator_python_tick_over_passthrough"] = figures["estimator_python_tick_us"] / figures["passthrough_us"]

    shape = (20, 20000) if quick else (100, 50000)
    r = np.abs(0.15 + 0.004 * rng.standard_normal(shape))
    r[rng.random(shape) < 0.05] = np.nan
    for mode in stats.MODES:
        params = stats.CriterionParameters(6, 15, 0.17, 0.004, mode=mode)
        runs = []
        for _ in range(3):
            start = time.perf_counter()
            stats.contact_probability_batch(r, params)
            runs.append(time.perf_counter() - start)
        figures[f"batch_{mode}_samples_per_s"] = r.size / statistics.median(runs)
    figures["batch_samples_per_s"] = figures["batch_normal_samples_per_s"]
    return figures


def bench_handover(quick: bool = False) -> dict:
    """Wall time per simulated second of the default hand-over, next to the same plant stepped
    with zero torques in the same run (``handover-drake bench handover``)."""
    from handover_drake.handover.builder import simulate_handover
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover()
    duration = 3.0 if quick else scenario.duration
    scenario = dataclasses.replace(scenario, duration=duration)
    full = simulate_handover(scenario, show_progress=False).metrics["wall_time_s"] / duration
    plant = float(np.median([plant_only_wall_per_sim_s(scenario, duration) for _ in range(3)]))
    return {
        "wall_per_sim_s": full,
        "plant_only_wall_per_sim_s": plant,
        "systems_over_plant": full / plant,
        "real_time_factor": 1.0 / full,
        "malloc": malloc_in_use(),
    }


def plant_only_wall_per_sim_s(scenario, duration: float) -> float:
    """Wall time per simulated second of the scenario's plant alone, stepped with zero torques."""
    from handover_drake.scene.plant import PoseConfig, build_scene

    builder = DiagramBuilder()
    scene = build_scene(builder, dataclasses.replace(
        scenario.scene, box_pose=PoseConfig(xyz=list(scenario.carrier.start_position), rpy=[0.0, 0.0, 0.0])))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(scene.plant.num_actuated_dofs())))
    builder.Connect(zero.get_output_port(), scene.plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return (time.perf_counter() - start) / duration
