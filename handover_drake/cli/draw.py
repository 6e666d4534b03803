"""``handover-drake draw SCENARIO.yaml``: the diagram's block picture (Graphviz)."""

import shutil
import subprocess
from pathlib import Path

from handover_drake import example_1d, handover


def register(subparsers):
    parser = subparsers.add_parser("draw", help="write the scenario's block diagram (Graphviz)")
    parser.add_argument("scenario", help="scenario YAML (a hand-over or the 1-D example)")
    parser.add_argument("--out", default=None, help="output path (.dot, .svg or .png; default: next to out/)")
    parser.add_argument("--depth", type=int, default=1, help="levels of sub-diagrams to expand (default 1)")
    parser.set_defaults(func=run)


def build_any(path):
    """The Diagram of a scenario file, whichever kind it is."""
    try:
        return handover.build_handover(handover.load_handover(path)).diagram
    except ValueError as handover_error:
        try:
            return example_1d.build_example_1d(example_1d.load_example_1d(path)).diagram
        except ValueError:
            raise handover_error from None


def run(args) -> int:
    diagram = build_any(args.scenario)
    dot = diagram.GetGraphvizString(max_depth=args.depth)
    out = Path(args.out) if args.out else Path("out") / (Path(args.scenario).stem + ".dot")
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".dot":
        out.write_text(dot)
    else:
        if shutil.which("dot") is None:
            fallback = out.with_suffix(".dot")
            fallback.write_text(dot)
            print(f"Graphviz 'dot' not found: wrote {fallback} (render with: dot -T{out.suffix[1:]} {fallback})")
            return 0
        subprocess.run(["dot", f"-T{out.suffix[1:]}", "-o", str(out)], input=dot, text=True, check=True)
    print(out)
    return 0
