"""Where the shipped data is: the models (grippers, objects) and the default config. One place
for every stage that reads them.

In a source checkout or an editable install they are the repository's top-level `models/` and
`configs/`; a wheel carries copies of both as `simgrasp/_data/` (pyproject.toml maps the two folders
into the package), which wins when present. `$SIMGRASP_MODELS` overrides the models folder.
"""

from __future__ import annotations

import os
from pathlib import Path

MODELS_ENV = "SIMGRASP_MODELS"  # overrides the models folder
PACKAGE = Path(__file__).resolve().parents[1]  # the simgrasp package folder
PACKAGED = PACKAGE / "_data"  # a wheel's copy of models/ and configs/
REPOSITORY = PACKAGE.parent  # a source checkout: models/ and configs/ beside simgrasp/


def data_root() -> Path:
    """The folder that holds `models/` and `configs/`: the wheel's copy, else the repository."""
    return PACKAGED if (PACKAGED / "models").is_dir() else REPOSITORY


def models_dir() -> Path:
    """`$SIMGRASP_MODELS`, else the shipped `models/` (see the module doc)."""
    env = os.environ.get(MODELS_ENV)
    return Path(env).expanduser() if env else data_root() / "models"


def default_config_path() -> Path:
    """The shipped `configs/default.yaml`: every config key with its default, documented."""
    return data_root() / "configs" / "default.yaml"


def demo_config_path() -> Path:
    """The shipped `configs/demo.yaml`: the run config of `simgrasp demo`."""
    return data_root() / "configs" / "demo.yaml"
