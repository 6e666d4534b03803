"""``handover-drake robustness``: the hand-over's robustness matrix (conditions x seeds)."""

import json

from handover_drake.cli.sweep import add_executor_arguments
from handover_drake.errors import InputError
from handover_drake.evaluation import montecarlo as mc
from handover_drake.evaluation import robustness as rb


def register(subparsers):
    parser = subparsers.add_parser(
        "robustness",
        help="hand-over robustness matrix: success rate, delays and free-space forces per condition",
        description="Run every condition of a robustness matrix (overrides of the default hand-over scenario) "
        "for N seeds in parallel; write a CSV (one row per run) and a figure (success rate and detection-delay "
        "spread per condition) and print a markdown table. A run succeeds when the box is handed over and not "
        "dropped, placed < 3 cm from the target, tilted < 5 deg, the mode switches once each way and there is no "
        "false contact; runs where the robots gave up (task.approach_timeout) are counted apart.",
    )
    parser.add_argument("matrix", nargs="?", default=str(rb.DEFAULT_MATRIX), metavar="FILE",
                        help="robustness matrix YAML (default: %(default)s)")
    parser.add_argument("--seeds", type=int, default=rb.DEFAULT_SEEDS, help="seeds per condition (default %(default)s)")
    parser.add_argument("--first-seed", type=int, default=0, help="seeds are FIRST_SEED .. FIRST_SEED + N - 1")
    parser.add_argument("--workers", type=int, default=mc.DEFAULT_WORKERS,
                        help="processes (default %(default)s; 1 = serial in this process)")
    add_executor_arguments(parser)
    parser.add_argument("--condition", action="append", metavar="NAME",
                        help="run only this condition (repeatable)")
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time of every run [s] (a smoke run)")
    parser.add_argument("--out", default="out/robustness", help="output directory (default %(default)s)")
    parser.add_argument("--from-csv", metavar="CSV", help="run nothing: redraw the table and figure of a CSV "
                        "this command wrote (the figure goes into --out)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the per-condition summary as JSON")
    parser.set_defaults(func=run)


def run(args) -> int:
    if args.from_csv:
        return _from_csv(args)
    # Bad input (the matrix file, a condition name, the executor options) raises InputError or
    # FileNotFoundError, which the command line prints as one line with exit status 2.
    conditions = rb.load_matrix(args.matrix, duration=args.duration)
    if args.condition:
        known = {c.name for c in conditions}
        unknown = [name for name in args.condition if name not in known]
        if unknown:
            raise InputError(f"unknown condition '{unknown[0]}'; valid: {', '.join(sorted(known))}")
        conditions = [c for c in conditions if c.name in args.condition]
    with mc.open_executor(args.executor, args.workers, args.scheduler) as executor:
        result = rb.run_and_write(conditions, args.out, seeds=args.seeds, first_seed=args.first_seed,
                                  executor=executor, workers=args.workers, quiet=args.quiet)
    if args.json:
        print(json.dumps({"conditions": result["summary"], "csv": result["csv"], "figure": result["figure"],
                          "wall_time_s": result["wall_time_s"]}))
        return 0
    print(rb.format_table(result["summary"], result["rows"]))
    print(f"\n{len(result['rows'])} runs in {result['wall_time_s']:.0f} s wall time\n"
          f"CSV: {result['csv']}\nfigure: {result['figure']}")
    return 0


def _from_csv(args) -> int:
    """The table (or --json summary) and figure of an earlier run's CSV."""
    from pathlib import Path

    try:
        rows = rb.read_csv(args.from_csv)
    except KeyError as error:
        raise InputError(f"{args.from_csv}: not a robustness CSV (no column {error})") from None
    summary = rb.summarize(rows)
    seeds = max(s["runs"] for s in summary)
    figure = rb.plot_matrix(rows, summary, Path(args.out) / "robustness.png",
                            title=f"hand-over robustness: {seeds} seeds per condition")
    if args.json:
        print(json.dumps({"conditions": summary, "csv": args.from_csv, "figure": str(figure)}))
    else:
        print(rb.format_table(summary, rows))
        print(f"\nfigure: {figure}")
    return 0
