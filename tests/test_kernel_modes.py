"""The one kernel pattern (``handover_drake/kernel_mode.py``): ``HANDOVER_DRAKE_KERNELS``, the
kernels' constants, the cache guards, and the default hand-over run compiled and as the plain
statements with the same outcome."""

import ast
import importlib
import inspect
import json
import os
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

from handover_drake import kernel_mode

PACKAGE = Path(kernel_mode.__file__).parent


def _kernel_modules() -> list:
    """Every module of the package that makes kernels (imports ``kernel_mode.kernel``)."""
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if "from handover_drake.kernel_mode import kernel" in path.read_text():
            names.append(".".join(("handover_drake",) + path.relative_to(PACKAGE).with_suffix("").parts))
    return [importlib.import_module(name) for name in names]


def _top_level_assignments(module) -> set:
    """The names a module assigns at its top level (its own constants), imports excluded."""
    names = set()
    for node in ast.parse(inspect.getsource(module)).body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        for target in targets:
            names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
    return names


def test_every_kernel_reads_only_its_own_modules_constants():
    """A kernel's globals are modules (math, numpy), other kernels, or number constants its own
    module assigns: nothing from another module's globals, whose value Numba would freeze into
    a cache that does not notice when it changes.  Everything else comes in the arguments."""
    modules = _kernel_modules()
    made = sum(line.lstrip().startswith("@kernel") or " = kernel(" in line
               for m in modules for line in inspect.getsource(m).splitlines())
    assert len(kernel_mode.KERNELS) == made > 20  # all of them imported, so all checked
    kernels = {id(f) for f in kernel_mode.KERNELS}
    compiled = {id(k) for k in (getattr(m, name) for m in modules for name in dir(m)) if getattr(k, "py_func", None)}
    checked = 0
    for f in kernel_mode.KERNELS:
        own = _top_level_assignments(sys.modules[f.__module__])
        for name in kernel_mode._global_names(f.__code__):
            if name not in f.__globals__:
                continue  # an attribute name, a builtin
            value = f.__globals__[name]
            if isinstance(value, types.ModuleType) or id(value) in kernels or id(value) in compiled:
                continue
            assert name in own and isinstance(value, (int, float)), (f.__module__, f.__qualname__, name, value)
            checked += 1
    assert checked > 0  # the own-module constants exist (NUM_ARM_JOINTS, the hash's words, ...)


def test_an_unknown_mode_is_a_one_line_error():
    """Any value but compiled and reference stops the command line before it imports a kernel,
    with one line naming the allowed values (exit status 2, bad usage); empty means compiled."""
    env = dict(os.environ, HANDOVER_DRAKE_KERNELS="fast")
    run = subprocess.run([sys.executable, "-m", "handover_drake.cli", "compile"], capture_output=True, text=True,
                         env=env, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        "handover-drake: error: HANDOVER_DRAKE_KERNELS='fast' is not a kernel mode: use one of compiled, reference"]
    probe = "from handover_drake import kernel_mode; print(kernel_mode.MODE)"
    for value, mode in (("", "compiled"), ("reference", "reference")):
        run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                             env=dict(os.environ, HANDOVER_DRAKE_KERNELS=value))
        assert run.stdout.strip() == mode, run.stderr


def _fake_module(folder: Path, name: str, caches_older: bool):
    """A source file with one function and Numba-style cache files of it; returns the function
    and the cache paths."""
    source = folder / f"{name}.py"
    source.write_text("def f(x):\n    return x\n")
    namespace = {}
    exec(compile(source.read_text(), str(source), "exec"), namespace)
    caches = [folder / "__pycache__" / f"{name}.f-1.py311.nbi", folder / "__pycache__" / f"{name}.f-1.py311.1.nbc"]
    caches[0].parent.mkdir(exist_ok=True)
    now = time.time()
    for path in caches:
        path.write_bytes(b"")
        stamp = now - 100.0 if caches_older else now + 100.0
        os.utime(path, (stamp, stamp))
    return namespace["f"], caches


