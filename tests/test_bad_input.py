"""Bad input never crashes or lies: exit 2, one line naming the input, no partial file, nothing changed.

Also: the file describes itself, a killed write leaves nothing behind, and two grippers are checked
against each other in every open/closed state.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import trimesh
import yaml
from conftest import grasp_row

from simgrasp.cli import main
from simgrasp.collision.rules import grippers_collide_any_order
from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import load_gripper
from simgrasp.gripper.placement import gripper_parts
from simgrasp.objects.model import load_mesh
from simgrasp.objects.sdf import build_sdf

REPO = Path(__file__).resolve().parents[1]


def one_line_error(capsys, code: int, *names: object) -> str:
    """Exit code 2, a single stderr line that names every given input, no traceback."""
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("simgrasp: error:"), err
    assert "Traceback" not in err
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    return lines[0]


def pairs(mesh, grasps, config, out, *extra) -> int:
    return main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config),
                 "--out", str(out), "--no-progress", "--mass", "0.3", *extra])


def test_a_mesh_in_millimetres_is_refused_with_the_scale_to_use(inputs, tmp_path, capsys):
    _, grasps, config = inputs
    big = tmp_path / "cube_mm.stl"
    trimesh.creation.box((60.0, 60.0, 60.0)).export(big)  # a 60 mm cube stored as 60 m
    out = tmp_path / "o.h5"
    line = one_line_error(capsys, pairs(big, grasps, config, out), big)
    assert "--scale 0.001" in line and "60 m across" in line
    assert not out.exists()


def test_an_sdf_grid_too_large_for_memory_names_the_spacing(inputs, tmp_path, capsys):
    mesh, grasps, _ = inputs
    config = tmp_path / "fine.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"spacing": 0.0003, "cache_dir": str(tmp_path / "cache")}}))
    out = tmp_path / "o.h5"
    line = one_line_error(capsys, pairs(mesh, grasps, config, out), mesh)
    assert "raise sdf.spacing" in line
    assert not out.exists()


def open_cylinder(tmp_path: Path) -> Path:
    """A cylinder without its top cap: one hole of 32 edges that fill_holes cannot close."""
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.08, sections=32)
    top = cyl.triangles_center[:, 2] > 0.039
    path = tmp_path / "open_cylinder.stl"
    trimesh.Trimesh(cyl.vertices, cyl.faces[~top]).export(path)
    return path


def test_repair_closes_a_small_hole(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    path = tmp_path / "holed_box.stl"
    trimesh.Trimesh(box.vertices, box.faces[1:]).export(path)  # one triangle missing
    with pytest.raises(InputError, match="1 holes .*set object.repair: true"):
        load_mesh(path)
    repaired = load_mesh(path, repair=True)
    assert repaired.is_watertight and repaired.volume == pytest.approx(0.05**3, rel=1e-6)  # STL stores float32


def test_repair_that_cannot_close_says_what_is_open(tmp_path, inputs, capsys):
    _, grasps, _ = inputs
    path = open_cylinder(tmp_path)
    config = tmp_path / "repair.yaml"
    config.write_text(yaml.safe_dump({"object": {"repair": True}, "sdf": {"cache_dir": str(tmp_path / "c")}}))
    line = one_line_error(capsys, pairs(path, grasps, config, tmp_path / "o.h5"), path)
    assert "1 holes (32 open edges)" in line and "object.repair could not close" in line
    assert "set object.repair: true" not in line


def test_a_textured_obj_loads(tmp_path):
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    uv = np.random.default_rng(0).random((len(box.vertices), 2))
    image = trimesh.visual.texture.SimpleMaterial(image=__import__("PIL.Image").Image.new("RGB", (8, 8), "red"))
    box.visual = trimesh.visual.TextureVisuals(uv=uv, material=image)
    path = tmp_path / "textured.obj"
    box.export(path)
    assert load_mesh(path).volume == pytest.approx(0.04**3, rel=1e-6)


def test_overlapping_bodies_are_merged_into_their_union(tmp_path):
    """Two convex pieces crossing each other (as VHACD writes them): the SDF is negative inside both."""
    a = trimesh.creation.box((0.08, 0.02, 0.02))
    b = trimesh.creation.box((0.02, 0.08, 0.02))
    path = tmp_path / "cross.stl"
    trimesh.util.concatenate([a, b]).export(path)
    mesh = load_mesh(path)
    assert mesh.body_count == 1
    assert mesh.volume == pytest.approx(2 * 0.08 * 0.02 * 0.02 - 0.02**3, rel=1e-6)
    sdf = build_sdf(mesh, 0.002, 0.01)
    inside = np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, -0.03, 0.0], [0.0, 0.0, 0.005]])
    phi, _ = sdf.query(inside)
    assert np.all(phi < -0.004)


def test_unwritable_out_is_refused_before_any_work(inputs, tmp_path):
    """Checked before the pipeline runs. As root, /proc is a folder nobody can create files in."""
    mesh, grasps, config = inputs
    if os.geteuid() == 0:
        locked = Path("/proc")
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o555)
    out = locked / "simgrasp-test-o.h5"
    proc = subprocess.run(
        [sys.executable, "-m", "simgrasp.cli", "pairs", "--mesh", str(mesh), "--grasps", str(grasps),
         "--config", str(config), "--mass", "0.3", "--out", str(out), "--no-progress"],
        capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "permission denied" in proc.stderr and str(out) in proc.stderr and "Traceback" not in proc.stderr
    assert "time:" not in proc.stdout  # no stage ran
    assert not out.exists()


def test_read_only_package_and_home_cache_kernels_in_a_temporary_folder(tmp_path, monkeypatch):
    """numba cannot cache beside the package or in HOME (/proc: unwritable even for root)."""
    import simgrasp.fileio.numba_cache as numba_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba_cache, "PACKAGE_DIR", Path("/proc/simgrasp"))
    monkeypatch.setattr(Path, "home", staticmethod(lambda: Path("/proc/home")))
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(numba_cache, "source_key", lambda: "0123456789abcdef")
    note = numba_cache.ensure_numba_cache()
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert folder.parent.parent == tmp_path and folder.name == "0123456789abcdef" and folder.is_dir()
    assert note is not None and "read-only" in note and str(folder) in note
    writable = tmp_path / "pkg"  # not the repository's own package: ensure_numba_cache prunes other keys
    writable.mkdir()
    monkeypatch.setattr(numba_cache, "PACKAGE_DIR", writable)
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert numba_cache.ensure_numba_cache() is None  # a writable package: no note, its own folder
    assert Path(os.environ["NUMBA_CACHE_DIR"]) == writable / "__pycache__" / "numba" / "0123456789abcdef"


def test_an_edited_source_gets_a_fresh_kernel_cache_and_the_old_one_goes(tmp_path, monkeypatch):
    """numba checks a kernel only against its own file: an edit of a file it calls must change the
    cache folder (the key digests every source), and the old folder is removed."""
    import simgrasp.fileio.numba_cache as numba_cache

    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "fast.py").write_text("from pkg.sub.dual import step\n")
    (package / "sub" / "dual.py").write_text("def step(): return 1\n")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba_cache, "PACKAGE_DIR", package)
    first = numba_cache.source_key()
    assert first == numba_cache.source_key(package) and len(first) == 16
    assert numba_cache.ensure_numba_cache() is None
    old = Path(os.environ["NUMBA_CACHE_DIR"])
    assert old == package / "__pycache__" / "numba" / first and old.is_dir()
    (old / "kernel.nbi").write_bytes(b"old machine code")
    (package / "sub" / "dual.py").write_text("def step(): return 2\n")
    assert numba_cache.source_key() != first
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    numba_cache.ensure_numba_cache()
    new = Path(os.environ["NUMBA_CACHE_DIR"])
    assert new.parent == old.parent and new != old and new.is_dir()
    assert not old.exists()


def test_kernels_cache_in_numba_cache_dir(tmp_path):
    """The folder ensure_numba_cache picks is where numba then writes its cache."""
    code = ("import numpy as np\n"
            "from simgrasp.collision.primitives import segment_segment_distance\n"
            "p, q = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]])\n"
            "print(segment_segment_distance(p, q, p + [0, 1, 0], q + [0, 1, 0])[0])\n")
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.split()[-1]) == pytest.approx(1.0)
    assert list((tmp_path / "numba").rglob("*.nbi"))


def test_numba_imported_first_still_caches_in_the_source_keyed_folder(tmp_path):
    """A user's `import numba` before simgrasp: numba has read its environment already, and a kernel
    would cache beside its own file (stale after an edit of a file it calls) unless numba reads the
    folder ensure_numba_cache picks."""
    from simgrasp.fileio.numba_cache import source_key

    code = ("import os, numba\n"
            "import simgrasp.forceclosure.dual as dual\n"
            "print(os.environ['NUMBA_CACHE_DIR'])\n"
            "print(dual.dual_batch._cache._cache_path)\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(REPO)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    folder, kernel_folder = proc.stdout.split()
    assert Path(folder).name == source_key()
    assert Path(kernel_folder).is_relative_to(folder), (folder, kernel_folder)


def test_a_config_error_names_the_config_file(inputs, tmp_path, capsys):
    mesh, grasps, _ = inputs
    config = tmp_path / "wide.yaml"
    config.write_text(yaml.safe_dump({"gripper": {"max_width": 0.5}}))
    line = one_line_error(capsys, pairs(mesh, grasps, config, tmp_path / "o.h5"), config)
    assert "gripper.max_width" in line and "<config>" not in line


def test_random_bytes_are_not_a_grasp_array(inputs, tmp_path, capsys):
    mesh, _, config = inputs
    junk = tmp_path / "junk.npy"
    junk.write_bytes(np.random.default_rng(1).bytes(4096))
    line = one_line_error(capsys, pairs(mesh, junk, config, tmp_path / "o.h5"), junk)
    assert "not an (N, 17) .npy grasp array" in line and "allow_pickle" not in line


def test_a_killed_writer_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    target = tmp_path / "out.h5"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.h5.{dead.pid}.x1y2.tmp"
    stale.write_bytes(b"half a file")
    live = tmp_path / f".out.h5.{os.getpid()}.other.tmp"  # a writer that is still running: kept
    live.write_bytes(b"in progress")
    with atomic_output(target) as tmp:
        tmp.write_bytes(b"done")
    assert target.read_bytes() == b"done"
    assert not stale.exists() and live.exists()


def test_the_file_describes_itself(inputs, tmp_path):
    mesh, grasps, config = inputs
    out = tmp_path / "box.h5"
    assert pairs(mesh, grasps, config, out) == 0
    with h5py.File(out) as h5:
        datasets: list[h5py.Dataset] = []
        h5.visititems(lambda _, node: datasets.append(node) if isinstance(node, h5py.Dataset) else None)
        assert len(datasets) >= 20
        for ds in datasets:
            assert "units" in ds.attrs, ds.name
        for name in ("grasp_jaw_status", "grasp_collision", "pairs/fc/status", "pairs/fc/quality_status",
                     "pairs/sim/outcome"):
            assert "codes" in h5[name].attrs, name
        assert "6 gripper_gripper" in h5["grasp_collision"].attrs["codes"]
        assert "5 cert_reject" in h5["pairs/fc/status"].attrs["codes"]
        assert [c.decode() if isinstance(c, bytes) else c for c in h5["grasps"].attrs["columns"]][:4] == \
            ["score", "width", "height", "depth"]
        assert len(h5["grasps"].attrs["columns"]) == 17
        assert h5["pairs/contacts"].attrs["frame"] == "object"
        stored = trimesh.Trimesh(h5["object/vertices"][()], h5["object/faces"][()], process=False)
    assert stored.volume == pytest.approx(trimesh.load(mesh).volume, rel=1e-9)


def test_sim_refuses_a_replaced_mesh_and_runs_from_the_stored_one(inputs, tmp_path, capsys):
    mesh, grasps, config = inputs
    out = tmp_path / "box.h5"
    assert pairs(mesh, grasps, config, out) == 0
    before = out.read_bytes()
    trimesh.creation.box((0.05, 0.05, 0.05)).export(mesh)  # another object at the same path
    capsys.readouterr()
    line = one_line_error(capsys, main(["sim", str(out), "--select", "1", "--no-progress"]), out, mesh)
    assert "changed since" in line
    assert out.read_bytes() == before
    mesh.unlink()  # the original is gone: the file carries its own mesh
    assert main(["sim", str(out), "--select", "1", "--no-progress"]) == 0
    with h5py.File(out) as h5:
        assert h5["pairs/sim/outcome"][0] in (0, 1)


def crossing_grippers() -> tuple[Grasps, float, float]:
    """Two grasps whose fingers interleave while open and overlap once either gripper closes.

    Grasp A at the origin approaches along +x; grasp B faces it (approach −x) with its fingertips over
    A's (over 5 of their 6 cm), shifted along y so that B's first finger sits where A's second finger ends up when A closes
    to a 2 cm gap, and A's second finger between B's two.
    """
    g = load_gripper()
    th, length = g.fingers.thickness, g.fingers.length
    open_gap, closed_gap, depth = 0.08, 0.02, 0.02
    shift = (open_gap / 2 + th / 2) + (closed_gap / 2 + th / 2)
    a = grasp_row([0, 0, 0], [1, 0, 0], [0, 1, 0], open_gap, depth)
    overlap = length - 0.01  # B's fingertips reach 1 cm short of A's palm and A's of B's
    b = grasp_row([2 * depth - overlap, shift, 0], [-1, 0, 0], [0, -1, 0], open_gap, depth)
    return Grasps(np.stack([a, b])), open_gap, closed_gap


def test_two_grippers_that_overlap_only_once_closed_are_rejected():
    grasps, open_gap, closed_gap = crossing_grippers()
    g = load_gripper()
    opened = gripper_parts(grasps, g, 0.0, np.full(2, open_gap))
    closed = gripper_parts(grasps, g, 0.0, np.full(2, closed_gap))
    index = np.array([[0, 1]])
    assert not grippers_collide_any_order(opened, None, index, 0.0)[0]  # open: the old check passed it
    assert grippers_collide_any_order(opened, closed, index, 0.0)[0]
    # and each mixed state alone: A closed against B open, A open against B closed
    for a_closed in (True, False):
        mixed = gripper_parts(grasps, g, 0.0, np.array([closed_gap, open_gap] if a_closed else [open_gap, closed_gap]))
        assert grippers_collide_any_order(mixed, None, index, 0.0)[0]


def children_of(pid: int) -> list[int]:
    """Live (not zombie) processes whose parent is `pid`, from /proc."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture
