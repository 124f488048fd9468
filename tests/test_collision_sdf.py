"""Gripper parts against an object's SDF and against a plane, on cases with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from simgrasp.collision.rules import parts_penetrate
from simgrasp.collision.sdf import (
    boxes_below_plane,
    boxes_hold_surface,
    boxes_reach_below,
    capsules_below_plane,
    capsules_reach_below,
    sdf_values,
)
from simgrasp.gripper.placement import Boxes, Capsules, GripperParts
from simgrasp.objects.sdf import build_sdf

TOL = 0.002
BOX_HALF = np.array([0.03, 0.03, 0.1])  # the 6 x 6 x 20 cm test box


@pytest.fixture(scope="module")
def box_sdf():
    return build_sdf(trimesh.creation.box(extents=2 * BOX_HALF), spacing=0.002, padding=0.02)


def exact_box_phi(points: np.ndarray) -> np.ndarray:
    """The exact signed distance of the axis-aligned test box (negative inside)."""
    q = np.abs(points) - BOX_HALF
    outside = np.linalg.norm(np.maximum(q, 0), axis=-1)
    inside = np.minimum(np.max(q, axis=-1), 0)
    return outside + inside


def one_box(centre, half, rotation=np.eye(3)) -> Boxes:
    return Boxes(np.asarray(centre, float)[None], np.asarray(rotation, float)[None], np.asarray(half, float)[None])


def test_compiled_phi_is_the_grid_interpolant(box_sdf):
    pts = np.random.default_rng(0).uniform(-0.2, 0.2, (5000, 3))  # inside and far outside the grid
    phi, _ = box_sdf.query(pts)
    assert np.allclose(sdf_values(box_sdf, pts), phi, atol=1e-12)


@pytest.mark.parametrize("depth, expected", [(-0.003, False), (0.0005, False), (0.0012, False), (0.003, True), (0.01, True)])
def test_a_finger_pressed_into_a_face(box_sdf, depth, expected):
    """A finger-sized box whose inner face sinks `depth` into the box's +x face (negative: a gap)."""
    half = np.array([0.005, 0.03, 0.01])
    finger = one_box([BOX_HALF[0] + half[0] - depth, 0.0, 0.0], half)
    sinks = boxes_reach_below(box_sdf, finger, -TOL, TOL / 16)[0]
    assert sinks == expected


@pytest.mark.parametrize("depth, expected", [(0.001, False), (0.003, True)])
def test_a_capsule_pressed_into_a_face(box_sdf, depth, expected):
    r = 0.02
    x = BOX_HALF[0] + r - depth
    capsule = Capsules(np.array([[[x, -0.02, 0.0], [x, 0.02, 0.05]]]), np.array([r]))
    assert capsules_reach_below(box_sdf, capsule, -TOL, TOL / 16)[0] == expected


def test_random_boxes_against_the_exact_box_sdf(box_sdf):
    """Certain outcomes agree with dense sampling of the exact SDF; only the band in between may go either way."""
    rng = np.random.default_rng(3)
    n = 300
    centres = rng.uniform(-1, 1, (n, 3)) * (BOX_HALF + 0.02)
    halves = rng.uniform(0.002, 0.02, (n, 3))
    rots = Rotation.random(n, random_state=4).as_matrix()
    ours = boxes_reach_below(box_sdf, Boxes(centres, rots, halves), -TOL, TOL / 16)
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 21)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    deep, shallow = 0, 0
    for k in range(n):
        local = grid * halves[k]
        phi = exact_box_phi(local @ rots[k].T + centres[k])
        sampled_min = phi.min()
        # no point of the box is more than half a sample cell's diagonal from a sample
        true_min_lower = sampled_min - 0.5 * np.linalg.norm(2 * halves[k] / 20)
        if sampled_min < -TOL - 2e-4:  # certainly deeper than the tolerance (grid interpolation < 0.2 mm here)
            assert ours[k], k
            deep += 1
        elif true_min_lower > -0.6 * TOL:  # certainly shallower than 0.6 x the tolerance
            assert not ours[k], k
            shallow += 1
    assert deep > 50 and shallow > 50


