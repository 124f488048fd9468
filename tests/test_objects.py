"""The shipped object set: closed solids of the stated size, mass and thin parts, reproducible."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from conftest import load_script

from simgrasp.errors import InputError
from simgrasp.objects.sdf import build_sdf
from simgrasp.objects.shipped import load_shipped, objects_dir, read_metadata, shipped_objects

ROOT = Path(__file__).resolve().parents[1]
OBJECTS = ROOT / "models" / "objects"
NAMES = sorted(p.name for p in OBJECTS.iterdir() if (p / "metadata.yaml").is_file())
REQUIRED = {"name", "mesh", "mass", "density", "friction", "license", "extents", "volume", "thin_features"}


def _meta(name: str) -> dict:
    return yaml.safe_load((OBJECTS / name / "metadata.yaml").read_text())


def _plain_mesh(name: str) -> trimesh.Trimesh:
    """The committed file, read by trimesh alone (no simgrasp code)."""
    return trimesh.load(OBJECTS / name / _meta(name)["mesh"], force="mesh")


def _first_chord(mesh: trimesh.Trimesh, origin, direction) -> tuple[float, float]:
    """Entry and exit distance of the first solid segment along a ray."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    locs, _, _ = mesh.ray.intersects_location([o], [d], multiple_hits=True)
    s = np.unique(np.round((locs - o) @ d, 9))
    assert s.size >= 2, "probe ray does not cross the part"
    return float(s[0]), float(s[1])


def test_the_set_has_the_required_kinds():
    assert len(NAMES) >= 8
    assert {"mug", "bottle", "can", "box", "bowl", "banana", "drill"} <= set(NAMES)
    assert {"hammer", "spatula"} & set(NAMES)
    assert shipped_objects() == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_object_is_a_closed_solid_of_household_size_and_mass(name):
    meta = _meta(name)
    assert REQUIRED <= set(meta), REQUIRED - set(meta)
    assert meta["name"] == name and meta["license"] == "MIT"
    mesh = _plain_mesh(name)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.split(only_watertight=False)) == 1  # one piece
    assert 0.03 <= mesh.extents.max() <= 0.20  # metres, 3-20 cm
    assert np.allclose(mesh.extents, meta["extents"], atol=1e-6)
    assert 12 <= len(mesh.faces) <= 5000
    assert np.isclose(mesh.volume, meta["volume"], rtol=1e-4)
    # mass: the stated one, equal to density x volume, in a household range
    assert 0.02 <= meta["mass"] <= 1.0
    assert np.isclose(meta["mass"], meta["density"] * mesh.volume, rtol=2e-3)
    assert 0.1 <= meta["friction"] <= 1.0
    assert abs(mesh.bounds[0, 2]) < 1e-9  # rests on z = 0


@pytest.mark.parametrize("name", NAMES)
def test_stated_thin_parts_have_the_stated_thickness(name):
    mesh = _plain_mesh(name)
    for feature in _meta(name)["thin_features"]:
        enter, leave = _first_chord(mesh, feature["probe_origin"], feature["probe_direction"])
        assert abs((leave - enter) - feature["thickness"]) <= 0.001, feature["name"]


def test_the_hard_parts_are_really_thin():
    """The mug handle 8-10 mm, mug and bowl walls 3-4 mm, the spatula blade and the can rim under 3 mm."""
    def thickness(name: str, part: str) -> float:
        f = next(f for f in _meta(name)["thin_features"] if f["name"] == part)
        enter, leave = _first_chord(_plain_mesh(name), f["probe_origin"], f["probe_direction"])
        return leave - enter

    assert 0.008 <= thickness("mug", "handle") <= 0.010
    assert 0.003 <= thickness("mug", "wall") <= 0.004
    assert 0.003 <= thickness("bowl", "wall at the rim") <= 0.004
    assert thickness("spatula", "blade") <= 0.003
    assert thickness("can", "rim") <= 0.003
    # the mug is open at the top: a ray down the axis meets the bottom first, 9 cm below the rim
    enter, _ = _first_chord(_plain_mesh("mug"), [0, 0, 0.2], [0, 0, -1])
    assert enter > 0.2 - 0.095 + 0.08
    # and its handle is a loop: genus 1
    assert _plain_mesh("mug").euler_number == 0


@pytest.mark.parametrize("name", ["mug", "bowl"])
def test_the_sdf_resolves_the_thin_walls(name):
    """At the default 2 mm spacing, the middle of each thin part is inside (φ < 0)."""
    mesh, meta = load_shipped(name)
    sdf = build_sdf(mesh, 0.002, 0.01)
    for f in meta.thin_features:
        enter, leave = _first_chord(mesh, f.probe_origin, f.probe_direction)
        mid = f.probe_origin + 0.5 * (enter + leave) * f.probe_direction
        phi, _ = sdf.query(mid[None])
        assert phi[0] < 0, f.name


def test_load_shipped_gives_the_file_and_its_metadata():
    mesh, meta = load_shipped("mug")
    plain = _plain_mesh("mug")
    assert np.isclose(mesh.volume, plain.volume) and len(mesh.faces) == len(plain.faces)
    assert meta.name == "mug" and meta.license == "MIT" and meta.mass == _meta("mug")["mass"]
    assert meta.mesh_path == OBJECTS / "mug" / "mug.obj"
    with pytest.raises(InputError, match="no shipped object 'teapot'"):
        load_shipped("teapot")


def test_models_folder_can_be_overridden(tmp_path, monkeypatch):
    shutil.copytree(OBJECTS / "can", tmp_path / "objects" / "can")
    monkeypatch.setenv("SIMGRASP_MODELS", str(tmp_path))
    assert objects_dir() == tmp_path / "objects"
    assert shipped_objects() == ["can"]
    assert read_metadata("can").mesh_path == tmp_path / "objects" / "can" / "can.obj"
    mesh, _ = load_shipped("can")
    assert mesh.is_watertight


def _make_objects_module():
    return load_script("make_objects")


def test_regenerating_gives_the_committed_files():
    make_objects = _make_objects_module()
    for name in ("can", "box"):
        mesh, meta = make_objects.build(name)
        assert make_objects.obj_text(mesh) == (OBJECTS / name / f"{name}.obj").read_text()
        assert meta == _meta(name)
