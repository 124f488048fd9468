"""Where the shipped models (grippers, objects) are: one place for every stage that reads them."""

from __future__ import annotations

import os
from pathlib import Path

MODELS_ENV = "SIMGRASP_MODELS"  # overrides the models folder


def models_dir() -> Path:
    """`$SIMGRASP_MODELS`, else the repository's `models/` beside the simgrasp package."""
    env = os.environ.get(MODELS_ENV)
    return Path(env).expanduser() if env else Path(__file__).resolve().parents[2] / "models"
