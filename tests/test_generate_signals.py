"""`simgrasp generate` stopped by SIGINT or SIGTERM, and the Ray it starts shut down on every way out.

A signal to the driver: no new shard starts, the shards running finish and are recorded, then the
driver exits 130 (SIGINT) or 143 (SIGTERM) with one line; a second signal stops the running shards
at once. Either way every complete shard file is `done` in the manifest, the pool is shut down
(no leaked semaphores) and `--resume` runs only what is left.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import pytest

from conftest import write_run_config

from simgrasp.cli import main
from simgrasp.fileio.digest import file_sha256
from simgrasp.generate.run import generate
from simgrasp.generate.shards import ShardOutput

REPO = Path(__file__).resolve().parents[1]
OBJECTS = ("box", "can", "bottle", "mug")


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


def _start(args: list[str], **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)}, **kw)


def _wait_for_a_done_shard(proc: subprocess.Popen, out: Path) -> int:
    """Once a shard is done: how many are."""
    manifest = out / "manifest.json"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        text = manifest.read_text() if manifest.is_file() else ""
        if '"done"' in text:
            return text.count('"status": "done"')
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    raise AssertionError("no shard done within 300 s")


def _stderr_lines(text: str) -> list[str]:
    """stderr less the numba cache note the CLI may print first."""
    return [line for line in text.strip().splitlines() if line and "numba" not in line]


def assert_every_complete_shard_is_done(out: Path) -> dict[str, str]:
    """Every file in RUN/shards is a done shard of the manifest, with its SHA-256; the statuses."""
    shards = json.loads((out / "manifest.json").read_text())["shards"]
    done = {state["file"]: state["sha256"] for state in shards.values() if state["status"] == "done"}
    for path in (out / "shards").glob("*.h5"):
        rel = str(path.relative_to(out))
        assert rel in done, f"{rel} is complete but the manifest says {[s['status'] for s in shards.values()]}"
        assert file_sha256(path) == done[rel]
    return {sid: state["status"] for sid, state in shards.items()}


@pytest.mark.parametrize("signum,code,word", [(signal.SIGINT, 130, "interrupted"),
                                              (signal.SIGTERM, 143, "terminated")])
def test_a_signal_to_the_driver_lets_running_shards_finish_and_records_them(tmp_path, cache, capsys,
                                                                            signum, code, word):
    config = write_run_config(tmp_path, cache, shipped=OBJECTS)
    out = tmp_path / "run"
    proc = _start(["-m", "simgrasp.cli", "generate", str(config), "--out", str(out), "--no-progress"])
    done_before = _wait_for_a_done_shard(proc, out)  # box done, say; can and bottle running, mug waiting
    proc.send_signal(signum)  # the driver alone, as `kill` does
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == code, err
    lines = _stderr_lines(err)
    assert len(lines) == 1 and word in lines[0], err
    assert "Traceback" not in err and "leaked" not in err
    states = assert_every_complete_shard_is_done(out)
    done = list(states.values()).count("done")
    # the shards running at the signal (2 workers) finished and were recorded; none started after it
    assert done_before + 1 <= done <= done_before + 2 < len(OBJECTS), states
    assert not any((out / ".work").glob("*.h5"))
    if signum == signal.SIGINT:  # --resume runs only what is left
        capsys.readouterr()
        assert main(["generate", str(config), "--out", str(out), "--resume", "--no-progress"]) == 0
        assert f"{done} kept, {len(OBJECTS) - done} run" in capsys.readouterr().out
        assert set(assert_every_complete_shard_is_done(out).values()) == {"done"}


def test_a_second_signal_stops_the_running_shards_at_once(tmp_path, cache):
    config = write_run_config(tmp_path, cache, shipped=("box", "can", "bottle"))
    out = tmp_path / "run"
    proc = _start(["-m", "simgrasp.cli", "generate", str(config), "--out", str(out), "--no-progress"])
    _wait_for_a_done_shard(proc, out)
    proc.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    start = time.monotonic()
    err = proc.communicate(timeout=60)[1]
    assert time.monotonic() - start < 8, "the second signal did not stop the running shards"
    assert proc.returncode == 143, err
    lines = _stderr_lines(err)
    assert len(lines) == 1 and "terminated" in lines[0], err
    assert "Traceback" not in err and "leaked" not in err
    states = assert_every_complete_shard_is_done(out)
    assert "done" in states.values() and "pending" in states.values(), states


# --- Ray: a fake `ray` module records what simgrasp asks of it -------------------------------------


class FakeRayError(Exception):
    pass


class FakeCancelled(FakeRayError):
    pass


class FakeRef:
    def __init__(self, shard) -> None:
        self.shard = shard


class FakeRay(types.ModuleType):
    """`ray` as RayExecutor uses it: init, remote tasks, wait, get, cancel, shutdown."""

    def __init__(self, initialized: bool = False, fail: str = "", on_wait=None) -> None:
        super().__init__("ray")
        self.calls: list[tuple[str, object]] = []
        self.initialized = initialized
        self.fail = fail
        self.on_wait = on_wait
        self.cancelled: set[str] = set()
        self.exceptions = types.SimpleNamespace(RayError=FakeRayError, TaskCancelledError=FakeCancelled)

    def is_initialized(self) -> bool:
        return self.initialized

    def init(self, address=None, **kwargs):
        self.calls.append(("init", kwargs))
        self.initialized = True  # started, then maybe failed part-way
        if self.fail == "init":
            raise RuntimeError("the raylet did not start")

    def shutdown(self) -> None:
        self.calls.append(("shutdown", None))
        self.initialized = False

    def cluster_resources(self) -> dict[str, float]:
        if self.fail == "resources":
            raise ConnectionError("lost the GCS")
        return {"CPU": 2.0}

    def remote(self, **options):
        fake = self

        class Task:
            def __init__(self, fn) -> None:
                self.fn = fn

            def remote(self, shard, run_dir, canonical, cores):
                return FakeRef(shard)

        def wrap(fn):
            fake.calls.append(("remote", options))
            return Task(fn)

        return wrap

    def wait(self, refs, num_returns=1, timeout=None):
        self.calls.append(("wait", len(refs)))
        if self.on_wait is not None:
            self.on_wait(self)
        return list(refs[:num_returns]), list(refs[num_returns:])

    def get(self, ref, timeout=None):
        if self.fail == "get":
            raise ValueError("a driver-side bug")
        if ref.shard.id in self.cancelled:
            raise FakeCancelled(f"{ref.shard.id} cancelled")
        return ShardOutput(ref.shard.id, "", "", {"grasps_in": 1}, 0.0)

    def cancel(self, ref, force=False, recursive=True) -> None:
        self.cancelled.add(ref.shard.id)

    def count(self, name: str) -> int:
        return sum(1 for call, _ in self.calls if call == name)


def _ray_config(tmp_path: Path, cache: Path) -> Path:
    return write_run_config(tmp_path, cache, shipped=("box", "can", "bottle"), executor={"kind": "ray"})


def test_a_local_ray_is_started_without_a_dashboard_and_shut_down_after_the_run(tmp_path, cache, monkeypatch):
    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    summary = generate(_ray_config(tmp_path, cache), tmp_path / "run", progress=False)
    assert not summary.failed and summary.executor == "ray"
    (init,) = [kw for call, kw in fake.calls if call == "init"]
    assert init["include_dashboard"] is False
    assert fake.count("shutdown") == 1 and fake.calls[-1][0] == "shutdown"


@pytest.mark.parametrize("fail", ["init", "resources", "manifest", "get"])
def test_a_ray_simgrasp_started_is_shut_down_when_the_run_fails(tmp_path, cache, monkeypatch, fail):
    fake = FakeRay(fail=fail)
    monkeypatch.setitem(sys.modules, "ray", fake)
    if fail == "manifest":  # the first manifest write, right after ray.init, fails
        from simgrasp.generate.manifest import Manifest

        def full_disk(self, run_dir):
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(Manifest, "write", full_disk)
    with pytest.raises(Exception):
        generate(_ray_config(tmp_path, cache), tmp_path / "run", progress=False)
    assert fake.count("shutdown") == 1, fake.calls
    assert not fake.initialized


def test_a_ray_the_caller_started_is_left_running(tmp_path, cache, monkeypatch):
    fake = FakeRay(initialized=True)
    monkeypatch.setitem(sys.modules, "ray", fake)
    summary = generate(_ray_config(tmp_path, cache), tmp_path / "run", progress=False)
    assert not summary.failed
    assert fake.count("shutdown") == 0 and fake.initialized


def test_sigint_during_a_ray_run_records_what_finished_and_shuts_ray_down(tmp_path, cache, monkeypatch):
    def interrupt_once(fake: FakeRay) -> None:
        if fake.count("wait") == 1:
            os.kill(os.getpid(), signal.SIGINT)  # while the first task is awaited

    fake = FakeRay(on_wait=interrupt_once)
    monkeypatch.setitem(sys.modules, "ray", fake)
    out = tmp_path / "run"
    handler_before = signal.getsignal(signal.SIGINT)  # SIG_IGN where pytest runs as a shell's background job
    with pytest.raises(KeyboardInterrupt):
        generate(_ray_config(tmp_path, cache), out, progress=False)
    assert fake.count("shutdown") == 1
    states = {k: v["status"] for k, v in json.loads((out / "manifest.json").read_text())["shards"].items()}
    assert states == {"shipped/box": "done", "shipped/can": "pending", "shipped/bottle": "pending"}
    assert signal.getsignal(signal.SIGINT) is handler_before  # the driver's handlers are put back


FAKE_RAY_SIGTERM = textwrap.dedent("""
    import os, signal, sys
    sys.path.insert(0, {tests!r})
    from test_generate_signals import FakeRay
    def terminate_once(fake):
        if fake.count("wait") == 1:
            os.kill(os.getpid(), signal.SIGTERM)
    fake = FakeRay(on_wait=terminate_once)
    sys.modules["ray"] = fake
    import atexit
    atexit.register(lambda: print("shutdown calls", fake.count("shutdown"), flush=True))
    from simgrasp.cli import main
    sys.exit(main(["generate", {config!r}, "--out", {out!r}, "--no-progress"]))
""")


def test_sigterm_during_a_ray_run_exits_143_and_shuts_ray_down(tmp_path, cache):
    out = tmp_path / "run"
    script = FAKE_RAY_SIGTERM.format(tests=str(REPO / "tests"), config=str(_ray_config(tmp_path, cache)),
                                     out=str(out))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 143, proc.stderr
    lines = _stderr_lines(proc.stderr)
    assert len(lines) == 1 and "terminated" in lines[0], proc.stderr
    assert "shutdown calls 1" in proc.stdout
    states = {k: v["status"] for k, v in json.loads((out / "manifest.json").read_text())["shards"].items()}
    assert states["shipped/box"] == "done" and list(states.values()).count("pending") == 2, states
