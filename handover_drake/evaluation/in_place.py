"""Where a running diagram's Python time goes: each Python system's own wall time, in place.

The isolated breakdown (:mod:`handover_drake.evaluation.breakdown`) steps each system alone, hot
in the caches.  Inside the running hand-over the same code costs 2-10x more: between two calls of
one system the plant step and every other system pass through the core's caches.  This module
measures the other way round: while a diagram runs, every method of every Python ``LeafSystem``
class is wrapped with a timer, and each call's time, minus the time of the timed calls it makes
(another system's output it evaluates, its own helpers), is added to the system that made it.

What a system's figure includes: its callbacks and helpers, and the Drake calls they make (its
own plant context's dynamics, a C++ upstream port it evaluates).  What it excludes: the Python
systems it pulls from (they get their own time).  The timer's own cost per call is calibrated and
subtracted.  Wrapping is done on the classes before the diagram is built (the callbacks are bound
methods taken at construction) and undone on exit.
"""

from __future__ import annotations

import functools
import inspect
import time
from collections import defaultdict

from pydrake.systems.framework import LeafSystem


def _python_leaf_classes() -> list[type]:
    """Every imported LeafSystem subclass written in Python (pydrake's own excluded)."""
    found, stack = [], list(LeafSystem.__subclasses__())
    while stack:
        cls = stack.pop()
        stack.extend(cls.__subclasses__())
        if not cls.__module__.startswith("pydrake") and cls not in found:
            found.append(cls)
    return found


class InPlaceTimer:
    """Context manager: while active, Python LeafSystem methods add their exclusive wall time to
    the instance that runs them.  Build the diagram inside the ``with`` block."""

    def __init__(self):
        self._seconds = defaultdict(float)
        self._calls = defaultdict(int)
        self._stack = []  # per active timed call: time taken by the timed calls it made
        self._patched = []  # (class, name, original function)
        self.overhead_s = 0.0
        """The timer's own cost per call [s], calibrated on entry and subtracted in :meth:`costs`."""

    def _wrap(self, function):
        seconds, calls, stack, clock = self._seconds, self._calls, self._stack, time.perf_counter

        @functools.wraps(function)
        def timed(instance, *args, **kwargs):
            start = clock()
            stack.append(0.0)
            try:
                return function(instance, *args, **kwargs)
            finally:
                elapsed = clock() - start
                inner = stack.pop()
                key = id(instance)
                seconds[key] += elapsed - inner
                calls[key] += 1
                if stack:
                    stack[-1] += elapsed

        return timed

    def _calibrate(self, repeats: int = 20000) -> float:
        class Probe:
            def method(self):
                return None

        probe = Probe()
        raw = Probe.method
        timed = self._wrap(raw)
        start = time.perf_counter()
        for _ in range(repeats):
            raw(probe)
        bare = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(repeats):
            timed(probe)
        wrapped = time.perf_counter() - start
        self._seconds.pop(id(probe), None)
        self._calls.pop(id(probe), None)
        return max(0.0, (wrapped - bare) / repeats)

    def __enter__(self) -> "InPlaceTimer":
        self.overhead_s = self._calibrate()
        for cls in _python_leaf_classes():
            for name, member in list(vars(cls).items()):
                if inspect.isfunction(member) and not (name.startswith("__") and name.endswith("__")):
                    self._patched.append((cls, name, member))
                    setattr(cls, name, self._wrap(member))
        return self

    def __exit__(self, *exc) -> None:
        for cls, name, original in reversed(self._patched):
            setattr(cls, name, original)
        self._patched.clear()

    def reset(self) -> None:
        """Forget what was timed so far (e.g. the build and a warm-up)."""
        self._seconds.clear()
        self._calls.clear()

    def costs(self, systems) -> dict:
        """``{system: (seconds, calls)}`` for ``systems``, the timer's cost per call subtracted."""
        result = {}
        for system in systems:
            calls = self._calls.get(id(system), 0)
            result[system] = (max(0.0, self._seconds.get(id(system), 0.0) - calls * self.overhead_s), calls)
        return result
