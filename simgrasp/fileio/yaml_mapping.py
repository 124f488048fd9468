"""Reading the project's YAML files (configs, gripper definitions, object metadata) as mappings."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from simgrasp.errors import InputError


def read_yaml_mapping(path: Path, what: str, missing: str | None = None) -> dict[str, Any]:
    """The YAML file's top-level mapping; an empty file is an empty mapping.

    Raises InputError naming `path`: `missing` (or "<what> not found") when there is no file,
    and for invalid YAML or a top level that is not a mapping.
    """
    if not path.is_file():
        raise InputError(path, missing or f"{what} not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(path, f"not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(path, f"{what} must be a mapping at the top level")
    return data
