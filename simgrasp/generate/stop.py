"""SIGINT and SIGTERM in the `simgrasp generate` driver: the running shards finish and are recorded.

Once the shards' executor exists, the first SIGINT or SIGTERM only asks the run to stop: no
further shard starts, the shards already running finish and are recorded in the manifest as
they end (a complete shard file is always `done` there), the executor is shut down (a process
pool joined, a Ray that simgrasp started shut down), and only then `Interrupted` is raised. A
second signal raises at once: the running shards are stopped (a local pool's workers killed, Ray
tasks cancelled), their half-written files in RUN/.work are removed by the next run, and
`--resume` recomputes them. Before the executor exists (loading the config, taking the lock,
`ray.init`) the first signal raises at once. Recording a finished shard (the manifest update and
its atomic write) is never cut short (`critical`); once `Interrupted` is on its way, further
signals are ignored, so the clean-up it runs is not cut short either.

`Interrupted` is a KeyboardInterrupt: the CLI prints one line and exits 130. `generate` turns one
from SIGTERM into one line and exit 143 (`exit_for`), as a shell reports a process SIGTERM
killed. Off the main thread no handler is installed (Python allows none there).
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from types import FrameType
from typing import Any, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The run was stopped by the signal `signum`."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(signum).name)


def never() -> bool:
    """The `stop` of an executor that nothing asks to stop."""
    return False


class StopSignals:
    """The driver's SIGINT/SIGTERM handler; calling it says whether a signal asked the run to stop."""

    def __init__(self) -> None:
        self.signum: int | None = None  # the first signal received
        self.draining = False  # the executor exists: the first signal lets the running shards finish
        self.notice = ""  # printed at the first signal while draining (generate sets it for a terminal)
        self._critical = 0
        self._deferred = False
        self._raised = False
        self._previous: dict[int, Any] = {}

    def __call__(self) -> bool:
        """True once a signal asked the run to stop: start no further shard."""
        return self.signum is not None

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if self._raised:  # Interrupted is on its way: let its clean-up run
            return
        if first and self.draining:
            if self.notice:
                print(self.notice, file=sys.stderr, flush=True)
            return
        if self._critical:
            self._deferred = True
            return
        self._raise()

    def _raise(self) -> None:
        self._raised = True
        raise Interrupted(self.signum if self.signum is not None else signal.SIGINT)

    def install(self) -> None:
        """Handle SIGINT and SIGTERM here (again after `ray.init`, which sets a SIGTERM handler of its own)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in SIGNALS:
            previous = signal.signal(signum, self._handle)
            self._previous.setdefault(signum, previous)

    def restore(self) -> None:
        """Put back the handlers from before the first `install`."""
        for signum, previous in self._previous.items():
            signal.signal(signum, signal.SIG_DFL if previous is None else previous)
        self._previous.clear()

    @contextmanager
    def critical(self) -> Iterator[None]:
        """A block no signal cuts short: a signal that would raise in it raises when it ends."""
        self._critical += 1
        try:
            yield
        finally:
            self._critical -= 1
        if not self._critical and self._deferred:
            self._deferred = False
            self._raise()

    def check(self) -> None:
        """Raise Interrupted if a signal asked the run to stop (called once the executor is shut down)."""
        if self.signum is not None:
            self._raise()


def exit_for(exc: Interrupted, message: str) -> BaseException:
    """What `generate` raises for a run `exc` stopped: from SIGINT the KeyboardInterrupt itself (the
    CLI says 'interrupted' and exits 130); from SIGTERM, after printing `message`, SystemExit(143)."""
    if exc.signum == signal.SIGTERM:
        print(message, file=sys.stderr, flush=True)
        return SystemExit(128 + signal.SIGTERM)
    return exc