def busy_file(tmp_path, tall_box):
    """A tall box with eight face grasps along its height: enough pairs for two workers to be busy."""
    mesh = tmp_path / "box.stl"
    tall_box.export(mesh)
    rows = [grasp_row([0, 0, z], [0, 1, 0] if i % 2 else [1, 0, 0], [1, 0, 0] if i % 2 else [0, 1, 0], 0.07)
            for i, z in enumerate(np.linspace(-0.08, 0.08, 8))]
    grasps = tmp_path / "grasps.npy"
    Grasps(np.stack(rows)).save(grasps)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "sdf")},
                                      "coacd": {"cache_dir": str(tmp_path / "coacd")}, "sim": {"workers": 2}}))
    out = tmp_path / "box.h5"
    assert pairs(mesh, grasps, config, out) == 0
    with h5py.File(out) as h5:
        assert len(h5["pairs/index"]) >= 6
    return out


def start_sim(path: Path) -> tuple[subprocess.Popen, list[int]]:
    """`simgrasp sim` in its own session, once both of its workers run."""
    # SIGINT at its default in the child, as in a terminal: an earlier test of this process may leave
    # it ignored (e.g. a local Ray instance), and an ignored SIGINT is inherited through exec
    proc = subprocess.Popen([sys.executable, "-m", "simgrasp.cli", "sim", str(path), "--select", "all", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for _ in range(600):
        workers = children_of(proc.pid)
        if len(workers) >= 2:
            return proc, workers
        assert proc.poll() is None, proc.communicate()
        __import__("time").sleep(0.1)
    proc.kill()
    raise AssertionError("the sim never started two workers")


def wait_gone(pids: list[int], seconds: float = 10.0) -> list[int]:
    for _ in range(int(seconds / 0.1)):
        left = [p for p in pids if alive(p)]
        if not left:
            return []
        __import__("time").sleep(0.1)
    return left


def test_kill_9_of_sim_leaves_no_worker_alive(busy_file):
    before = busy_file.read_bytes()
    proc, workers = start_sim(busy_file)
    os.kill(proc.pid, 9)
    proc.wait(timeout=10)
    assert wait_gone(workers) == []
    assert busy_file.read_bytes() == before


def test_ctrl_c_of_sim_exits_130_and_keeps_the_file(busy_file):
    before = busy_file.read_bytes()
    # up to three tries: on a loaded machine the interrupt has once arrived where the run did not see
    # it and the run completed (exit 0, trials written); a run that ignored Ctrl-C fails all three
    for _ in range(3):
        busy_file.write_bytes(before)
        proc, workers = start_sim(busy_file)
        os.killpg(proc.pid, 2)  # SIGINT to the process group, as a terminal's Ctrl-C
        _, err = proc.communicate(timeout=60)
        if proc.returncode != 0:
            break
    assert proc.returncode == 130 and "interrupted" in err, (proc.returncode, err)
    # the workers leave Ctrl-C to the run: none prints a KeyboardInterrupt of its own, nor the run one
    # of a pool interrupted while it started its processes
    assert "Traceback" not in err, err
    assert wait_gone(workers) == []
    assert busy_file.read_bytes() == before
    assert not list(busy_file.parent.glob(".box.h5.*.tmp"))


# --- a user's issue: bad values refused where they are read, before any work (exit 2, one line) ---

# the pipeline with no kernel to compile: the reference solver, no collision checks
FAST = {"force_closure": {"solver": "reference", "quality": False}, "collision": {"enabled": False}}


def fast_config(folder: Path, name: str = "fast.yaml", **sections: object) -> Path:
    """A config whose pipeline runs in seconds (reference solver, no collision checks), with a private SDF cache."""
    data: dict = {"sdf": {"cache_dir": str(folder / "sdf")}, **FAST}
    for key, values in sections.items():
        data[key] = {**data.get(key, {}), **values} if isinstance(values, dict) else values
    path = folder / name
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def stored(tmp_path_factory) -> dict[str, Path]:
    """One `simgrasp pairs` run of the box with its two grasps (and its verdict recordings), for the
    tests to copy and damage."""
    folder = tmp_path_factory.mktemp("stored")
    mesh = folder / "box.stl"
    trimesh.creation.box(extents=(0.06, 0.06, 0.20)).export(mesh)
    grasps = folder / "grasps.npy"
    Grasps(np.stack([grasp_row([0, 0, 0.05], [0, 1, 0], [1, 0, 0], 0.07, score=0.9),
                     grasp_row([0, 0, -0.05], [1, 0, 0], [0, 1, 0], 0.07, score=0.8)])).save(grasps)
    config = fast_config(folder)
    out = folder / "box.h5"
    assert pairs(mesh, grasps, config, out, "--record", str(folder / "rec"), "--record-select", "all") == 0
    return {"mesh": mesh, "grasps": grasps, "config": config, "file": out, "rec": folder / "rec"}


def test_a_negative_seed_on_the_command_line_is_refused_before_any_work(stored, tmp_path, capsys):
    out = tmp_path / "g.npy"
    code = main(["sample", "--mesh", str(stored["mesh"]), "--out", str(out), "--seed", "-1",
                 "--config", str(stored["config"]), "--no-progress"])
    line = one_line_error(capsys, code, "--seed")
    assert "non-negative integer, got -1" in line and not out.exists()
    with pytest.raises(SystemExit) as done:  # not an integer: argparse refuses it, exit 2
        main(["sample", "--mesh", str(stored["mesh"]), "--out", str(out), "--seed", "1.5", "--no-progress"])
    assert done.value.code == 2 and "--seed: invalid int value: '1.5'" in capsys.readouterr().err


@pytest.mark.parametrize("seed,message", [(-1, "'seed' must be a non-negative integer, got -1"),
                                          (1.5, "'seed' must be an integer, got 1.5")])
def test_a_config_seed_that_is_negative_or_not_an_integer_is_refused(stored, tmp_path, capsys, seed, message):
    config = fast_config(tmp_path, seed=seed)
    out = tmp_path / "o.h5"
    line = one_line_error(capsys, pairs(stored["mesh"], stored["grasps"], config, out), config)
    assert message in line and not out.exists()


@pytest.mark.parametrize("extra,message", [
    (["--mass", "1e308"], "--mass must be > 0 and at most 10000 kg, got 1e+308"),
    (["--mass", "20000"], "--mass must be > 0 and at most 10000 kg"),
    (["--mass", "nan"], "--mass must be > 0 and at most 10000 kg, got nan"),
    (["--density", "1e6"], "--density must be > 0 and at most 100000 kg/m^3, got 1e+06"),
])
def test_a_mass_or_density_beyond_its_limit_is_refused_before_any_work(stored, tmp_path, capsys, extra, message):
    out = tmp_path / "o.h5"
    code = main(["pairs", "--mesh", str(stored["mesh"]), "--grasps", str(stored["grasps"]), "--config",
                 str(stored["config"]), "--out", str(out), "--no-progress", *extra])
    line = one_line_error(capsys, code, extra[0])
    assert message in line and not out.exists()
    assert "time:" not in capsys.readouterr().out  # no stage ran


def test_a_config_density_and_a_load_that_overflows_are_refused(stored, tmp_path, capsys, cfg, tall_box):
    import dataclasses

    from simgrasp.objects.model import make_object

    config = fast_config(tmp_path, object={"density": 1e6})
    line = one_line_error(capsys, pairs(stored["mesh"], stored["grasps"], config, tmp_path / "o.h5"), config)
    assert "'object.density' must be in (0, 100000] kg/m^3, got 1000000.0" in line
    # the common path of --mass, --density and a run config's objects[].mass: make_object
    with pytest.raises(InputError, match="box.stl: mass must be > 0 and at most 10000 kg, got 1e"):
        make_object(tall_box, cfg, mesh_path="box.stl", mass=1e308)
    huge_k = dataclasses.replace(cfg, force_closure=dataclasses.replace(cfg.force_closure, k=1e305))
    with pytest.raises(InputError, match=r"box.stl: the load k \* m \* g = 1e\+305 x 10000 kg .* not a finite"):
        make_object(tall_box, huge_k, mesh_path="box.stl", mass=1e4)


@pytest.mark.parametrize("friction,accepted", [(50.0, False), (2.5, False), (0.0, False), (2.0, True), (0.35, True)])
def test_friction_is_bounded_to_0_2(tmp_path, cfg, tall_box, friction, accepted):
    import dataclasses

    from simgrasp.config import load_config
    from simgrasp.objects.model import make_object

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"object": {"friction": friction}}))
    per_object = dataclasses.replace(cfg, object=dataclasses.replace(cfg.object, friction=friction))
    if accepted:
        assert load_config(path).object.friction == friction
        assert make_object(tall_box, per_object, mass=0.3).friction == friction
        return
    with pytest.raises(InputError, match=rf"c.yaml: 'object.friction' must be in \(0, 2\], got {friction}"):
        load_config(path)
    # a run config's objects[].friction and a shipped object's own reach make_object through the config
    with pytest.raises(InputError, match=r"box.stl: friction \(object.friction\) must be in \(0, 2\]"):
        make_object(tall_box, per_object, mesh_path="box.stl", mass=0.3)


