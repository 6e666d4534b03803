"""StatusPacedLoop: run the controller diagram one tick per arm status, as Drake's iiwa driver
paces a controller, with a clock as the watchdog.

A real iiwa sends its status every millisecond and waits for the command; the controller's
clock is the robot's: each status (its ``utime``, rounded to the status period's grid) moves the
controller's Simulator to the status's time plus one period, which handles that status and
publishes the command; the work the next status cannot change follows at once
(:func:`advance_between_ticks`).  A status of a period already ticked (a duplicate, or one
overtaken by a later one) runs no tick and is counted as stale.

What is watched:

- ``tick_us_*``: wall time from the status's handling to the return of the tick (the command is
  published inside it), percentiles as ``bench control-loop`` reports them;
- ``between_tick_us_*`` (and ``between_ticks_over_*``): the work done after the command and
  before the next status (:func:`advance_between_ticks`: the pending updates and the 240 Hz
  events), and ``cycle_tick_us_*`` the two together: the loop keeps up while a cycle fits in a
  status period (``cycle_ticks_over_1ms`` counts those that do not);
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

import gc
import logging
import math
import time

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.systems.analysis import Simulator

from handover_drake.hardware.config import LcmBoundaryConfig

LOG = logging.getLogger(__name__)

LOGGED = 10
"""Missed deadlines logged one by one (the rest are counted)."""

DEADLINE_US = 1000.0
"""The iiwa FRI period: a command is due 1 ms after the status [µs]."""


def tick_figures(ticks_us, prefix: str = "") -> dict:
    """Percentiles and deadline counts of per-tick wall times [µs]."""
    ticks_us = np.asarray(ticks_us, dtype=float)
    if ticks_us.size == 0:
        return {f"{prefix}ticks": 0}
    p50, p99, p999 = np.percentile(ticks_us, [50, 99, 99.9])
    return {f"{prefix}tick_us_p50": float(p50), f"{prefix}tick_us_p99": float(p99),
            f"{prefix}tick_us_p999": float(p999), f"{prefix}tick_us_max": float(ticks_us.max()),
            f"{prefix}ticks_over_1ms": int(np.count_nonzero(ticks_us > DEADLINE_US)),
            f"{prefix}ticks_over_2ms": int(np.count_nonzero(ticks_us > 2 * DEADLINE_US)),
            f"{prefix}ticks": int(ticks_us.size)}


def loop_figures(ticks_us, between_us, prefix: str = "") -> dict:
    """:func:`tick_figures` of the ticks, of the work between ticks (``between_``) and of the two
    together (``cycle_``), per-tick arrays of the same length [µs]."""
    ticks_us, between_us = np.asarray(ticks_us, dtype=float), np.asarray(between_us, dtype=float)
    figures = tick_figures(ticks_us, prefix)
    figures.update(tick_figures(between_us, f"{prefix}between_"))
    figures.update(tick_figures(ticks_us + between_us, f"{prefix}cycle_"))
    return figures


def freeze_startup_objects() -> None:
    """Collect once, then move every object alive (the diagram, its Context, pydrake, numpy,
    the compiled kernels: hundreds of thousands) out of the garbage collector's reach
    (``gc.freeze``), so that a collection during the loop scans only what the loop allocated:
    its pause stays in microseconds.  Call it once the controller is built and initialised, and
    :func:`release_startup_objects` when the loop ends (what was frozen is never collected)."""
    gc.collect()
    gc.freeze()


def release_startup_objects() -> None:
    """Undo :func:`freeze_startup_objects`: the frozen objects are the collector's again."""
    gc.unfreeze()


