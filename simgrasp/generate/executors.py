"""Where shards run: a local process pool (default) or a Ray cluster. Both retry a failed shard.

An executor takes the shards to run and yields, for each, its output or its last error. It never
writes the manifest: the driver does, as results arrive. Once `stop()` is true (a SIGINT or
SIGTERM to the driver, `stop.StopSignals`) it starts no further shard and retries none: a local
pool lets its running shards finish and yields them; Ray cancels its tasks (a running one is
interrupted and removes its half-written file) and yields those that had finished. However the
driver leaves (its end, an exception, a second signal), the pool is shut down: joined, or its
workers killed when shards are still running, so nothing outlives the run and multiprocessing's
resource tracker finds nothing leaked; a Ray that simgrasp started is shut down (`close`).
"""

from __future__ import annotations

import os
import signal
import socket
import threading
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Protocol
from urllib.parse import urlparse

from simgrasp.errors import InputError
from simgrasp.generate.shards import ShardOutput, ShardSpec, run_shard
from simgrasp.generate.stop import Interrupted, never
from simgrasp.sim.workers import die_with_parent, end_pool, leave_sigint_to_parent, new_pool, start_workers


@dataclass(frozen=True)
class Attempted:
    """A shard's end: its output, or the error of its last attempt, and how many attempts it took."""

    shard: ShardSpec
    output: ShardOutput | None
    error: str
    attempts: int


def _error_text(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[-1] if text else ''}".strip()


class Executor(Protocol):
    name: str
    workers: int
    stop: Callable[[], bool]  # true once a signal asked the run to stop (given to the constructor)

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]: ...

    def close(self) -> None: ...


def _shard_worker(parent_pid: int) -> None:
    """Pool initializer: end with the driver; leave Ctrl-C to it (a terminal sends SIGINT to the whole
    process group: the driver decides what stops); on SIGTERM end at once, leaving nothing behind."""
    die_with_parent(parent_pid)
    leave_sigint_to_parent()
    signal.signal(signal.SIGTERM, _worker_terminated)
    try:  # tqdm's default lock is a multiprocessing semaphore, one per process that makes a bar (even
        from tqdm import tqdm  # a disabled one): a worker's bars need no lock shared with other processes

        tqdm.set_lock(threading.RLock())
    except ImportError:
        pass


def _worker_terminated(signum: int, frame: object) -> None:
    """SIGTERM in a shard worker (the driver stopping it, a broken pool, a `kill` of the process group):
    release what multiprocessing registered for this process (its semaphores, which the resource
    tracker would otherwise report as leaked) and end. The shard's half-written file in RUN/.work
    is removed by the next run."""
    from multiprocessing import util

    try:
        util._run_finalizers(0)
    finally:
        os._exit(128 + signum)


def _shard_pool(workers: int) -> ProcessPoolExecutor:
    """`workers` spawned processes (never forked after OpenMP has run), all started, that end with the driver."""
    pool = new_pool(workers, _shard_worker, "spawn")
    start_workers(pool, workers)
    return pool


class LocalExecutor:
    """A process pool of `workers` processes; each shard gets cores // workers threads."""

    name = "local"

    def __init__(self, workers: int = 0, stop: Callable[[], bool] = never) -> None:
        self.stop = stop
        cores = os.cpu_count() or 1
        self.workers = workers or cores
        self.cores_per_shard = max(1, cores // self.workers)

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]:
        if self.workers == 1:  # in this process: nothing to fork, no nested pools
            for shard in shards:
                end = None if self.stop() else self._serial(shard, run_dir, canonical, retries)
                if end is None:  # asked to stop: the shard that was running has finished, the rest wait
                    return
                yield end
            return
        yield from self._pooled(shards, run_dir, canonical, retries)

    def _serial(self, shard: ShardSpec, run_dir: str, canonical: dict[str, Any], retries: int) -> Attempted | None:
        """The shard's end in this process; None when a retry was due after a stop was asked for."""
        error = ""
        for attempt in range(1, retries + 2):
            if attempt > 1 and self.stop():  # no retry once asked to stop: the shard stays pending
                return None
            try:
                return Attempted(shard, run_shard(shard, run_dir, canonical, self.cores_per_shard), "", attempt)
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # noqa: BLE001 - a shard's failure is recorded, the run goes on
                error = _error_text(exc)
        return Attempted(shard, None, error, retries + 1)

    def _pooled(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
                retries: int) -> Iterator[Attempted]:
        queue = list(shards)
        attempts = {s.id: 0 for s in shards}
        pool = _shard_pool(self.workers)
        running: dict[Future[ShardOutput], ShardSpec] = {}
        try:
            while queue or running:
                if self.stop():  # asked to stop: no shard starts or is retried, the running ones finish
                    queue.clear()
                while queue and len(running) < self.workers:
                    shard = queue.pop(0)
                    attempts[shard.id] += 1
                    running[pool.submit(run_shard, shard, run_dir, canonical, self.cores_per_shard)] = shard
                if not running:
                    break
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                broken = False
                for future in done:
                    shard = running.pop(future)
                    try:
                        yield Attempted(shard, future.result(), "", attempts[shard.id])
                        continue
                    except BrokenProcessPool as exc:
                        broken, error = True, f"worker died ({_error_text(exc)})"
                    except Exception as exc:  # noqa: BLE001
                        error = _error_text(exc)
                    if broken and self.stop():  # the signal reached the workers too: pending, not failed
                        continue
                    if attempts[shard.id] <= retries:
                        queue.insert(0, shard)
                    else:
                        yield Attempted(shard, None, error, attempts[shard.id])
                if broken:  # every shard in flight died with the pool: retry them on a new one
                    for future, shard in list(running.items()):
                        running.pop(future)
                        if self.stop():
                            continue
                        if attempts[shard.id] <= retries:
                            queue.insert(0, shard)
                        else:
                            yield Attempted(shard, None, "worker died", attempts[shard.id])
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = _shard_pool(self.workers)
        finally:  # shards still running here are not going to be recorded: stop them
            end_pool(pool, kill=bool(running))

    def close(self) -> None:
        pass


