"""Reproduce the paper's Fig. 2: the 1-D example, noise-free / noisy x threshold / confidence.

    python examples/reproduce_fig2.py [--out out/fig2.png] [--seed 0]

Writes a four-panel PNG (x, x^e, u, mode and P over time) and prints the switch counts.  The work
is done by :mod:`handover_drake.evaluation.fig2` (also what ``handover-drake demo`` runs).
"""

import argparse
import sys

from handover_drake.evaluation.fig2 import format_fig2, reproduce_fig2


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/fig2.png")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(format_fig2(reproduce_fig2(args.out, args.seed)))
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
