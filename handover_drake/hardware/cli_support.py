"""What the ``station`` and ``control`` commands share: loading the boundary settings and running
one side of the boundary alone, at real time, on a real LCM bus."""

from __future__ import annotations

import time

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.progress import Progress
from handover_drake.scenario_file import load_scenario


def load_boundary_config(path: str | None) -> LcmBoundaryConfig:
    """The boundary settings from a YAML file of :class:`LcmBoundaryConfig`, or the defaults."""
    config = LcmBoundaryConfig() if path is None else load_scenario(LcmBoundaryConfig, path)
    config.validate()
    return config


def run_alone(diagram, duration: float, realtime_rate: float, label: str, quiet: bool) -> float:
    """Simulate one side for ``duration`` s paced at ``realtime_rate`` (0: as fast as possible);
    returns the wall time [s]."""
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    bar = Progress(total=duration, label=label, unit="s", quiet=quiet)
    start = time.perf_counter()
    simulator.Initialize()
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + 0.1, duration)
        simulator.AdvanceTo(t)
        bar.update(t)
    bar.close()
    return time.perf_counter() - start


def make_lcm(url: str) -> DrakeLcm:
    """A ``DrakeLcm`` on ``url`` (e.g. ``udpm://239.255.76.67:7667?ttl=0`` for one host)."""
    return DrakeLcm(url)
