"""``handover-drake draw SCENARIO.yaml``: the diagram's block picture (Graphviz)."""

import dataclasses
import shutil
import subprocess
from pathlib import Path

from handover_drake import example_1d, handover
from handover_drake.scenario_file import parse_yaml


def register(subparsers):
    parser = subparsers.add_parser("draw", help="write the scenario's block diagram (Graphviz)")
    parser.add_argument("scenario", help="scenario YAML (a hand-over or the 1-D example)")
    parser.add_argument("--out", default=None, help="output path (.dot, .svg or .png; default: next to out/)")
    parser.add_argument("--depth", type=int, default=1, help="levels of sub-diagrams to expand (default 1)")
    parser.set_defaults(func=run)


def is_example_1d(path) -> bool:
    """Whether a scenario file is the 1-D example's: it names a field only that schema has.

    Deciding up front (rather than trying one loader, then the other) lets an error in the file
    be reported against the schema it was written for.
    """
    document = parse_yaml(Path(path).read_text(encoding="utf-8", errors="replace"), str(path))
    only_1d = {f.name for f in dataclasses.fields(example_1d.Example1dScenario)} - {
        f.name for f in dataclasses.fields(handover.HandoverScenario)}
    return isinstance(document, dict) and bool(only_1d & set(document))


def build_any(path):
    """The Diagram of a scenario file, whichever kind it is (bad input: InputError / OSError)."""
    if not Path(path).exists():
        return handover.load_handover(path)  # raises the FileNotFoundError with its hint
    if is_example_1d(path):
        return example_1d.build_example_1d(example_1d.load_example_1d(path)).diagram
    return handover.build_handover(handover.load_handover(path)).diagram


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
