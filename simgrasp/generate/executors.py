"""Where shards run: a local process pool (default) or a Ray cluster. Both retry a failed shard.

An executor takes the shards to run and yields, for each, its output or its last error. It never
writes the manifest: the driver does, as results arrive.
"""

from __future__ import annotations

import os
import socket
from concurrent.futures import FIRST_COMPLETED, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Iterator, Protocol
from urllib.parse import urlparse

from simgrasp.errors import InputError
from simgrasp.generate.shards import ShardOutput, ShardSpec, run_shard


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

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]: ...

    def close(self) -> None: ...


class LocalExecutor:
    """A process pool of `workers` processes; each shard gets cores // workers threads."""

    name = "local"

    def __init__(self, workers: int = 0) -> None:
        cores = os.cpu_count() or 1
        self.workers = workers or cores
        self.cores_per_shard = max(1, cores // self.workers)

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]:
        if self.workers == 1:  # in this process: nothing to fork, no nested pools
            for shard in shards:
                yield self._serial(shard, run_dir, canonical, retries)
            return
        yield from self._pooled(shards, run_dir, canonical, retries)

    def _serial(self, shard: ShardSpec, run_dir: str, canonical: dict[str, Any], retries: int) -> Attempted:
        error = ""
        for attempt in range(1, retries + 2):
            try:
                return Attempted(shard, run_shard(shard, run_dir, canonical, self.cores_per_shard), "", attempt)
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # noqa: BLE001 - a shard's failure is recorded, the run goes on
                error = _error_text(exc)
        return Attempted(shard, None, error, retries + 1)

    def _pooled(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
                retries: int) -> Iterator[Attempted]:
        from simgrasp.sim.workers import worker_pool

        queue = list(shards)
        attempts = {s.id: 0 for s in shards}
        pool = worker_pool(self.workers, "spawn")
        running: dict[Future[ShardOutput], ShardSpec] = {}
        try:
            while queue or running:
                while queue and len(running) < self.workers:
                    shard = queue.pop(0)
                    attempts[shard.id] += 1
                    running[pool.submit(run_shard, shard, run_dir, canonical, self.cores_per_shard)] = shard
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
                    if attempts[shard.id] <= retries:
                        queue.insert(0, shard)
                    else:
                        yield Attempted(shard, None, error, attempts[shard.id])
                if broken:  # every shard in flight died with the pool: retry them on a new one
                    for future, shard in list(running.items()):
                        running.pop(future)
                        if attempts[shard.id] <= retries:
                            queue.insert(0, shard)
                        else:
                            yield Attempted(shard, None, "worker died", attempts[shard.id])
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = worker_pool(self.workers, "spawn")
        finally:
            pool.shutdown(wait=False, cancel_futures=True)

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
    """The shards as Ray tasks of one CPU each, on the cluster at `address` or a local ray.init()."""

    name = "ray"

    def __init__(self, address: str, workers: int, source: str) -> None:
        try:
            import ray
        except ImportError:
            raise InputError(source, "executor 'ray' needs Ray: pip install 'simgrasp[ray]'") from None
        address = address or os.environ.get("RAY_ADDRESS", "")
        if address:
            _probe(address, source)
        self._ray = ray
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "ignore_reinit_error": True}
        if not address and workers:
            kwargs["num_cpus"] = workers
        try:
            ray.init(address=address or None, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise InputError(source, f"'executor.address': cannot start or reach Ray ({_error_text(exc)})") from None
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._task = ray.remote(num_cpus=1, max_retries=0)(run_shard)

    def run(self, shards: list[ShardSpec], run_dir: str, canonical: dict[str, Any],
            retries: int) -> Iterator[Attempted]:
        ray = self._ray
        attempts = {s.id: 1 for s in shards}
        running = {self._task.remote(s, run_dir, canonical, 1): s for s in shards}
        while running:
            done, _ = ray.wait(list(running), num_returns=1)
            ref = done[0]
            shard = running.pop(ref)
            try:
                yield Attempted(shard, ray.get(ref), "", attempts[shard.id])
            except ray.exceptions.RayError as exc:
                cause = getattr(exc, "cause", None) or exc
                if attempts[shard.id] <= retries:
                    attempts[shard.id] += 1
                    running[self._task.remote(shard, run_dir, canonical, 1)] = shard
                else:
                    yield Attempted(shard, None, _error_text(cause), attempts[shard.id])

    def close(self) -> None:
        self._ray.shutdown()
