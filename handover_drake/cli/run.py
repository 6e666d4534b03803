"""``handover-drake run``: simulate a hand-over scenario (default ``diagrams/handover.yaml``)."""

import dataclasses

from handover_drake import handover
from handover_drake.cli.output import print_metrics
from handover_drake.errors import InputError


def register(subparsers):
    parser = subparsers.add_parser(
        "run",
        help="simulate the dual-arm hand-over (paper Section IV)",
        description="Simulate a hand-over scenario and print its metrics.",
    )
    parser.add_argument("scenario", nargs="?", default=str(handover.DEFAULT_SCENARIO),
                        help="scenario YAML (default: %(default)s)")
    parser.add_argument("--meshcat", action="store_true",
                        help="draw in Meshcat (prints the URL) at real time, with buttons to push the box and to pause")
    parser.add_argument("--record", metavar="OUT.html", help="save a self-contained Meshcat replay")
    parser.add_argument("--plot", metavar="OUT.png", help="save a figure like the paper's Fig. 5")
    parser.add_argument("--seed", type=int, help="random seed (motion-capture noise, start offset)")
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--lcm-loopback", action="store_true",
                        help="run the controller and the station as two diagrams over one in-process LCM bus")
    parser.add_argument("--lcm-config", metavar="FILE", help="LCM boundary settings (YAML of LcmBoundaryConfig)")
    parser.add_argument("--lcm-log", metavar="FILE", help="with --lcm-loopback: write the session's LCM log "
                        "(status, frames, commands) for handover-drake replay-log")
    parser.add_argument("--paced-by-status", action="store_true",
                        help="with --lcm-loopback: the station and the controller as two Simulators, the "
                        "controller ticking once per arm status as on real arms (reports its deadline misses)")
    parser.add_argument("--realtime-rate", type=float, default=0.0, metavar="R",
                        help="with --lcm-loopback: pace the station at R x real time (default 0: as fast as "
                        "possible)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from handover_drake.surface.config import is_surface_file

    if is_surface_file(args.scenario):
        return _run_surface(args)
    scenario = handover.load_handover(args.scenario)
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.duration is not None:
        changes["duration"] = args.duration
    scenario = dataclasses.replace(scenario, **changes)
    if args.lcm_loopback:
        return _run_lcm_loopback(args, scenario)
    for flag, given in (("--lcm-log", args.lcm_log), ("--paced-by-status", args.paced_by_status),
                        ("--realtime-rate", args.realtime_rate)):
        if given:
            raise InputError(f"{flag} needs --lcm-loopback")
    meshcat = _meshcat(args, " (buttons: push the box, pause / resume)")
    result = handover.simulate_handover(
        scenario, meshcat=meshcat, record=args.record, realtime=args.meshcat, show_progress=not args.quiet
    )
    from handover_drake.evaluation.plotting import plot_handover

    return _report(args, result, scenario, plot_handover)


def _run_lcm_loopback(args, scenario) -> int:
    if args.meshcat or args.record:
        raise InputError("--meshcat and --record are not available with --lcm-loopback")
    from handover_drake.hardware.cli_support import load_boundary_config
    from handover_drake.hardware.loopback import simulate_lcm_loopback
    from handover_drake.hardware.paced_loopback import simulate_paced_loopback

    if not args.realtime_rate >= 0:
        raise InputError(f"--realtime-rate must be >= 0, got {args.realtime_rate!r}")
    config = load_boundary_config(args.lcm_config)
    if args.paced_by_status:
        if args.lcm_log:
            raise InputError("--lcm-log is not available with --paced-by-status")
        result = simulate_paced_loopback(scenario, config, realtime_rate=args.realtime_rate,
                                         show_progress=not args.quiet)
    else:
        result = simulate_lcm_loopback(scenario, config, show_progress=not args.quiet, lcm_log=args.lcm_log,
                                       realtime_rate=args.realtime_rate)
    metrics = dict(result.metrics, scenario=args.scenario, seed=scenario.seed)
    if args.lcm_log:
        metrics["lcm_log"] = args.lcm_log
    if args.plot:
        from handover_drake.evaluation.plotting import plot_handover

        plot_handover(result, args.plot)
        metrics["plot"] = args.plot
    print_metrics(metrics, args.json)
    return 0


def _run_surface(args) -> int:
    """A surface-contact scenario (paper Fig. 1): metrics, plot and replay as for the hand-over."""
    for flag, given in (("--lcm-loopback", args.lcm_loopback), ("--lcm-log", args.lcm_log),
                        ("--paced-by-status", args.paced_by_status), ("--realtime-rate", args.realtime_rate)):
        if given:
            raise InputError(f"{flag} is not available for a surface-contact scenario")
    from handover_drake.surface.builder import build_surface_contact
    from handover_drake.surface.config import load_surface

    scenario = load_surface(args.scenario)
    changes = {key: value for key, value in (("seed", args.seed), ("duration", args.duration)) if value is not None}
    scenario = dataclasses.replace(scenario, **changes)
    scenario.validate()
    meshcat = _meshcat(args)
    result = build_surface_contact(scenario, meshcat=meshcat).run(
        record=args.record, realtime=args.meshcat, show_progress=not args.quiet)
    from handover_drake.evaluation.plotting import plot_surface

    return _report(args, result, scenario, plot_surface)


def _report(args, result, scenario, plot) -> int:
    """Print a run's metrics (with its scenario file, seed, plot and replay), the plot drawn by
    ``plot(result, path)`` when asked for."""
    metrics = dict(result.metrics, scenario=args.scenario, seed=scenario.seed)
    if args.plot:
        plot(result, args.plot)
        metrics["plot"] = args.plot
    if args.record:
        metrics["record"] = args.record
    print_metrics(metrics, args.json)
    return 0


def _meshcat(args, buttons: str = ""):
    """A Meshcat for ``--meshcat`` (its URL printed) or ``--record``; None without either."""
    if not (args.meshcat or args.record):
        return None
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}{buttons}", flush=True)
    return meshcat
