"""Compiled or reference kernels: the one switch, ``HANDOVER_DRAKE_KERNELS``, and the one kernel pattern.

A *kernel* is a function decorated with :func:`kernel` (in the ``*_kernel.py`` modules,
:mod:`~handover_drake.small_linalg`, :mod:`~handover_drake.rotations`, the sensors'
:mod:`~handover_drake.sensing.tick_generator`): numpy and Python statements in the subset that
Numba compiles, which run as they are in the interpreter too.  ``HANDOVER_DRAKE_KERNELS`` chooses,
once per process (read when this module is first imported):

- ``compiled`` (the default): :func:`kernel` returns ``numba.njit(cache=True)(f)``; Numba keeps
  the machine code next to the source (``__pycache__/*.nbi``, ``*.nbc``).
- ``reference``: :func:`kernel` returns ``f`` itself, the same statements run by the
  interpreter (much slower: the default hand-over takes minutes, not seconds), and Numba is not
  imported.  For stepping through a kernel in a debugger, for holding the compiled code to the
  statements it was compiled from, and for a machine without Numba.

Any other value is refused with one line naming the allowed ones.

The pattern every kernel follows:

- Its constants come through its arguments (the module's ``pack_*`` function packs the
  configuration into one float array) or are literals of its own module; it reads no other
  module's globals.  Numba freezes a global's value into the machine code, and a cache is keyed
  by the kernel's own file: a constant changed in another module would keep its old value.
- It may call other kernels, of its own module or of others (``small_linalg``, ``rotations``).
  The caller's machine code then holds a copy of the callee's, and Numba's cache does not know:
  after an edit of the callee's file, the caller's cache would still load, stale.  Two guards:
  when :func:`kernel` compiles a function it first deletes that function's cache files if any is
  older than the function's source file or than the file of any kernel it calls, transitively
  (:func:`_drop_stale_caches`; only the callees it names directly as globals, which is how every
  kernel here calls another); and ``handover-drake compile`` deletes every cache before it
  compiles (:func:`clear_caches`), as ``make clean`` does.  Both know only the caches Numba
  writes next to the sources, its default (not a ``NUMBA_CACHE_DIR``).
- No Numba-only constructs (typed lists, ``prange``, ``literal_unroll``, ``objmode``), and
  integer arithmetic that means the same in both: the reference mode runs the statements as
  they are (``tests/test_kernel_modes.py`` holds the two modes to each other).
"""

from __future__ import annotations

import os
from pathlib import Path

from handover_drake.errors import InputError

ENVIRONMENT_VARIABLE = "HANDOVER_DRAKE_KERNELS"
MODES = ("compiled", "reference")
"""The values ``HANDOVER_DRAKE_KERNELS`` may take; the first is the default."""

PACKAGE = Path(__file__).resolve().parent


def mode_from_environment() -> str:
    """``HANDOVER_DRAKE_KERNELS``, checked (unset or empty: ``compiled``)."""
    value = os.environ.get(ENVIRONMENT_VARIABLE, "") or MODES[0]
    if value not in MODES:
        raise InputError(f"{ENVIRONMENT_VARIABLE}={value!r} is not a kernel mode: use one of {', '.join(MODES)}")
    return value


MODE = mode_from_environment()
"""This process's kernel mode (one of :data:`MODES`)."""
COMPILED = MODE == "compiled"

KERNELS: list = []
"""Every kernel's plain function, in either mode, in the order they were made (the tests read
them to check the pattern)."""

_sources: dict = {}
"""id(compiled kernel) -> (the kernel, the source files its machine code is built from)."""


def kernel(f=None, **options):
    """``@kernel`` or ``@kernel(inline="always")``: ``f`` compiled by Numba with ``cache=True``
    and ``options``, or ``f`` itself in the reference mode (module docstring)."""
    if f is None:
        return lambda g: kernel(g, **options)
    KERNELS.append(f)
    if not COMPILED:
        return f
    import numba  # only here: the reference mode runs without Numba

    sources = _sources_of(f)
    _drop_stale_caches(f, sources)
    compiled = numba.njit(cache=True, **options)(f)
    _sources[id(compiled)] = (compiled, sources)
    return compiled


def _global_names(code) -> set:
    """The names ``code`` (and the code nested in it) looks up."""
    names = set(code.co_names)
    for constant in code.co_consts:
        if hasattr(constant, "co_names"):
            names |= _global_names(constant)
    return names


def _sources_of(f) -> frozenset:
    """The files whose statements end up in ``f``'s machine code: its own, and those of the
    kernels it calls by a global name, transitively (they were compiled first: imported before)."""
    files = {f.__code__.co_filename}
    for name in _global_names(f.__code__):
        entry = _sources.get(id(f.__globals__.get(name)))
        if entry is not None:
            files |= entry[1]
    return frozenset(files)


def _cache_files(f) -> list:
    """Numba's cache files of ``f`` next to its source: ``__pycache__/<module>.<name>-<line>.*``."""
    source = Path(f.__code__.co_filename)
    folder = source.parent / "__pycache__"
    return list(folder.glob(f"{source.stem}.{f.__qualname__}-*.nbi")) + list(
        folder.glob(f"{source.stem}.{f.__qualname__}-*.nbc"))


def _drop_stale_caches(f, sources) -> None:
    """Delete ``f``'s cache files if one is older than a file in ``sources`` (then the cached
    machine code may hold an edited callee's old statements)."""
    files = _cache_files(f)
    if not files:
        return
    newest_source = max(os.stat(source).st_mtime for source in sources)
    try:
        stale = min(path.stat().st_mtime for path in files) < newest_source
    except FileNotFoundError:  # another process is rewriting them: it compiles afresh anyway
        stale = True
    if stale:
        for path in files:
            path.unlink(missing_ok=True)


def clear_caches(root: Path = PACKAGE) -> int:
    """Delete every Numba cache file (``*.nbi``, ``*.nbc``) under ``root`` (the package);
    returns how many.  ``handover-drake compile`` runs it first."""
    removed = 0
    for pattern in ("*.nbi", "*.nbc"):
        for path in Path(root).rglob(pattern):
            path.unlink(missing_ok=True)
            removed += 1
    return removed
