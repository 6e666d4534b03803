"""``handover-drake demo``: the main job, headless, on the built-in default scenario.

Runs the dual-arm hand-over (``diagrams/handover.yaml``) and the whole experiment with its
take-away (``diagrams/handover_take.yaml``: paper Fig. 4), writes their Fig. 5-style plots and
self-contained Meshcat replays, then the surface contact (``diagrams/surface_contact.yaml``:
paper Fig. 1, its plot and replay) and the paper's Fig. 2 reproduction (the 1-D example), into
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
        from pydrake.geometry import Meshcat

        from handover_drake.evaluation.plotting import plot_surface
        from handover_drake.surface.builder import build_surface_contact
        from handover_drake.surface.config import load_surface

        surface = load_surface()
        surface.seed = args.seed
        result = build_surface_contact(surface, meshcat=Meshcat()).run(record=str(out / "surface_contact_replay.html"))
        plot_surface(result, out / "surface_contact.png")
        print(json.dumps(result.metrics))
        print(f"surface_contact.yaml: plot {out / 'surface_contact.png'}, Meshcat replay "
              f"{out / 'surface_contact_replay.html'}")
    from handover_drake.evaluation.fig2 import format_fig2, reproduce_fig2

    print(format_fig2(reproduce_fig2(str(out / "fig2.png"), args.seed)))
    print(f"figure: {out / 'fig2.png'}")
    return 0
