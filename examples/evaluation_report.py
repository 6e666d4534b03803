"""Regenerate the evaluation report: the criteria against the baselines.

    python examples/evaluation_report.py [--out out/evaluation] [--trials 200] [--workers 2]
                                         [--figures examples/figures] [--readme README.md]

Writes into ``--out``: ``sweep_approach6d.csv`` (the 6-D Monte Carlo over sigma x speed x every
criterion's parameters), ``sweep_example1d.csv`` (open-loop 1-D example), ``closed_loop_1d.csv``
(closed-loop Drake runs of the 1-D example), ``kth.json`` (the KTH recording), the frontier
figures (``frontier_6d.png``, ``frontier_1d.png``) and ``report.md`` (also printed).  With
``--figures`` the PNGs are copied there too; with ``--readme`` the markdown replaces the
README section between ``<!-- evaluation -->`` and ``<!-- /evaluation -->``.  Everything is
seeded (base seed 0): the same command gives the same numbers.
"""

import argparse
import csv
import json
import math
import shutil
import sys
from pathlib import Path

from handover_drake.evaluation import montecarlo as mc
from handover_drake.evaluation import recording_evaluation as rec
from handover_drake.sensing import recording
from handover_drake.criterion import config as sc

ROOT = Path(__file__).resolve().parent.parent
KTH = ROOT / "tests" / "data" / "kth-handover-sample"
PAPER = dict(sigma=0.002, speed=0.1)  # the 6-D condition of the headline table
DEFAULTS = {  # each baseline's default parameter (a row of its grid) and the paper's confidence
    "threshold": 1.0, "hysteresis": 2, "debounce": 5, "dwell": 0.05, "cusum": 5,
    "confidence-normal": 0.99, "confidence-chi": 0.99, "confidence-exact": 0.99,
}


def ms(x):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{1e3 * x:.0f}"


def headline_rows(rows, sigma, speed, window=15):
    out = []
    for family, value in DEFAULTS.items():
        for r in rows:
            if (r["family"] == family and r["value"] == value and r["sigma"] == sigma and r["speed"] == speed
                    and (not family.startswith("confidence") or r["window_size"] == window)):
                out.append(r)
    return out


def param_text(r):
    if r["family"].startswith("confidence"):
        return f"T_k={r['window_size']}, δ_p={r['value']:g}"
    return f"{r['param']}={r['value']:g}"


def mc_table(rows):
    lines = ["| criterion | parameter | false contact | missed | delay median / p95 [ms] | switches / trial | release delay [ms] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['family']} | {param_text(r)} | {r['false_contact_rate']:.1%} | {r['missed_rate']:.1%} | "
                     f"{ms(r['delay_median'])} / {ms(r['delay_p95'])} | {r['switches_mean']:.2f} | "
                     f"{ms(r['break_delay_median'])} |")
    return "\n".join(lines)


def best_at(rows, sigma, speed, max_false=0.01):
    """Per family: the lowest median delay among configurations with false-contact rate <= max_false."""
    out = {}
    for r in rows:
        if r["sigma"] != sigma or r["speed"] != speed or r["false_contact_rate"] > max_false or r["missed_rate"] > 0:
            continue
        if r["family"] not in out or r["delay_median"] < out[r["family"]]["delay_median"]:
            out[r["family"]] = r
    return out


def kth_report(release=False):
    obj = recording.load_pose_csv(KTH / "baton_pose_saved.csv")
    hands = [recording.load_pose_csv(KTH / "taker_RHand_pose_saved.csv"), recording.load_pose_csv(KTH / "taker_LHand_pose_saved.csv")]
    return rec.evaluate_recording(obj, hands, recording.load_wrench_csv(KTH / "Wrench_taker_saved.csv"), release=release)


