"""Where numba caches its compiled kernels: a folder named by the package's sources.

numba checks a cached kernel only against the stamp of the file that defines it, not of the files
whose functions it calls: after an edit (or a `git pull`) of `forceclosure/dual.py` alone,
`fast._quality_chunk`, which links in `dual.dual_batch`'s machine code, would load the old one. So
`ensure_numba_cache()`, run before the package defines a kernel, points NUMBA_CACHE_DIR at
`<base>/<key>`, the key a digest of every source file of the package, and removes the folders of
other keys beside it. It runs once per process (`cache_note`), where the first kernel is defined
(`fileio.jit.njit`) or where an entry point asks for its note. The base is the package's
`__pycache__/numba`; where that cannot be written (a read-only install), the user's cache folder, else a private one in the system's temp
folder (without any, numba raises "cannot cache function ... no locator available"). numba
unpickles its cache index, so a folder in a world-writable temp folder is used only when it is
ours alone: `simgrasp-numba-<uid>`, made with mode 0700, a real folder (no link), owned by this
user and writable by nobody else; where that name is taken by anything else (planted by another
user, or left group/world-writable) a fresh mkdtemp() folder serves this process and its workers,
and is removed at exit. A NUMBA_CACHE_DIR the user set is left alone. Where numba is imported
first (a kernel module imports it before defining a kernel), it has read its environment already:
`numba.core.config.reload_config()` has it read the new folder before any kernel of the package
is defined (numba picks a kernel's cache folder then).
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import os
import re
import shutil
import stat
import sys
import tempfile
from pathlib import Path
from typing import Iterator

from simgrasp.fileio.atomic import can_create_files

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def _writable(folder: Path) -> bool:
    """The folder exists, or can be made, and a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return can_create_files(folder)


def _uid() -> int:
    return os.getuid() if hasattr(os, "getuid") else 0


def private_folder(folder: Path) -> bool:
    """`folder` is ours alone: made here with mode 0700 if missing, else an existing real folder (not a
    link) owned by this user that neither group nor others may write. Anything else is refused."""
    try:
        folder.mkdir(mode=0o700)
    except FileExistsError:
        pass
    except OSError:
        return False
    try:
        st = os.lstat(folder)
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode) or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return False
    return not hasattr(os, "getuid") or st.st_uid == os.getuid()


def _fresh_private_base() -> Path | None:
    """A new mkdtemp() folder (mode 0700, unpredictable name) for this process, removed at its exit."""
    try:
        base = Path(tempfile.mkdtemp(prefix=f"simgrasp-numba-{_uid()}-", dir=tempfile.gettempdir()))
    except OSError:
        return None
    owner = os.getpid()
    atexit.register(lambda: os.getpid() == owner and shutil.rmtree(base, ignore_errors=True))
    return base


def _temp_base() -> Path | None:
    """The temp folder's cache base: `simgrasp-numba-<uid>` where it is private, else a fresh one."""
    shared = Path(tempfile.gettempdir()) / f"simgrasp-numba-{_uid()}"
    return shared if private_folder(shared) else _fresh_private_base()


def _bases() -> Iterator[Path]:
    """The cache bases, best first; the temp folder's is made (private) only when it comes to that."""
    yield PACKAGE_DIR / "__pycache__" / "numba"
    yield Path.home() / ".cache" / "simgrasp" / "numba"
    base = _temp_base()  # in a folder anyone may write: private, or not at all
    if base is not None:
        yield base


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
    for base in _bases():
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


@functools.cache
def cache_note() -> str | None:
    """`ensure_numba_cache()` once per process: its note where the folder is not the package's own."""
    return ensure_numba_cache()
