"""The checked-mesh cache (`objects.model.load_solid`): the same solid as trimesh gives, read back
without importing trimesh, rebuilt when the file, the scale or the entry changes."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh
import yaml

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.objects.model import load_mesh, load_solid, make_object
from simgrasp.objects.sdf import build_sdf


def _entries(cache):
    return sorted(cache.glob("solid-*.npz"))


def test_the_cached_solid_is_the_loaded_mesh(tmp_path, tall_box):
    path = tmp_path / "box.obj"
    tall_box.export(path)
    cache = tmp_path / "cache"
    built = load_solid(path, 1.0, False, cache)
    assert len(_entries(cache)) == 1
    again = load_solid(path, 1.0, False, cache)
    mesh = load_mesh(path)
    for solid in (built, again):
        assert np.array_equal(solid.vertices, mesh.vertices) and np.array_equal(solid.faces, mesh.faces)
        assert solid.volume == mesh.volume
        assert np.array_equal(solid.center_mass, mesh.mass_properties["center_mass"])
        assert np.array_equal(solid.unit_inertia, mesh.mass_properties["inertia"])
    cfg = Config()
    sdf = build_sdf(again, 0.004, 0.02)
    assert np.array_equal(sdf.values, build_sdf(mesh, 0.004, 0.02).values)
    from_solid = make_object(again, cfg, mass=0.3, sdf=sdf)
    from_mesh = make_object(mesh, cfg, mass=0.3, sdf=sdf)
    assert np.array_equal(from_solid.com, from_mesh.com) and np.array_equal(from_solid.inertia, from_mesh.inertia)
    assert np.array_equal(from_solid.mesh.vertices, mesh.vertices)  # the trimesh object, built on demand


def test_a_cache_hit_needs_no_trimesh(tmp_path, tall_box):
    path = tmp_path / "box.stl"
    tall_box.export(path)
    cache = tmp_path / "cache"
    load_solid(path, 1.0, False, cache)
    code = textwrap.dedent(f"""
        import sys
        from simgrasp.objects.model import load_solid
        solid = load_solid({str(path)!r}, 1.0, False, {str(cache)!r})
        print(solid.volume, 'trimesh' in sys.modules, 'scipy.spatial' in sys.modules)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert float(out[0]) == pytest.approx(float(tall_box.volume), rel=1e-6)  # STL stores float32
    assert out[1:] == ["False", "False"]


def test_changed_bytes_or_scale_are_another_entry_and_a_bad_entry_is_rebuilt(tmp_path, tall_box):
    path = tmp_path / "box.obj"
    tall_box.export(path)
    cache = tmp_path / "cache"
    first = load_solid(path, 1.0, False, cache)
    halved = load_solid(path, 0.5, False, cache)
    assert halved.volume == pytest.approx(first.volume / 8, rel=1e-12) and len(_entries(cache)) == 2
    moved = tall_box.copy()
    moved.apply_translation([0.01, 0.0, 0.0])
    moved.export(path)
    shifted = load_solid(path, 1.0, False, cache)
    assert shifted.center_mass[0] == pytest.approx(first.center_mass[0] + 0.01, abs=1e-12)
    assert len(_entries(cache)) == 3
    for entry in _entries(cache):
        entry.write_bytes(b"not an npz")
    assert load_solid(path, 1.0, False, cache).volume == pytest.approx(first.volume, rel=1e-12)


def test_a_bad_mesh_is_refused_and_not_cached(tmp_path):
    open_box = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)
    path = tmp_path / "open.obj"
    open_box.export(path)
    cache = tmp_path / "cache"
    with pytest.raises(InputError, match="not watertight"):
        load_solid(path, 1.0, False, cache)
    assert _entries(cache) == []
    with pytest.raises(InputError, match="not found"):
        load_solid(tmp_path / "missing.obj", 1.0, False, cache)


def test_simgrasp_pairs_on_a_cached_mesh_imports_neither_trimesh_nor_scipy_spatial(inputs, tmp_path):
    # with the jaw faces' own normals (contacts.normals: pad) nothing after the caches needs the mesh;
    # the default rigid normals read the triangles (the mesh's where a pad's rim meets a face), so trimesh is
    # imported there by design
    from simgrasp.cli import main

    mesh, grasps, config = inputs
    settings = yaml.safe_load(config.read_text())
    settings["contacts"] = {"normals": "pad"}
    config.write_text(yaml.safe_dump(settings))
    args = ["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config), "--mass", "0.3"]
    assert main([*args, "--out", str(tmp_path / "first.h5")]) == 0  # fills the SDF and solid caches
    code = textwrap.dedent(f"""
        import sys
        from simgrasp.cli import main
        assert main({[*args, "--out", str(tmp_path / "second.h5")]!r}) == 0
        print('trimesh' in sys.modules, 'scipy.spatial' in sys.modules, 'igl' in sys.modules)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-3:] == ["False", "False", "False"]
