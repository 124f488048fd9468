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


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temp files of `path` (`.<name>.<pid>.<random>.tmp`) whose writer process is gone.

    A kill -9 during a write leaves its temp file; the next write of the same target cleans it
    up. A live writer's temp file is never touched.
    """
    removed = []
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        pid_text = tmp.name[len(path.name) + 2:].split(".", 1)[0]
        if pid_text.isdigit() and not _alive(int(pid_text)):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temp path in `path`'s folder; on a clean exit it replaces `path`, else it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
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
    _check_writable_parent(path)
    return path


def can_create_files(folder: Path) -> bool:
    """A file can be created in the existing `folder` (tried, so read-only mounts and ACLs count)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _check_writable_parent(path: Path) -> None:
    """The nearest existing folder above `path` is a folder we may create files in."""
    from simgrasp.errors import InputError

    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(path, f"cannot write under {parent}: it is a file")
            if not can_create_files(parent):
                raise InputError(path, f"cannot write: permission denied in {parent}")
            return


def check_output_dir(path: str | Path) -> Path:
    """Refuse, before any work, an output directory that exists as a file."""
    from simgrasp.errors import InputError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(path, "output directory exists as a file")
    if path.is_dir():
        if not can_create_files(path):
            raise InputError(path, "cannot write: permission denied in the output directory")
    else:
        _check_writable_parent(path)
    return path
