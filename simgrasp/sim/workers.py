"""Worker processes that never outlive the run that started them.

A `kill -9` of the parent gives its workers no chance to be told; each worker therefore asks the
kernel for SIGKILL when its parent dies (Linux `PR_SET_PDEATHSIG`) and, on any platform, watches
its parent's pid and exits once it changes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1
PARENT_POLL_S = 0.5


def _watch_parent(parent_pid: int) -> None:
    stop = threading.Event()
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != parent_pid:
            os._exit(1)


def die_with_parent(parent_pid: int) -> None:
    """Process-pool initializer: end this worker when the process `parent_pid` goes away."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def worker_pool(workers: int, start_method: str | None = None) -> ProcessPoolExecutor:
    """A process pool of `workers` processes bound to this process's lifetime.

    start_method "spawn" for workers that run OpenMP code (numba's parallel kernels, CoACD): a
    forked child of a process that already used GNU OpenMP aborts when it uses it again.
    """
    context = None if start_method is None else multiprocessing.get_context(start_method)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=die_with_parent,
                               initargs=(os.getpid(),))
