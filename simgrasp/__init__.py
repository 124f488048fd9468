"""simgrasp: physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps."""

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"

__all__ = ["__version__", "SCHEMA_VERSION"]
