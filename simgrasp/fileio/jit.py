"""numba's `njit`, with the package's kernel cache folder chosen first.

numba picks a kernel's cache folder when the kernel is defined (decorated), from NUMBA_CACHE_DIR.
So the first kernel the package defines has `fileio.numba_cache.ensure_numba_cache` point that at
the folder of these sources, once per process: importing `simgrasp` alone changes nothing; the
work happens where a module that holds kernels is imported (or where an entry point asks for its
note, `fileio.numba_cache.cache_note`, which imports no numba).

`run_chunks` runs a kernel over consecutive chunks of a batch on Python threads, the kernel compiled
with `nogil=True`: the force-closure and contact-search kernels are plain loops run so rather than
numba's `parallel=True` prange, whose first compilation outlines the loop body and compiles and
optimises it again with everything it calls (for the k* kernel, as long as the rest of its compile).
The collision kernels use prange: they compile in seconds, and there it runs their code faster.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

import numba

from simgrasp.fileio.numba_cache import cache_note


MIN_CHUNK = 64  # items a run at least where run_chunks chooses the size


def njit(*args: Any, **kwargs: Any) -> Any:
    """`numba.njit` after `cache_note()`: `@njit`, `@njit(cache=True, ...)` as numba takes them."""
    cache_note()
    return numba.njit(*args, **kwargs)


def run_chunks(call: Callable[[int, int], None], count: int, chunk: int | None = None,
               threads: int | None = None) -> None:
    """call(start, stop) for the runs [0, chunk), [chunk, 2 chunk), ... that cover range(count), on
    `threads` threads, the calling one and threads − 1 started for the call (numba's thread count
    where None: `numba.set_num_threads` sets it), each taking the next run until none is left.

    chunk None: four runs a thread, of at least MIN_CHUNK items. `call` runs a compiled kernel with
    `nogil=True` on its run of the batch and writes that run of its outputs only, so the result does
    not depend on the thread count. An error in a run is raised here once the runs under way have
    ended; no run starts after it."""
    workers = numba.get_num_threads() if threads is None else max(1, threads)
    if chunk is None:
        chunk = max(MIN_CHUNK, -(-count // (4 * workers)))
    starts = iter(range(0, count, max(1, chunk)))
    runs = -(-count // max(1, chunk))
    workers = min(workers, runs)
    if workers <= 1:
        for start in starts:
            call(start, min(count, start + chunk))
        return
    lock = threading.Lock()
    errors: list[BaseException] = []
    stop = threading.Event()  # a run failed, or the caller was interrupted: start no more

    def work() -> None:  # take the next run until none is left
        while not stop.is_set():
            with lock:
                start = next(starts, None)
            if start is None:
                return
            try:
                call(start, min(count, start + chunk))
            except BaseException as exc:  # raised in the caller's thread below
                errors.append(exc)
                stop.set()

    helpers = [threading.Thread(target=work, daemon=True) for _ in range(workers - 1)]
    for helper in helpers:
        helper.start()
    try:
        work()  # the calling thread takes runs too
    except BaseException:  # KeyboardInterrupt, say: the helpers finish the run they are in
        stop.set()
        raise
    finally:
        for helper in helpers:
            helper.join()
    if errors:
        raise errors[0]
