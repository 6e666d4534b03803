"""Reading scenario dataclasses from YAML (``diagrams/*.yaml``) with Drake's typed loader.

Shared by every builder: :func:`load_scenario` turns Drake's loader errors into one-line
ValueErrors that name the file, and an unknown component tag into the list of valid ones.
"""

import re
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed


def load_scenario(schema, path: str | Path | None = None, *, data: str | None = None):
    """Read a scenario of dataclass type ``schema`` from a YAML file (or a YAML string).

    Errors are ValueErrors that name the file; an unknown component tag lists the valid ones.
    """
    if (path is None) == (data is None):
        raise ValueError("load_scenario: give exactly one of path and data")
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"scenario file not found: {path}")
    where = str(path) if path is not None else "<string>"
    try:
        if path is not None:
            return yaml_load_typed(schema=schema, filename=str(path))
        return yaml_load_typed(schema=schema, data=data)
    except RuntimeError as error:
        message = str(error)
        tag = re.search(r"tag value '([^']*)' did not match any of the allowed type options for '([^']*)' \((.*)\)", message)
        if tag:
            valid = re.findall(r"\.(\w+)'>", tag.group(3))
            raise ValueError(
                f"{where}: unknown component '!{tag.group(1)}' for '{tag.group(2)}'; valid: {', '.join(valid)}"
            ) from None
        raise ValueError(f"{where}: {message}") from None
