"""Which OpenGL MuJoCo renders with off screen, chosen before MuJoCo is imported.

MuJoCo reads MUJOCO_GL once, when `mujoco` is imported. `simgrasp report`'s pictures and
`generate`'s camera views need an offscreen context on machines without a display, so the entry
points (`simgrasp.cli.main`, each `generate` shard in `generate.shards.run_shard`) and the
report's renderer, on import, call `choose_mujoco_gl()` first.
"""

from __future__ import annotations

import ctypes
import os
import sys

BACKEND_LIBRARIES = (("egl", ("libEGL.so.1", "libEGL.so")),
                     ("osmesa", ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")))


def choose_mujoco_gl() -> str | None:
    """Where the user has not set MUJOCO_GL (Linux only): EGL if its library loads, else OSMesa,
    set in the environment; a PYOPENGL_PLATFORM the user set (egl or osmesa) decides instead.
    Returns the value MUJOCO_GL then has (None: unset). Does nothing once `mujoco` is imported:
    MuJoCo has read its choice then."""
    if "MUJOCO_GL" in os.environ or not sys.platform.startswith("linux") or "mujoco" in sys.modules:
        return os.environ.get("MUJOCO_GL")
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform:
        if platform in ("egl", "osmesa"):
            os.environ["MUJOCO_GL"] = platform
        return os.environ.get("MUJOCO_GL")
    for backend, libraries in BACKEND_LIBRARIES:
        for library in libraries:
            try:
                ctypes.CDLL(library)
            except OSError:
                continue
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
