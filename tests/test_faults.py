"""Environment faults the user can fix: a full disk, a read-only folder, a second run in the same folder.

Each gets one line naming the file and the problem, exit 2, no traceback, no partial output file, and
the previous file intact. Also: the same inputs give the same file bytes, and numba's cache is never
a folder someone else could have planted.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import socket
from collections import namedtuple
from pathlib import Path

import pytest
import yaml

import simgrasp.fileio.atomic as atomic
from simgrasp.cli import main

Usage = namedtuple("Usage", "total used free")


def run_pairs(inputs, out):
    mesh, grasps, config = inputs
    return main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config),
                 "--out", str(out), "--no-progress"])


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


def temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


@pytest.fixture
def dataset(inputs, tmp_path):
    """A finished dataset file (box, two grasps, one pair): out/box.h5, and its bytes."""
    out = tmp_path / "out" / "box.h5"
    assert run_pairs(inputs, out) == 0
    return out, out.read_bytes()


# 1. full disk ---------------------------------------------------------------------------------


def test_pairs_refuses_early_when_the_disk_has_no_room(inputs, dataset, monkeypatch, capsys):
    out, before = dataset
    capsys.readouterr()
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(real(p).total, real(p).total, 0))
    assert run_pairs(inputs, out) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "no space left on device" in line and str(out) in line
    assert out.read_bytes() == before and not temporaries(out.parent)


@pytest.mark.parametrize("code, words", [(errno.ENOSPC, "no space left on device"),
                                         (errno.EDQUOT, "disk quota exceeded"),
                                         (errno.EROFS, "read-only file system"),
                                         (errno.EACCES, "permission denied")])
def test_pairs_turns_a_failed_hdf5_write_into_one_line(inputs, dataset, monkeypatch, capsys, code, words):
    """The disk fills while h5py writes (h5py's OSError carries the errno): exit 2, old file intact."""
    import h5py

    import simgrasp.store.dataset as store

    out, before = dataset
    capsys.readouterr()
    real_fill = store._fill

    def fill_then_fail(h5, *args, **kwargs):
        real_fill(h5, *args, **kwargs)
        h5.flush()
        raise OSError(code, f"Can't synchronously write data (file write failed: errno = {code}, "
                            f"error message = '{os.strerror(code)}')")

    monkeypatch.setattr(store, "_fill", fill_then_fail)
    assert run_pairs(inputs, out) == 2
    line = one_error_line(capsys.readouterr().err)
    assert words in line and str(out) in line
    assert out.read_bytes() == before and not temporaries(out.parent)
    with h5py.File(out) as h5:  # still the previous, complete file
        assert h5["pairs/fc/passed"][()].tolist() == [True]


def test_atomic_output_names_the_final_file_and_removes_its_temporary(tmp_path):
    from simgrasp.errors import InputError

    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(InputError) as info:
        with atomic.atomic_output(target) as tmp:
            tmp.write_bytes(b"half")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert "no space left on device" in str(info.value) and str(target) in str(info.value)
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["f.bin"]
    with pytest.raises(OSError) as other:  # any other OSError stays what it is
        with atomic.atomic_output(target) as tmp:
            raise OSError(errno.EIO, "Input/output error")
    assert not isinstance(other.value, InputError) and target.read_bytes() == b"old"


def test_hdf5_is_written_with_the_default_driver(inputs, tmp_path, monkeypatch):
    """No mmap-backed driver: a disk filling under an mmap write is SIGBUS, not an error."""
    import h5py

    import simgrasp.store.dataset as store

    drivers = []
    real = h5py.File

    def spy(*args, **kwargs):
        f = real(*args, **kwargs)
        drivers.append(f.driver)
        return f

    monkeypatch.setattr(store.h5py, "File", spy)
    assert run_pairs(inputs, tmp_path / "d.h5") == 0
    assert drivers and set(drivers) == {"sec2"}


def write_run_config(folder: Path) -> Path:
    cache = folder / "cache"
    spec = {"seed": 7,
            "config": {"sdf": {"cache_dir": str(cache / "sdf")}, "coacd": {"cache_dir": str(cache / "coacd")}},
            "objects": [{"shipped": "box"}], "grasps": {"count": 4}, "simulate": {"trials": 0},
            "executor": {"workers": 1, "retries": 1}}
    path = folder / "run.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_generate_with_no_free_space_refuses_before_any_work(tmp_path, monkeypatch, capsys):
    import simgrasp.generate.executors as executors

    config = write_run_config(tmp_path)
    out = tmp_path / "run"
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(real(p).total, real(p).total, 0))
    monkeypatch.setattr(executors, "run_shard", lambda *a, **k: pytest.fail("a shard ran"))
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "no space left on device" in line and str(out) in line
    assert not (out / "manifest.json").exists()


