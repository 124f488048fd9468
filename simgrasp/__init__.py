"""simgrasp: physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps."""

import os

from simgrasp.fileio.numba_cache import ensure_numba_cache

NUMBA_CACHE_NOTE = ensure_numba_cache()  # before any module imports numba

if not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # off-screen rendering without a display (Mesa's EGL on a CPU); before mujoco

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"

__all__ = ["__version__", "SCHEMA_VERSION", "NUMBA_CACHE_NOTE"]
