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


def run_alone(diagram, duration: float, realtime_rate: float, label: str, quiet: bool, lcm=None, lcm_log=None,
              config: LcmBoundaryConfig | None = None) -> float:
    """Simulate one side for ``duration`` s paced at ``realtime_rate`` (0: as fast as possible);
    with ``lcm_log`` the session's status, frames and commands on ``lcm`` go to that LCM log
    (stamped with the side's simulated time); returns the wall time [s]."""
    from handover_drake.handover.builder import advance_in_steps
    from handover_drake.hardware.session_log import SessionRecorder

    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    recorder = None
    if lcm_log is not None:
        recorder = SessionRecorder(lcm, lambda: simulator.get_context().get_time(), config, lcm_log)
    wall = advance_in_steps(simulator, duration, label, not quiet)
    if recorder is not None:
        lcm.HandleSubscriptions(0)
        recorder.close()
    return wall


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
    if side == "control":
        parser.add_argument("--idle-timeout", type=float, default=5.0, metavar="S",
                            help="stop when no arm status has come for S s (default %(default)s); the "
                            "controller ticks once per status")
    else:
        parser.add_argument("--realtime-rate", type=float, default=1.0, metavar="R",
                            help="pace at R x real time (default %(default)s; 0: as fast as possible)")
    parser.add_argument("--lcm-log", metavar="FILE", help="write the session's LCM log (status, frames, "
                        "commands) for handover-drake replay-log")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=lambda args: _run_side(args, side, build))


def run_paced_by_status(diagram, lcm, config: LcmBoundaryConfig, duration: float, quiet: bool,
                        lcm_log=None, idle_timeout: float = 5.0) -> dict:
    """Run the controller ``diagram`` one tick per arm status (:class:`StatusPacedLoop`) until its
    time reaches ``duration`` or no status comes for ``idle_timeout`` s; returns the loop's
    summary with ``wall_time_s``."""
    import time

    from handover_drake.hardware.session_log import SessionRecorder
    from handover_drake.hardware.status_paced_loop import StatusPacedLoop
    from handover_drake.progress import Progress

    with StatusPacedLoop(diagram, lcm, config) as loop:
        recorder = None if lcm_log is None else SessionRecorder(lcm, lambda: loop.time, config, lcm_log)
        bar = Progress(total=float(duration), label="control (paced by status)", unit="s", quiet=quiet)
        start = time.perf_counter()
        summary = loop.run(duration, idle_timeout=idle_timeout, progress=bar)
        bar.close()
    summary["wall_time_s"] = time.perf_counter() - start
    if recorder is not None:
        lcm.HandleSubscriptions(0)
        recorder.close()
    return summary


def _run_side(args, side: str, build) -> int:
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration
    if not duration > 0:
        raise InputError(f"--duration must be > 0, got {duration!r}")
    lcm, config = make_lcm(args.lcm), load_boundary_config(args.lcm_config)
    built = build(scenario, lcm, config)
    if side == "control":  # paced by the arms' status, as on real robots
        summary = {"side": side, "lcm": args.lcm, **run_paced_by_status(
            built.diagram, lcm, config, duration, args.quiet, lcm_log=args.lcm_log, idle_timeout=args.idle_timeout)}
        if args.lcm_log:
            summary["lcm_log"] = args.lcm_log
        print(json.dumps(summary))
        return 0
    wall = run_alone(built.diagram, duration, args.realtime_rate, side, args.quiet, lcm=lcm, lcm_log=args.lcm_log,
                     config=config)
    summary = {"side": side, "lcm": args.lcm, "sim_time_s": duration, "wall_time_s": wall}
    if args.lcm_log:
        summary["lcm_log"] = args.lcm_log
    print(json.dumps(summary))
    return 0
