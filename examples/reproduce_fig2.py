"""Reproduce the paper's Fig. 2: the 1-D example, noise-free / noisy x threshold / confidence.

    python examples/reproduce_fig2.py [--out out/fig2.png] [--seed 0]

Writes a four-panel PNG (x, x^e, u, mode and P over time) and prints the switch counts.
"""

import argparse
import dataclasses
import sys

from handover_drake import example_1d
from handover_drake.criterion import config as scenario
from handover_drake.evaluation.plotting import plot_example_1d


def reproduce_fig2(out: str, seed: int = 0) -> dict:
    """Simulate the four runs of Fig. 2, write the figure to ``out``; return the results."""
    base = dataclasses.replace(example_1d.load_example_1d(), seed=seed)
    runs = {}
    for noisy in (False, True):
        sigma = base.system_noise_std if noisy else 0.0
        for name, selector in (("threshold (eq. 2)", scenario.ThresholdSelector()), ("confidence (eq. 9)", scenario.ConfidenceSelector())):
            s = dataclasses.replace(base, selector=selector, system_noise_std=sigma, agent_noise_std=sigma)
            label = f"{'noisy σ=' + str(sigma) if noisy else 'noise-free'}, {name}"
            runs[label] = example_1d.simulate_example_1d(s)
    plot_example_1d(runs, out, title="Paper Fig. 2: 1-D example, T_k = 30, δ = 0.02, δ_p = 0.99, chi reading")
    return runs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/fig2.png")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    runs = reproduce_fig2(args.out, args.seed)
    for label, result in runs.items():
        m = result.metrics
        print(f"{label:<40} switches {m['switches']:>4}  first contact {m['first_contact_time']:.3f} s  "
              f"false contact {m['false_contact_time']:.3f} s  control TV {m['control_total_variation']:.3f}")
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
