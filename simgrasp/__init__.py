"""simgrasp: physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps."""

import os as _os
import sys as _sys

from simgrasp.fileio.numba_cache import ensure_numba_cache

NUMBA_CACHE_NOTE = ensure_numba_cache()  # before any module imports numba

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"

__all__ = ["__version__", "SCHEMA_VERSION", "NUMBA_CACHE_NOTE"]


def _choose_mujoco_gl() -> None:
    """Offscreen rendering without a display (`simgrasp report`'s pictures): where the user has not
    set MUJOCO_GL, pick EGL if its library loads, else OSMesa, before anything imports mujoco (which
    reads MUJOCO_GL once, on import). A PYOPENGL_PLATFORM the user set decides instead."""
    if "MUJOCO_GL" in _os.environ or not _sys.platform.startswith("linux"):
        return
    platform = _os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform:
        if platform in ("egl", "osmesa"):
            _os.environ["MUJOCO_GL"] = platform
        return
    import ctypes

    for backend, libraries in (("egl", ("libEGL.so.1", "libEGL.so")),
                               ("osmesa", ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"))):
        for library in libraries:
            try:
                ctypes.CDLL(library)
            except OSError:
                continue
            _os.environ["MUJOCO_GL"] = backend
            return


_choose_mujoco_gl()
