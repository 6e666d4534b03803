"""``handover-drake evaluate-recording``: the criteria on recorded motion capture vs grip force."""

import json

from handover_drake.errors import InputError
from handover_drake.evaluation import recording_evaluation as rec
from handover_drake.sensing import recording


def register(subparsers):
    parser = subparsers.add_parser(
        "evaluate-recording",
        help="run the criteria on a recorded hand-object distance; compare with the grip force",
        description="Reads pose CSVs (x,y,z,q0,q1,q2,q3 at a fixed rate), computes the hand-object distance, "
        "and runs every criterion with delta = offset + tolerance. With --wrench, contact ground truth is "
        "grip force -Fz above --force-threshold, and every make/break event gets a signed timing error "
        "(detected - truth). The noise sigma is estimated from the still segment unless --noise-std is given.",
    )
    parser.add_argument("--object", required=True, metavar="CSV", help="object pose CSV (e.g. baton_pose_saved.csv)")
    parser.add_argument("--hand", required=True, action="append", metavar="CSV", help="hand pose CSV (repeatable)")
    parser.add_argument("--wrench", metavar="CSV", help="wrench CSV (Fx,Fy,Fz,Tx,Ty,Tz) of the hand's grip sensor")
    parser.add_argument("--rate", type=float, default=recording.DEFAULT_RATE, metavar="HZ", help="sample rate (default %(default)s)")
    parser.add_argument("--offset", type=float, default=rec.DEFAULT_OFFSET, metavar="M",
                        help="hand frame to object centre when holding [m] (default %(default)s)")
    parser.add_argument("--tolerance", type=float, default=rec.DEFAULT_TOLERANCE, metavar="M",
                        help="added to the offset: delta = offset + tolerance (default %(default)s)")
    parser.add_argument("--criterion", action="append", metavar="NAME",
                        help="threshold, hysteresis, debounce, dwell, cusum, confidence[-normal|-chi|-exact] "
                        "(repeatable; default: all)")
    parser.add_argument("--noise-std", type=float, metavar="M", help="sigma~ [m] (default: estimated, see --still)")
    parser.add_argument("--still", default="0:1", type=_still, metavar="T0:T1",
                        help="still segment for the noise estimate [s] (default %(default)s)")
    parser.add_argument("--window-size", type=int, default=rec.DEFAULT_WINDOW, help="T_k (default %(default)s)")
    parser.add_argument("--mode", default=rec.DEFAULT_MODE, choices=("normal", "chi", "exact"),
                        help="estimator mode of 'confidence' (default %(default)s)")
    parser.add_argument("--confidence", type=float, default=rec.DEFAULT_CONFIDENCE, help="delta_p (default %(default)s)")
    parser.add_argument("--release", action="store_true", help="confidence criteria release on P(D > delta)")
    parser.add_argument("--force-threshold", type=float, default=rec.DEFAULT_FORCE_THRESHOLD, metavar="N",
                        help="grip force for ground-truth contact (default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(func=run)


def _still(text: str) -> tuple[float, float]:
    """``T0:T1`` -> (T0, T1), for argparse (a ValueError is its one-line error)."""
    t0, t1 = (float(v) for v in text.split(":"))
    if not 0 <= t0 < t1:
        raise ValueError(text)
    return t0, t1


_still.__name__ = "T0:T1 segment"  # argparse's message: "invalid T0:T1 segment value: ..."


def run(args) -> int:
    # A ValueError here is bad input: the CSVs' columns and numbers, the criterion names, a
    # still segment without data, parameters out of range.  OSErrors (a missing or unreadable
    # file) go to cli.main as they are.
    try:
        obj = recording.load_pose_csv(args.object, args.rate)
        hands = [recording.load_pose_csv(path, args.rate) for path in args.hand]
        wrench = recording.load_wrench_csv(args.wrench, args.rate) if args.wrench else None
        report = rec.evaluate_recording(
            obj, hands, wrench, criteria=args.criterion, offset=args.offset, tolerance=args.tolerance,
            noise_std=args.noise_std, still=args.still, window_size=args.window_size, mode=args.mode,
            confidence=args.confidence, release=args.release, force_threshold=args.force_threshold,
        )
    except InputError:
        raise
    except ValueError as error:
        raise InputError(str(error)) from error
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(format_report(report))
    return 0


def _fmt(x):
    return "open" if x is None else f"{x:.3f}"


def format_report(report) -> str:
    lines = [f"delta = {report['contact_distance']:.3f} m, T_k = {report['window_size']}, "
             f"delta_p = {report['confidence']}, {report['rate']:g} Hz"]
    if "ground_truth" in report:
        gt = ", ".join(f"[{_fmt(a)}, {_fmt(b)}]" for a, b in report["ground_truth"]["intervals"])
        lines.append(f"ground truth (grip force > {report['ground_truth']['force_threshold']} N): {gt}")
    for hand in report["hands"]:
        lines.append(f"\n{hand['hand']}: sigma~ = {1e3 * hand['noise_std']:.3f} mm ({hand['noise_std_source']})")
        lines.append(f"  {'criterion':18} {'switches':>8}  make errors [s]      intervals")
        for name, res in hand["criteria"].items():
            errors = " ".join(f"{e['error']:+.3f}" for e in res.get("make_events", []) if e["error"] is not None)
            found = ", ".join(f"[{_fmt(a)}, {_fmt(b)}]" for a, b in res["intervals"][:4])
            more = f" (+{len(res['intervals']) - 4})" if len(res["intervals"]) > 4 else ""
            lines.append(f"  {name:18} {res['switches']:8d}  {errors[:20]:20} {found}{more}")
    return "\n".join(lines)
