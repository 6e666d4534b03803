"""A tiny progress indicator on stderr (no dependency).

On a terminal it redraws one line (``label [#####.....] 12/40 30% 0:05``) at most ten times a
second; elsewhere (CI logs, pipes) it prints a compact line at every 25% and at the end, so logs
stay short.  ``quiet=True`` silences it.  Use the generator :func:`progress` around an iterable,
or :class:`Progress` directly for something that is not an iteration, e.g. simulated time::

    bar = Progress(total=duration, label="simulate", unit="s")
    while t < duration:
        simulator.AdvanceTo(t := t + 0.1)
        bar.update(t)          # absolute value, not an increment
    bar.close()
"""

from __future__ import annotations

import sys
import time


class Progress:
    """Progress towards ``total`` (a count, or any quantity such as simulated seconds)."""

    def __init__(self, total: float | None, label: str = "", *, stream=None, quiet: bool = False,
                 unit: str = "", width: int = 24, interval: float = 0.1):
        self.total = total
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet
        self.unit = unit
        self.width = width
        self.interval = interval
        self.value = 0.0
        self._start = time.monotonic()
        self._last_draw = -1.0
        self._last_quarter = -1
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self._closed = False

    def _text(self) -> str:
        elapsed = time.monotonic() - self._start
        clock = f"{int(elapsed // 60)}:{int(elapsed % 60):02d}"
        value = f"{self.value:g}{self.unit}"
        if not self.total:
            return f"{self.label} {value} {clock}"
        fraction = min(max(self.value / self.total, 0.0), 1.0)
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        return f"{self.label} [{bar}] {value}/{self.total:g}{self.unit} {fraction:4.0%} {clock}"

    def update(self, value: float) -> None:
        """Set the progress to ``value`` (absolute) and redraw if due."""
        self.value = float(value)
        if self.quiet or self._closed:
            return
        now = time.monotonic()
        if self.tty:
            if now - self._last_draw >= self.interval:
                self._last_draw = now
                self.stream.write("\r" + self._text())
                self.stream.flush()
        elif self.total:
            quarter = int(4 * min(self.value / self.total, 1.0))
            if quarter > self._last_quarter and quarter < 4:
                self._last_quarter = quarter
                self.stream.write(self._text() + "\n")
                self.stream.flush()

    def advance(self, step: float = 1.0) -> None:
        """Add ``step`` to the progress."""
        self.update(self.value + step)

    def close(self) -> None:
        """Draw the final state and end the line."""
        if self._closed:
            return
        self._closed = True
        if self.quiet:
            return
        self.stream.write(("\r" if self.tty else "") + self._text() + "\n")
        self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def progress(iterable, total: int | None = None, label: str = "", **kwargs):
    """Yield from ``iterable`` while showing progress (``total`` defaults to ``len(iterable)``)."""
    if total is None:
        try:
            total = len(iterable)
        except TypeError:
            total = None
    bar = Progress(total, label, **kwargs)
    try:
        bar.update(0)
        for count, item in enumerate(iterable, start=1):
            yield item
            bar.update(count)
    finally:
        bar.close()