def reading(best, kth, kth_release):
    """The paragraph under the tables, from the numbers (nothing hard-coded)."""
    order = sorted(best.items(), key=lambda kv: kv[1]["delay_median"])
    fastest, row = order[0]
    right = kth["hands"][0]["criteria"]
    single = [name for name, res in right.items() if len(res["intervals"]) == 1]
    name = f"confidence-{rec.DEFAULT_MODE}"
    rel = kth_release["hands"][0]["criteria"][name]
    rel_text = ""
    if rel["break_events"]:
        b = rel["break_events"][0]
        rel_text = (f" With `--release` ({name}) it lets go {b['error']:+.2f} s from the end of the grip force, "
                    f"and finds {len(rel['intervals'])} interval(s) in all (the hand stays near the baton after "
                    "the release).")
    return (f"Reading: over each criterion's whole parameter grid, the fastest configuration with at most 1 % false "
            f"contacts at the headline condition is {fastest} ({param_text(row)}, median delay "
            f"{1e3 * row['delay_median']:.0f} ms). At default parameters a tuned debounce or CUSUM is as clean as the "
            "confidence criterion on synthetic data; what they lack is calibration: their parameters are counts and "
            "levels in units of the noise, while the criterion's are a confidence and a window. On the real handover "
            f"the criteria with exactly one contact interval are: {', '.join(single)}. The latched criterion cannot "
            "see the release on this sample, since the hand stays at the baton after letting go." + rel_text)


def kth_table(report):
    (g0, g1), = report["ground_truth"]["intervals"]
    right, left = report["hands"]
    lines = [f"Ground truth (grip force −Fz > 2 N): contact from {g0:.3f} s to {g1:.3f} s. "
             f"δ = {report['contact_distance']:.2f} m (offset 0.20 + tolerance 0.02), T_k = {report['window_size']}, "
             f"δ_p = {report['confidence']}, σ̃ = {1e3 * right['noise_std']:.2f} mm estimated from the still first "
             "second (std of the second difference / √6).",
             "",
             "| criterion | intervals found (right hand) [s] | switches | first make − grip onset [s] | left hand switches |",
             "|---|---|---|---|---|"]
    for name, res in right["criteria"].items():
        found = ", ".join(f"[{a:.2f}, {'open' if b is None else f'{b:.2f}'}]" for a, b in res["intervals"][:3])
        if len(res["intervals"]) > 3:
            found += f" … ({len(res['intervals'])})"
        first = res["make_events"][0]["error"] if res["make_events"] else None
        lines.append(f"| {name} | {found} | {res['switches']} | {'–' if first is None else f'{first:+.3f}'} | "
                     f"{left['criteria'][name]['switches']} |")
    return "\n".join(lines)


