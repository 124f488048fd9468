"""The `simgrasp sim` checkpoint: finished trials that survive a killed run.

`simgrasp sim F.h5` writes its results into F.h5 only once every trial has run. Meanwhile the
trials finished so far are saved beside it, in F.h5.sim-checkpoint.npz, every few finished batches
(or seconds); each save is atomic (a temp file beside it, fsynced, renamed over it), so a kill at any
moment leaves either the previous checkpoint or the new one. The next run of the same command keeps
those trials and runs only the rest; trials are deterministic per pair, so the file ends up as an
uninterrupted run would have left it. The checkpoint names the trial config (trial_config()) and
the file's content (file_identity()): one of another config or another content is ignored and
removed. It is removed once the file holds the results.
"""

from __future__ import annotations

import hashlib
import os
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.fileio.atomic import atomic_output

if TYPE_CHECKING:
    from simgrasp.sim.trial import TrialResult

SUFFIX = ".sim-checkpoint.npz"
VERSION = 1
CHECKPOINT_BATCHES = 4  # save after this many finished batches ...
CHECKPOINT_SECONDS = 10.0  # ... or this many seconds since the last save, whichever comes first ...
CHECKPOINT_OVERHEAD = 10.0  # ... but never sooner than this many times the last save took (a large checkpoint)
# what a trial's outcome depends on in the dataset file: its checkpoint is valid only while these are unchanged
IDENTITY_DATASETS = tuple(node.key for node in S.TRIAL_INPUTS)
IDENTITY_ATTRS = S.TRIAL_INPUT_ATTRS  # of /object
IDENTITY_GROUPS = tuple(node.key for node in S.TRIAL_INPUT_GROUPS)  # every dataset under these


def checkpoint_path(path: Path) -> Path:
    """Where the checkpoint of the dataset file `path` lives: F.h5.sim-checkpoint.npz beside it."""
    return path.with_name(path.name + SUFFIX)


def _hash_dataset(digest: Any, name: str, data: NDArray) -> None:
    """Feed one dataset's name, dtype, shape and bytes to the sha256 `digest`."""
    arr = np.ascontiguousarray(data)
    digest.update(f"{name}|{arr.dtype.str}|{arr.shape}|".encode())
    digest.update(arr.tobytes())


def file_identity(path: Path) -> str:
    """sha256 of what the trials of a dataset file depend on: its grasps, pairs, labels, contacts,
    patches, object and scene (IDENTITY_*), not its stored sim results. Unreadable parts count as absent."""
    digest = hashlib.sha256()
    with h5py.File(path, "r") as h5:
        for name in IDENTITY_DATASETS:
            if name in h5 and isinstance(h5[name], h5py.Dataset):
                _hash_dataset(digest, name, np.asarray(h5[name][()]))
        if S.OBJECT.key in h5:
            attrs = h5[S.OBJECT.key].attrs
            for key in IDENTITY_ATTRS:
                if key in attrs:
                    digest.update(f"@{key}={attrs[key]!r}|".encode())
        for group in IDENTITY_GROUPS:
            if group in h5 and isinstance(h5[group], h5py.Group):
                names: list[str] = []
                h5[group].visititems(lambda n, obj: names.append(n) if isinstance(obj, h5py.Dataset) else None)
                for n in sorted(names):
                    _hash_dataset(digest, f"{group}/{n}", np.asarray(h5[group][n][()]))
    return digest.hexdigest()


@dataclass(frozen=True)
class CheckpointTrials:
    """Finished trials: their pairs, outcomes, figures (rows in `pairs` order) and error messages."""

    pairs: NDArray[np.int64]  # (n,) unique rows of /pairs/index
    outcome: NDArray[np.int8]  # (n,)
    figures: dict[str, NDArray[np.float64]]  # name -> (n, *shape)
    errors: dict[int, str]  # pair -> its sim error message


@dataclass(frozen=True)
class LoadedCheckpoint:
    """What a checkpoint file says: None trials with `why` when it cannot be used."""

    trials: CheckpointTrials | None
    why: str  # "" when usable; else why it is ignored


def save_checkpoint(path: Path, trials: CheckpointTrials, config: str, identity: str) -> None:
    """Write `trials` to the checkpoint file `path` atomically (temp file, fsync, os.replace)."""
    arrays: dict[str, NDArray] = {
        "version": np.array(VERSION), "config": np.array(config), "identity": np.array(identity),
        "pairs": np.asarray(trials.pairs, dtype=np.int64), "outcome": np.asarray(trials.outcome, dtype=np.int8),
        "error_pairs": np.array(sorted(trials.errors), dtype=np.int64),
        "error_text": np.array([trials.errors[p] for p in sorted(trials.errors)], dtype=str),
    }
    for name, values in trials.figures.items():
        arrays[f"figure_{name}"] = np.asarray(values, dtype=np.float64)
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as f:  # a file object: np.savez would append .npz to a name
            np.savez(f, **arrays)  # type: ignore[arg-type]
            f.flush()
            os.fsync(f.fileno())


