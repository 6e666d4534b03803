"""What the ``station`` and ``control`` commands share: loading the boundary settings and running
one side of the boundary alone, at real time, on a real LCM bus."""

from __future__ import annotations

import json

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from handover_drake.errors import InputError
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.scenario_file import load_scenario


def load_boundary_config(path: str | None) -> LcmBoundaryConfig:
    """The boundary settings from a YAML file of :class:`LcmBoundaryConfig`, or the defaults."""
    config = LcmBoundaryConfig() if path is None else load_scenario(LcmBoundaryConfig, path)
    config.validate()
    return config


def run_alone(diagram, duration: float, realtime_rate: float, label: str, quiet: bool) -> float:
    """Simulate one side for ``duration`` s paced at ``realtime_rate`` (0: as fast as possible);
    returns the wall time [s]."""
    from handover_drake.handover.builder import advance_in_steps

    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    return advance_in_steps(simulator, duration, label, not quiet)


def make_lcm(url: str) -> DrakeLcm:
    """A ``DrakeLcm`` on ``url`` (e.g. ``udpm://239.255.76.67:7667?ttl=0`` for one host)."""
    return DrakeLcm(url)


def register_side(subparsers, side: str, what: str, build) -> None:
    """Register the command ``side`` (``station`` or ``control``): ``build(scenario, lcm, config)``
    returns the side's diagram (an object with ``.diagram``), run alone on ``--lcm URL``."""
    from handover_drake.handover.scenario import DEFAULT_SCENARIO

    parser = subparsers.add_parser(side, help=f"run {what} over LCM")
    parser.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO), help="scenario YAML (default: %(default)s)")
    parser.add_argument("--lcm", required=True, metavar="URL", help="LCM URL of the bus")
    parser.add_argument("--lcm-config", metavar="FILE", help="LCM boundary settings (YAML of LcmBoundaryConfig)")
    parser.add_argument("--duration", type=float, metavar="S", help="how long to run [s] (default: the scenario's)")
    parser.add_argument("--realtime-rate", type=float, default=1.0, metavar="R",
                        help="pace at R x real time (default %(default)s; 0: as fast as possible)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=lambda args: _run_side(args, side, build))


def _run_side(args, side: str, build) -> int:
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration
    if not duration > 0:
        raise InputError(f"--duration must be > 0, got {duration!r}")
    built = build(scenario, make_lcm(args.lcm), load_boundary_config(args.lcm_config))
    wall = run_alone(built.diagram, duration, args.realtime_rate, side, args.quiet)
    print(json.dumps({"side": side, "lcm": args.lcm, "sim_time_s": duration, "wall_time_s": wall}))
    return 0
