"""SDF grids and jaw contacts against exact geometry."""

from __future__ import annotations

import os

import numpy as np
import pytest
import trimesh
from conftest import grasp_row

import simgrasp.objects.sdf as sdf_module
from simgrasp.errors import InputError
from simgrasp.forceclosure.contacts import JawContact, find_contacts
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import build_sdf, cached_sdf, read_sdfgen


def cylinder_grasps(rng: np.random.Generator, n: int, radius: float, height: float) -> Grasps:
    """Grasps closing through the cylinder axis at random heights and angles, slightly off-centre."""
    rows = []
    for _ in range(n):
        phi = rng.uniform(0, 2 * np.pi)
        y = np.array([np.cos(phi), np.sin(phi), 0.0])
        x = np.array([-np.sin(phi), np.cos(phi), 0.0])
        offset = rng.uniform(-0.4, 0.4) * radius * x
        t = offset + np.array([0, 0, rng.uniform(-0.35, 0.35) * height])
        rows.append(grasp_row(t, x=x, y=y, width=2 * radius + 0.02))
    return Grasps(np.stack(rows))


def test_contacts_lie_on_the_surface_and_normals_match_faces():
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=96)
    sdf = build_sdf(mesh, 0.002, 0.02)
    grasps = cylinder_grasps(np.random.default_rng(0), 200, 0.03, 0.1)
    gc = find_contacts(grasps, sdf, tolerance=1e-4)
    assert gc.ok.all()
    pts = gc.points.reshape(-1, 3)
    closest, dist, tri = trimesh.proximity.closest_point(mesh, pts)
    assert dist.max() < 5e-4
    inward_face = -mesh.face_normals[tri]
    cos = np.sum(gc.normals.reshape(-1, 3) * inward_face, axis=1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 10.0


def test_jaw_status_for_miss_and_start_inside():
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.06))
    sdf = build_sdf(box, 0.002, 0.02)
    miss = grasp_row([0.0, 0.0, 0.06], x=[0, 0, -1], y=[1, 0, 0], width=0.07)  # 3 cm above the box
    inside = grasp_row([0.0, 0.0, 0.0], x=[0, 0, -1], y=[1, 0, 0], width=0.04)  # jaws start in the box
    good = grasp_row([0.0, 0.0, 0.0], x=[0, 0, -1], y=[1, 0, 0], width=0.08)
    gc = find_contacts(Grasps(np.stack([miss, inside, good])), sdf)
    assert gc.status[0].tolist() == [JawContact.MISSED, JawContact.MISSED]
    assert gc.status[1].tolist() == [JawContact.STARTS_INSIDE, JawContact.STARTS_INSIDE]
    assert gc.ok.tolist() == [False, False, True]
    assert np.allclose(gc.points[2], [[-0.03, 0, 0], [0.03, 0, 0]], atol=1e-4)


def test_sdf_matches_exact_distance_and_gradient_matches_finite_differences():
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=0.04)
    sdf = build_sdf(mesh, 0.002, 0.02)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.05, 0.05, (500, 3))
    # the interpolant's gradient jumps across cell faces: keep the probes inside cells
    cells = np.floor((pts - sdf.origin) / sdf.spacing)
    pts = sdf.origin + sdf.spacing * (cells + rng.uniform(0.1, 0.9, pts.shape))
    phi, grad = sdf.query(pts)
    exact = np.linalg.norm(pts, axis=1) - 0.04
    assert np.abs(phi - exact).max() < 5e-4  # faceting of the icosphere plus interpolation
    h = 1e-6
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        fd = (sdf.query(pts + e)[0] - sdf.query(pts - e)[0]) / (2 * h)
        assert np.allclose(grad[:, axis], fd, atol=1e-4)


def test_query_outside_the_grid_stays_positive():
    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    sdf = build_sdf(box, 0.002, 0.01)
    phi, grad = sdf.query(np.array([[0.5, 0.0, 0.0]]))
    assert phi[0] > 0.45 and grad[0, 0] > 0.9


def test_cache_is_reused_and_a_corrupt_file_is_rebuilt(tmp_path, monkeypatch):
    mesh = trimesh.creation.box(extents=(0.03, 0.04, 0.05))
    calls = []
    real = sdf_module.build_sdf

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(sdf_module, "build_sdf", counting)
    first = cached_sdf(mesh, 0.002, 0.01, tmp_path)
    second = cached_sdf(mesh, 0.002, 0.01, tmp_path)
    assert len(calls) == 1 and np.array_equal(first.values, second.values)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"  # no temp file left behind
    files[0].write_bytes(b"not an npz at all")
    third = cached_sdf(mesh, 0.002, 0.01, tmp_path)
    assert len(calls) == 2 and np.array_equal(first.values, third.values)
    cached_sdf(mesh, 0.003, 0.01, tmp_path)  # another resolution is another key
    assert len(calls) == 3 and len(list(tmp_path.iterdir())) == 2
    moved = mesh.copy().apply_translation([0.001, 0, 0])
    cached_sdf(moved, 0.002, 0.01, tmp_path)  # other content is another key
    assert len(calls) == 4


