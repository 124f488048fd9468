"""simgrasp: physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps.

Importing the package does no work: numba's kernel cache folder is chosen where the first kernel
is defined (`simgrasp.fileio.jit`), MuJoCo's offscreen OpenGL where the command line starts or a
module that renders is imported (`simgrasp.fileio.mujoco_gl`).
"""

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"

__all__ = ["__version__", "SCHEMA_VERSION"]
