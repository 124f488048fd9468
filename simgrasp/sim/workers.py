"""Worker processes that never outlive the run that started them, and leave Ctrl-C to it.

A `kill -9` of the parent gives its workers no chance to be told; each worker therefore asks the
kernel for SIGKILL when its parent dies (Linux `PR_SET_PDEATHSIG`) and, on any platform, watches
its parent's pid and exits once it changes.

A terminal's Ctrl-C sends SIGINT to the whole process group. The workers ignore it: the parent
decides what stops, and stops them (`end_pool`). The parent holds SIGINT back while the pool
starts its processes (a KeyboardInterrupt inside `concurrent.futures`' start-up leaves a pool that
cannot be shut down: "cannot join thread before it is started"); a Ctrl-C in that moment arrives
as soon as the processes run. The workers inherit the held-back signal and ignore it before
they let it through.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, Callable

PR_SET_PDEATHSIG = 1
PARENT_POLL_S = 0.5
KILL_GRACE_S = 3.0  # a stopped worker's time to end on SIGTERM before SIGKILL
HOLDS_SIGNALS = hasattr(signal, "pthread_sigmask")


def _watch_parent(parent_pid: int) -> None:
    stop = threading.Event()
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != parent_pid:
            os._exit(1)


def die_with_parent(parent_pid: int) -> None:
    """End this worker when the process `parent_pid` goes away."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)  # the process's own symbols: libc's prctl among them
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def leave_sigint_to_parent() -> None:
    """In a worker: ignore SIGINT (a SIGINT held back since the fork is dropped with it), then let
    signals through again."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if HOLDS_SIGNALS:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _sim_worker(parent_pid: int) -> None:
    """Process-pool initializer of the trial workers."""
    die_with_parent(parent_pid)
    leave_sigint_to_parent()


@contextmanager
def sigint_held() -> Iterator[None]:
    """Hold SIGINT back in this thread (and in the threads and processes it starts meanwhile); one
    that arrived meanwhile is delivered on leaving."""
    if not HOLDS_SIGNALS:
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def _signal_process(process: Any, how: str) -> None:
    try:
        getattr(process, how)()
    except (OSError, ValueError, AttributeError):  # gone already (reaped by the pool's own thread)
        pass


def end_pool(pool: ProcessPoolExecutor, kill: bool) -> None:
    """Shut the pool down and join it; with `kill`, stop its workers first (work still running that
    nobody will record: Ctrl-C, an exception in the parent): SIGTERM, then SIGKILL."""
    if kill:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for process in processes:
            _signal_process(process, "terminate")
        deadline = time.monotonic() + KILL_GRACE_S
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
        for process in processes:
            if process.exitcode is None:
                _signal_process(process, "kill")
    pool.shutdown(wait=True, cancel_futures=True)


def new_pool(workers: int, initializer: Callable[[int], None], start_method: str | None = None) -> ProcessPoolExecutor:
    """A process pool of `workers` processes, none started yet; `initializer(parent_pid)` runs first in
    each (it must call `leave_sigint_to_parent`)."""
    context = None if start_method is None else multiprocessing.get_context(start_method)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=initializer,
                               initargs=(os.getpid(),))


def start_workers(pool: ProcessPoolExecutor, workers: int) -> None:
    """Start the pool's `workers` processes now, with SIGINT held back (a task each: a forked pool starts
    them all at its first task, a spawned one one process per task)."""
    with sigint_held():
        for _ in range(workers):
            pool.submit(os.getpid)


@contextmanager
def worker_pool(workers: int, start_method: str | None = None) -> Iterator[ProcessPoolExecutor]:
    """A process pool of `workers` processes bound to this process's lifetime; left by an exception
    (KeyboardInterrupt included), its workers are stopped, not waited for.

    start_method "spawn" for workers that run OpenMP code (numba's parallel kernels, CoACD): a
    forked child of a process that already used GNU OpenMP aborts when it uses it again.
    """
    pool = new_pool(workers, _sim_worker, start_method)
    try:
        start_workers(pool, workers)  # a Ctrl-C held back meanwhile is raised here, inside the try
        yield pool
    except BaseException:
        end_pool(pool, kill=True)
        raise
    end_pool(pool, kill=False)