def load_checkpoint(path: Path, config: str, identity: str, pairs: int,
                    figure_shapes: dict[str, tuple[int, ...]]) -> LoadedCheckpoint:
    """The trials of the checkpoint file `path` when it belongs to this run: written with the trial
    config `config` for the file content `identity`, with valid rows of a file of `pairs` pairs and
    every figure of `figure_shapes`. Else no trials, and why not (why "": there is no checkpoint)."""
    if not path.is_file():
        return LoadedCheckpoint(None, "")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {key: npz[key] for key in npz.files}
        if int(data["version"]) != VERSION:
            return LoadedCheckpoint(None, f"it has format version {int(data['version'])}, not {VERSION}")
        if str(data["config"]) != config:
            return LoadedCheckpoint(None, "its trials ran with another config")
        if str(data["identity"]) != identity:
            return LoadedCheckpoint(None, "it was written for another content of the file")
        rows = np.asarray(data["pairs"], dtype=np.int64)
        outcome = np.asarray(data["outcome"], dtype=np.int8)
        figures = {name: np.asarray(data[f"figure_{name}"], dtype=np.float64) for name in figure_shapes}
        error_pairs = np.asarray(data["error_pairs"], dtype=np.int64).tolist()
        errors = dict(zip(error_pairs, (str(t) for t in data["error_text"]), strict=True))
    except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile) as exc:
        return LoadedCheckpoint(None, f"it is damaged ({type(exc).__name__})")
    n = len(rows)
    if (rows.ndim != 1 or outcome.shape != (n,) or len(np.unique(rows)) != n or (n and (rows.min() < 0
            or rows.max() >= pairs)) or any(figures[k].shape != (n, *s) for k, s in figure_shapes.items())
            or not set(errors) <= set(rows.tolist())):
        return LoadedCheckpoint(None, "it is damaged (its arrays do not fit the file)")
    return LoadedCheckpoint(CheckpointTrials(rows, outcome, figures, errors), "")


class Checkpoint:
    """The trials finished in this run (and kept from an interrupted one), saved to `path` now and then.

    `add` takes each finished batch, as run_sim gets it, and saves when due (CHECKPOINT_*); `flush`
    saves what is not saved yet; `remove` deletes the file once the dataset file holds the results.
    A save that fails (a full disk) is reported once and the run goes on without it."""

    def __init__(self, path: Path, config: str, identity: str, pairs: int, figure_shapes: dict[str, tuple[int, ...]],
                 not_run: int, kept: CheckpointTrials | None = None,
                 report: Callable[[str], None] | None = None) -> None:
        self.path, self.config, self.identity, self.report = path, config, identity, report
        self.not_run = not_run
        self.outcome = np.full(pairs, not_run, dtype=np.int8)
        self.figures = {name: np.full((pairs, *shape), np.nan) for name, shape in figure_shapes.items()}
        self.errors: dict[int, str] = {}
        self.unsaved = 0  # batches finished since the last save
        self.failed = False
        self.last_save = time.monotonic()
        self.save_seconds = 0.0  # how long the last save took
        if kept is not None:
            self.outcome[kept.pairs] = kept.outcome
            for name in self.figures:
                self.figures[name][kept.pairs] = kept.figures[name]
            self.errors.update(kept.errors)

    def add(self, results: Iterable[tuple[int, TrialResult]]) -> None:
        """Take one finished batch of (pair, TrialResult); save when due."""
        for p, r in results:
            self.outcome[p] = r.outcome
            for name in self.figures:
                self.figures[name][p] = getattr(r, name)
            if r.error:
                self.errors[p] = r.error
        self.unsaved += 1
        since = time.monotonic() - self.last_save
        if ((self.unsaved >= CHECKPOINT_BATCHES or since >= CHECKPOINT_SECONDS)
                and since >= CHECKPOINT_OVERHEAD * self.save_seconds):
            self.flush()

    def trials(self) -> CheckpointTrials:
        """Every trial finished so far."""
        done = np.flatnonzero(self.outcome != self.not_run)
        return CheckpointTrials(done, self.outcome[done], {k: v[done] for k, v in self.figures.items()},
                                {p: e for p, e in self.errors.items() if self.outcome[p] != self.not_run})

    def flush(self) -> None:
        """Save the trials finished so far, if any is not saved yet; a failure is reported, never raised."""
        if not self.unsaved or self.failed:
            return
        start = time.monotonic()
        try:
            save_checkpoint(self.path, self.trials(), self.config, self.identity)
        except (OSError, InputError) as exc:
            self.failed = True
            if self.report is not None:
                self.report(f"sim: cannot write the checkpoint {self.path} ({exc}); going on without one")
            return
        self.last_save = time.monotonic()
        self.save_seconds = self.last_save - start
        self.unsaved = 0

    def remove(self) -> None:
        """Delete the checkpoint file (the dataset file holds its trials now)."""
        self.path.unlink(missing_ok=True)
