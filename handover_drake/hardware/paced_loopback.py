"""The hand-over with the station and the controller as two Simulators, as on real arms: the
station steps in time, the controller ticks once per arm status it receives
(:class:`StatusPacedLoop`), and the bus between them may be faulty (:class:`FaultyLink`).

Unlike the one-diagram loopback (:mod:`~handover_drake.hardware.loopback`), the controller here
has its own clock (the statuses' times) and its own LCM bus, so a late, duplicated or reordered
status reaches it as it would from a real robot.  The station advances in ``resolution`` steps
(finer than the 1 ms status period when the link jitters); after each, the link delivers what
is due and the controller ticks on it, and its commands go back to the station at once.  With
``realtime_rate`` > 0 the station's steps are paced at that rate of the wall clock.
"""

from __future__ import annotations

import math
import time

import numpy as np
from drake import lcmt_iiwa_command
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import LogVectorOutput

from handover_drake.handover.metrics import run_metrics
from handover_drake.handover.scenario import HandoverScenario
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.controller import build_controller
from handover_drake.hardware.faulty_link import FaultyLink
from handover_drake.hardware.loopback import (CONTROLLER_SIGNALS, STATION_SIGNALS, TAKE_CONTROLLER_SIGNALS,
                                              TAKE_STATION_SIGNALS, LoopbackResult)
from handover_drake.hardware.station import build_station
from handover_drake.hardware.status_paced_loop import StatusPacedLoop
from handover_drake.progress import Progress
from handover_drake.scene import iiwa_facts


def _with_loggers(diagram, lcm, names, period, label):
    """``diagram`` with an ``LcmInterfaceSystem`` on ``lcm`` and a logger per output in ``names``."""
    builder = DiagramBuilder()
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    builder.AddSystem(diagram)
    if diagram.HasInputPort("status_late"):
        builder.ExportInput(diagram.GetInputPort("status_late"), "status_late")
    loggers = {name: LogVectorOutput(diagram.GetOutputPort(name), builder, period) for name in names}
    parent = builder.Build()
    parent.set_name(label)
    return parent, loggers


def simulate_paced_loopback(scenario: HandoverScenario, config: LcmBoundaryConfig | None = None, faults=(),
                            resolution: float = 1e-3, realtime_rate: float = 0.0, seed: int = 0,
                            show_progress: bool = False) -> LoopbackResult:
    """Run the hand-over as described above; the metrics are the loopback's plus the controller
    loop's (:meth:`StatusPacedLoop.summary`), ``commands`` (how many it sent),
    ``command_torque_max_ratio`` (largest |torque| / effort limit) and ``commands_finite``."""
    config = config or LcmBoundaryConfig()
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0, got {resolution!r}")
    station_lcm, controller_lcm = DrakeLcm("memq://"), DrakeLcm("memq://")
    period = 1.0 / scenario.mocap.rate
    controller = build_controller(scenario, controller_lcm, config, add_lcm_interface=False)
    station = build_station(scenario, station_lcm, config, add_lcm_interface=False)
    take = scenario.task.finish == "present", scenario.taker is not None
    controller_parent, controller_logs = _with_loggers(
        controller.diagram, controller_lcm, CONTROLLER_SIGNALS + (TAKE_CONTROLLER_SIGNALS if take[0] else ()),
        period, "controller_paced")
    station_parent, station_logs = _with_loggers(
        station.diagram, station_lcm, STATION_SIGNALS + (TAKE_STATION_SIGNALS if take[1] else ()), period,
        "station")
    station_sim = Simulator(station_parent)
    station_sim.Initialize()
    clock = lambda: station_sim.get_context().get_time()  # noqa: E731
    link = FaultyLink(station_lcm, controller_lcm, clock, config, faults, seed)
    loop = StatusPacedLoop(controller_parent, controller_lcm, config, clock=clock)
    effort = np.asarray(iiwa_facts.effort_limits(), dtype=float)
    checked = {"count": 0, "ratio": 0.0, "finite": True}

    def check(data):
        torque = np.asarray(lcmt_iiwa_command.decode(data).joint_torque)
        checked["count"] += 1
        checked["finite"] &= bool(np.all(np.isfinite(torque)))
        if torque.size:
            checked["ratio"] = max(checked["ratio"], float(np.max(np.abs(torque) / effort)))

    for suffix in config.suffixes():
        controller_lcm.Subscribe(f"IIWA_COMMAND_{suffix}", check)
    steps = int(math.ceil(scenario.duration / resolution - 1e-9))
    bar = Progress(total=float(scenario.duration), label="handover (paced)", unit="s", quiet=not show_progress)
    wall_start = time.perf_counter()
    with loop:
        for k in range(1, steps + 1):
            t = min(k * resolution, scenario.duration)
            if realtime_rate > 0:
                while time.perf_counter() - wall_start < t / realtime_rate:
                    pass  # spin: a sleep's wake-up jitter is as large as a step
            station_sim.AdvanceTo(t)
            if link.deliver():
                loop.poll(0)
                link.return_commands()
            if k % 100 == 0:
                bar.update(t)
                bar.note(loop.live())
    bar.close()
    wall = time.perf_counter() - wall_start
    station_times = station_logs["box_state"].FindLog(station_sim.get_context()).sample_times()
    logs = {name: logger.FindLog(station_sim.get_context()).data().copy() for name, logger in station_logs.items()}
    controller_context = loop.simulator.get_context()
    controller_data = {name: logger.FindLog(controller_context).data().copy()
                       for name, logger in controller_logs.items()}
    # The controller's samples are on its own clock (the statuses' times): matched by index.
    count = min(len(station_times), *(data.shape[1] for data in controller_data.values()))
    logs = {name: data[:, :count] for name, data in logs.items()}
    logs.update({name: data[:, :count] for name, data in controller_data.items()})
    times = np.asarray(station_times[:count]).copy()
    metrics = run_metrics(times, logs, scenario)
    metrics.update(loop.summary())
    metrics.update(transport="lcm (paced by status)", commands=checked["count"], commands_finite=checked["finite"],
                   command_torque_max_ratio=checked["ratio"], status_rejected=int(logs["status_rejected"][:, -1].sum()),
                   sim_time_s=float(scenario.duration), wall_time_s=float(wall),
                   realtime_factor=float(scenario.duration / wall) if wall > 0 else math.inf)
    return LoopbackResult(times, logs, metrics, scenario)
