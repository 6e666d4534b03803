"""The hand-over under the confidence criterion and under the paper's eq. (2) threshold rule.

    python examples/compare_handover_criteria.py [--seeds 0 1 2 3 4] [--workers 2]

Runs diagrams/handover.yaml and diagrams/handover_threshold.yaml (identical but the selector)
on the same seeds, in parallel, and prints one row per run and a summary.
"""

import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor

from handover_drake import handover
from handover_drake.paths import DIAGRAMS_DIR

FILES = {"confidence (eq. 9)": DIAGRAMS_DIR / "handover.yaml", "threshold (eq. 2)": DIAGRAMS_DIR / "handover_threshold.yaml"}
COLUMNS = ("switches", "false_contact_s", "detection_delay_s", "handed_over", "dropped", "placed_error_m", "wall_time_s")


def run(job):
    label, path, seed = job
    scenario = dataclasses.replace(handover.load_handover(path), seed=seed)
    return label, seed, handover.simulate_handover(scenario, show_progress=False).metrics


def _fmt(value):
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    jobs = [(label, path, seed) for label, path in FILES.items() for seed in args.seeds]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run, jobs))
    print(f"{'criterion':<20} {'seed':>4} " + " ".join(f"{c:>18}" for c in COLUMNS))
    for label, seed, metrics in rows:
        print(f"{label:<20} {seed:>4} " + " ".join(f"{_fmt(metrics[c]):>18}" for c in COLUMNS))
    for label in FILES:
        mine = [m for lab, _, m in rows if lab == label]
        switches = sorted(m["switches"] for m in mine)
        done = sum(m["handed_over"] and not m["dropped"] and m["placed_error_m"] < 0.03 for m in mine)
        print(f"{label}: switches {switches}, placed within 3 cm in {done}/{len(mine)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
