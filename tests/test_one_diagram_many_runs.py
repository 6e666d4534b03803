"""One built hand-over diagram serves many runs: everything a run leaves behind, and every random
draw, lives in its Context (item 1 and 2 of the discipline issue)."""

import dataclasses

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import MonteCarloSimulation, Simulator

from handover_drake.handover.builder import build_handover, read_logs
from handover_drake.handover.human_carrier import start_position
from handover_drake.handover.scenario import load_handover

# Long enough for the contact controller to hold, carry and put the box down (the grasp switches
# at ~3.5 s, the person lets go by ~4.6 s): the solver memory is exercised for seconds.
DURATION = 8.0


@pytest.fixture(scope="module")
def built():
    return build_handover(dataclasses.replace(load_handover(), duration=DURATION))


def _same_logs(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def test_one_diagram_twice_gives_the_same_run_bit_for_bit(built):
    first = built.run(0)
    other = built.run(1)  # a different run in between must leave nothing behind
    again = built.run(0)
    assert first.metrics["switches_to_contact"] == 1 and first.metrics["handed_over"]
    assert _same_logs(first.logs, again.logs)
    assert np.array_equal(first.t, again.t)
    assert not np.array_equal(first.logs["box_state"], other.logs["box_state"])


def test_a_cloned_context_continues_as_the_original(built):
    """Clone mid-grasp: both copies must finish alike, the contact controller's solver memory
    (warm start, remembered active sets, last wrench) included.  Were it kept on the system
    object, the clone would resume from where the original finished."""
    context = built.new_context(2)
    simulator = Simulator(built.diagram, context)
    simulator.AdvanceTo(4.0)
    mode = built.systems["selector"].GetOutputPort("mode").Eval(
        built.systems["selector"].GetMyContextFromRoot(context))
    assert mode[0] == 1.0  # cloned while the contact controller holds the box
    contact = built.systems["contact"].GetSubsystemByName("projected_inverse_dynamics")
    memory = contact.memory(contact.GetMyContextFromRoot(context))
    assert memory[6] == 1.0 and np.any(memory[:6] != 0.0)  # a warm active set and a wrench
    clone = context.Clone()
    simulator.AdvanceTo(DURATION)
    Simulator(built.diagram, clone).AdvanceTo(DURATION)
    t_original, original_logs = read_logs(built.loggers, context)
    t_clone, clone_logs = read_logs(built.loggers, clone)
    # The clone's new Simulator logs the instant it starts at (t = 4 s) twice: once on
    # initializing (the sample the original logged) and once more as its first step begins.
    first = np.r_[True, np.diff(t_clone) > 0]
    assert np.count_nonzero(~first) == 1 and t_clone[~first][0] == 4.0
    np.testing.assert_array_equal(t_clone[first], t_original)
    assert _same_logs(original_logs, {name: log[:, first] for name, log in clone_logs.items()})


def test_the_seed_lives_in_the_context(built):
    """A seed set on a Context is that run: the person's start offset and the box's initial pose
    follow it, and run(seed) on a diagram built for seed 0 is the run of a diagram built for
    that seed."""
    scenario = built.scenario
    for seed in (0, 5):
        context = built.new_context(seed)
        carrier = built.systems["carrier"]
        start = carrier.start_position(carrier.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(start, start_position(scenario.carrier, seed))
        plant = built.scene.plant
        box = plant.GetBodyByName("box", built.scene.box)
        pose = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(context), box)
        np.testing.assert_array_equal(pose.translation(), start)
    assert not np.allclose(start_position(scenario.carrier, 0), start_position(scenario.carrier, 5))
    short = dataclasses.replace(scenario, duration=1.0)
    on_one = build_handover(short).run(5)
    own = build_handover(dataclasses.replace(short, seed=5)).run()
    assert _same_logs(on_one.logs, own.logs)
    with pytest.raises(ValueError, match="seed must be an integer"):
        built.new_context(-1)


def test_drake_monte_carlo_simulation_gives_our_runner_s_figures(built):
    """Drake's MonteCarloSimulation runs hand-overs: its make_simulator draws the seed from the
    generator; the output is the detection delay.  Each draw builds its diagram for that seed,
    because MonteCarloSimulation then calls SetRandomContext, which resets a Python system's
    parameters to their model values (shown below): only the built-in default survives it."""
    from handover_drake.evaluation.drake_monte_carlo import handover_monte_carlo

    scenario = dataclasses.replace(built.scenario, duration=5.0)
    results, seeds = handover_monte_carlo(scenario, num_samples=2, generator=RandomGenerator(7))
    assert len(set(seeds)) == 2
    ours = build_handover(scenario)
    for result, seed in zip(results, seeds):
        expected = ours.run(seed).metrics["detection_delay_s"]
        assert expected is not None and result.output == expected

    # Why a draw needs its own build: SetRandomContext brings back the default seed.
    context = ours.new_context(seeds[0])
    ours.diagram.SetRandomContext(context, RandomGenerator(1))
    carrier = ours.systems["carrier"]
    assert carrier.get_seed(carrier.GetMyContextFromRoot(context)) == scenario.seed
