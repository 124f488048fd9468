"""Atomic file output: write to a temp file beside the target, rename over it on success.

A reader never sees a half-written file, and a failure (bad input found late, an exception, an
interrupt) leaves no partial output behind. A fault of the environment the user can fix (a full
disk, a quota, a read-only mount, a folder they may not write) becomes an InputError naming the
output file: one line, exit 2, the previous file intact.
"""

from __future__ import annotations

import errno
import os
import re
import shutil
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


# errno of a write the user can fix -> how the one line says it
ENVIRONMENT_FAULTS = {
    errno.ENOSPC: "no space left on device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
}
_ERRNO_IN_TEXT = re.compile(r"errno\s*=\s*(\d+)")  # h5py/HDF5: '... errno = 28, error message = ...'


def environment_fault(exc: BaseException) -> str | None:
    """'no space left on device', ... when `exc` (or an exception it was raised from) is such a fault.

    h5py raises OSError with the errno of the failed write(2) set, or only in its text
    ('file write failed: ..., errno = 28, ...'); both count."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        seen.add(id(cause))
        if isinstance(cause, OSError):
            if cause.errno in ENVIRONMENT_FAULTS:
                return ENVIRONMENT_FAULTS[cause.errno]
            match = _ERRNO_IN_TEXT.search(str(cause))
            if match and int(match.group(1)) in ENVIRONMENT_FAULTS:
                return ENVIRONMENT_FAULTS[int(match.group(1))]
        cause = cause.__cause__ or cause.__context__
    return None


def _fault_error(path: Path, fault: str):  # type: ignore[no-untyped-def]
    from simgrasp.errors import InputError

    hint = {"no space left on device": "free some space and run again",
            "disk quota exceeded": "free some space or raise the quota and run again"}.get(fault, "")
    return InputError(path, f"cannot write it: {fault}" + (f" ({hint})" if hint else ""))


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temp path in `path`'s folder; on a clean exit it replaces `path`, else it is removed.

    An environment fault inside the block (ENOSPC, EDQUOT, EROFS, EACCES, also as h5py wraps them)
    becomes an InputError naming `path`; `path` is left as it was."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(path)
        fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    except OSError as exc:
        fault = environment_fault(exc)
        if fault is None:
            raise
        raise _fault_error(path, fault) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the output gets the usual permissions
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        fault = environment_fault(exc)
        if fault is None:
            raise
        raise _fault_error(path, fault) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


MB = 1 << 20


def nearest_folder(path: str | Path) -> Path:
    """The nearest existing folder at or above `path`'s folder (where a file at `path` would go)."""
    for parent in Path(path).absolute().parents:
        if parent.is_dir():
            return parent
    return Path(os.sep)


def estimated_size(nbytes: int) -> int:
    """What writing `nbytes` of arrays takes on disk, with room to spare: 1.2 x + 1 MB."""
    return int(1.2 * nbytes) + MB


def check_free_space(path: str | Path, needed: int) -> None:
    """Refuse, before writing, a file of about `needed` bytes that the disk cannot hold."""
    from simgrasp.errors import InputError

    folder = nearest_folder(path)
    try:
        free = shutil.disk_usage(folder).free
    except OSError:  # cannot tell: the write itself will say
        return
    if free < needed:
        raise InputError(path, f"cannot write it: no space left on device (about {_size(needed)} needed, "
                               f"{_size(free)} free in {folder})")


def _size(nbytes: int) -> str:
    if nbytes >= 100 * MB:
        return f"{nbytes / MB:.0f} MB"
    return f"{nbytes / 1024:.0f} kB" if nbytes >= 10 * 1024 else f"{nbytes} bytes"


def can_write_in(folder: Path) -> bool:
    """We may create files in the existing `folder`: os.access says so and a temp file can be made there
    (read-only mounts, ACLs and root's exemption from the mode bits all count)."""
    return os.access(folder, os.W_OK | os.X_OK) and can_create_files(folder)


def _writable_folder(folder: Path) -> bool:
    """can_write_in, with a probe that fails on an environment fault counting as 'no'."""
    try:
        return can_write_in(folder)
    except OSError as exc:
        if environment_fault(exc) is None:
            raise
        return False


def _read_only_mount(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def check_can_write(path: str | Path) -> Path:
    """Refuse, before any work, an output `path` (file or folder) whose nearest existing folder is a
    file or one we may not create files in."""
    from simgrasp.errors import InputError

    path = Path(path)
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(path, f"cannot write under {parent}: it is a file")
            if not _writable_folder(parent):
                why = "read-only file system" if _read_only_mount(parent) else "permission denied"
                raise InputError(path, f"cannot write: {why} in {parent}")
            return path
    return path


def check_replaceable(path: str | Path) -> Path:
    """Refuse, before any work, to rewrite the existing file `path` through a copy beside it (as
    `simgrasp sim` does): its folder must be writable and have room for the copy."""
    path = Path(path)
    if not path.is_file():  # missing or not a file: the reader says so
        return path
    check_can_write(path)
    check_free_space(path, estimated_size(path.stat().st_size))
    return path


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
    check_can_write(path)


def check_output_dir(path: str | Path) -> Path:
    """Refuse, before any work, an output directory that exists as a file."""
    from simgrasp.errors import InputError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(path, "output directory exists as a file")
    if path.is_dir():
        if not _writable_folder(path):
            why = "read-only file system" if _read_only_mount(path) else "permission denied"
            raise InputError(path, f"cannot write: {why} in the output directory")
    else:
        _check_writable_parent(path)
    return path