def closed_loop(trials, workers):
    selectors = {
        "threshold": sc.ThresholdSelector(), "hysteresis": sc.HysteresisSelector(), "debounce": sc.DebounceSelector(),
        "dwell": sc.DwellSelector(), "cusum": sc.CusumSelector(noise_std=math.hypot(0.007, 0.007)),
        "confidence-chi": sc.ConfidenceSelector(),
    }
    rows = []
    for name, selector in selectors.items():
        metrics = mc.run_1d_closed_loop(trials, selector, base_seed=0, workers=workers, quiet=False)
        first = sorted(m["first_contact_time"] for m in metrics if m["first_contact_time"] is not None)
        rows.append({
            "criterion": name,
            "trials": trials,
            "switches_mean": sum(m["switches"] for m in metrics) / trials,
            "false_contact_time_mean": sum(m["false_contact_time"] for m in metrics) / trials,
            "first_contact_median": first[len(first) // 2] if first else math.nan,
            "control_tv_mean": sum(m["control_total_variation"] for m in metrics) / trials,
        })
    return rows


def closed_loop_table(rows):
    lines = ["| criterion (default parameters) | switches / run | time in contact while D > δ [ms] | first contact (median) [s] | control total variation |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['criterion']} | {r['switches_mean']:.1f} | {1e3 * r['false_contact_time_mean']:.1f} | "
                     f"{r['first_contact_median']:.3f} | {r['control_tv_mean']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="out/evaluation")
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--closed-loop-trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=mc.DEFAULT_WORKERS)
    parser.add_argument("--figures", help="also copy the PNGs into this directory")
    parser.add_argument("--readme", help="README to update between the evaluation markers")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    cfg6 = mc.SweepConfig(trials=args.trials)
    rows6 = mc.sweep(cfg6, workers=args.workers)
    mc.write_csv(rows6, out / "sweep_approach6d.csv")
    fig6 = mc.plot_frontiers(rows6, out / "frontier_6d.png",
                             title=f"6-D approach, σ = 2 mm, 0.1 m/s, δ = 2 cm, {args.trials} trials",
                             select=lambda r: r["sigma"] == PAPER["sigma"] and r["speed"] == PAPER["speed"])
    cfg1 = mc.SweepConfig(scenario="example1d", trials=args.trials, sigmas=(0.007,))
    rows1 = mc.sweep(cfg1, workers=args.workers)
    mc.write_csv(rows1, out / "sweep_example1d.csv")
    fig1 = mc.plot_frontiers(rows1, out / "frontier_1d.png",
                             title=f"1-D example (open loop), σ = σ_e = 7 mm, δ = 2 cm, {args.trials} trials")
    cl = closed_loop(args.closed_loop_trials, args.workers)
    with (out / "closed_loop_1d.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(cl[0]))
        writer.writeheader()
        writer.writerows(cl)
    kth = kth_report()
    kth_release = kth_report(release=True)
    (out / "kth.json").write_text(json.dumps(kth, indent=1))

    figures_ref = Path(args.figures) if args.figures else out
    if args.figures:
        figures_ref.mkdir(parents=True, exist_ok=True)
        for fig in (fig6, fig1):
            shutil.copy(fig, figures_ref / fig.name)
    rel = lambda p: (figures_ref / p).as_posix()

    best = best_at(rows6, **PAPER)
    best_lines = ", ".join(f"{fam} {1e3 * r['delay_median']:.0f} ms ({param_text(r)})" for fam, r in
                           sorted(best.items(), key=lambda kv: kv[1]["delay_median"]))
    hard = [r for r in headline_rows(rows6, 0.004, 0.05)]
    md = "\n".join([
        "## Evaluation: the criterion against baselines",
        "",
        "Regenerate with `python examples/evaluation_report.py --figures examples/figures --readme README.md` "
        f"(seeded; {args.trials} trials per condition; CSVs in `out/evaluation/`). Definitions "
        "(`handover_drake/evaluation/montecarlo.py`): *false contact* = a trial in which some free→contact switch happens while "
        "the true distance D > δ; *missed* = no contact mode while D ≤ δ; *delay* = from the first tick with D ≤ δ to "
        "contact mode; *release delay* = from D > δ again to free mode. Batch criteria (`handover_drake/criterion/batch.py`) "
        "are tested equal, sample for sample, to the Drake selectors.",
        "",
        "**6-D approach** (two 3-D grasp points, d = 6, 240 Hz, δ = 2 cm, hold at D = 5 mm, per-axis motion-capture "
        "noise σ = 2 mm, approach 0.1 m/s; confidence criteria release on the lower-bound separation probability), "
        "default parameter of each criterion:",
        "",
        mc_table(headline_rows(rows6, **PAPER)),
        "",
        f"Fastest configuration of each criterion with ≤ 1 % false contacts and no misses at this condition: {best_lines}.",
        "",
        f"![delay vs false-contact frontier, 6-D]({rel('frontier_6d.png')})",
        "",
        "Harder condition (σ = 4 mm, 0.05 m/s: the distance crawls through δ under noise):",
        "",
        mc_table(hard),
        "",
        "**1-D example, closed loop** (Drake, `simulate_example_1d`, 2 s, σ = σ_e = 7 mm, "
        f"{args.closed_loop_trials} seeded runs each):",
        "",
        closed_loop_table(cl),
        "",
        f"Open-loop 1-D frontier (first-make metrics equal the closed loop's): ![1-D frontier]({rel('frontier_1d.png')})",
        "",
        "**Real motion capture** (KTH Handovers@RPL sample, taker's right hand vs baton, 120 Hz; the left hand never "
        "touches):",
        "",
        kth_table(kth),
        "",
        reading(best, kth, kth_release),
    ])
    (out / "report.md").write_text(md + "\n")
    print(md)
    if args.readme:
        readme = Path(args.readme)
        text = readme.read_text()
        start, end = "<!-- evaluation -->", "<!-- /evaluation -->"
        if text.count(start) != 1 or text.count(end) != 1:
            print(f"{readme}: evaluation markers not found exactly once", file=sys.stderr)
            return 1
        head, rest = text.split(start)
        _, tail = rest.split(end)
        readme.write_text(head + start + "\n" + md + "\n" + end + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
