"""A session's LCM traffic, kept in memory or in an LCM log file, for replaying the controller offline.

A session is every message on the bus between the station (or the real arms and motion
capture) and the controller: the station's (arm status, OptiTrack frames), which are the
controller's inputs, and the controller's commands.  Each is stamped with the simulated time
at which the bus delivered it (in a log file: the event's timestamp, in µs).  Written with the
``lcm`` package's ``EventLog``, so ``lcm-logplayer`` and ``lcm-spy`` read the files too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import lcm as lcm_package

from handover_drake.errors import InputError
from handover_drake.hardware.config import LcmBoundaryConfig


@dataclass
class RecordedSession:
    """The messages of one session: inputs as ``(time [s], channel, bytes)`` in the order
    delivered, and the controller's commands per channel, in order."""

    station: list = field(default_factory=list)
    """What the station sent (status, motion capture): the controller's inputs."""
    commands: dict = field(default_factory=dict)
    """Command channel -> the controller's messages, in order."""
    duration: float = 0.0
    """The session's length: the time of its last input [s]."""


def channel_roles(config: LcmBoundaryConfig) -> tuple[set, set]:
    """(input channels, command channels) of the boundary ``config``."""
    suffixes = config.suffixes()
    return ({config.optitrack_channel} | {f"IIWA_STATUS_{s}" for s in suffixes},
            {f"IIWA_COMMAND_{s}" for s in suffixes})


class SessionRecorder:
    """Keeps every input and command message ``lcm`` (a ``DrakeLcm``) delivers, stamped by
    ``clock()`` [s] (e.g. the Simulator's time), in a :class:`RecordedSession` (``session``)
    and, with ``path``, in an LCM log file as well.  Subscribes at construction; call
    :meth:`close` at the end (it flushes the file)."""

    def __init__(self, lcm, clock, config: LcmBoundaryConfig | None = None, path=None):
        self._inputs, self._commands = channel_roles(config or LcmBoundaryConfig())
        self._clock = clock
        self.session = RecordedSession(commands={channel: [] for channel in self._commands})
        self._log = None
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self._log = lcm_package.EventLog(str(path), "w", overwrite=True)
        lcm.SubscribeAllChannels(self._keep)

    def _keep(self, channel, data):
        t = float(self._clock())
        if channel in self._commands:
            self.session.commands[channel].append(bytes(data))
        elif channel in self._inputs:
            self.session.station.append((t, channel, bytes(data)))
            self.session.duration = t
        else:
            return
        if self._log is not None:
            self._log.write_event(int(round(t * 1e6)), channel, bytes(data))

    def close(self) -> RecordedSession:
        if self._log is not None:
            self._log.close()
            self._log = None
        return self.session


def read_session(path, config: LcmBoundaryConfig | None = None) -> RecordedSession:
    """The :class:`RecordedSession` of an LCM log file written by :class:`SessionRecorder`
    (other channels are skipped); a missing or unreadable file, or one without inputs, is a
    one-line InputError."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: LCM log not found")
    inputs, commands = channel_roles(config or LcmBoundaryConfig())
    session = RecordedSession(commands={channel: [] for channel in commands})
    try:
        log = lcm_package.EventLog(str(path), "r")
        for event in log:
            if event.channel in commands:
                session.commands[event.channel].append(bytes(event.data))
            elif event.channel in inputs:
                session.station.append((event.timestamp * 1e-6, event.channel, bytes(event.data)))
        log.close()
    except (OSError, ValueError) as error:
        raise InputError(f"{path}: not a readable LCM log ({error})") from None
    if not session.station:
        raise InputError(f"{path}: no status or motion-capture messages in the log "
                         f"(channels {', '.join(sorted(inputs))})")
    session.duration = session.station[-1][0]
    return session
