"""``handover-drake demo``: the main job, headless, on the built-in default scenario.

Runs the dual-arm hand-over (``diagrams/handover.yaml``) and the whole experiment with its
take-away (``diagrams/handover_take.yaml``: paper Fig. 4), writes their Fig. 5-style plots and
self-contained Meshcat replays, then the paper's Fig. 2 reproduction (the 1-D example), into
``--out``.
"""

import json
from pathlib import Path

from handover_drake import handover
from handover_drake.paths import DIAGRAMS_DIR


def register(subparsers):
    parser = subparsers.add_parser("demo", help="run the main job headless (what `make demo` runs)")
    parser.add_argument("--out", default="out", help="output directory (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-handover", action="store_true", help="only the 1-D example (fast)")
    parser.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not args.skip_handover:
        from handover_drake.evaluation.plotting import plot_handover

        for name, file in (("handover", "handover.yaml"), ("handover_take", "handover_take.yaml")):
            scenario = handover.load_handover(DIAGRAMS_DIR / file)
            scenario.seed = args.seed
            result = handover.simulate_handover(scenario, record=str(out / f"{name}_replay.html"))
            plot_handover(result, out / f"{name}.png")
            print(json.dumps(result.metrics))
            print(f"{file}: plot {out / f'{name}.png'}, Meshcat replay {out / f'{name}_replay.html'}")
    from handover_drake.evaluation.fig2 import format_fig2, reproduce_fig2

    print(format_fig2(reproduce_fig2(str(out / "fig2.png"), args.seed)))
    print(f"figure: {out / 'fig2.png'}")
    return 0
