"""Progress bars on stderr: a thin wrapper over tqdm, quiet unless stderr is a terminal.

Every long loop (``run``, ``sweep``, ``robustness``, ``bench``) shows its progress through
:class:`Progress` or :func:`progress`, so they all look and behave the same:

- drawn by tqdm, on stderr (``stream``), redrawn at most ten times a second;
- silent when that stream is not a terminal (CI logs, pipes, ``2> file``: nothing is written), or
  with ``quiet=True`` (the commands' ``--quiet``).

:class:`Progress` keeps the interface its callers use: an absolute :meth:`Progress.update`,
suited to a quantity such as simulated time, and :meth:`Progress.advance` for counts::

    bar = Progress(total=duration, label="simulate", unit="s")
    while t < duration:
        simulator.AdvanceTo(t := t + 0.1)
        bar.update(t)          # absolute value, not an increment
    bar.close()
"""

from __future__ import annotations

import sys

from tqdm import tqdm


def is_terminal(stream) -> bool:
    """Whether ``stream`` is an interactive terminal (False for files, pipes, StringIO)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Progress:
    """Progress towards ``total`` (a count, or any quantity such as simulated seconds)."""

    def __init__(self, total: float | None, label: str = "", *, stream=None, quiet: bool = False,
                 unit: str = "", interval: float = 0.1):
        self.total = total
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.value = 0  # stays an int for counts, so tqdm prints 8/8, not 8.0/8
        self.enabled = not quiet and is_terminal(self.stream)
        """False: nothing is ever written (quiet, or the stream is not a terminal)."""
        options = {}
        if isinstance(total, float):
            # A quantity, not a count: tqdm would print the raw float sums (0.30000000000000004).
            options["bar_format"] = "{l_bar}{bar}| {n:.2f}/{total:.2f}" + unit + " [{elapsed}<{remaining}]"
        self._bar = tqdm(total=total, desc=label or None, unit=unit or "it", file=self.stream,
                         disable=not self.enabled, mininterval=interval, dynamic_ncols=True, leave=True,
                         **options)

    def update(self, value: float) -> None:
        """Set the progress to ``value`` (absolute); tqdm redraws when due."""
        value = value if isinstance(value, int) else float(value)
        step, self.value = value - self.value, value
        if self.enabled and step:
            self._bar.update(step)

    def note(self, text: str) -> None:
        """Show ``text`` after the bar (e.g. live figures)."""
        if self.enabled:
            self._bar.set_postfix_str(text, refresh=False)

    def advance(self, step: float = 1) -> None:
        """Add ``step`` to the progress."""
        self.update(self.value + step)

    def close(self) -> None:
        """Draw the final state and end the line (only once)."""
        self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def progress(iterable, total: int | None = None, label: str = "", **kwargs):
    """Yield from ``iterable`` while showing progress (``total`` defaults to ``len(iterable)``).

    ``kwargs`` go to :class:`Progress` (``stream``, ``quiet``, ``unit``).
    """
    if total is None:
        try:
            total = len(iterable)
        except TypeError:
            total = None
    with Progress(total, label, **kwargs) as bar:
        for item in iterable:
            yield item
            bar.advance(1)
