"""``handover-drake control --lcm URL``: run the hand-over controller alone on an LCM bus.

Run ``handover-drake station`` and ``handover-drake control`` in two terminals on the same bus
(e.g. ``--lcm "udpm://239.255.76.67:7667?ttl=0"``, LCM's default multicast address, kept on the
host by ttl=0) to split the hand-over across processes; point ``control`` at the real arms'
bus to run the controller on hardware.  Both pace themselves at real time.
"""

import json

from handover_drake import handover
from handover_drake.errors import InputError


def register(subparsers):
    parser = subparsers.add_parser("control", help="run the hand-over controller alone over LCM")
    parser.add_argument("scenario", nargs="?", default=str(handover.DEFAULT_SCENARIO),
                        help="scenario YAML (default: %(default)s)")
    parser.add_argument("--lcm", required=True, metavar="URL", help="LCM URL of the bus")
    parser.add_argument("--lcm-config", metavar="FILE", help="LCM boundary settings (YAML of LcmBoundaryConfig)")
    parser.add_argument("--duration", type=float, metavar="S", help="how long to run [s] (default: the scenario's)")
    parser.add_argument("--realtime-rate", type=float, default=1.0, metavar="R",
                        help="pace at R x real time (default %(default)s; 0: as fast as possible)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args) -> int:
    from handover_drake.hardware.cli_support import load_boundary_config, make_lcm, run_alone
    from handover_drake.hardware.controller import build_controller

    scenario = handover.load_handover(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration
    if not duration > 0:
        raise InputError(f"--duration must be > 0, got {duration!r}")
    built = build_controller(scenario, make_lcm(args.lcm), load_boundary_config(args.lcm_config))
    wall = run_alone(built.diagram, duration, args.realtime_rate, "control", args.quiet)
    print(json.dumps({"side": "control", "lcm": args.lcm, "sim_time_s": duration, "wall_time_s": wall}))
    return 0
