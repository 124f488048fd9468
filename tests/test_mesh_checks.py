"""Mesh checks: `sim` compares the mesh file's vertices with the stored mesh's (a mirror image is
refused, a float32 re-export passes), bodies that only touch are merged with a warning or refused,
and the plan's time estimate includes the start-up."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
import trimesh

from simgrasp.cli import main
from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.objects.model import load_mesh
from simgrasp.sim.run import check_mesh_unchanged, estimated_time, plan_line, same_geometry, stored_object_mesh


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """An OBJ with every float64 digit, vertices and faces in the given order."""
    lines = ["v %.17g %.17g %.17g" % tuple(p) for p in vertices] + ["f %d %d %d" % tuple(t + 1) for t in faces]
    path.write_text("\n".join(lines) + "\n")


def lopsided_box() -> tuple[np.ndarray, np.ndarray]:
    """The 6 x 6 x 20 cm box with its top (+x, +y) corner moved in along x: its mirror image in x has the same
    vertex and face counts, bounds, volume and area, and is another solid."""
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.20))
    vertices, faces = box.vertices.copy(), box.faces.copy()
    corner = np.flatnonzero((vertices[:, 0] > 0) & (vertices[:, 1] > 0) & (vertices[:, 2] > 0))[0]
    vertices[corner, 0] = 0.0123456789  # not a float32 value
    return vertices, faces


def pairs(mesh: Path, grasps: Path, config: Path, out: Path) -> int:
    return main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config),
                 "--out", str(out), "--no-progress", "--mass", "0.3"])


def one_line_error(capsys, code: int, *names: object) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("simgrasp: error:") and "Traceback" not in err, err
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    return lines[0]


# ----------------------------------------------------------------------------------------------
# 1. the mesh file is compared vertex by vertex with the stored mesh


def test_sim_refuses_a_mesh_replaced_by_its_mirror_image(inputs, tmp_path, capsys):
    _, grasps, config = inputs
    vertices, faces = lopsided_box()
    mesh = tmp_path / "lopsided.obj"
    write_obj(mesh, vertices, faces)
    out = tmp_path / "lopsided.h5"
    assert pairs(mesh, grasps, config, out) == 0
    before = out.read_bytes()
    mirrored = vertices * [-1.0, 1.0, 1.0]
    write_obj(mesh, mirrored, faces[:, ::-1])  # x -> -x, faces flipped to keep them wound outward
    original, mirror = trimesh.Trimesh(vertices, faces), load_mesh(mesh)
    # what the old check compared is all the same
    assert len(original.vertices) == len(mirror.vertices) and len(original.faces) == len(mirror.faces)
    assert np.allclose(original.bounds, mirror.bounds, rtol=0, atol=1e-12)
    assert original.volume == pytest.approx(mirror.volume, rel=1e-12)
    assert original.area == pytest.approx(mirror.area, rel=1e-12)
    capsys.readouterr()
    line = one_line_error(capsys, main(["sim", str(out), "--select", "1", "--no-progress"]), out, mesh)
    assert "changed since" in line
    assert out.read_bytes() == before


def test_a_float32_re_export_of_the_same_mesh_still_passes(inputs, tmp_path, cfg):
    _, grasps, config = inputs
    vertices, faces = lopsided_box()
    mesh = tmp_path / "lopsided.obj"
    write_obj(mesh, vertices, faces)
    out = tmp_path / "lopsided.h5"
    assert pairs(mesh, grasps, config, out) == 0
    with h5py.File(out) as h5:
        stored = stored_object_mesh(h5["object"])
    assert stored is not None
    rounded = vertices.astype(np.float32).astype(np.float64)
    assert not np.array_equal(rounded, vertices)  # the file's bytes and mesh_sha256 differ
    write_obj(mesh, rounded, faces)
    check_mesh_unchanged(out, str(mesh), 1.0, stored, cfg)  # accepted: no InputError
    assert same_geometry(load_mesh(mesh), stored)


def test_same_geometry_compares_the_vertices_whatever_their_order():
    vertices, faces = lopsided_box()
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert same_geometry(trimesh.Trimesh(vertices.astype(np.float32), faces, process=False), mesh)
    mirror = trimesh.Trimesh(vertices * [-1.0, 1.0, 1.0], faces[:, ::-1], process=False)
    assert not same_geometry(mirror, mesh)
    order = np.random.default_rng(0).permutation(len(vertices))  # the same solid, vertices listed otherwise
    back = np.argsort(order)
    permuted = trimesh.Trimesh(vertices[order], back[faces], process=False)
    assert permuted.volume == pytest.approx(mesh.volume, rel=1e-12)
    assert same_geometry(permuted, mesh)  # a re-export may list them otherwise (STL merges on reading)
    assert same_geometry(trimesh.Trimesh(vertices, faces[::-1], process=False), mesh)  # faces reordered
    assert not same_geometry(trimesh.Trimesh(vertices, faces[:, ::-1], process=False), mesh)  # turned inside out
    moved = vertices.copy()
    moved[0] += 1e-4  # a tenth of a millimetre on a 20 cm object
    assert not same_geometry(trimesh.Trimesh(moved, faces, process=False), mesh)


# ----------------------------------------------------------------------------------------------
# 2. bodies that only touch


def box_at(extents, centre) -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(centre)
    return box


def test_two_boxes_that_share_a_face_are_merged_with_a_warning(tmp_path, capsys):
    """Two 4 cm cubes side by side, the face between them in both (its vertices shared once the file is
    read): one 8 x 4 x 4 cm solid, without the wall inside it, and a warning naming the file."""
    path = tmp_path / "two_cubes.stl"
    trimesh.util.concatenate([box_at((0.04, 0.04, 0.04), (0, 0, 0)),
                              box_at((0.04, 0.04, 0.04), (0.04, 0, 0))]).export(path)
    capsys.readouterr()
    mesh = load_mesh(path)
    err = capsys.readouterr().err
    assert mesh.is_watertight and mesh.body_count == 1
    assert mesh.volume == pytest.approx(2 * 0.04**3, rel=1e-6)
    assert np.allclose(mesh.extents, [0.08, 0.04, 0.04], atol=1e-7)
    assert not np.any(np.isclose(mesh.triangles_center[:, 0], 0.02, atol=1e-7))  # no wall left inside
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("simgrasp: warning:") and str(path) in lines[0], err
    assert "share a face" in lines[0] and "merged" in lines[0]


def test_bodies_that_share_part_of_a_face_are_merged_with_a_warning(tmp_path, capsys):
    """A small cube standing on a larger one (no vertex in common): their union, and a warning."""
    path = tmp_path / "stack.stl"
    trimesh.util.concatenate([box_at((0.04, 0.04, 0.04), (0, 0, 0)),
                              box_at((0.02, 0.02, 0.02), (0, 0, 0.03))]).export(path)
    capsys.readouterr()
    mesh = load_mesh(path)
    err = capsys.readouterr().err
    assert mesh.body_count == 1 and mesh.volume == pytest.approx(0.04**3 + 0.02**3, rel=1e-6)
    assert "simgrasp: warning:" in err and str(path) in err and "merged" in err


@pytest.mark.parametrize("second", [((0.04, 0.04, 0.04), (0.04, 0.04, 0.0)),  # a whole edge, vertices shared
                                    ((0.04, 0.04, 0.02), (0.04, 0.04, 0.0)),  # part of an edge
                                    ((0.04, 0.04, 0.04), (0.04, 0.04, 0.04))],  # one corner
                         ids=["edge", "part_of_an_edge", "corner"])
def test_bodies_that_touch_only_along_an_edge_or_at_a_point_are_refused(tmp_path, inputs, capsys, second):
    _, grasps, config = inputs
    path = tmp_path / "touching.stl"
    trimesh.util.concatenate([box_at((0.04, 0.04, 0.04), (0, 0, 0)), box_at(*second)]).export(path)
    with pytest.raises(InputError, match="only along an edge or at a point") as info:
        load_mesh(path)
    assert info.value.source == str(path)
    out = tmp_path / "o.h5"
    capsys.readouterr()
    line = one_line_error(capsys, pairs(path, grasps, config, out), path)
    assert "refused" in line
    assert not out.exists()


def test_overlapping_and_apart_bodies_print_no_warning(tmp_path, capsys):
    crossing = tmp_path / "cross.stl"
    trimesh.util.concatenate([box_at((0.08, 0.02, 0.02), (0, 0, 0)),
                              box_at((0.02, 0.08, 0.02), (0, 0, 0))]).export(crossing)
    apart = tmp_path / "apart.stl"
    trimesh.util.concatenate([box_at((0.04, 0.04, 0.04), (0, 0, 0)),
                              box_at((0.02, 0.02, 0.02), (0.05, 0, 0))]).export(apart)
    capsys.readouterr()
    assert load_mesh(crossing).body_count == 1
    assert load_mesh(apart).body_count == 2  # a gap of 1 cm: two bodies of one object, as before
    assert capsys.readouterr().err == ""


# ----------------------------------------------------------------------------------------------
# 3. the plan's time estimate

# `time simgrasp sim mug.h5 --select N --overwrite --no-progress` on the shipped mug (100 sampled grasps, its
# metadata's mass, 2,230 pairs; 34 CoACD hulls, cached), this machine: 2 cores, the default sim.workers 0 = 2
# processes, wall seconds, three runs each, interleaved (trial protocol 3):
#   --select 200: 9.11 8.91 10.11 (median 9.11)
#   --select 20:  2.11 2.05  2.78 (median 2.11)
#   --select 5:   1.51 1.39  1.77 (median 1.51)
#   --select 1:   1.56 1.51  1.56 (median 1.56)
# The busiest process runs 104, 12, 3 and 1 trials (batches of at most 8): 0.073 s a trial, 1.5 s of start-up.
# Of the start-up, in one process (measured before): `import simgrasp.sim.run` 1.3 | 2.1 s, reading the file
# and the cached hulls 0.07 | 0.09 s, building the scene 0.03 s, starting 2 workers 0.04 | 0.2 s.
MEASURED_WALL_S = {200: 9.11, 20: 2.11, 5: 1.51}
MEASURED_START_UP_S = 1.3  # at least: one trial's run, 1.56 s, less the trial, 0.2 s


def estimate_seconds(text: str) -> float:
    found = re.fullmatch(r"about (\d+) (s|min) on \d+ process(es)?", text)
    assert found, text
    return float(found.group(1)) * (60 if found.group(2) == "min" else 1)


def workers(n: int) -> Config:
    cfg = Config()
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=n))


@pytest.mark.parametrize("trials", sorted(MEASURED_WALL_S))
def test_the_estimate_is_within_a_factor_1_5_of_the_measured_time(trials):
    text = estimated_time(trials, workers(2))
    assert text.endswith(" on 2 processes")
    measured = MEASURED_WALL_S[trials]
    assert measured / 1.5 <= estimate_seconds(text) <= measured * 1.5, (text, measured)


def test_the_estimate_includes_the_start_up():
    assert estimate_seconds(estimated_time(1, workers(2))) >= MEASURED_START_UP_S
    assert estimate_seconds(estimated_time(1, workers(1))) >= MEASURED_START_UP_S
    # more trials take longer, and more processes share them
    assert estimate_seconds(estimated_time(200, workers(2))) > estimate_seconds(estimated_time(20, workers(2)))
    assert estimate_seconds(estimated_time(200, workers(8))) < estimate_seconds(estimated_time(200, workers(2)))


def test_the_plan_line_says_the_estimate_in_whole_seconds():
    passed = np.array([True, False] * 10)
    everything = np.arange(20)
    line = plan_line(passed, everything, everything, workers(2))
    assert re.search(r"; 20 trials to run, about \d+ s on 2 processes", line), line