@pytest.mark.parametrize("key,value,message", [
    ("resolution", 0, ">= 100, got 0"),
    ("resolution", 99, ">= 100, got 99"),
    ("mcts_iterations", -1, ">= 10, got -1"),
    ("mcts_iterations", 1, ">= 10, got 1"),
    ("max_ch_vertex", 0, ">= 4, got 0"),
    ("max_ch_vertex", 3, ">= 4, got 3"),
    ("preprocess_resolution", 4, ">= 20, got 4"),
    ("max_convex_hull", -5, ">= 1, or -1 for no limit, got -5"),
    ("max_convex_hull", 0, ">= 1, or -1 for no limit, got 0"),
])
def test_coacd_settings_that_hang_abort_or_mean_nothing_are_refused(tmp_path, key, value, message):
    from simgrasp.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"coacd": {key: value}}))
    with pytest.raises(InputError, match=rf"c.yaml: 'coacd.{key}' must be {message}"):
        load_config(path)


def test_coacd_limits_keep_the_documented_values(tmp_path):
    from simgrasp.config import load_config

    path = tmp_path / "c.yaml"
    for settings in ({"max_convex_hull": -1}, {"max_convex_hull": 1, "resolution": 100, "mcts_iterations": 10,
                                               "max_ch_vertex": 4, "preprocess_resolution": 20}):
        path.write_text(yaml.safe_dump({"coacd": settings}))
        assert all(getattr(load_config(path).coacd, k) == v for k, v in settings.items())