def test_generate_stops_at_a_shard_that_hits_a_full_disk(tmp_path, monkeypatch, capsys):
    """The disk fills while a shard writes: exit 2 with one line, no .work file, no shard file."""
    import simgrasp.store.dataset as store

    config = write_run_config(tmp_path)
    out = tmp_path / "run"
    real_fill = store._fill

    def fill_then_fail(h5, *args, **kwargs):
        real_fill(h5, *args, **kwargs)
        raise OSError(errno.ENOSPC, "Can't synchronously write data (errno = 28, error message = "
                                    "'No space left on device')")

    monkeypatch.setattr(store, "_fill", fill_then_fail)
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "no space left on device" in line and "box" in line
    assert not (out / "shards").exists() or not any((out / "shards").iterdir())
    assert not (out / ".work").exists() or not any((out / ".work").iterdir())


# 2. read-only output ----------------------------------------------------------------------------


def test_sim_into_a_read_only_folder_refuses_before_any_trial(dataset, monkeypatch, capsys):
    import simgrasp.sim.run as sim_run

    out, before = dataset
    capsys.readouterr()
    monkeypatch.setattr(atomic, "can_write_in", lambda folder: False)
    monkeypatch.setattr(sim_run, "run_sim", lambda *a, **k: pytest.fail("a trial ran"))
    assert main(["sim", str(out), "--select", "all", "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(out) in line and ("read-only" in line or "permission denied" in line)
    assert out.read_bytes() == before and not temporaries(out.parent)


def test_sim_probe_raising_permission_error_is_one_line(dataset, monkeypatch, capsys):
    import simgrasp.sim.run as sim_run

    out, before = dataset
    capsys.readouterr()

    def denied(folder):
        raise PermissionError(errno.EACCES, "Permission denied", str(folder))

    monkeypatch.setattr(atomic, "can_create_files", denied)
    monkeypatch.setattr(sim_run, "run_sim", lambda *a, **k: pytest.fail("a trial ran"))
    assert main(["sim", str(out), "--select", "all", "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(out) in line and "permission denied" in line
    assert out.read_bytes() == before


def test_sim_refuses_when_the_copy_it_writes_does_not_fit(dataset, monkeypatch, capsys):
    import simgrasp.sim.run as sim_run

    out, before = dataset
    capsys.readouterr()
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(real(p).total, real(p).total, 1000))
    monkeypatch.setattr(sim_run, "run_sim", lambda *a, **k: pytest.fail("a trial ran"))
    assert main(["sim", str(out), "--select", "all", "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "no space left on device" in line and str(out) in line
    assert out.read_bytes() == before


def _denied(folder):
    raise PermissionError(errno.EACCES, "Permission denied", str(folder))


@pytest.mark.parametrize("probe, replacement", [("can_write_in", lambda folder: False),
                                                ("can_create_files", _denied)])
def test_report_into_a_read_only_folder_refuses_before_rendering(dataset, tmp_path, monkeypatch, capsys, probe,
                                                                 replacement):
    import simgrasp.report.build as build

    out, _ = dataset
    report = tmp_path / "reports" / "r"
    report.parent.mkdir()
    capsys.readouterr()
    monkeypatch.setattr(atomic, probe, replacement)
    monkeypatch.setattr(build, "collect", lambda *a, **k: pytest.fail("the report read its inputs"))
    monkeypatch.setattr(build, "build_context", lambda *a, **k: pytest.fail("the report was built"))
    assert main(["report", str(out), "--out", str(report), "--no-render"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(report) in line and ("read-only" in line or "permission denied" in line)
    assert not report.exists() and not list(report.parent.iterdir())


# 3. two runs into one folder ---------------------------------------------------------------------


def test_a_second_generate_into_a_locked_run_folder_exits_2_naming_the_holder(tmp_path, monkeypatch, capsys):
    import simgrasp.generate.executors as executors

    config = write_run_config(tmp_path)
    out = tmp_path / "run"
    (out / ".work").mkdir(parents=True)
    (out / ".work" / "busy.h5").write_bytes(b"a running shard")
    holder_pid, holder_host = 4242424, "elsewhere.example"
    with open(out / ".lock", "w") as fh:  # another run holds the lock
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fh.write(f"{holder_pid} {holder_host}\n")
        fh.flush()
        monkeypatch.setattr(executors, "run_shard", lambda *a, **k: pytest.fail("a shard ran"))
        for extra in ([], ["--resume"]):
            assert main(["generate", str(config), "--out", str(out), "--no-progress", *extra]) == 2
            line = one_error_line(capsys.readouterr().err)
            assert str(holder_pid) in line and holder_host in line and str(out) in line
        assert (out / ".work" / "busy.h5").read_bytes() == b"a running shard"  # --resume left it alone
        assert not (out / "manifest.json").exists()


def test_generate_holds_the_lock_for_the_whole_run(tmp_path, monkeypatch):
    import simgrasp.generate.run as gen_run

    config = write_run_config(tmp_path)
    out = tmp_path / "run"
    seen = []

    def pool_run(self, shards, run_dir, canonical, retries):
        with open(out / ".lock") as fh:  # while the shards run, nobody else can take it
            with pytest.raises(BlockingIOError):
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            seen.append(fh.read().split())
        return iter(())

    monkeypatch.setattr(gen_run.LocalExecutor, "run", pool_run)
    summary = gen_run.generate(config, out, progress=False)
    assert seen == [[str(os.getpid()), socket.gethostname()]]
    assert summary.manifest is not None
    with open(out / ".lock") as fh:  # released at the end
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)


def test_a_bad_run_config_with_a_new_folder_leaves_no_folder(tmp_path, capsys):
    config = write_run_config(tmp_path)
    spec = yaml.safe_load(config.read_text())
    spec["executor"]["workers"] = -1
    config.write_text(yaml.safe_dump(spec))
    out = tmp_path / "run"
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 2
    one_error_line(capsys.readouterr().err)
    assert not out.exists()


# 4. identical bytes ------------------------------------------------------------------------------


def test_the_same_inputs_give_the_same_file_bytes(inputs, tmp_path, monkeypatch):
    import datetime as dt
    import time

    import h5py

    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert run_pairs(inputs, a) == 0
    time.sleep(1.1)  # HDF5 timestamps have a resolution of one second

    class Later(dt.datetime):
        @classmethod
        def now(cls, tz=None):
            return dt.datetime(2031, 1, 1, tzinfo=tz)

    monkeypatch.setattr(dt, "datetime", Later)
    assert run_pairs(inputs, b) == 0
    assert a.read_bytes() == b.read_bytes()
    with h5py.File(a) as h5:
        assert "created" not in h5.attrs


# 5. numba cache ----------------------------------------------------------------------------------


def test_numba_cache_never_uses_a_predictable_folder_someone_else_owns(tmp_path, monkeypatch):
    import simgrasp.fileio.numba_cache as numba_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba_cache, "PACKAGE_DIR", Path("/proc/simgrasp"))
    monkeypatch.setattr(Path, "home", staticmethod(lambda: Path("/proc/home")))
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(numba_cache.tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(numba_cache, "source_key", lambda: "0123456789abcdef")
    planted = tmp_path / f"simgrasp-numba-{os.getuid()}"
    (planted / "0123456789abcdef").mkdir(parents=True)
    (planted / "0123456789abcdef" / "kernel.nbi").write_bytes(b"a pickle someone else wrote")
    for p in (planted, planted / "0123456789abcdef"):
        os.chmod(p, 0o777)
        if os.getuid() == 0:
            os.chown(p, 12345, 12345)
    numba_cache.ensure_numba_cache()
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert not folder.is_relative_to(planted)
    assert (planted / "0123456789abcdef" / "kernel.nbi").exists()  # not ours: left alone
    base = folder.parent
    st = base.lstat()
    assert st.st_uid == os.getuid() and st.st_mode & 0o077 == 0 and not base.is_symlink()


def test_numba_cache_refuses_its_own_folder_when_others_may_write_it(tmp_path, monkeypatch):
    import simgrasp.fileio.numba_cache as numba_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba_cache, "PACKAGE_DIR", Path("/proc/simgrasp"))
    monkeypatch.setattr(Path, "home", staticmethod(lambda: Path("/proc/home")))
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(numba_cache.tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(numba_cache, "source_key", lambda: "0123456789abcdef")
    shared = tmp_path / f"simgrasp-numba-{os.getuid()}"
    shared.mkdir()
    os.chmod(shared, 0o777)  # ours, but anyone could have put a pickle in it
    numba_cache.ensure_numba_cache()
    assert not Path(os.environ["NUMBA_CACHE_DIR"]).is_relative_to(shared)

    monkeypatch.delenv("NUMBA_CACHE_DIR")
    shutil.rmtree(shared)
    link_target = tmp_path / "elsewhere"
    link_target.mkdir(mode=0o700)
    shared.symlink_to(link_target)  # a link planted in the temp folder: refused too
    numba_cache.ensure_numba_cache()
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert not folder.is_relative_to(shared) and not folder.resolve().is_relative_to(link_target)

    monkeypatch.delenv("NUMBA_CACHE_DIR")
    shared.unlink()
    numba_cache.ensure_numba_cache()  # nothing there: made private, and reused by the next process
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert folder == shared / "0123456789abcdef"
    assert shared.stat().st_mode & 0o777 == 0o700 and shared.stat().st_uid == os.getuid()
