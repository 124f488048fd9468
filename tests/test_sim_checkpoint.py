"""A killed `simgrasp sim` keeps its finished trials: the checkpoint beside the file, and the re-run."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import simgrasp.sim.checkpoint as checkpoint
import simgrasp.sim.run as run
from simgrasp.sim.checkpoint import CheckpointTrials, checkpoint_path, file_identity, save_checkpoint
from simgrasp.sim.run import FIGURE_SHAPES, FIGURES, HELD, NOT_RUN, select_pairs, simulate_file, trial_config


def sim_results(path: Path) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """Every /pairs/sim dataset, and the group's trial_config with the sim counts of /stats."""
    with h5py.File(path) as h5:
        g = h5["pairs/sim"]
        data = {name: g[name][()] for name in g}
        attrs = {"trial_config": g.attrs["trial_config"],
                 **{k: v for k, v in h5["stats"].attrs.items() if k.startswith("sim_")}}
    return data, attrs


def assert_same_results(path: Path, reference: Path) -> None:
    data, attrs = sim_results(path)
    ref_data, ref_attrs = sim_results(reference)
    assert sorted(data) == sorted(ref_data) and attrs == ref_attrs
    for name in data:
        assert np.array_equal(data[name], ref_data[name], equal_nan=True), name


def counting(calls: list[list[int]], then=None):  # type: ignore[no-untyped-def]
    """A stand-in for run._trial_batch that notes each batch's pairs, then runs it (or `then` does)."""
    real = run._trial_batch

    def batch(task):  # type: ignore[no-untyped-def]
        calls.append([int(p) for p in task[3]])
        return (then or real)(task)

    return batch


