"""numba's `njit`, with the package's kernel cache folder chosen first.

numba picks a kernel's cache folder when the kernel is defined (decorated), from NUMBA_CACHE_DIR.
So the first kernel the package defines has `fileio.numba_cache.ensure_numba_cache` point that at
the folder of these sources, once per process: importing `simgrasp` alone changes nothing; the
work happens where a module that holds kernels is imported (or where an entry point asks for its
note, `fileio.numba_cache.cache_note`, which imports no numba).
"""

from __future__ import annotations

from typing import Any

import numba

from simgrasp.fileio.numba_cache import cache_note


def njit(*args: Any, **kwargs: Any) -> Any:
    """`numba.njit` after `cache_note()`: `@njit`, `@njit(cache=True, ...)` as numba takes them."""
    cache_note()
    return numba.njit(*args, **kwargs)
