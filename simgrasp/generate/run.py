"""`simgrasp generate`: a whole dataset from one run config, resumable, on a local pool or Ray.

SIGINT or SIGTERM to the driver (`stop.py`): no further shard starts, the running shards finish
and are recorded (every complete shard file is `done` in the manifest), the pool or Ray is shut
down, then exit 130 (SIGINT) or 143 (SIGTERM) with one line; `--resume` runs what is left. A
second signal stops the running shards at once. A Ray simgrasp started is shut down however the
run ends (`RayExecutor.close` in a `finally`).
"""

from __future__ import annotations

import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from tqdm import tqdm

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import ENVIRONMENT_FAULTS, check_free_space, check_output_dir
from simgrasp.generate.executors import Executor, LocalExecutor, RayExecutor
from simgrasp.generate.lock import run_lock
from simgrasp.generate.manifest import MANIFEST, Manifest, ShardState, read_manifest, software_versions
from simgrasp.generate.shards import WORK_DIR, ShardSpec, plan_shards
from simgrasp.generate.spec import LoadedRun, changed_keys, load_run
from simgrasp.generate.stop import Interrupted, StopSignals, exit_for, never


@dataclass(frozen=True)
class GenerateSummary:
    run_dir: Path
    manifest: Manifest
    executor: str
    workers: int
    wall_s: float
    ran: int  # shards computed in this invocation
    kept: int  # shards kept from an earlier invocation (--resume)

    @property
    def failed(self) -> list[str]:
        return [k for k, v in self.manifest.shards.items() if v.status != "done"]

    def total(self, key: str) -> int:
        return sum(int(v.counts.get(key, 0)) for v in self.manifest.shards.values())


def make_executor(kind: str, workers: int, address: str, source: str,
                  stop: Callable[[], bool] = never) -> Executor:
    if kind == "ray":
        return RayExecutor(address, workers, source, stop)
    return LocalExecutor(workers, stop)


def _start_manifest(run: LoadedRun, run_dir: Path, resume: bool, force: bool,
                    shards: list[ShardSpec]) -> Manifest:
    old = read_manifest(run_dir)
    if old is not None and not resume:
        raise InputError(run_dir, "holds a run already: add --resume to finish it, or choose another --out")
    if old is not None and old.config_sha256 != run.sha256 and not force:
        changed = changed_keys(old.config, run.canonical)
        raise InputError(run.source, f"differs from the run in {run_dir} in {', '.join(changed[:5])}; "
                         "--resume --force recomputes it with the new config")
    fresh = {s.id: ShardState() for s in shards}
    if old is not None and old.config_sha256 == run.sha256:
        for sid in fresh:
            if old.is_done(sid, run_dir):
                fresh[sid] = old.shards[sid]
    return Manifest(run.canonical, run.sha256, run.spec.seed, software_versions(), fresh)


def generate(config: str | Path | LoadedRun, out: str | Path, executor: str | None = None, workers: int | None = None,
             resume: bool = False, force: bool = False, progress: bool = True,
             pipeline_config: str | Path | None = None) -> GenerateSummary:
    """Run every shard not already done; the manifest is rewritten after each one.

    config: a run config file, or one already checked (`spec.run_from_mapping`); pipeline_config:
    a pipeline config YAML in place of the run config file's `config` entry (`--config`). The run holds
    RUN/.lock throughout: a second run into the same folder is refused at once (`lock.run_lock`).
    SIGINT and SIGTERM (in the main thread): the running shards finish and are recorded, then
    KeyboardInterrupt (`stop.Interrupted`) for SIGINT, one line and SystemExit(143) for SIGTERM.
    """
    stop = StopSignals()
    stop.install()
    progress_note: list[str] = []
    try:
        if isinstance(config, LoadedRun) and pipeline_config is not None:
            raise ValueError("generate: pipeline_config goes with a run config file, not a LoadedRun (load_run takes it)")
        run = config if isinstance(config, LoadedRun) else load_run(config, pipeline_config)
        return _generate(run, out, executor, workers, resume, force, progress, stop, progress_note)
    except Interrupted as exc:
        note = f": {progress_note[0]}" if progress_note else ""
        raise exit_for(exc, f"simgrasp: terminated (SIGTERM){note}") from None
    finally:
        stop.restore()