def damaged_copy(stored: dict[str, Path], folder: Path, damage: str, simulated: bool = False) -> Path:
    """A copy of the stored file with one defect; `simulated`: every pair's trial stored as held,
    with the file's own trial config, so `simgrasp sim` has nothing new to simulate."""
    from simgrasp.sim.run import stored_config, trial_config

    path = folder / "damaged.h5"
    path.write_bytes(stored["file"].read_bytes())
    with h5py.File(path, "r+") as h5:
        if simulated:
            h5["pairs/sim/outcome"][...] = 1
            h5["pairs/sim"].attrs["trial_config"] = trial_config(stored_config(path))
        if damage == "mass":
            h5["object/mass"][()] = -1.0
        elif damage == "index":
            h5["pairs/index"][0] = [0, 99]
        elif damage in ("passed", "outcome"):
            name = {"passed": "pairs/fc/passed", "outcome": "pairs/sim/outcome"}[damage]
            values = h5[name][()]
            del h5[name]
            h5[name] = np.concatenate([values, values])
    return path


@pytest.mark.parametrize("damage,message", [("mass", "/object/mass must be a positive number, got -1.0"),
                                            ("index", "/pairs/index must hold rows of /grasps (0..1)")])
def test_sim_refuses_a_damaged_file_even_with_nothing_new_to_simulate(stored, tmp_path, capsys, damage, message):
    path = damaged_copy(stored, tmp_path, damage, simulated=True)
    before = path.read_bytes()
    line = one_line_error(capsys, main(["sim", str(path), "--select", "all", "--no-progress"]), path)
    assert message in line and path.read_bytes() == before