@pytest.mark.parametrize("crash", ["after the first batch", "in the final write"])
def test_a_killed_run_keeps_its_finished_trials_and_the_rerun_completes_them(six_pair_file, monkeypatch, crash):
    path, cfg = six_pair_file
    reference = path.with_name("reference.h5")
    shutil.copyfile(path, reference)
    monkeypatch.setattr(run, "BATCH", 2)  # serial, two pairs a batch: several batches
    monkeypatch.setattr(checkpoint, "CHECKPOINT_BATCHES", 1)  # saved after every batch
    simulate_file(path, cfg, select="2", progress=False)  # two trials stored by an earlier run
    with h5py.File(path) as h5:
        stored = set(np.flatnonzero(h5["pairs/sim/outcome"][()] != NOT_RUN).tolist())
    assert len(stored) == 2
    where = checkpoint_path(path)
    assert where.name == "six.h5.sim-checkpoint.npz" and not where.exists()

    calls: list[list[int]] = []
    on_disk: list[list[int]] = []
    real = run._trial_batch

    def crashing(task):  # type: ignore[no-untyped-def]
        if len(calls) > 1:  # the second batch: the first one is on disk already, while the run goes on
            on_disk.append(sorted(np.load(where)["pairs"].tolist()))
            raise KeyboardInterrupt
        return real(task)

    def killed_write(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise SystemExit(1)

    if crash == "in the final write":
        monkeypatch.setattr(run, "write_sim", killed_write)
        monkeypatch.setattr(run, "_trial_batch", counting(calls))
    else:
        monkeypatch.setattr(run, "_trial_batch", counting(calls, crashing))
    before = path.read_bytes()
    with pytest.raises((KeyboardInterrupt, SystemExit)):
        simulate_file(path, cfg, select="all", progress=False)
    assert path.read_bytes() == before  # the file itself is as it was
    finished = sorted(calls[0] if crash == "after the first batch" else sum(calls, []))
    assert len(finished) == (2 if crash == "after the first batch" else 4) and not set(finished) & stored
    if crash == "after the first batch":
        assert on_disk == [finished]
    with np.load(where) as saved:  # the checkpoint holds exactly the finished trials, with the config
        assert sorted(saved["pairs"].tolist()) == finished and np.all(saved["outcome"] != NOT_RUN)
        assert str(saved["config"]) == trial_config(cfg) and str(saved["identity"]) == file_identity(path)
        assert all(saved[f"figure_{name}"].shape == (len(finished), *FIGURE_SHAPES.get(name, ())) for name in FIGURES)

    monkeypatch.undo()  # the same command again, nothing patched but the count
    monkeypatch.setattr(run, "BATCH", 2)
    calls.clear()
    monkeypatch.setattr(run, "_trial_batch", counting(calls))
    lines: list[str] = []
    resumed = simulate_file(path, cfg, select="all", progress=False, report=lines.append)
    assert any(f"{len(finished)} already simulated in an interrupted run" in line for line in lines), lines
    left = sorted(set(range(6)) - stored - set(finished))
    assert sorted(sum(calls, [])) == left and sorted(resumed.simulated_now.tolist()) == left
    assert not where.exists()  # removed once the file holds the trials

    monkeypatch.setattr(run, "_trial_batch", real)
    simulate_file(reference, cfg, select="2", progress=False)  # the same commands, uninterrupted
    simulate_file(reference, cfg, select="all", progress=False)
    assert_same_results(path, reference)
    with h5py.File(path) as h5:
        assert np.count_nonzero(h5["pairs/sim/outcome"][()] != NOT_RUN) == 6


def fake_trials(pairs: np.ndarray) -> CheckpointTrials:
    """Trials no simulation gives (every figure 123): merged, they would show in the file."""
    return CheckpointTrials(np.asarray(pairs, dtype=np.int64), np.full(len(pairs), HELD, dtype=np.int8),
                            {name: np.full((len(pairs), *FIGURE_SHAPES.get(name, ())), 123.0) for name in FIGURES}, {})


@pytest.mark.parametrize("case", ["another config", "another file content", "damaged", "this run's",
                                  "this run's, --overwrite"])
def test_a_checkpoint_of_another_config_or_content_is_ignored_and_removed(six_pair_file, monkeypatch, case):
    path, cfg = six_pair_file
    selected = select_pairs(np.array([True, False, True, False, True, False]), "2", cfg)
    assert len(selected) == 2
    where = checkpoint_path(path)
    other = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, hold_time=0.2))
    if case == "this run's, --overwrite":  # the file holds trials of another config, which --overwrite replaces
        simulate_file(path, other, select="2", progress=False)
    config = trial_config(other if case == "another config" else cfg)
    save_checkpoint(where, fake_trials(selected[:1]), config, file_identity(path))
    if case == "another file content":  # the file changed under its checkpoint (here, the object's friction)
        with h5py.File(path, "r+") as h5:
            h5["object/friction"][()] = 0.9 * h5["object/friction"][()]
    if case == "damaged":
        where.write_bytes(b"not a checkpoint")
    calls: list[list[int]] = []
    monkeypatch.setattr(run, "_trial_batch", counting(calls))
    lines: list[str] = []
    summary = simulate_file(path, cfg, select="2", progress=False, report=lines.append,
                            overwrite=case.endswith("--overwrite"))
    ran = sorted(sum(calls, []))
    with h5py.File(path) as h5:
        figures = {name: h5[f"pairs/sim/{name}"][()] for name in FIGURES}
        outcome = h5["pairs/sim/outcome"][()]
        assert h5["pairs/sim"].attrs["trial_config"] == trial_config(cfg)
    merged = any(np.any(values == 123.0) for values in figures.values())
    assert not where.exists()
    assert sorted(np.flatnonzero(outcome != NOT_RUN).tolist()) == sorted(selected.tolist())
    if case.startswith("this run's"):  # the control: a checkpoint of this config and content is merged
        assert merged and ran == sorted(selected[1:].tolist()) == sorted(summary.simulated_now.tolist())
        assert outcome[selected[0]] == HELD and np.all(figures["sim_time"][selected[0]] == 123.0)
        assert any("1 already simulated in an interrupted run" in line for line in lines), lines
        return
    assert not merged and ran == sorted(selected.tolist())
    why = {"another config": "its trials ran with another config",
           "another file content": "it was written for another content of the file",
           "damaged": "it is damaged"}[case]
    assert any("ignored the checkpoint six.h5.sim-checkpoint.npz" in line and why in line and "removed it" in line
               for line in lines), lines
    assert not any("already simulated in an interrupted run" in line for line in lines)


def test_a_serial_checkpoint_is_completed_on_worker_processes(six_pair_file, monkeypatch):
    """sim.workers does not change a trial: a run on two workers keeps a serial run's checkpoint, and
    its batches, arriving from the workers, end where an uninterrupted serial run does."""
    path, cfg = six_pair_file
    reference = path.with_name("reference.h5")
    shutil.copyfile(path, reference)
    monkeypatch.setattr(run, "BATCH", 2)
    calls: list[list[int]] = []
    real = run._trial_batch

    def crashing(task):  # type: ignore[no-untyped-def]
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(run, "_trial_batch", counting(calls, crashing))
    with pytest.raises(KeyboardInterrupt):
        simulate_file(path, cfg, select="all", progress=False)
    assert len(np.load(checkpoint_path(path))["pairs"]) == 2
    monkeypatch.setattr(run, "_trial_batch", real)  # the workers get the real one (pickled by name)
    lines: list[str] = []
    two = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=2))
    resumed = simulate_file(path, two, select="all", progress=False, report=lines.append)
    assert any("2 already simulated in an interrupted run" in line for line in lines), lines
    assert len(resumed.simulated_now) == 4 and not checkpoint_path(path).exists()
    simulate_file(reference, cfg, select="all", progress=False)
    assert_same_results(path, reference)
