"""``handover-drake sweep``: Monte Carlo comparison of the criteria and the baselines."""

import json
from pathlib import Path

from handover_drake.errors import InputError
from handover_drake.evaluation import montecarlo as mc


def _floats(text):
    return tuple(float(v) for v in text.split(",") if v.strip())


def _ints(text):
    return tuple(int(v) for v in text.split(",") if v.strip())


# argparse names the type in its error: "invalid comma list of numbers value: 'a,b'".
_floats.__name__ = "comma list of numbers"
_ints.__name__ = "comma list of integers"


def register(subparsers):
    parser = subparsers.add_parser(
        "sweep",
        help="Monte Carlo sweep: false contacts, misses, delays and switches per criterion",
        description="Seeded trials of the 6-D approach (approach6d) or the open-loop 1-D example (example1d), "
        "over grids of noise sigma, approach speed, T_k and delta_p; every criterion over its own parameter. "
        "Writes a CSV (one row per condition and configuration) and a figure of detection delay against "
        "false-contact rate. Trial i uses SeedSequence([seed, i]): serial and parallel runs agree.",
    )
    parser.add_argument("--scenario", choices=sorted(mc.SCENARIOS), default="approach6d")
    parser.add_argument("--trials", type=int, default=200, help="trials per condition (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default %(default)s)")
    parser.add_argument("--sigmas", type=_floats, default=None,
                        help="comma list of per-axis noise sigma [m] (default 0.001,0.002,0.004; example1d: 0.007)")
    parser.add_argument("--speeds", type=_floats, default=(0.05, 0.1, 0.2), help="approach speeds [m/s] (approach6d)")
    parser.add_argument("--window-sizes", type=_ints, default=(5, 15, 30), help="T_k values (default 5,15,30)")
    parser.add_argument("--confidences", type=_floats, default=(0.9, 0.99, 0.999), help="delta_p values")
    parser.add_argument("--modes", default="normal,chi,exact", help="estimator modes (default %(default)s)")
    parser.add_argument("--latched", action="store_true", help="confidence criteria never release (paper's experiment)")
    parser.add_argument("--workers", type=int, default=mc.DEFAULT_WORKERS,
                        help="processes (default %(default)s; 1 = serial in this process)")
    add_executor_arguments(parser)
    parser.add_argument("--chunk", type=int, default=50, help="trials per task (default %(default)s)")
    parser.add_argument("--out", default="out/sweep", help="output directory (default %(default)s)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")
    parser.set_defaults(func=run)


def add_executor_arguments(parser) -> None:
    """``--executor processes|dask`` and ``--scheduler ADDRESS`` (shared with ``robustness``)."""
    parser.add_argument("--executor", choices=mc.EXECUTORS, default=None,
                        help="where tasks run: local processes (default) or Dask (a LocalCluster of --workers "
                        "processes, or the cluster at --scheduler)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (implies --executor dask)")


def run(args) -> int:
    sigmas = args.sigmas or ((0.007,) if args.scenario == "example1d" else (0.001, 0.002, 0.004))
    config = mc.SweepConfig(
        scenario=args.scenario,
        trials=args.trials,
        base_seed=args.seed,
        sigmas=sigmas,
        speeds=args.speeds,
        window_sizes=args.window_sizes,
        confidences=args.confidences,
        modes=tuple(m.strip() for m in args.modes.split(",") if m.strip()),
        release=not args.latched,
        chunk=args.chunk,
    )
    try:
        with mc.open_executor(args.executor, args.workers, args.scheduler) as executor:
            rows = mc.sweep(config, executor=executor, workers=args.workers, quiet=args.quiet)
    except ValueError as error:  # the sweep's settings (trials, modes, executor): cli.main prints one line
        raise InputError(str(error)) from error
    out = Path(args.out)
    csv_path = mc.write_csv(rows, out / f"sweep_{args.scenario}.csv")
    figures = []
    for condition in config.conditions():
        name = f"frontier_{args.scenario}_sigma{condition.sigma:g}_v{condition.speed:g}.png"
        figures.append(str(mc.plot_frontiers(
            rows, out / name, title=f"{args.scenario}: sigma={condition.sigma:g} m, speed={condition.speed:g} m/s, "
            f"{args.trials} trials",
            select=lambda r, c=condition: r["sigma"] == c.sigma and r["speed"] == c.speed)))
    if args.json:
        print(json.dumps({"csv": str(csv_path), "figures": figures, "rows": rows}, indent=1, default=str))
        return 0
    print(format_table(rows))
    print(f"\nCSV: {csv_path}\nfigures: {', '.join(figures)}")
    return 0


def format_table(rows) -> str:
    """Fixed-width table of the rows (delays in ms)."""
    head = f"{'sigma':>6} {'speed':>5} {'criterion':18} {'parameter':16} {'value':>6} {'false':>6} {'missed':>6} " \
           f"{'d50 ms':>7} {'d95 ms':>7} {'switch':>6}"
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['sigma']:6g} {r['speed']:5g} {r['family']:18} {r['param']:16} {r['value']:6g} "
            f"{r['false_contact_rate']:6.3f} {r['missed_rate']:6.3f} {1e3 * r['delay_median']:7.1f} "
            f"{1e3 * r['delay_p95']:7.1f} {r['switches_mean']:6.2f}"
        )
    return "\n".join(lines)
