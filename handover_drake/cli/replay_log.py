"""``handover-drake replay-log FILE [SCENARIO]``: re-run the controller offline on a recorded LCM session."""

import json

from handover_drake import handover


def register(subparsers):
    parser = subparsers.add_parser(
        "replay-log",
        help="re-run the controller on a recorded LCM log and compare its commands with the recorded ones",
        description="Feed the status and OptiTrack messages of an LCM log (run --lcm-loopback --lcm-log FILE) "
        "to a fresh controller, one 1 kHz tick at a time as fast as it runs, and compare the commands it "
        "sends with those in the log: the largest torque difference per channel, and the tick times.",
    )
    parser.add_argument("log", metavar="FILE", help="LCM log of a session")
    parser.add_argument("scenario", nargs="?", default=str(handover.DEFAULT_SCENARIO),
                        help="the scenario the session ran (default: %(default)s)")
    parser.add_argument("--lcm-config", metavar="FILE", help="LCM boundary settings (YAML of LcmBoundaryConfig)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args) -> int:
    import dataclasses

    from handover_drake.evaluation.control_loop_bench import channel_differences, replay_ticks, tick_figures
    from handover_drake.hardware.cli_support import load_boundary_config
    from handover_drake.hardware.session_log import read_session

    config = load_boundary_config(args.lcm_config)
    session = read_session(args.log, config)
    scenario = dataclasses.replace(handover.load_handover(args.scenario), duration=session.duration)
    run = replay_ticks(scenario, session, config, paced=False, show_progress=not args.quiet)
    result = {"log": args.log, "scenario": args.scenario, "duration_s": session.duration,
              "command_max_difference": channel_differences(session.commands, run["commands"]),
              **tick_figures(run["ticks"])}
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:<24} {value}")
    return 0
