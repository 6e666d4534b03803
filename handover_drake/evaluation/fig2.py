"""The paper's Fig. 2: the 1-D example, noise-free / noisy x threshold / confidence.

Lives in the package (not only in ``examples/``) so that ``handover-drake demo`` works from an
installed wheel, which carries no ``examples/`` folder; ``examples/reproduce_fig2.py`` calls it.
"""

import dataclasses

from handover_drake import example_1d
from handover_drake.criterion import config as scenario
from handover_drake.evaluation.plotting import plot_example_1d


def reproduce_fig2(out: str, seed: int = 0) -> dict:
    """Simulate the four runs of Fig. 2, write the figure to ``out``; return the results by label."""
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


def format_fig2(runs: dict) -> str:
    """One line of figures per run of :func:`reproduce_fig2`."""
    lines = []
    for label, result in runs.items():
        m = result.metrics
        lines.append(f"{label:<40} switches {m['switches']:>4}  first contact {m['first_contact_time']:.3f} s  "
                     f"false contact {m['false_contact_time']:.3f} s  control TV {m['control_total_variation']:.3f}")
    return "\n".join(lines)