@pytest.mark.parametrize("damage,message", [
    ("mass", "/object/mass must be a positive number, got -1.0"),
    ("index", "/pairs/index must hold rows of /grasps (0..1), got 0..99"),
    ("passed", "/pairs/fc/passed has 2 values, /pairs/index 1 rows"),
    ("outcome", "/pairs/sim/outcome has 2 values, /pairs/index 1 rows"),
])
def test_report_refuses_a_damaged_file(stored, tmp_path, capsys, damage, message):
    path = damaged_copy(stored, tmp_path, damage, simulated=True)
    out = tmp_path / "report"
    line = one_line_error(capsys, main(["report", str(path), "--out", str(out), "--no-render"]), path)
    assert message in line and not out.exists()


def damaged_recording(stored: dict[str, Path], folder: Path, suffix: str, damage: str) -> Path:
    path = folder / f"{damage}{suffix}"
    if damage == "garbage":
        path.write_bytes(np.random.default_rng(3).bytes(3000))
    else:  # the first half of a verdict recording `pairs --record` wrote
        whole = (stored["rec"] / f"verdict_000000{suffix}").read_bytes()
        path.write_bytes(whole[: len(whole) // 2] if damage == "half" else whole[:200])
    return path


@pytest.mark.parametrize("suffix,damage,message", [
    (".mcap", "garbage", "cannot read it as an MCAP recording: damaged, truncated or another format (InvalidMagic"),
    (".mcap", "half", "cannot read it as an MCAP recording"),
    (".rrd", "garbage", "cannot read it as a rerun recording: damaged, truncated or another format (RuntimeError"),
    (".rrd", "cut", "this rerun recording has no footer: it was cut off while written (truncated)"),
    (".rrd", "half", "this rerun recording has no footer"),
])
def test_replay_of_a_damaged_recording_is_one_line_naming_it(stored, tmp_path, suffix, damage, message):
    """In a real process: rerun's warnings (Python's and its Rust log) would reach the terminal."""
    path = damaged_recording(stored, tmp_path, suffix, damage)
    proc = subprocess.run([sys.executable, "-m", "simgrasp.cli", "replay", str(path), "--print"], capture_output=True,
                          text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"simgrasp: error: {path}: ") and message in lines[0], lines[0]
    assert proc.stdout == ""


def test_replay_still_describes_an_intact_recording(stored, capsys):
    for suffix in (".mcap", ".rrd"):
        path = stored["rec"] / f"verdict_000000{suffix}"
        assert main(["replay", str(path), "--print"]) == 0
        out = capsys.readouterr()
        assert f"{path}: pair 0, analytic" in out.out and out.err == ""


def make_unreadable(monkeypatch, target: Path) -> None:
    """Opening `target` raises PermissionError, as a chmod 000 file does for any user but root (the
    tests run as root, who reads it anyway): through open() (trimesh) and Path.open (read_text/read_bytes)."""
    import builtins
    import pathlib

    target.chmod(0)
    denied = str(target.resolve())

    def guarded(real):
        def opener(file, *args, **kwargs):
            if isinstance(file, (str, os.PathLike)) and os.path.realpath(file) == denied:
                raise PermissionError(13, "Permission denied", str(file))
            return real(file, *args, **kwargs)
        return opener

    monkeypatch.setattr(builtins, "open", guarded(builtins.open))
    monkeypatch.setattr(pathlib.Path, "open", guarded(pathlib.Path.open))


@pytest.mark.parametrize("which,cache", [("config", True), ("mesh", True), ("mesh", False)])
def test_an_unreadable_mesh_or_config_is_refused_naming_it(stored, tmp_path, capsys, monkeypatch, which, cache):
    mesh = tmp_path / "box.stl"
    mesh.write_bytes(stored["mesh"].read_bytes())
    config = fast_config(tmp_path, sdf={"cache_dir": str(tmp_path / "sdf") if cache else ""})
    target = mesh if which == "mesh" else config
    make_unreadable(monkeypatch, target)
    out = tmp_path / "o.h5"
    line = one_line_error(capsys, pairs(mesh, stored["grasps"], config, out), target)
    assert f"cannot read {which} file (Permission denied)" in line and not out.exists()


def test_a_config_that_is_not_text_is_refused_naming_it(tmp_path):
    from simgrasp.config import load_config

    path = tmp_path / "c.yaml"
    path.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(InputError, match="c.yaml: config file is not UTF-8 text"):
        load_config(path)
