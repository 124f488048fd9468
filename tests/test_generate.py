"""`simgrasp generate`: end to end, identical across executors and worker counts, resumable after kill -9."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import write_run_config

from simgrasp.cli import main
from simgrasp.fileio.digest import file_sha256
from simgrasp.generate.run import generate
from simgrasp.generate.seeds import shard_seed
from simgrasp.store.run import open_run

REPO = Path(__file__).resolve().parents[1]
SHARDS = ("shipped/box", "shipped/can")


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, cache) -> Path:
    """One uninterrupted run on two local workers."""
    folder = tmp_path_factory.mktemp("baseline")
    out = folder / "run"
    assert main(["generate", str(write_run_config(folder, cache)), "--out", str(out), "--no-progress"]) == 0
    return out


def arrays(run_dir: Path) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for shard in open_run(run_dir):
        out[shard.id] = {name: getattr(shard, name) for name in
                         ("grasps", "pair_index", "contacts", "normals", "fc_passed", "k_star", "sim_outcome")}
    return out


def assert_same_dataset(a: Path, b: Path) -> None:
    left, right = arrays(a), arrays(b)
    assert sorted(left) == sorted(right) == sorted(SHARDS)
    for sid in left:
        for name, value in left[sid].items():
            assert np.array_equal(value, right[sid][name]), (sid, name)
    counts_a = {k: v["counts"] for k, v in json.loads((a / "manifest.json").read_text())["shards"].items()}
    counts_b = {k: v["counts"] for k, v in json.loads((b / "manifest.json").read_text())["shards"].items()}
    assert counts_a == counts_b


def test_a_small_run_writes_a_manifest_and_its_shards(baseline):
    manifest = json.loads((baseline / "manifest.json").read_text())
    assert manifest["seed"] == 7 and len(manifest["config_sha256"]) == 64
    assert manifest["versions"]["mujoco"] and manifest["versions"]["numpy"]
    assert sorted(manifest["shards"]) == sorted(SHARDS)
    for sid, state in manifest["shards"].items():
        assert state["status"] == "done" and state["attempts"] == 1 and state["error"] == ""
        assert file_sha256(baseline / state["file"]) == state["sha256"]
        assert state["counts"]["fc_input"] > 0 and state["counts"]["sim_run"] == 2
    run = open_run(baseline)
    pairs = run.pairs()
    total = sum(s["counts"]["fc_input"] for s in manifest["shards"].values())
    assert len(pairs) == total and pairs.contacts.shape == (total, 4, 3) and pairs.grasps.shape == (total, 2, 17)
    assert np.count_nonzero(pairs.sim_outcome >= 0) == 4
    assert not (baseline / ".work").exists() or not any((baseline / ".work").iterdir())


def test_shard_seeds_depend_on_the_run_seed_and_the_shard_only():
    assert shard_seed(7, "shipped/box") == shard_seed(7, "shipped/box")
    assert len({shard_seed(7, "shipped/box"), shard_seed(7, "shipped/can"), shard_seed(8, "shipped/box")}) == 3


def test_one_worker_and_ray_give_identical_arrays(baseline, tmp_path, cache):
    config = write_run_config(tmp_path, cache)
    one = tmp_path / "one"
    generate(config, one, workers=1, progress=False)
    assert_same_dataset(baseline, one)
    pytest.importorskip("ray")
    on_ray = tmp_path / "ray"
    summary = generate(config, on_ray, executor="ray", workers=2, progress=False)
    assert summary.executor == "ray" and not summary.failed
    assert_same_dataset(baseline, on_ray)


def test_kill_9_then_resume_equals_an_uninterrupted_run(baseline, tmp_path, cache):
    config = write_run_config(tmp_path, cache, executor={"workers": 1, "retries": 0})
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "simgrasp.cli", "generate", str(config), "--out", str(out),
                             "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    manifest = out / "manifest.json"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:  # kill once the first shard is done and the second is under way
        if manifest.is_file() and '"done"' in manifest.read_text():
            break
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    states = [s["status"] for s in json.loads(manifest.read_text())["shards"].values()]
    assert states.count("done") == 1, states  # killed part-way
    assert main(["generate", str(config), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert_same_dataset(baseline, out)


def test_a_truncated_shard_is_recomputed_on_resume(baseline, tmp_path, cache, capsys):
    out = tmp_path / "run"
    shutil.copytree(baseline, out)
    manifest = json.loads((out / "manifest.json").read_text())
    box = out / manifest["shards"]["shipped/box"]["file"]
    box.write_bytes(box.read_bytes()[: box.stat().st_size // 2])
    can_mtime = (out / manifest["shards"]["shipped/can"]["file"]).stat().st_mtime_ns
    config = write_run_config(tmp_path, cache)
    assert main(["generate", str(config), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert "1 kept, 1 run" in capsys.readouterr().out
    assert (out / manifest["shards"]["shipped/can"]["file"]).stat().st_mtime_ns == can_mtime
    assert_same_dataset(baseline, out)


def test_resume_with_a_changed_config_is_refused(baseline, tmp_path, cache, capsys):
    out = tmp_path / "run"
    shutil.copytree(baseline, out)
    config = write_run_config(tmp_path, cache, grasps={"count": 9})
    assert main(["generate", str(config), "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "grasps.count" in err and "--force" in err
    assert main(["generate", str(config), "--out", str(baseline), "--no-progress"]) == 2  # no --resume
    assert "--resume" in capsys.readouterr().err


def test_config_names_the_pipeline_config_in_place_of_the_run_configs(baseline, tmp_path, cache, capsys):
    out = tmp_path / "run"
    shutil.copytree(baseline, out)
    run = write_run_config(tmp_path, cache)
    pipeline = yaml.safe_load(run.read_text())["config"]
    same = tmp_path / "same.yaml"
    same.write_text(yaml.safe_dump(pipeline))  # the run config's own mapping, as a file: the same run
    assert main(["generate", str(run), "--out", str(out), "--resume", "--config", str(same), "--no-progress"]) == 0
    assert "2 kept, 0 run" in capsys.readouterr().out
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump({**pipeline, "force_closure": {"k": 12.0}}))
    assert main(["generate", str(run), "--out", str(out), "--resume", "--config", str(changed), "--no-progress"]) == 2
    assert "force_closure.k" in capsys.readouterr().err
    assert main(["generate", str(run), "--out", str(tmp_path / "new"), "--config", str(tmp_path / "nope.yaml"),
                 "--no-progress"]) == 2
    assert "nope.yaml" in capsys.readouterr().err and not (tmp_path / "new").exists()


@pytest.mark.parametrize("change,named", [
    ({"objectz": []}, "objectz"),
    ({"grasps": {"count": "many"}}, "grasps.count"),
    ({"objects": [{"mesh": "missing.obj"}]}, "missing.obj"),
    ({"objects": [{"shipped": "teapot"}]}, "teapot"),
    ({"graspnet": [{"root": "/nonexistent/graspnet", "scenes": [0]}]}, "/nonexistent/graspnet"),
    ({"executor": {"kind": "ray", "address": "127.0.0.1:9"}}, "executor.address"),
    ({"config": {"force_closure": {"k": -1}}}, "force_closure.k"),
])
def test_a_bad_run_config_fails_before_any_work(tmp_path, cache, capsys, change, named):
    config = write_run_config(tmp_path, cache, **change)
    out = tmp_path / "run"
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0] and "Traceback" not in err[0]
    assert not (out / "shards").exists() and not (out / "manifest.json").exists()


@pytest.mark.parametrize("change,key", [
    ({"seed": -1}, "'seed'"),
    ({"seed": 2.5}, "'seed'"),
    ({"seed": True}, "'seed'"),
    ({"objects": [{"shipped": "box", "mass": 2e4}]}, "'objects[0].mass'"),
    ({"objects": [{"shipped": "box"}, {"shipped": "can", "mass": -0.5}]}, "'objects[1].mass'"),
    ({"objects": [{"shipped": "box", "density": 2e5}]}, "'objects[0].density'"),
    ({"objects": [{"shipped": "box", "friction": 3.0}]}, "'objects[0].friction'"),
])
def test_a_bad_seed_or_object_limit_is_refused_at_load_naming_the_file_and_key(tmp_path, cache, capsys, change,
                                                                                key):
    """The run config's own seed and each object's mass (0, MAX_MASS], density and friction are
    checked when the config is loaded, not when the object's shard starts."""
    from simgrasp.errors import InputError
    from simgrasp.generate.spec import load_run

    config = write_run_config(tmp_path, cache, **change)
    with pytest.raises(InputError) as info:
        load_run(config)
    assert key in str(info.value) and str(config) in str(info.value)
    out = tmp_path / "run"
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and str(config) in err[0] and "Traceback" not in err[0]
    assert not out.exists()