def test_a_cache_older_than_its_source_or_a_callees_is_deleted(tmp_path):
    """The guard :func:`kernel` runs before compiling: a kernel's cache files go when one is
    older than its own source or than the source of a kernel it calls; newer ones stay.  And
    clear_caches (``handover-drake compile``'s first step) deletes every one under a folder."""
    f, caches = _fake_module(tmp_path, "stale", caches_older=True)
    kernel_mode._drop_stale_caches(f, {f.__code__.co_filename})
    assert not any(path.exists() for path in caches)

    f, caches = _fake_module(tmp_path, "fresh", caches_older=False)
    kernel_mode._drop_stale_caches(f, {f.__code__.co_filename})
    assert all(path.exists() for path in caches)
    callee = tmp_path / "callee.py"
    callee.write_text("")
    stamp = time.time() + 200.0  # edited after the caller's cache was written
    os.utime(callee, (stamp, stamp))
    kernel_mode._drop_stale_caches(f, {f.__code__.co_filename, str(callee)})
    assert not any(path.exists() for path in caches)

    _fake_module(tmp_path, "other", caches_older=False)
    assert kernel_mode.clear_caches(tmp_path) == 2
    assert not list(tmp_path.rglob("*.nb[ic]"))


def test_make_clean_deletes_the_caches():
    """``make clean``'s recipe deletes the caches under the package (read with make -n: running
    it would delete the venv)."""
    root = PACKAGE.parent
    if not (root / "Makefile").exists():
        import pytest

        pytest.skip("an installed package: no Makefile")
    run = subprocess.run(["make", "-n", "-C", str(root), "clean"], capture_output=True, text=True, timeout=60)
    if run.returncode != 0 and "not found" in run.stderr:
        import pytest

        pytest.skip("no make")
    assert run.returncode == 0, run.stderr
    assert "find handover_drake \\( -name '*.nbi' -o -name '*.nbc' \\) -delete" in run.stdout


_RUN = """
import dataclasses, json, sys
from handover_drake import kernel_mode
from handover_drake.handover.builder import simulate_handover
from handover_drake.handover.scenario import load_handover

result = simulate_handover(dataclasses.replace(load_handover(), duration=float(sys.argv[1])), show_progress=False)
print(json.dumps({"mode": kernel_mode.MODE, "numba_imported": "numba" in sys.modules, "metrics": result.metrics,
                  "box_position": result.logs["box_state"][4:7].tolist()}))
"""

HANDOVER_DURATION = 4.4
"""Seconds of the default hand-over run both ways: the approach, the switch to contact (3.2 s)
and the person letting go (4.2 s); the rest (the carry, the placing, the switch back) costs
the plain statements about 12 s of wall time for each simulated second."""


def test_the_default_hand_over_has_the_same_outcome_compiled_and_as_plain_statements():
    """HANDOVER_DRAKE_KERNELS=reference runs the kernels' numpy statements (Numba not even
    imported); the default hand-over then has the compiled run's outcome: the same switches,
    handed over, the box within 0.1 mm of it all along (so the placement error too), and
    detection delays within one motion-capture sample.  Both in fresh processes, side by side."""
    runs = {}
    for mode in ("compiled", "reference"):
        runs[mode] = subprocess.Popen([sys.executable, "-c", _RUN, str(HANDOVER_DURATION)], stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True,
                                      env=dict(os.environ, HANDOVER_DRAKE_KERNELS=mode))
    reports = {}
    for mode, process in runs.items():
        out, err = process.communicate(timeout=900)
        assert process.returncode == 0, err
        reports[mode] = json.loads(out.strip().splitlines()[-1])
    compiled, reference = reports["compiled"], reports["reference"]
    assert (compiled["mode"], compiled["numba_imported"]) == ("compiled", True)
    assert (reference["mode"], reference["numba_imported"]) == ("reference", False)
    a, b = compiled["metrics"], reference["metrics"]
    for name in ("switches", "switches_to_contact", "switches_to_free", "handed_over", "dropped"):
        assert a[name] == b[name], name
    assert a["handed_over"] and a["switches_to_contact"] == 1
    assert abs(a["placed_error_m"] - b["placed_error_m"]) < 1e-4
    assert np.abs(np.array(compiled["box_position"]) - np.array(reference["box_position"])).max() < 1e-4
    sample = 1.0 / 240.0
    for name in ("detection_delay_s", "first_contact_time_s"):
        assert abs(a[name] - b[name]) <= sample + 1e-9, name
    print(f"compiled {a['wall_time_s']:.1f} s, reference {b['wall_time_s']:.1f} s of wall time; "
          f"placed error {a['placed_error_m']:.9f} / {b['placed_error_m']:.9f} m")
