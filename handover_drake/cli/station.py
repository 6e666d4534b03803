"""``handover-drake station --lcm URL``: run the simulated robot station (plant, person, motion
capture) alone on an LCM bus; see :mod:`handover_drake.cli.control` for running the two sides apart."""


def register(subparsers):
    from handover_drake.hardware.cli_support import register_side

    def build(scenario, lcm, config):
        from handover_drake.hardware.station import build_station

        return build_station(scenario, lcm, config)

    register_side(subparsers, "station", "the simulated robot station (plant, person, motion capture) alone", build)
