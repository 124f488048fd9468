"""Atomic file output: write to a temp file beside the target, rename over it on success.

A reader never sees a half-written file, and a failure (bad input found late, an exception, an
interrupt) leaves no partial output behind.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temp path in `path`'s folder; on a clean exit it replaces `path`, else it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the output gets the usual permissions
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_output_file(path: str | Path) -> Path:
    """Refuse, before any work, an output path that is a directory or lies under a file."""
    from simgrasp.errors import InputError

    path = Path(path)
    if path.is_dir():
        raise InputError(path, "output is a directory; give a file name")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(path, f"cannot write under {parent}: it is a file")
            break
    return path


def check_output_dir(path: str | Path) -> Path:
    """Refuse, before any work, an output directory that exists as a file."""
    from simgrasp.errors import InputError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(path, "output directory exists as a file")
    return path
