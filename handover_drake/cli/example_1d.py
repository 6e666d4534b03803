"""``handover-drake example-1d``: simulate the paper's 1-D example and print its metrics."""

import dataclasses

from handover_drake import example_1d
from handover_drake.criterion import config as scenario
from handover_drake.cli.output import print_metrics


def register(subparsers):
    parser = subparsers.add_parser(
        "example-1d",
        help="the paper's 1-D example (eqs. 10-11, Fig. 2)",
        description="Simulate the 1-D example and print switches, first contact time, false contact time, "
        "time in contact and control total variation.",
    )
    parser.add_argument("--scenario", default=str(example_1d.DEFAULT_SCENARIO), help="scenario YAML (default: %(default)s)")
    parser.add_argument(
        "--selector", choices=sorted(scenario.SELECTOR_NAMES), help="replace the scenario's selector (default parameters)"
    )
    parser.add_argument("--noise", type=float, metavar="SIGMA", help="noise std on both measured states [m]")
    parser.add_argument("--seed", type=int, help="random seed")
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    parser.add_argument("--plot", metavar="PATH", help="write a PNG of x, x^e, u, mode and P")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def scenario_from_args(args) -> example_1d.Example1dScenario:
    """The scenario file with the command-line overrides applied."""
    s = example_1d.load_example_1d(args.scenario)
    changes = {}
    if args.selector:
        changes["selector"] = scenario.SELECTOR_NAMES[args.selector]()
    if args.noise is not None:
        changes["system_noise_std"] = changes["agent_noise_std"] = args.noise
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.duration is not None:
        changes["duration"] = args.duration
    return dataclasses.replace(s, **changes)


def run(args) -> int:
    s = scenario_from_args(args)
    result = example_1d.simulate_example_1d(s)
    metrics = dict(result.metrics, selector=type(s.selector).__name__, seed=s.seed, noise_std=s.system_noise_std)
    if args.plot:
        from handover_drake.evaluation.plotting import plot_example_1d

        plot_example_1d({type(s.selector).__name__: result}, args.plot)
        metrics["plot"] = args.plot
    print_metrics(metrics, args.json)
    return 0