def test_a_thin_wall_through_a_finger_is_a_collision():
    """A 3.5 mm wall inside a 10 mm finger: no finger point is 2 mm deep, yet the wall is inside the finger."""
    wall = build_sdf(trimesh.creation.box(extents=(0.0035, 0.1, 0.1)), spacing=0.001, padding=0.01)
    finger = one_box([0.0, 0.0, 0.0], [0.005, 0.03, 0.01])
    assert not boxes_reach_below(wall, finger, -TOL, TOL / 16)[0]  # sinking alone misses it
    far = [1.0, 1.0, 1.0]  # the other finger, the palm and the wrist well away from the wall
    parts = GripperParts(Boxes(np.array([[[0.0, 0, 0], far, far]]), np.repeat(np.eye(3)[None, None], 3, axis=1),
                               np.array([[[0.005, 0.03, 0.01], [0.001] * 3, [0.001] * 3]])),
                         Capsules(np.array([[far, [1.1, 1, 1]]]), np.array([0.01])))
    assert parts_penetrate(parts, wall, TOL)[0]  # the object inside the finger's core catches it
    moved = GripperParts(Boxes(parts.boxes.centre + [0.00175 + 0.005 + 0.0005, 0, 0], parts.boxes.rotation,
                               parts.boxes.half), parts.wrist)
    assert not parts_penetrate(moved, wall, TOL)[0]  # 0.5 mm clear of the wall


def test_region_between_the_fingers_holds_surface(box_sdf):
    across = one_box([0.0, 0.0, 0.05], [0.04, 0.03, 0.01])  # straddles the box
    beside = one_box([0.1, 0.0, 0.0], [0.03, 0.03, 0.01])  # 4 cm beside it
    grazing = one_box([BOX_HALF[0] + 0.005 - 0.002, 0.0, 0.0], [0.005, 0.01, 0.01])  # 2 mm over the face
    regions = [across, beside, grazing]
    out = boxes_hold_surface(box_sdf, Boxes(np.concatenate([r.centre for r in regions]),
                                            np.concatenate([r.rotation for r in regions]),
                                            np.concatenate([r.half for r in regions])))
    assert out.tolist() == [True, False, True]


def test_plane_checks_by_hand():
    point, normal = np.array([0.0, 0.0, -0.1]), np.array([0.0, 0.0, 1.0])
    half = np.array([0.01, 0.01, 0.01])
    # a cube resting 1 mm into the table is within the 2 mm tolerance; 3 mm is not
    assert not boxes_below_plane(one_box([0, 0, -0.1 + 0.01 - 0.001], half), point, normal, TOL)[0]
    assert boxes_below_plane(one_box([0, 0, -0.1 + 0.01 - 0.003], half), point, normal, TOL)[0]
    # turned 45° about x its lowest edge is √2·0.01 below the centre
    turned = Rotation.from_euler("x", 45, degrees=True).as_matrix()
    low = np.sqrt(2) * 0.01
    assert not boxes_below_plane(one_box([0, 0, -0.1 + low - 0.0015], half, turned), point, normal, TOL)[0]
    assert boxes_below_plane(one_box([0, 0, -0.1 + low - 0.0025], half, turned), point, normal, TOL)[0]
    capsule = Capsules(np.array([[[0, 0, -0.07], [0.05, 0, -0.09 + 0.0015]]]), np.array([0.01]))
    assert not capsules_below_plane(capsule, point, normal, TOL)[0]
    capsule = Capsules(np.array([[[0, 0, -0.07], [0.05, 0, -0.09 - 0.0025]]]), np.array([0.01]))
    assert capsules_below_plane(capsule, point, normal, TOL)[0]