def test_the_largest_mass_and_seed_zero_are_accepted(tmp_path, cache):
    from simgrasp.config import MAX_MASS
    from simgrasp.generate.spec import load_run

    run = load_run(write_run_config(tmp_path, cache, seed=0, objects=[{"shipped": "box", "mass": MAX_MASS}]))
    assert run.spec.seed == 0 and run.spec.objects[0].mass == MAX_MASS


def test_graspnet_frames_are_shards_of_a_run(tmp_path, cache):
    """A run config's graspnet entry: one shard per object of the frame, in the table frame."""
    from simgrasp.graspnet.fixture import write_fixture

    write_fixture(tmp_path / "graspnet", seed=7)
    # the fixture's labels are synthetic, not collision-checked: with the frame's table they all
    # collide, so the collision stage is off here for pairs to form
    config = write_run_config(tmp_path, cache, objects=[],
                              graspnet=[{"root": "graspnet", "scenes": [0], "annotations": [0], "camera": "kinect",
                                         "objects": [5], "density": 600.0}],
                              simulate={"trials": 0}, executor={"workers": 1},
                              config={"sdf": {"cache_dir": str(cache / "sdf")}, "collision": {"enabled": False}})
    out = tmp_path / "run"
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 0
    (shard,) = list(open_run(out))
    assert shard.id == "graspnet/scene_0000/kinect/0000/obj_005"
    assert shard.grasps.shape[1] == 17 and len(shard.pair_index) > 0
    assert not np.allclose(shard.world_T_object, np.eye(4))  # posed in the table frame
    assert np.allclose(np.linalg.norm(shard.gravity), 1.0)