def test_sdfgen_reader_uses_x_fastest_order(tmp_path):
    nx, ny, nz = 3, 4, 5
    origin = np.array([-0.1, 0.2, 0.3])
    grid = np.arange(nx * ny * nz, dtype=float).reshape(nx, ny, nz)  # grid[i,j,k]
    values = grid.transpose(2, 1, 0).reshape(-1)  # x fastest
    path = tmp_path / "textured.sdf"
    path.write_text(f"{nx} {ny} {nz}\n{origin[0]} {origin[1]} {origin[2]}\n0.005\n" + "\n".join(map(str, values)) + "\n")
    sdf = read_sdfgen(path)
    assert sdf.shape == (nx, ny, nz) and sdf.spacing == 0.005
    assert np.array_equal(sdf.values, grid)
    node = origin + 0.005 * np.array([2, 1, 3])
    assert sdf.query(node[None])[0][0] == pytest.approx(grid[2, 1, 3])


def test_sdfgen_reader_rejects_a_short_file(tmp_path):
    path = tmp_path / "bad.sdf"
    path.write_text("3 3 3\n0 0 0\n0.01\n1 2 3\n")
    with pytest.raises(InputError, match="bad.sdf.*expected 27"):
        read_sdfgen(path)
    assert os.path.exists(path)


def _thin_wall_pinches():
    """A 3 mm wall turned off the grid axes, 40 grasps closing straight across it (width 13 mm)."""
    from scipy.spatial.transform import Rotation

    from simgrasp.objects.sdf import build_sdf

    R = Rotation.from_euler("zyx", [23, 9, 11], degrees=True).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [0.001, -0.0007, 0.0013]
    wall = trimesh.creation.box(extents=(0.003, 0.08, 0.08)).apply_transform(T)
    rng = np.random.default_rng(0)
    k = np.arange(40)
    x = np.cos(k)[:, None] * R[:, 1] + np.sin(k)[:, None] * R[:, 2]  # approach directions in the wall's plane
    y = np.broadcast_to(R[:, 0], x.shape)  # close along the face normal
    rot = np.stack([x, y, np.cross(x, y)], axis=-1)
    t = T[:3, 3] + (rng.uniform(-0.02, 0.02, (40, 2)) @ np.stack([R[:, 1], R[:, 2]]))
    grasps = Grasps.from_rows(np.ones(40), np.full(40, 0.013), np.full(40, 0.02), rot, t)
    return wall, build_sdf(wall, 0.002, 0.02), grasps, R[:, 0]


def _angles(normals, face):
    a1 = np.degrees(np.arccos(np.clip(normals[:, 0] @ face, -1, 1)))
    a2 = np.degrees(np.arccos(np.clip(normals[:, 1] @ -face, -1, 1)))
    return np.concatenate([a1, a2])


def test_a_thin_wall_normal_from_the_mesh_is_within_5_degrees_of_the_face_normal():
    from simgrasp.forceclosure.contacts import PadFace

    wall, sdf, grasps, face = _thin_wall_pinches()
    sdf_normals = find_contacts(grasps, sdf)  # −∇φ: the 2 mm grid bends it across a 3 mm wall
    line = find_contacts(grasps, sdf, mesh=wall)
    pad = find_contacts(grasps, sdf, mesh=wall, pad=PadFace(0.06, 0.02))
    assert sdf_normals.ok.all() and line.ok.all() and pad.ok.all()
    assert _angles(sdf_normals.normals, face).max() > 5.0  # what this test guards against
    assert _angles(line.normals, face).max() < 5.0
    assert _angles(pad.normals, face).max() < 5.0
    # the contacts lie on the wall's two faces, 3 mm apart
    gap = np.einsum("nk,k->n", line.points[:, 1] - line.points[:, 0], face)
    assert np.allclose(gap, 0.003, atol=3e-4)


def test_smoothed_mesh_normals_keep_sharp_edges_and_smooth_tessellated_curves():
    from simgrasp.forceclosure.contacts import smoothed_face_normals

    box = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    assert np.allclose(smoothed_face_normals(box), box.face_normals)  # 90° edges are features
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=64)
    smooth = smoothed_face_normals(cyl)
    side = np.abs(cyl.face_normals[:, 2]) < 1e-6
    # on the side the smoothed normal stays radial (the average of the ring), caps unchanged
    assert np.allclose(np.abs(smooth[~side][:, 2]), 1.0)
    assert np.all(np.abs(smooth[side][:, 2]) < 1e-9)
