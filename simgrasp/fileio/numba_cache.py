"""Where numba caches its compiled kernels: a folder named by the package's sources.

numba checks a cached kernel only against the stamp of the file that defines it, not of the files
whose functions it calls: after an edit (or a `git pull`) of `forceclosure/dual.py` alone,
`fast._quality_batch`, which links in `dual.dual_batch`'s machine code, would load the old one. So
`ensure_numba_cache()`, run before numba is imported, points NUMBA_CACHE_DIR at
`<base>/<key>`, the key a digest of every source file of the package, and removes the folders of
other keys beside it. The base is the package's `__pycache__/numba`; where that cannot be
written (a read-only install), the user's cache folder, else a temporary one (without any, numba
raises "cannot cache function ... no locator available"). A NUMBA_CACHE_DIR the user set is
left alone. Where numba was imported first (a user's `import numba` before `import simgrasp`),
it has read its environment already: `numba.core.config.reload_config()` has it read the new
folder before any kernel of the package is defined (numba picks a kernel's cache folder then).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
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


def source_key(package_dir: Path | None = None) -> str:
    """16 hex digits of a digest of the package's Python sources (their paths and bytes)."""
    root = PACKAGE_DIR if package_dir is None else package_dir
    digest = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


KEY_NAME = re.compile(r"[0-9a-f]{16}")


def _prune(base: Path, key: str) -> None:
    """Remove the cache folders of other source keys in base (earlier versions' kernels)."""
    for other in base.iterdir():
        if other.name != key and KEY_NAME.fullmatch(other.name) and other.is_dir():
            shutil.rmtree(other, ignore_errors=True)


def ensure_numba_cache() -> str | None:
    """Set NUMBA_CACHE_DIR to `<base>/<source key>`; a note when the base is not the package's own
    folder (a read-only install), else None."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    key = source_key()
    for base in (PACKAGE_DIR / "__pycache__" / "numba", Path.home() / ".cache" / "simgrasp" / "numba",
                 Path(tempfile.gettempdir()) / f"simgrasp-numba-{os.getuid() if hasattr(os, 'getuid') else 0}"):
        folder = base / key
        if _writable(folder):
            _prune(base, key)
            os.environ["NUMBA_CACHE_DIR"] = str(folder)
            if "numba.core.config" in sys.modules:  # imported before simgrasp: it read its environment then
                sys.modules["numba.core.config"].reload_config()
            if base.parent.parent == PACKAGE_DIR:
                return None
            return f"numba: the package folder is read-only; caching compiled kernels in {folder}"
    return None  # no writable folder at all: numba reports it
