"""The hand-over across the LCM boundary in one process: controller and station on one bus.

``handover-drake run SCENARIO --lcm-loopback``.  Both diagrams share one in-process
``DrakeLcm("memq://")`` (two ``memq://`` instances never hear each other) and sit side by side in
one parent diagram with a single ``LcmInterfaceSystem``, so that messages are handled while the
one Simulator steps (Drake handles LCM messages only then).  Every signal crosses the bus: arm
status and commands at 1 kHz, OptiTrack frames at 240 Hz, the mode at 1 kHz.  The metrics are
those of the in-process run (:func:`~handover_drake.handover.metrics.run_metrics`: with a taker,
the take's too), plus
``transport: "lcm"`` and the command latency: the age of the latest command when the station
applies it, from the command's utime.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import LogVectorOutput

from handover_drake.handover.builder import advance_in_steps, read_logs
from handover_drake.handover.metrics import run_metrics
from handover_drake.handover.scenario import HandoverScenario
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.controller import build_controller
from handover_drake.hardware.session_log import SessionRecorder
from handover_drake.hardware.station import build_station

CONTROLLER_SIGNALS = ("mode", "phase", "holding", "contact_probability", "separation_probability",
                      "distance_measured", "distance_mean", "tau_command", "status_rejected")
STATION_SIGNALS = ("box_state", "paddle_positions", "markers_measured", "paddle_in_contact",
                   "paddle_normal_force", "paddle_normal_force_peak", "box_on_support", "carrier_released",
                   "command_latency")
TAKE_CONTROLLER_SIGNALS = ("take",)
TAKE_STATION_SIGNALS = ("gripping", "pulling", "hand_position", "hand_target", "paddle_force_on_box")


@dataclass
class LoopbackResult:
    """Logs (at the motion-capture rate) and metrics of a loopback run."""

    t: np.ndarray
    logs: dict
    metrics: dict
    scenario: HandoverScenario


def build_loopback(scenario: HandoverScenario, config: Optional[LcmBoundaryConfig] = None, lcm=None):
    """(parent diagram, loggers by signal, controller, station) on one shared ``memq://`` bus."""
    lcm = lcm if lcm is not None else DrakeLcm("memq://")
    builder = DiagramBuilder()
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    controller = build_controller(scenario, lcm, config, add_lcm_interface=False)
    station = build_station(scenario, lcm, config, add_lcm_interface=False)
    builder.AddSystem(controller.diagram)
    builder.AddSystem(station.diagram)
    period = 1.0 / scenario.mocap.rate
    loggers = {}
    take = (TAKE_CONTROLLER_SIGNALS if scenario.task.finish == "present" else (),
            TAKE_STATION_SIGNALS if scenario.taker is not None else ())
    for diagram, names in ((controller.diagram, CONTROLLER_SIGNALS + take[0]),
                           (station.diagram, STATION_SIGNALS + take[1])):
        for name in names:
            loggers[name] = LogVectorOutput(diagram.GetOutputPort(name), builder, period)
            loggers[name].set_name(f"log_{name}")
    parent = builder.Build()
    parent.set_name("lcm_loopback")
    return parent, loggers, controller, station


def simulate_lcm_loopback(scenario: HandoverScenario, config: Optional[LcmBoundaryConfig] = None,
                          show_progress: bool = True, lcm_log=None, realtime_rate: float = 0.0) -> LoopbackResult:
    """Run the hand-over for ``scenario.duration`` with every signal crossing LCM; ``lcm_log``:
    write the session's status, frames and commands to this LCM log file
    (:class:`~handover_drake.hardware.session_log.SessionRecorder`, for ``replay-log``);
    ``realtime_rate`` > 0: paced at that rate (``realtime_factor`` in the metrics says what was
    achieved)."""
    lcm = DrakeLcm("memq://")
    parent, loggers, _, _ = build_loopback(scenario, config, lcm=lcm)
    simulator = Simulator(parent)
    simulator.set_target_realtime_rate(realtime_rate)
    recorder = None
    if lcm_log is not None:
        recorder = SessionRecorder(lcm, lambda: simulator.get_context().get_time(), config, lcm_log)
    wall = advance_in_steps(simulator, scenario.duration, "handover (lcm)", show_progress)
    if recorder is not None:
        lcm.HandleSubscriptions(0)  # what the last step sent
        recorder.close()
    times, logs = read_logs(loggers, simulator.get_context())
    metrics = run_metrics(times, logs, scenario)
    latency = logs["command_latency"][0]
    latency = latency[np.isfinite(latency)]
    metrics.update(
        transport="lcm",
        command_latency_ms=float(np.median(latency) * 1e3) if latency.size else None,
        command_latency_max_ms=float(np.max(latency) * 1e3) if latency.size else None,
        holds=_episodes(logs["holding"][0] > 0.5),
        status_rejected=int(logs["status_rejected"][:, -1].sum()),
        sim_time_s=float(scenario.duration),
        wall_time_s=float(wall),
        realtime_factor=float(scenario.duration / wall) if wall > 0 else None,
    )
    return LoopbackResult(times, logs, metrics, scenario)


def _episodes(flags) -> int:
    """Number of runs of True in a boolean array."""
    flags = np.asarray(flags, dtype=bool)
    return int(np.count_nonzero(flags[1:] & ~flags[:-1]) + (1 if flags.size and flags[0] else 0))
