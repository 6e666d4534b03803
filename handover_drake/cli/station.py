"""``handover-drake station --lcm URL``: run the simulated robot station (plant, person, motion capture) alone on an LCM bus.

Run ``handover-drake station`` and ``handover-drake control`` in two terminals on the same bus
(e.g. ``--lcm "udpm://239.255.76.67:7667?ttl=0"``, LCM's default multicast address, kept on the
host by ttl=0) to split the hand-over across processes; point ``control`` at the real arms'
bus to run the controller on hardware.  Both pace themselves at real time.
"""


def register(subparsers):
    from handover_drake.hardware.cli_support import register_side

    def build(scenario, lcm, config):
        from handover_drake.hardware.station import build_station

        return build_station(scenario, lcm, config)

    register_side(subparsers, "station", "the simulated robot station (plant, person, motion capture) alone", build)
