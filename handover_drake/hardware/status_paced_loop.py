"""StatusPacedLoop: run the controller diagram one tick per arm status, as Drake's iiwa driver
paces a controller, with a clock as the watchdog.

A real iiwa sends its status every millisecond and waits for the command; the controller's
clock is the robot's: each status (its ``utime``) moves the controller's Simulator to the
status's time plus one period, which handles that status, runs the controller's updates and
publishes the command.  A status whose time is not past the controller's (a duplicate, or one
overtaken by a later one) runs no tick and is counted as stale.

What is watched:

- ``tick_us_*``: wall time from the status's handling to the return of the tick (the command is
  published inside it), percentiles as ``bench control-loop`` reports them;
- ``missed_deadlines``: ticks longer than ``deadline`` (the command came late); each is logged,
  the first ``LOGGED`` of them in full;
- ``late_status``: statuses that came more than ``late_after`` after the previous one (by the
  watchdog's clock: the wall clock on a real bus, the station's simulated time in a test);
  ``status_gap_ms_max``: the longest gap;
- ``stale_status``: duplicates and out-of-order statuses;
- ``status_latency_ms_max``: the largest one-way delay of a status over the session's least
  (arrival clock minus status time, against its minimum: the clocks' offset cancels).  While it
  exceeds the boundary's ``max_status_latency`` the loop sets the diagram's ``status_late``
  input (when it has one) and the :class:`CommandGuard` holds; ``late_ticks`` counts them.
"""

from __future__ import annotations

import logging
import time

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.systems.analysis import Simulator

from handover_drake.hardware.config import LcmBoundaryConfig

LOG = logging.getLogger(__name__)

LOGGED = 10
"""Missed deadlines logged one by one (the rest are counted)."""


class StatusPacedLoop:
    """Tick ``diagram`` (the controller, with its own ``LcmInterfaceSystem`` on ``lcm``) on each
    status of the first arm (``IIWA_STATUS_<first suffix>``).

    Args:
        diagram: the controller diagram (:func:`~handover_drake.hardware.controller.build_controller`).
        lcm: its ``DrakeLcm``.
        config: the boundary (channel suffixes, status period; the deadline is its command period).
        clock: the watchdog's clock [s] (default the wall clock).
        late_after: a status is late when it comes more than this after the previous one [s]
            (default 1.5 status periods).
    """

    def __init__(self, diagram, lcm, config: LcmBoundaryConfig | None = None, clock=time.perf_counter,
                 late_after: float | None = None):
        self.config = config = config or LcmBoundaryConfig()
        config.validate()
        self.simulator = Simulator(diagram)
        self.simulator.Initialize()
        self.lcm = lcm
        self.period = config.status_period
        self.deadline = config.command_period
        self.late_after = 1.5 * self.period if late_after is None else float(late_after)
        if not self.late_after > 0:
            raise ValueError(f"late_after must be > 0, got {late_after!r}")
        self._clock = clock
        self._arrivals = []  # (utime, clock at handling, wall time at handling), not yet ticked
        self._utime_zero = None
        self._last_arrival = None
        self._offset_min = float("inf")
        self.status_latency_max = 0.0
        self.late_ticks = 0
        self._late_port = diagram.GetInputPort("status_late") if diagram.HasInputPort("status_late") else None
        if self._late_port is not None:
            self._late_port.FixValue(self.simulator.get_mutable_context(), [0.0])
        self.ticks_us = []
        self.missed_deadlines = self.late_status = self.stale_status = 0
        self.status_gap_max = 0.0
        lcm.Subscribe(f"IIWA_STATUS_{config.suffixes()[0]}", self._on_status)

    def _on_status(self, data) -> None:
        self._arrivals.append((lcmt_iiwa_status.decode(data).utime, self._clock(), time.perf_counter()))

    @property
    def time(self) -> float:
        """The controller's time [s]."""
        return self.simulator.get_context().get_time()

    def poll(self, timeout_ms: int = 0) -> int:
        """Handle what the bus holds (waiting up to ``timeout_ms`` for it) and tick once per new
        status; returns the number of ticks run."""
        self.lcm.HandleSubscriptions(timeout_ms)
        ticks = 0
        while self._arrivals:
            ticks += self._handle(*self._arrivals.pop(0))
        return ticks

    def status_age(self) -> float:
        """How long ago (watchdog clock) the last status came [s] (inf before the first)."""
        return float("inf") if self._last_arrival is None else self._clock() - self._last_arrival

    def _handle(self, utime: int, arrived: float, wall: float) -> int:
        if self._last_arrival is not None:
            gap = arrived - self._last_arrival
            self.status_gap_max = max(self.status_gap_max, gap)
            self.late_status += gap > self.late_after + 1e-9
        self._last_arrival = arrived
        if self._utime_zero is None:
            self._utime_zero = utime
        t = (utime - self._utime_zero) * 1e-6 + self.period
        if t <= self.time + 1e-9:
            self.stale_status += 1
            return 0
        offset = arrived - utime * 1e-6
        self._offset_min = min(self._offset_min, offset)
        latency = offset - self._offset_min
        self.status_latency_max = max(self.status_latency_max, latency)
        late = latency > self.config.max_status_latency
        self.late_ticks += late
        if self._late_port is not None:
            self._late_port.FixValue(self.simulator.get_mutable_context(), [float(late)])
        self.simulator.AdvanceTo(t)
        tick_us = (time.perf_counter() - wall) * 1e6
        self.ticks_us.append(tick_us)
        if tick_us > self.deadline * 1e6:
            self.missed_deadlines += 1
            if self.missed_deadlines <= LOGGED:
                LOG.warning("control tick at t = %.3f s took %.0f us (deadline %.0f us)%s", t, tick_us,
                            self.deadline * 1e6, "; further misses are only counted" if self.missed_deadlines == LOGGED
                            else "")
        return 1

    def summary(self) -> dict:
        """The figures of the module docstring, as JSON-ready numbers."""
        from handover_drake.evaluation.control_loop_bench import tick_figures

        figures = tick_figures(np.asarray(self.ticks_us))
        figures.update(missed_deadlines=self.missed_deadlines, late_status=self.late_status,
                       stale_status=self.stale_status, status_gap_ms_max=self.status_gap_max * 1e3,
                       status_latency_ms_max=self.status_latency_max * 1e3, late_ticks=self.late_ticks,
                       controller_time_s=self.time)
        return figures

    def live(self) -> str:
        """A short line for a progress bar: status age, tick p99, overruns."""
        p99 = float(np.percentile(self.ticks_us[-1000:], 99)) if self.ticks_us else float("nan")
        return f"status age {self.status_age() * 1e3:.1f} ms, tick p99 {p99:.0f} us, overruns {self.missed_deadlines}"

    def run(self, duration: float, idle_timeout: float = 5.0, progress=None) -> dict:
        """Tick on the statuses until the controller's time reaches ``duration`` or no status
        has come for ``idle_timeout`` s of the watchdog clock; ``progress`` (a
        :class:`~handover_drake.progress.Progress`) shows :meth:`live`.  Returns :meth:`summary`."""
        waited_since = self._clock()
        shown = 0
        while self.time < duration - 1e-9:
            if self.poll(timeout_ms=1):
                waited_since = self._clock()
            elif self._clock() - waited_since > idle_timeout:
                LOG.warning("no arm status for %.1f s: stopping at t = %.3f s", idle_timeout, self.time)
                break
            if progress is not None and len(self.ticks_us) - shown >= 100:
                shown = len(self.ticks_us)
                progress.update(self.time)
                progress.note(self.live())
        return self.summary()
