"""Hand-overs through Drake's own Monte Carlo runner, ``pydrake.systems.analysis.MonteCarloSimulation``.

Drake's runner calls ``make_simulator(generator)``, then ``SetRandomContext`` on the simulator's
Context, simulates to the final time and reads one scalar ``output(system, context)``.  Our
random systems keep their seeds as numeric parameters, and pydrake lets a Python system override
neither ``SetRandomState`` nor ``SetRandomParameters``: their defaults reset the parameters and
state to the model values, which are those of the run the diagram was built for.  So each draw
here builds its diagram for the drawn seed (one build per sample, about a second); our own
runners (``HandoverDiagram.run(seed)``, the robustness matrix) reuse one diagram for every seed.
"""

from __future__ import annotations

import dataclasses

from pydrake.common import RandomGenerator
from pydrake.systems.analysis import MonteCarloSimulation, Simulator

SEED_RANGE = 2**31
"""Seeds are drawn from the generator modulo this (numpy and our parameters take any of them)."""


def handover_monte_carlo(scenario, num_samples: int, generator: RandomGenerator,
                         metric: str = "detection_delay_s"):
    """Run ``num_samples`` hand-overs of ``scenario`` with Drake's MonteCarloSimulation, each
    seeded by a draw of ``generator``; the scalar output is the run's ``metric`` (NaN when the
    run has none, e.g. no switch).  Returns (Drake's RandomSimulationResult list, the seeds)."""
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.metrics import handover_metrics
    from handover_drake.handover.builder import read_logs

    if num_samples < 1:
        raise ValueError(f"num_samples must be >= 1, got {num_samples!r}")
    seeds, built = [], {}

    def make_simulator(draw):
        seed = int(draw()) % SEED_RANGE
        seeds.append(seed)
        diagram = build_handover(dataclasses.replace(scenario, seed=seed))
        built[id(diagram.diagram)] = diagram
        return Simulator(diagram.diagram, diagram.new_context(seed))

    def output(system, context):
        diagram = built.pop(id(system))
        times, logs = read_logs(diagram.loggers, context)
        value = handover_metrics(times, logs, diagram.scenario)[metric]
        return float("nan") if value is None else float(value)

    results = MonteCarloSimulation(make_simulator=make_simulator, output=output,
                                   final_time=scenario.duration, num_samples=num_samples,
                                   generator=generator)
    return results, seeds