def advance_between_ticks(simulator, next_tick: float) -> None:
    """Run, right after a tick has published its command, the controller's work that the next
    status cannot change, so that it is off the path from a status to its command.

    That work is the updates pending at the tick's time (Drake runs a step's discrete updates at
    the start of the next ``AdvanceTo``, before it handles the messages that came meanwhile, so
    they read the inputs as they were at the tick) and the timed events before ``next_tick``:
    the 240 Hz ones (estimator, selector, supervisor, planner).  Those read the arms through the
    status monitors' state, which only the next tick's updates change, and a motion-capture
    frame reaches the controller a millisecond or more after its time, so an event between two
    ticks never needs the second one's messages.  The same events run at the same simulated
    times on the same values (a replay's commands are bit-identical, tested); only where the
    wall-clock time is spent moves.  The controller has no continuous state, so stopping one
    double short of ``next_tick`` changes nothing either.
    """
    # To the last double before the next tick, and the updates pending there: a 240 Hz event
    # that meets the 1 kHz clock every 25 ms lands, by rounding, an ulp before the tick's time.
    simulator.AdvanceTo(max(simulator.get_context().get_time(), math.nextafter(next_tick, -math.inf)))
    simulator.AdvancePendingEvents()


class StatusPacedLoop:
    """Tick ``diagram`` (the controller, with its own ``LcmInterfaceSystem`` on ``lcm``) on each
    status of the first arm (``IIWA_STATUS_<first suffix>``).

    The objects alive when it starts are kept out of the garbage collector's reach until
    :meth:`close` (:func:`freeze_startup_objects`); use it as a context manager.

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
        freeze_startup_objects()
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
        self.ticks_us, self.between_ticks_us = [], []
        self._last_index = -1  # the last tick's status period (see _tick_index); -1: none yet
        self.missed_deadlines = self.late_status = self.stale_status = 0
        self.status_gap_max = 0.0
        lcm.Subscribe(f"IIWA_STATUS_{config.suffixes()[0]}", self._on_status)

    def close(self) -> None:
        """End the loop: the startup objects are the garbage collector's again."""
        release_startup_objects()

    def __enter__(self) -> "StatusPacedLoop":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _on_status(self, data) -> None:
        self._arrivals.append((lcmt_iiwa_status.decode(data).utime, self._clock(), time.perf_counter()))

    @property
    def time(self) -> float:
        """The controller's time: the last tick's [s] (0 before the first; its Simulator runs up
        to a status period ahead, the work between ticks done)."""
        return (self._last_index + 1) * self.period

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

    def _tick_index(self, utime: int) -> int:
        """The status period a status stamped ``utime`` belongs to, counted from the first
        status's: its stamp rounded to the period grid (a driver that truncates its clock to
        µs stamps 999 or 1001 µs apart); the controller's tick for it is at ``(index + 1)``
        periods, and the next status's at ``(index + 2)``, computed alike to the bit."""
        return round((utime - self._utime_zero) * 1e-6 / self.period)

    def _handle(self, utime: int, arrived: float, wall: float) -> int:
        if self._last_arrival is not None:
            gap = arrived - self._last_arrival
            self.status_gap_max = max(self.status_gap_max, gap)
            self.late_status += gap > self.late_after + 1e-9
        self._last_arrival = arrived
        if self._utime_zero is None:
            self._utime_zero = utime
        index = self._tick_index(utime)
        if index <= self._last_index:  # a duplicate, or overtaken by a later status: stale
            self.stale_status += 1
            return 0
        t = (index + 1) * self.period
        offset = arrived - utime * 1e-6
        self._offset_min = min(self._offset_min, offset)
        latency = offset - self._offset_min
        self.status_latency_max = max(self.status_latency_max, latency)
        late = latency > self.config.max_status_latency
        self.late_ticks += late
        if self._late_port is not None:
            self._late_port.FixValue(self.simulator.get_mutable_context(), [float(late)])
        self.simulator.AdvanceTo(t)
        self._last_index = index
        done = time.perf_counter()
        tick_us = (done - wall) * 1e6
        self.ticks_us.append(tick_us)
        advance_between_ticks(self.simulator, (index + 2) * self.period)
        self.between_ticks_us.append((time.perf_counter() - done) * 1e6)
        if tick_us > self.deadline * 1e6:
            self.missed_deadlines += 1
            if self.missed_deadlines <= LOGGED:
                LOG.warning("control tick at t = %.3f s took %.0f us (deadline %.0f us)%s", t, tick_us,
                            self.deadline * 1e6, "; further misses are only counted" if self.missed_deadlines == LOGGED
                            else "")
        return 1

    def summary(self) -> dict:
        """The figures of the module docstring, as JSON-ready numbers."""
        figures = loop_figures(self.ticks_us, self.between_ticks_us)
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
