"""Progress on stderr for work that takes seconds: status lines and progress bars.

Shown only while stderr is a terminal and the run did not ask for `--no-progress` (the CLI calls
`set_enabled`); a library call, a test or a piped run prints nothing here. A status line opens
with "message ..." and closes with the seconds the work took, on the same line when nothing else
was printed in between.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Any, Iterator

_state = {"allowed": True, "open": ""}  # allowed: no --no-progress; open: a status line awaiting its end


def _stderr() -> Any:
    """Where progress goes: stderr as it is at the call."""
    return sys.stderr


def set_enabled(flag: bool) -> None:
    """False turns every status line and bar off (`--no-progress`)."""
    _state["allowed"] = bool(flag)


def enabled() -> bool:
    """Whether progress is shown: allowed, and stderr is a terminal."""
    if not _state["allowed"]:
        return False
    isatty = getattr(_stderr(), "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


def _break_open_line() -> None:
    """End an open status line before anything else is printed below it."""
    if _state["open"]:
        _stderr().write("\n")
        _stderr().flush()
        _state["open"] = ""


@contextmanager
def status(message: str) -> Iterator[None]:
    """'message ...' on stderr while the block runs, then how long it took."""
    if not enabled():
        yield
        return
    _break_open_line()
    out = _stderr()
    out.write(f"{message} ...")
    out.flush()
    _state["open"] = message
    start = time.perf_counter()
    try:
        yield
    finally:
        seconds = time.perf_counter() - start
        out.write(f" {seconds:.1f} s\n" if _state["open"] == message else f"{message}: {seconds:.1f} s\n")
        out.flush()
        _state["open"] = ""


def bar(total: int, desc: str, unit: str = "it", **kwargs: Any) -> Any:
    """A tqdm bar on stderr, disabled unless progress is shown."""
    from tqdm import tqdm

    show = enabled()
    if show:
        _break_open_line()
    return tqdm(total=total, desc=desc, unit=unit, disable=not show, file=_stderr(), **kwargs)
