"""Where numba caches its compiled kernels, when the package folder cannot hold them.

numba caches beside each source file (`__pycache__`), else in the user's cache folder; with both
unwritable (a read-only install and HOME) it raises "cannot cache function ... no locator
available". `ensure_numba_cache()` runs before numba is imported and, in that case only, points
NUMBA_CACHE_DIR at a writable folder.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from simgrasp.fileio.atomic import can_create_files

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def _writable(folder: Path) -> bool:
    """The folder exists, or can be made, and a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return can_create_files(folder)


def ensure_numba_cache() -> str | None:
    """Set NUMBA_CACHE_DIR when numba could not cache beside the package; a note saying where, else None."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if _writable(PACKAGE_DIR / "__pycache__"):
        return None
    for folder in (Path.home() / ".cache" / "simgrasp" / "numba",
                   Path(tempfile.gettempdir()) / f"simgrasp-numba-{os.getuid() if hasattr(os, 'getuid') else 0}"):
        if _writable(folder):
            os.environ["NUMBA_CACHE_DIR"] = str(folder)
            return f"numba: the package folder is read-only; caching compiled kernels in {folder}"
    return None  # no writable folder at all: numba reports it
