"""RUN/.lock: one `simgrasp generate` at a time in a run folder.

An OS-level lock (flock, exclusive, non-blocking) on RUN/.lock, held for the whole run; the file
says who holds it ("<pid> <host>"). The kernel drops the lock when its holder ends, however it ends
(kill -9 included), so a stale file never blocks a later run. A second run into the same folder,
fresh or --resume, is refused at once, naming the holder, before it reads or removes anything.
"""

from __future__ import annotations

import errno
import fcntl
import os
import socket
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import environment_fault

LOCK = ".lock"


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 256, 0).decode("utf-8", "replace").split()
    except OSError:
        text = []
    if len(text) >= 2 and text[0].isdigit():
        return f"pid {text[0]} on host {text[1]}"
    return "a process that has not said who it is yet"


@contextmanager
def run_lock(run_dir: Path) -> Iterator[Path]:
    """Hold RUN/.lock for the block; InputError at once if another process holds it.

    A run folder this call created is removed again when the block fails before writing anything
    else into it (bad input found after the lock was taken)."""
    run_dir = Path(run_dir)
    created = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _holder(fd)
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise InputError(path, f"cannot lock it ({exc.strerror}): its file system does not support "
                                       "locks; choose an --out on a local disk") from None
            raise InputError(run_dir, f"another simgrasp generate is writing this run ({holder}, lock file "
                                      f"{path}); wait for it to end, or choose another --out") from None
        try:  # the file we locked may have been removed by its last holder (see below): lock the new one
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
        run_dir.mkdir(parents=True, exist_ok=True)
    try:
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
        except OSError as exc:
            fault = environment_fault(exc)
            if fault is None:
                raise
            raise InputError(path, f"cannot write it: {fault}") from None
        yield path
    except BaseException:
        if created and {p.name for p in run_dir.iterdir()} <= {LOCK}:  # nothing but the lock: leave no folder
            path.unlink(missing_ok=True)
            try:
                run_dir.rmdir()
            except OSError:
                pass
        raise
    finally:
        os.close(fd)  # releases the lock
