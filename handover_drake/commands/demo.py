"""``handover-drake demo``: the main job, headless, on the built-in default scenario.

Until the dual-arm handover lands this is the paper's Fig. 2 reproduction (the 1-D example):
it writes the figure and a Meshcat HTML replay of the runs into ``--out``.
"""

import runpy

from handover_drake.paths import REPO_ROOT


def register(subparsers):
    parser = subparsers.add_parser("demo", help="run the main job headless (what `make demo` runs)")
    parser.add_argument("--out", default="out", help="output directory (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.set_defaults(func=run)


def run(args) -> int:
    fig2 = runpy.run_path(str(REPO_ROOT / "examples" / "reproduce_fig2.py"))
    return fig2["main"](["--out", f"{args.out}/fig2.png", "--seed", str(args.seed)])
