"""Where the package's data live: the models (SDF + ``package.xml``) and the scenario files.

Both ship inside the package, as ``handover_drake.models`` and ``handover_drake.diagrams``:
pyproject.toml maps the repository's top-level ``models/`` and ``diagrams/`` folders to those
names, for a wheel and an editable install alike, and this module finds them with
:mod:`importlib.resources`, never relative to the source files.  So ``diagrams/handover.yaml`` in
a checkout and ``site-packages/handover_drake/diagrams/handover.yaml`` in a wheel install are the
same file to the code.

Drake's Parser and YAML loader take file names, and ``package.xml`` must sit in a real folder
beside the SDFs it resolves.  We therefore assume the package is installed unzipped, as pip
installs every wheel, and check it here: a zipped install (zipimport) fails at import with a
clear message rather than later inside Drake.  (``importlib.resources.as_file`` extracts single
files, but a whole folder only from Python 3.12 on.)
"""

from importlib import resources
from pathlib import Path

MODELS_PACKAGE = "handover_drake.models"
DIAGRAMS_PACKAGE = "handover_drake.diagrams"


def data_dir(package: str) -> Path:
    """The file-system folder of the data package ``package`` (e.g. ``handover_drake.models``)."""
    try:
        root = resources.files(package)
    except ModuleNotFoundError as error:
        # A checkout put on sys.path by hand (PYTHONPATH) has no mapping of models/ and diagrams/
        # into the package; only an install (`pip install -e .` or a wheel) provides it.
        raise ModuleNotFoundError(
            f"{package} not found: install handover_drake (`pip install -e .` in a checkout) "
            "so that its models/ and diagrams/ are part of the package"
        ) from error
    if not isinstance(root, Path):
        raise RuntimeError(
            f"{package} is not in a folder on disk ({root!r}): handover_drake must be installed "
            "unzipped, because Drake reads its models and scenarios by file name"
        )
    return root


MODELS_DIR = data_dir(MODELS_PACKAGE)
"""Folder of the SDF models and their ``package.xml``."""
DIAGRAMS_DIR = data_dir(DIAGRAMS_PACKAGE)
"""Folder of the scenario files (``handover.yaml``, ``example_1d.yaml``, ...)."""


def packaged_scenarios() -> list[str]:
    """File names of the scenario files that ship with the package, sorted."""
    return sorted(path.name for path in DIAGRAMS_DIR.glob("*.yaml"))
