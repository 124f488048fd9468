"""CLI contract: the schema on success; exit 2, one line, no output file on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest
import trimesh
import yaml
from conftest import grasp_row

from simgrasp.cli import main
from simgrasp.config import Config, load_config
from simgrasp.errors import InputError
from simgrasp.grasps.array import Grasps, load_grasps


def run_pairs_cli(mesh, grasps, config, out, *extra):
    return main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config),
                 "--out", str(out), "--no-progress", *extra])


def test_pairs_writes_the_schema(inputs, tmp_path, capsys):
    mesh, grasps, config = inputs
    out = tmp_path / "out" / "box.h5"
    assert run_pairs_cli(mesh, grasps, config, out, "--mass", "0.3") == 0
    assert "wrote" in capsys.readouterr().out
    with h5py.File(out) as h5:
        for key in ("schema_version", "simgrasp_version", "config", "source"):
            assert key in h5.attrs
        assert yaml.safe_load(h5.attrs["config"])["force_closure"]["k"] == 10.0
        assert h5["object/mass"][()] == pytest.approx(0.3)
        assert h5["object/com"].shape == (3,) and h5["object/inertia"].shape == (3, 3)
        assert np.allclose(h5["object/gravity"][()], [0, 0, -1])
        assert h5["grasps"].shape == (2, 17)
        assert h5["pairs/index"].dtype == np.int32 and h5["pairs/index"].shape == (1, 2)
        assert h5["pairs/contacts"].shape == (1, 4, 3) and h5["pairs/normals"].shape == (1, 4, 3)
        assert h5["pairs/fc/passed"][()].tolist() == [True]
        assert h5["pairs/fc/forces"].shape == (1, 4, 3) and h5["pairs/fc/status"].dtype == np.uint8
        assert h5["pairs/sim/outcome"][()].tolist() == [-1]
        assert h5["stats"].attrs["fc_passed"] == 1 and h5["stats"].attrs["grasps_in"] == 2
        # the inertia of a 6 x 6 x 20 cm box of 0.3 kg, by hand
        ixx = 0.3 * (0.06**2 + 0.2**2) / 12
        assert h5["object/inertia"][0, 0] == pytest.approx(ixx, rel=1e-5)


def test_density_gives_mass_from_volume(inputs, tmp_path):
    mesh, grasps, config = inputs
    out = tmp_path / "d.h5"
    assert run_pairs_cli(mesh, grasps, config, out, "--density", "1000") == 0
    with h5py.File(out) as h5:
        assert h5["object/mass"][()] == pytest.approx(1000 * 0.06 * 0.06 * 0.2, rel=1e-6)  # STL is float32


def bad_case(tmp_path, inputs, kind):
    mesh, grasps, config = inputs
    arr = np.load(grasps)
    if kind == "truncated":
        bad = tmp_path / "trunc.npy"
        bad.write_bytes(grasps.read_bytes()[:100])
        return mesh, bad, "trunc.npy"
    if kind == "nan":
        arr[1, 14] = np.nan
        bad = tmp_path / "nan.npy"
        np.save(bad, arr)
        return mesh, bad, "row 1: non-finite"
    if kind == "rotation":
        arr[0, 4:13] *= 1.01
        bad = tmp_path / "rot.npy"
        np.save(bad, arr)
        return mesh, bad, "row 0: rotation is not orthonormal"
    if kind == "missing_mesh":
        return tmp_path / "nope.obj", grasps, "nope.obj: mesh file not found"
    if kind == "open_mesh":
        box = trimesh.creation.box(extents=(0.06, 0.06, 0.2))
        box.update_faces(np.arange(len(box.faces)) != 0)
        bad = tmp_path / "open.stl"
        box.export(bad)
        return bad, grasps, "open.stl: mesh is not watertight"
    if kind == "flat_mesh":
        verts = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], float)
        faces = np.array([[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]])
        bad = tmp_path / "flat.obj"
        trimesh.Trimesh(verts, faces, process=False).export(bad)
        return bad, grasps, "flat.obj"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["truncated", "nan", "rotation", "missing_mesh", "open_mesh", "flat_mesh"])
def test_bad_input_exits_2_without_output(kind, inputs, tmp_path, capsys):
    mesh, grasps, expect = bad_case(tmp_path, inputs, kind)
    out = tmp_path / "out.h5"
    code = run_pairs_cli(mesh, grasps, inputs[2], out)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and expect in err and "Traceback" not in err
    assert not out.exists()
    assert not list(tmp_path.glob(".out.h5*"))


def test_bad_input_from_a_real_process_has_no_traceback(inputs, tmp_path):
    mesh, grasps, config = inputs
    out = tmp_path / "x.h5"
    proc = subprocess.run([sys.executable, "-m", "simgrasp.cli", "pairs", "--mesh", str(tmp_path / "missing.ply"),
                           "--grasps", str(grasps), "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("simgrasp: error:") and "missing.ply" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


@pytest.mark.parametrize("column,value,message", [
    (1, 0.0, "width must be > 0"),
    (1, 0.2, "width exceeds the gripper's maximum"),
    (3, -0.01, "depth must be >= 0"),
    (16, 1.5, "object id is not an integer"),
])
def test_grasp_validation_names_file_and_row(tmp_path, column, value, message):
    rows = np.stack([grasp_row([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.05)] * 3)
    rows[2, column] = value
    path = tmp_path / "g.npy"
    np.save(path, rows)
    with pytest.raises(InputError, match=f"g.npy: row 2: {message}"):
        load_grasps(path, 0.1)


def test_reflection_is_rejected(tmp_path):
    row = grasp_row([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.05)
    row[4:13] = np.diag([1.0, 1.0, -1.0]).reshape(9)
    path = tmp_path / "g.npy"
    np.save(path, row[None])
    with pytest.raises(InputError, match="row 0: rotation has det"):
        load_grasps(path, 0.1)


def test_grasps_of_several_objects_are_refused_for_one_mesh(inputs, tmp_path, capsys):
    mesh, grasps, config = inputs
    arr = np.load(grasps)
    arr[1, 16] = 7
    mixed = tmp_path / "mixed.npy"
    np.save(mixed, arr)
    out = tmp_path / "m.h5"
    assert run_pairs_cli(mesh, mixed, config, out) == 2
    assert "mixed.npy: grasps of 2 objects" in capsys.readouterr().err and not out.exists()


def test_wrong_shape_is_rejected(tmp_path):
    path = tmp_path / "g.npy"
    np.save(path, np.zeros((4, 16)))
    with pytest.raises(InputError, match=r"shape \(N, 17\)"):
        load_grasps(path, 0.1)


def test_grasps_round_trip_like_graspgroup(tmp_path, perpendicular_pair):
    path = tmp_path / "g.npy"
    perpendicular_pair.save(path)
    raw = np.load(path)
    assert raw.shape == (2, 17) and np.array_equal(raw, perpendicular_pair.array)
    assert np.array_equal(load_grasps(path, 0.1).array, perpendicular_pair.array)
    assert isinstance(load_grasps(path, 0.1), Grasps)


def test_default_yaml_documents_exactly_the_defaults():
    """The compiled defaults are the source of truth; configs/default.yaml lists each with its value."""
    from pathlib import Path

    from simgrasp.config import flatten

    path = Path(__file__).resolve().parents[1] / "configs" / "default.yaml"
    in_yaml = flatten(yaml.safe_load(path.read_text()))
    compiled = flatten(Config().to_dict())
    assert sorted(set(compiled) - set(in_yaml)) == [], "keys with a default that default.yaml does not list"
    assert sorted(set(in_yaml) - set(compiled)) == [], "keys in default.yaml that Config does not have"
    differ = [f"{key}: yaml {in_yaml[key]!r}, compiled {compiled[key]!r}" for key in compiled
              if not (in_yaml[key] == compiled[key] and type(in_yaml[key]) is type(compiled[key]))]
    assert differ == []
    assert load_config(path) == Config()


def test_a_config_that_sets_the_friction_wins_over_each_shipped_object(tmp_path, capsys):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}, "object": {"friction": 0.55}}))
    assert main(["demo", "--out", str(tmp_path / "run"), "--config", str(config), "--grasps", "10",
                 "--objects", "box", "--sim", "0", "--no-progress"]) == 0
    assert "object.friction 0.55 from the config, for every object" in capsys.readouterr().out
    with h5py.File(tmp_path / "run" / "shards" / "shipped__box.h5") as h5:
        assert h5["object/friction"][()] == 0.55
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}}))
    assert main(["demo", "--out", str(tmp_path / "run2"), "--config", str(config), "--grasps", "10",
                 "--objects", "box", "--sim", "0", "--no-progress"]) == 0
    assert "from the config" not in capsys.readouterr().out
    with h5py.File(tmp_path / "run2" / "shards" / "shipped__box.h5") as h5:
        assert h5["object/friction"][()] == 0.4  # the box's own, from its metadata


def test_tiny_masses_keep_their_digits():
    from simgrasp.summary import format_mass

    assert format_mass(2.5e-5) == "2.5e-05 kg" and format_mass(0.2534) == "0.2534 kg" and format_mass(1.0) == "1 kg"


def test_unknown_config_key_is_an_input_error(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("force_closure:\n  mu: 0.4\n")
    with pytest.raises(InputError, match="unknown config key 'force_closure.mu'"):
        load_config(path)


def test_demo_runs_end_to_end(tmp_path, capsys):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}}))
    run = tmp_path / "run"
    argv = ["demo", "--out", str(run), "--config", str(config), "--grasps", "30", "--objects", "box,mug",
            "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    last = out.rstrip().splitlines()
    assert "2 of 2 shards done (0 kept, 2 run)" in out
    assert "demo: 32 pairs simulated" in out and last[-2].strip().startswith("agreement ")
    assert last[-1].startswith("report: ")  # the report comes last
    assert "kept by distance" in out and "removed by collision" in out
    manifest = json.loads((run / "manifest.json").read_text())
    assert sorted(manifest["shards"]) == ["shipped/box", "shipped/mug"]  # --objects: no composed scenes
    for name in ("box", "mug"):
        assert load_grasps(run / "grasps" / f"{name}_grasps.npy", 0.1).array.shape == (30, 17)
        with h5py.File(run / "shards" / f"shipped__{name}.h5") as h5:
            assert h5["stats"].attrs["fc_input"] > 0 and h5["stats"].attrs["sim_run"] == 16
            assert h5["pairs/fc/passed"].shape == h5["pairs/fc/loss"].shape
            assert h5["object"].attrs["name"] == name
    assert main(argv) == 0  # again: the run is resumed, nothing is recomputed
    assert "2 of 2 shards done (2 kept, 0 run)" in capsys.readouterr().out
    assert main(["demo", "--out", str(tmp_path / "run2"), "--objects", "teapot"]) == 2
    assert "unknown object 'teapot'" in capsys.readouterr().err


def test_output_paths_are_checked_before_any_work(inputs, tmp_path, capsys):
    mesh, grasps, config = inputs
    a_dir = tmp_path / "outdir"
    a_dir.mkdir()
    assert run_pairs_cli(mesh, grasps, config, a_dir) == 2
    assert "output is a directory" in capsys.readouterr().err
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert run_pairs_cli(mesh, grasps, config, a_file / "x.h5") == 2
    assert "it is a file" in capsys.readouterr().err
    assert main(["demo", "--out", str(a_file), "--no-progress"]) == 2
    assert "output directory exists as a file" in capsys.readouterr().err


def test_config_numbers_without_a_dot_and_non_finite_values(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("force_closure:\n  eps: 1e-6\n")
    assert load_config(path).force_closure.eps == 1e-6
    path.write_text("pairing:\n  alpha: .inf\n")
    with pytest.raises(InputError, match="'pairing.alpha' must be finite"):
        load_config(path)
    path.write_text("sdf:\n  padding: -0.01\n")
    with pytest.raises(InputError, match="'sdf.padding' must be >= 0"):
        load_config(path)


def test_complex_grasp_arrays_are_refused(tmp_path):
    path = tmp_path / "c.npy"
    np.save(path, np.zeros((2, 17), dtype=np.complex128))
    with pytest.raises(InputError, match="must be real numbers"):
        load_grasps(path, 0.1)


def test_outputs_get_the_usual_file_permissions(inputs, tmp_path):
    import os
    import stat

    mesh, grasps, config = inputs
    out = tmp_path / "perm.h5"
    assert run_pairs_cli(mesh, grasps, config, out) == 0
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