def _probe(address: str, source: str) -> None:
    """Refuse, within seconds, a Ray address nothing listens on (ray.init would retry for a minute)."""
    if address == "auto":
        return
    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    host, port = parsed.hostname, parsed.port
    if not host or not port:
        raise InputError(source, f"'executor.address' {address!r} is not host:port or ray://host:port")
    try:
        socket.create_connection((host, port), timeout=3).close()
    except OSError as exc:
        raise InputError(source, f"'executor.address': cannot reach the Ray cluster at {address} ({exc})") from None


class RayExecutor:
    """The shards as Ray tasks of one CPU each, on the cluster at `address` or a local ray.init().

    A Ray this executor started (`ray.init`: a local instance, or the connection to a cluster) is
    shut down by `close`, and at once when the start fails part-way; a local instance is started
    without the dashboard. A Ray the caller had started already is used and left running.
    """

    name = "ray"
    CANCEL_WAIT_S = 10.0  # after a stop: how long the cancelled tasks get to end and report

    def __init__(self, address: str, workers: int, source: str, stop: Callable[[], bool] = never) -> None:
        try:
            import ray
        except ImportError:
            raise InputError(source, "executor 'ray' needs Ray: pip install 'simgrasp[ray]'") from None
        self.stop = stop
        self._ray = ray
        self._owned = not ray.is_initialized()
        if self._owned:
            address = address or os.environ.get("RAY_ADDRESS", "")
            if address:
                _probe(address, source)
            self._init(address, workers, source)
        try:
            self.workers = int(ray.cluster_resources().get("CPU", 1))
            self._task = ray.remote(num_cpus=1, max_retries=0)(run_shard)
        except BaseException:
            self.close()
            raise

    def _init(self, address: str, workers: int, source: str) -> None:
        ray = self._ray
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "ignore_reinit_error": True}
        if not address and workers:
            kwargs["num_cpus"] = workers
        main = threading.current_thread() is threading.main_thread()
        handler = signal.getsignal(signal.SIGTERM) if main else None
        try:
            ray.init(address=address or None, **kwargs)
        except BaseException as exc:
            self.close()  # whatever it started before it failed
            if isinstance(exc, (ConnectionError, RuntimeError, ValueError)):
                raise InputError(source, "'executor.address': cannot start or reach Ray "
                                         f"({_error_text(exc)})") from None
            if isinstance(exc, SystemExit):  # the SIGTERM handler ray.init sets while it starts exits
                raise Interrupted(signal.SIGTERM) from None
            raise
        finally:
            if main and handler is not None:  # ray.init replaced the driver's SIGTERM handler with its own
                signal.signal(signal.SIGTERM, handler)

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]:
        ray = self._ray
        attempts = {s.id: 1 for s in shards}
        running = {self._task.remote(s, run_dir, canonical, 1): s for s in shards}
        while running:
            if self.stop():
                yield from self._cancel(running, attempts)
                return
            done, _ = ray.wait(list(running), num_returns=1, timeout=0.5)  # the timeout: to see a stop
            if not done:
                continue
            ref = done[0]
            shard = running.pop(ref)
            try:
                yield Attempted(shard, ray.get(ref), "", attempts[shard.id])
            except ray.exceptions.RayError as exc:
                cause = getattr(exc, "cause", None) or exc
                if attempts[shard.id] <= retries and not self.stop():
                    attempts[shard.id] += 1
                    running[self._task.remote(shard, run_dir, canonical, 1)] = shard
                elif attempts[shard.id] > retries:
                    yield Attempted(shard, None, _error_text(cause), attempts[shard.id])

    def _cancel(self, running: dict[Any, ShardSpec], attempts: dict[str, int]) -> Iterator[Attempted]:
        """Asked to stop: cancel every task not ended (a queued one never starts; a running one gets a
        KeyboardInterrupt and removes its half-written file), then yield those that had finished."""
        ray = self._ray
        for ref in running:
            try:
                ray.cancel(ref)
            except Exception:  # noqa: BLE001 - ended meanwhile, or not cancellable: its result decides
                pass
        refs = list(running)
        done, _ = ray.wait(refs, num_returns=len(refs), timeout=self.CANCEL_WAIT_S)
        for ref in done:
            try:
                output = ray.get(ref)
            except ray.exceptions.RayError:  # cancelled (or failed): pending, for --resume
                continue
            yield Attempted(running[ref], output, "", attempts[running[ref].id])

    def close(self) -> None:
        """Shut down the Ray this executor started (once; a caller's Ray stays up)."""
        if self._owned:
            self._owned = False
            self._ray.shutdown()
