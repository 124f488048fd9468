"""simgrasp: physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps."""

from simgrasp.fileio.numba_cache import ensure_numba_cache

NUMBA_CACHE_NOTE = ensure_numba_cache()  # before any module imports numba

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"

__all__ = ["__version__", "SCHEMA_VERSION", "NUMBA_CACHE_NOTE"]