def _generate(run: LoadedRun, out: str | Path, executor: str | None, workers: int | None,
              resume: bool, force: bool, progress: bool, stop: StopSignals, note: list[str]) -> GenerateSummary:
    start = time.perf_counter()
    run_dir = check_output_dir(out)
    shards = plan_shards(run)
    kind = executor or run.spec.executor.kind
    n_workers = run.spec.executor.workers if workers is None else workers
    if n_workers < 0:
        raise InputError(None, f"--workers must be >= 0, got {n_workers}")
    check_free_space(run_dir / MANIFEST, MIN_FREE)  # a full disk: refused before any work
    with run_lock(run_dir):  # before the manifest is read and .work removed: nobody else is running here
        manifest = _start_manifest(run, run_dir, resume, force, shards)
        todo = [s for s in shards if manifest.shards[s.id].status != "done"]
        pool: Executor | None = None
        try:
            pool = make_executor(kind, n_workers, run.spec.executor.address, str(run.source), stop)  # or exit 2
            stop.draining = True  # from here on, a signal lets the running shards finish (stop.py)
            stop.install()  # ray.init set a SIGTERM handler of its own
            if progress and sys.stderr.isatty():
                stop.notice = "simgrasp: stopping once the running shards finish (again: stop them now)"
            shutil.rmtree(run_dir / WORK_DIR, ignore_errors=True)  # half-written shards of a killed run
            manifest.write(run_dir)
            bar = tqdm(total=len(shards), initial=len(shards) - len(todo), desc="shards", unit="shard",
                       disable=not progress or not sys.stderr.isatty(), file=sys.stderr)
            try:
                _run_shards(pool, todo, run, run_dir, manifest, stop, bar, start)
            finally:
                bar.close()
        finally:
            if pool is not None:
                with stop.critical():
                    pool.close()  # a Ray simgrasp started is shut down on every way out
            stop.draining = False  # nothing left to finish: a signal from here on raises at once
            done = sum(st.status == "done" for st in manifest.shards.values())
            note[:] = [f"{done} of {len(shards)} shards done; --resume finishes the run"]
        stop.check()  # a signal came: the running shards are recorded, the pool is shut down
    assert pool is not None
    return GenerateSummary(run_dir, manifest, pool.name, pool.workers, time.perf_counter() - start,
                           len(todo), len(shards) - len(todo))


def _run_shards(pool: Executor, todo: list[ShardSpec], run: LoadedRun, run_dir: Path, manifest: Manifest,
                stop: StopSignals, bar: tqdm, start: float) -> None:
    """Record each shard's end in the manifest as it arrives; the pool is stopped before this returns."""
    ends = pool.run(todo, str(run_dir.resolve()), run.canonical, run.spec.executor.retries)
    try:
        for end in ends:
            with stop.critical():  # a finished shard is recorded whole, whatever signal comes
                if end.output is not None:
                    manifest.record(end.output, end.attempts)
                else:
                    manifest.fail(end.shard.id, end.error, end.attempts)
                manifest.write(run_dir)
            if end.output is None and _environment_fault(end.error):  # the other shards would fail alike
                raise InputError(None, end.error.removeprefix("InputError:").strip())
            bar.update(1)
            elapsed = max(time.perf_counter() - start, 1e-9)
            pairs = sum(int(v.counts.get("fc_input", 0)) for v in manifest.shards.values())
            trials = sum(int(v.counts.get("sim_run", 0)) for v in manifest.shards.values())
            bar.set_postfix_str(f"{pairs / elapsed:.0f} pairs/s, {trials / elapsed:.1f} trials/s")
    finally:
        close = getattr(ends, "close", None)
        if close is not None:
            with stop.critical():
                close()  # a pool stops before the lock is released


MIN_FREE = 1 << 20  # bytes free in the run folder to start a run at all (the manifest, the first shard's start)
_FAULT = re.compile(r"^InputError: .*cannot write( it)?: (" + "|".join(ENVIRONMENT_FAULTS.values()) + ")")


def _environment_fault(error: str) -> bool:
    """A shard's error is a full disk, a quota, a read-only or unwritable folder: not the shard's fault."""
    return bool(_FAULT.match(error))


def summary_lines(summary: GenerateSummary) -> list[str]:
    """The table printed at the end: one line per shard, then the totals."""
    lines = [f"{'shard':48s} {'status':7s} {'grasps':>6s} {'pairs':>7s} {'passed':>7s} {'trials':>6s} "
             f"{'held':>5s} {'time':>7s}"]
    for sid, st in summary.manifest.shards.items():
        c = st.counts
        lines.append(f"{sid:48s} {st.status:7s} {c.get('grasps_after_nms', 0):6d} {c.get('fc_input', 0):7d} "
                     f"{c.get('fc_passed', 0):7d} {c.get('sim_run', 0):6d} {c.get('sim_held', 0):5d} "
                     f"{st.wall_s:6.1f}s" + (f"  {st.error}" if st.error else ""))
    n = len(summary.manifest.shards)
    wall = summary.wall_s
    lines.append(f"{n - len(summary.failed)} of {n} shards done ({summary.kept} kept, {summary.ran} run) on "
                 f"{summary.executor} x{summary.workers} in {wall:.1f} s: {summary.total('fc_input')} pairs, "
                 f"{summary.total('fc_passed')} passed, {summary.total('sim_run')} trials, "
                 f"{summary.total('sim_held')} held; {60 * summary.ran / max(wall, 1e-9):.1f} shards/min")
    lines.append(f"wrote {summary.run_dir / 'manifest.json'}")
    return lines
