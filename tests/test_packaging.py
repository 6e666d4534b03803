"""Packaging: the wheel carries the models and the scenario files, and runs a hand-over installed.

The wheel test is offline end to end:

- it builds from a copy of the source tree (setuptools writes build/ and *.egg-info next to the
  sources, and other checkouts' runs must not collide), with ``pip wheel --no-build-isolation
  --no-index``, so the build backend is the venv's own setuptools (>= 70.1 needs no ``wheel``
  package; the ``test`` extra asks for it) and nothing is fetched;
- it installs the wheel with ``--no-deps`` into a fresh venv made without system site-packages;
- the fresh venv reuses this venv's installed dependencies (Drake, numpy, ...) through a ``.pth``
  file that lists this venv's site-packages folder.  A path line in a ``.pth`` only extends
  sys.path: the ``.pth`` files inside that folder are not run, so the editable install's import
  hook (``__editable__.handover_drake-*.pth``) stays off and ``handover_drake`` can only come from
  the wheel.  The .pth is written after the install, so pip does not see the editable
  distribution and skip the install as "already satisfied";
- it runs ``handover-drake`` from an empty directory and checks where ``handover_drake`` and its
  data were imported from.
"""

import json
import os
import shutil
import site
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import handover_drake
from handover_drake import paths

REPO = Path(__file__).resolve().parent.parent
SOURCE_PACKAGE = Path(handover_drake.__file__).resolve().parent


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def test_pyproject_lists_every_package_and_maps_the_data_folders():
    setuptools = _pyproject()["tool"]["setuptools"]
    code = {"handover_drake"} | {
        "handover_drake." + ".".join(init.parent.relative_to(SOURCE_PACKAGE).parts)
        for init in SOURCE_PACKAGE.rglob("__init__.py") if init.parent != SOURCE_PACKAGE
    }
    mapped = setuptools["package-dir"]
    assert mapped == {"handover_drake.models": "models", "handover_drake.diagrams": "diagrams"}
    assert set(setuptools["packages"]) == code | set(mapped), "pyproject's [tool.setuptools] packages is out of date"
    for package, folder in mapped.items():
        assert (REPO / folder / "__init__.py").is_file(), f"{folder}/ must be a regular package"
        assert package in setuptools["package-data"]


def test_data_is_found_through_the_package():
    # The editable install maps the top-level folders into the package: same files as the README's.
    assert paths.MODELS_DIR == REPO / "models"
    assert paths.DIAGRAMS_DIR == REPO / "diagrams"
    assert (paths.MODELS_DIR / "package.xml").is_file()
    assert "handover.yaml" in paths.packaged_scenarios()
    assert "example_1d.yaml" in paths.packaged_scenarios()


def _copy_sources(destination: Path) -> Path:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")
    for name in ("handover_drake", "models", "diagrams"):
        shutil.copytree(REPO / name, destination / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, destination / name)
    return destination


def _require_offline_wheel_backend():
    import setuptools

    version = tuple(int(part) for part in setuptools.__version__.split(".")[:2])
    has_wheel = shutil.which("wheel") is not None or _importable("wheel")
    if version < (70, 1) and not has_wheel:
        pytest.fail(f"setuptools {setuptools.__version__} cannot build a wheel offline without the 'wheel' "
                    "package: install the test extra (pip install -e '.[test]' asks for setuptools>=70.1)")


def _importable(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


def test_wheel_installs_and_runs_a_handover_from_another_directory(tmp_path):
    _require_offline_wheel_backend()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env.setdefault("DRAKE_ALLOW_NETWORK", "meshcat")
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"

    def run(command, **kwargs):
        result = subprocess.run([str(c) for c in command], capture_output=True, text=True, env=env, **kwargs)
        assert result.returncode == 0, f"{' '.join(map(str, command))} failed:\n{result.stdout}\n{result.stderr}"
        return result

    source = _copy_sources(tmp_path / "src")
    dist = tmp_path / "dist"
    run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
         "--wheel-dir", dist, source])
    (wheel,) = dist.glob("handover_drake-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("package.xml", "iiwa_style_arm.sdf", "box.sdf", "table.sdf"):
        assert f"handover_drake/models/{name}" in names
    for name in paths.packaged_scenarios():
        assert f"handover_drake/diagrams/{name}" in names
    assert not any(n.startswith(("models/", "diagrams/")) for n in names), "data must not be top-level packages"

    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps", "--no-index", wheel])
    (fresh_site,) = (venv / "lib").glob("python3*/site-packages")
    # After the install (see the module docstring): our dependencies, without our editable hook.
    (fresh_site / "_dev_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = run([python, "-c", "import handover_drake, handover_drake.paths as p; "
                 "print(handover_drake.__file__); print(p.MODELS_DIR); print(p.DIAGRAMS_DIR)"], cwd=elsewhere)
    package_file, models, diagrams = (Path(line) for line in where.stdout.split())
    installed = fresh_site / "handover_drake"
    assert package_file == installed / "__init__.py"
    assert models == installed / "models" and diagrams == installed / "diagrams"

    result = run([venv / "bin" / "handover-drake", "run", "--duration", "0.5", "--json", "--quiet"], cwd=elsewhere)
    metrics = json.loads(result.stdout.strip().splitlines()[-1])
    assert Path(metrics["scenario"]) == installed / "diagrams" / "handover.yaml"
    assert metrics["sim_time_s"] == pytest.approx(0.5)
    assert "switches" in metrics
    assert "Traceback" not in result.stderr
