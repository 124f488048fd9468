"""Rigid contact normals (`contacts.normals: rigid`): two rigid bodies press along the normal of the
one that is smooth where they touch.

Hand-derived cases, one grasp from above (approach −z, closing y: the pad's 60 mm length runs along
z, its 20 mm height along x):
- a 20 mm square bar standing on end, turned 45° so that an edge faces each jaw: the flat pads
  meet the edges inside their 20 mm height. The pad is the smooth side there, so each jaw presses
  along its own normal, the closing axis, 45° off the faces beside the edge (which the mesh normals
  give);
- a wedge whose faces open 12° each towards its base, below the fingertips: each pad meets a face
  with its fingertip rim and the face rises past it. The face is the smooth side: the contact
  presses along the face's normal, 12° off the closing axis (the mesh normal; the pad normal is
  the closing axis);
- `touches_inside` on synthetic crossings: a bump inside the face, a tilted plane met at the rim,
  a ridge across the whole face, a plane tilted less than seat_angle_deg.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import grasp_row

from simgrasp.forceclosure.contacts import PadFace, find_contacts, touches_inside
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import build_sdf

PAD = PadFace(0.06, 0.02)
SLOPE_5_DEG = np.tan(np.deg2rad(5.0))


def grasp_from_above(turn_deg: float, width: float) -> Grasps:
    """One grasp at z = 3 cm closing along y turned by turn_deg about z; fingertips 2.5 cm below it."""
    a = np.deg2rad(turn_deg)
    return Grasps(grasp_row([0.0, 0.0, 0.03], x=[0, 0, -1], y=[-np.sin(a), np.cos(a), 0], width=width,
                            depth=0.025)[None])


def contact_normals(mesh: trimesh.Trimesh, grasps: Grasps, mode: str) -> np.ndarray:
    """(2, 3) the two jaws' inward normals under `contacts.normals: mode`."""
    pad_normals = {"rigid": "rigid", "pad": True, "mesh": False}[mode]
    gc = find_contacts(grasps, build_sdf(mesh, 0.001, 0.01), mesh=mesh, pad=PAD, pad_normals=pad_normals,
                       max_lag=0.003, seat_turn_deg=10.0)
    assert gc.ok.all(), gc.status
    return gc.normals[0]


def angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1.0, 1.0))))


def test_pads_squeezing_the_edges_of_a_square_bar_press_along_their_own_normal():
    bar = trimesh.creation.box(extents=(0.02, 0.02, 0.08))  # a square bar standing on end, its edges 14 mm off its axis
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(45.0), (0, 0, 1)))  # an edge facing each jaw
    grasps = grasp_from_above(0.0, 0.04)
    rigid = contact_normals(bar, grasps, "rigid")
    mesh = contact_normals(bar, grasps, "mesh")
    # jaw 1 closes along +y, jaw 2 along −y: each presses along its own direction of motion
    assert angle_deg(rigid[0], np.array([0.0, 1.0, 0.0])) < 0.5 and angle_deg(rigid[1], np.array([0.0, -1.0, 0.0])) < 0.5
    # the mesh normal is a face's beside the edge, or a blend of the two: not the jaw's
    assert angle_deg(mesh[0], np.array([0.0, 1.0, 0.0])) > 10.0


def test_a_face_tilted_against_the_pad_at_its_rim_keeps_the_face_normal():
    tilt = np.deg2rad(12.0)
    top, z_top, z_bottom = 0.0005, 0.04, -0.04  # half thickness 0.5 mm at the top, opening 12° per face downwards
    bottom = top + (z_top - z_bottom) * np.tan(tilt)
    corners = [[x, s * h, z] for x in (-0.04, 0.04) for z, h in ((z_top, top), (z_bottom, bottom)) for s in (-1, 1)]
    wedge = trimesh.convex.convex_hull(np.array(corners))
    grasps = grasp_from_above(0.0, 0.04)
    face_1 = np.array([0.0, np.cos(tilt), -np.sin(tilt)])  # inward normal of the face at y < 0 (jaw 1's): in and down
    rigid = contact_normals(wedge, grasps, "rigid")
    assert angle_deg(rigid[0], face_1) < 1.0
    assert angle_deg(rigid[1], face_1 * [1, -1, 1]) < 1.0
    assert angle_deg(contact_normals(wedge, grasps, "pad")[0], grasps.closing[0]) < 0.5  # the pad model's


def _grid(surface) -> np.ndarray:  # type: ignore[no-untyped-def]
    """lam (1, 31, 11): a jaw's crossings on the pad's 2 mm grid, surface(x, z) (m, 0 at the face centre)."""
    x = np.linspace(-0.03, 0.03, 31)[:, None]
    z = np.linspace(-0.01, 0.01, 11)[None, :]
    return np.asarray(surface(x, z) + np.zeros((31, 11)), dtype=np.float64)[None]


@pytest.mark.parametrize(("surface", "inside"), [
    (lambda x, z: 0.01 + 20.0 * (x - 0.004) ** 2 + 20.0 * z ** 2, True),  # a bump nearest the face inside it
    (lambda x, z: 0.01 + np.tan(np.deg2rad(12.0)) * (z + 0.01), False),  # a face tilted 12°, nearest the rim row
    (lambda x, z: 0.01 + np.tan(np.deg2rad(12.0)) * (0.03 - x), False),  # the same at the fingertip rim
    (lambda x, z: 0.01 + 0.5 * np.abs(z - 0.002), True),  # a ridge across the whole face, inside its height
    (lambda x, z: 0.01 + np.tan(np.deg2rad(3.0)) * (z + 0.01), True),  # tilted under 5°: seats flat
])
def test_touches_inside_tells_the_face_interior_from_its_rim(surface, inside):
    assert touches_inside(_grid(surface), 0.002, 0.002, SLOPE_5_DEG).tolist() == [inside]


def test_touches_inside_is_false_where_only_the_rim_lines_meet_the_object():
    lam = np.full((1, 31, 11), np.inf)
    lam[0, 0, :] = 0.01  # the fingertip row alone touches something
    assert touches_inside(lam, 0.002, 0.002, SLOPE_5_DEG).tolist() == [False]


def test_the_default_contact_search_uses_rigid_normals_and_the_line_model_the_mesh_normals():
    """The pipeline's search (`jaw_contacts`) with the default config gives the square bar's jaws their own
    normal; with `contacts.jaw: line` (a point finger, the sharp side) the face's beside the edge."""
    from simgrasp.config import ContactConfig
    from simgrasp.forceclosure.contacts import jaw_contacts

    bar = trimesh.creation.box(extents=(0.02, 0.02, 0.08))
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(45.0), (0, 0, 1)))
    grasps = grasp_from_above(0.0, 0.04)
    sdf = build_sdf(bar, 0.001, 0.01)
    default = ContactConfig()
    assert default.normals == "rigid"
    pad = jaw_contacts(grasps, sdf, bar, default, PAD)
    assert pad.ok.all() and angle_deg(pad.normals[0, 0], np.array([0.0, 1.0, 0.0])) < 0.5
    line = jaw_contacts(grasps, sdf, bar, ContactConfig(jaw="line"), PAD)
    assert line.ok.all() and angle_deg(line.normals[0, 0], np.array([0.0, 1.0, 0.0])) > 10.0
