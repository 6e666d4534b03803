"""``handover-drake bench NAME [--json]``: speed figures (medians, with same-run references)."""

import importlib
import inspect
import json

from handover_drake.errors import InputError
from handover_drake.progress import Progress

# name -> ["module:function", ...]; each function takes quick: bool and returns a flat dict of
# figures; a benchmark's figures are the union of its functions' dicts.
BENCHES = {
    "estimator": ["handover_drake.evaluation.benchmarks:bench_estimator"],
    "controllers": [
        "handover_drake.evaluation.controller_benchmarks:bench_controllers_free_space",
        "handover_drake.evaluation.controller_benchmarks:bench_controllers_contact",
    ],
    "evaluation": [
        "handover_drake.evaluation.montecarlo:bench_evaluation",
        "handover_drake.evaluation.robustness:bench_handovers",
    ],
    "handover": ["handover_drake.evaluation.benchmarks:bench_handover"],
    "control-loop": ["handover_drake.evaluation.control_loop_bench:bench_control_loop"],
}


def register(subparsers):
    parser = subparsers.add_parser("bench", help="speed benchmarks")
    parser.add_argument("name", choices=sorted(BENCHES) + ["all"], help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--breakdown", action="store_true",
                        help="with 'handover': µs per tick of every system, alone on logged inputs and (Python systems) in place")
    parser.add_argument("--executor", choices=("processes", "dask"), default=None,
                        help="with 'evaluation' and dask: also hand-overs per minute on Dask "
                        "(a 2-worker LocalCluster, or the cluster at --scheduler)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="with 'evaluation': a Dask scheduler address (implies --executor dask)")
    parser.set_defaults(func=run)


def run(args) -> int:
    if args.breakdown:
        return _run_breakdown(args)
    names = sorted(BENCHES) if args.name == "all" else [args.name]
    figures = {}
    # One step per benchmark function (each runs for seconds to minutes); stderr only, quiet off a terminal.
    bar = Progress(sum(len(BENCHES[name]) for name in names), "bench", quiet=args.quiet)
    for name in names:
        result = {}
        for target in BENCHES[name]:
            module, function = target.split(":")
            bench = getattr(importlib.import_module(module), function)
            # Only the benchmarks that can run on a cluster take the executor options.
            options = {key: getattr(args, key) for key in ("executor", "scheduler")
                       if key in inspect.signature(bench).parameters}
            result.update(bench(quick=args.quick, **options))
            bar.advance()
        figures.update(result if len(names) == 1 else {f"{name}.{k}": v for k, v in result.items()})
    bar.close()
    if args.json:
        print(json.dumps(figures))
    else:
        width = max(len(k) for k in figures)
        for key, value in figures.items():
            print(f"{key:<{width}}  {value:,.3f}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    return 0


def _run_breakdown(args) -> int:
    if args.name != "handover":
        raise InputError(f"--breakdown applies to 'handover', not {args.name!r}")
    from handover_drake.evaluation.breakdown import bench_handover_breakdown, format_breakdown

    figures = bench_handover_breakdown(quick=args.quick)
    print(json.dumps(figures) if args.json else format_breakdown(figures))
    return 0
