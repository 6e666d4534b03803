"""FaultyLink: the station's bus and the controller's joined by a link that can be late, jittery,
duplicate or reorder messages, for testing the controller at its real boundary.

What the station sends (arm status, OptiTrack frames) reaches the controller through the link;
what the controller sends (commands, its mode, presenting) goes back at once.  A fault acts on
the messages of the channels starting with ``channel`` that are *sent* within ``[start, end)``
(station time):

- ``delay`` [s]: delivered that much later.  The link keeps order (a message never overtakes
  the one before it on its channel), so a delay window is a stall followed by a burst;
- ``jitter`` [s]: delivered after a uniform draw in ``[0, 2 jitter]`` (``jitter`` ± ``jitter``
  around a nominal latency of ``jitter``), seeded;
- ``duplicate``: delivered twice;
- ``reorder``: each pair of messages delivered swapped.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from handover_drake.errors import InputError
from handover_drake.hardware.config import LcmBoundaryConfig


@dataclass(frozen=True)
class LinkFault:
    """One fault of the link (module docstring)."""

    channel: str
    start: float
    end: float
    delay: float = 0.0
    jitter: float = 0.0
    duplicate: bool = False
    reorder: bool = False

    def __post_init__(self):
        if not self.end > self.start:
            raise InputError(f"LinkFault on {self.channel}: end must be > start, got [{self.start}, {self.end}]")
        if self.delay < 0 or self.jitter < 0:
            raise InputError(f"LinkFault on {self.channel}: delay and jitter must be >= 0")

    def covers(self, channel: str, t: float) -> bool:
        return channel.startswith(self.channel) and self.start <= t < self.end


class FaultyLink:
    """Relay between ``station_lcm`` and ``controller_lcm`` (two ``DrakeLcm`` s), with ``faults``.

    ``clock()`` is the station's time [s]; call :meth:`deliver` after each station step to pass
    on what is due, and :meth:`return_commands` after each controller tick."""

    def __init__(self, station_lcm, controller_lcm, clock, config: LcmBoundaryConfig | None = None,
                 faults=(), seed: int = 0):
        config = config or LcmBoundaryConfig()
        self._station, self._controller, self._clock = station_lcm, controller_lcm, clock
        self._faults = tuple(faults)
        self._rng = np.random.default_rng(seed)
        self._queue = []  # heap of (delivery time, sequence, channel, bytes)
        self._sequence = 0
        self._last_delivery = {}  # channel -> latest delivery time queued (the link keeps order)
        self._held = {}  # channel -> a message held back to be swapped with the next (reorder)
        suffixes = config.suffixes()
        for channel in [f"IIWA_STATUS_{s}" for s in suffixes] + [config.optitrack_channel]:
            station_lcm.Subscribe(channel, lambda data, c=channel: self._send(c, bytes(data)))
        for channel in [f"IIWA_COMMAND_{s}" for s in suffixes] + [config.mode_channel, config.presenting_channel]:
            controller_lcm.Subscribe(channel, lambda data, c=channel: station_lcm.Publish(c, bytes(data)))
        self.delivered = 0

    def _send(self, channel: str, data: bytes) -> None:
        t = self._clock()
        faults = [f for f in self._faults if f.covers(channel, t)]
        delivery = t + sum(f.delay for f in faults)
        for f in faults:
            if f.jitter:
                delivery += self._rng.uniform(0.0, 2.0 * f.jitter)
        if any(f.reorder for f in faults):
            held = self._held.pop(channel, None)
            if held is None:
                self._held[channel] = data
                return
            self._push(channel, data, delivery, keep_order=True)
            self._push(channel, held, delivery, keep_order=False)  # the older one after the newer
            return
        held = self._held.pop(channel, None)
        if held is not None:  # the window ended on an odd message: it goes out now
            self._push(channel, held, delivery, keep_order=True)
        copies = 2 if any(f.duplicate for f in faults) else 1
        for _ in range(copies):
            self._push(channel, data, delivery, keep_order=True)

    def _push(self, channel, data, delivery, keep_order) -> None:
        if keep_order:
            delivery = max(delivery, self._last_delivery.get(channel, -np.inf))
        self._last_delivery[channel] = max(delivery, self._last_delivery.get(channel, -np.inf))
        heapq.heappush(self._queue, (delivery, self._sequence, channel, data))
        self._sequence += 1

    def deliver(self) -> int:
        """Handle the station's bus, then publish on the controller's bus every message due by
        the station's time, in delivery order; returns how many."""
        self._station.HandleSubscriptions(0)
        now, count = self._clock(), 0
        while self._queue and self._queue[0][0] <= now + 1e-12:
            _, _, channel, data = heapq.heappop(self._queue)
            self._controller.Publish(channel, data)
            count += 1
        self.delivered += count
        return count

    def return_commands(self) -> None:
        """Pass the controller's messages back to the station (at once)."""
        self._controller.HandleSubscriptions(0)
