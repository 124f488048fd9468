"""A jaw that first touches another feature than the common patch (`contacts.max_offset`).

Hand-built case: a 20 mm slab (y ∈ [−10, 10] mm) held from above by one grasp closing along y, the
pad's 60 mm length along z (fingertip at z = 5 mm), its 20 mm height along x. Jaw 1 (on −y) faces
a 2 mm ridge A at z ∈ [50, 60] mm, jaw 2 (on +y) a 1 mm ridge B at z ∈ [5, 15] mm:
- a line's lag is the larger of the two jaws' distances past their own first touch: 1 mm on A
  (jaw 2 is 1 mm past its first touch, B), 2 mm on B (jaw 1 is 2 mm past A) and 2 mm between, so
  the common patch is ridge A (lag 1 mm, under max_lag 3 mm: balanced);
- jaw 1 first touches A itself (offset 0); jaw 2 first touches B, whose nearest line lies
  50 − 15 = 35 mm (less one 2 mm line spacing at most) from A's nearest: it presses B, not A.
Without ridge B, jaw 2 first touches the slab's whole flat face, A's lines among them: offset 0.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import grasp_row

from simgrasp.forceclosure.contacts import JawContact, PadFace, find_contacts, first_touch_offset
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import build_sdf

PAD = PadFace(0.06, 0.02)


def box(x: tuple[float, float], y: tuple[float, float], z: tuple[float, float]) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=(x[1] - x[0], y[1] - y[0], z[1] - z[0]))
    b.apply_translation([0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1]), 0.5 * (z[0] + z[1])])
    return b


def ridged_slab(ridge_b: bool = True) -> trimesh.Trimesh:
    parts = [box((-0.02, 0.02), (-0.01, 0.01), (0.0, 0.07)), box((-0.02, 0.02), (-0.012, -0.0099), (0.05, 0.06))]
    if ridge_b:
        parts.append(box((-0.02, 0.02), (0.0099, 0.011), (0.005, 0.015)))
    mesh = trimesh.boolean.union(parts)
    assert mesh.is_watertight
    return mesh


def from_above() -> Grasps:
    """Closing along y across the slab; the fingertips reach z = 5 mm, the pad runs up to 65 mm."""
    return Grasps(grasp_row([0.0, 0.0, 0.03], x=[0, 0, -1], y=[0, 1, 0], width=0.03, depth=0.025)[None])


def contacts(mesh: trimesh.Trimesh, max_offset: float):  # type: ignore[no-untyped-def]
    return find_contacts(from_above(), build_sdf(mesh, 0.001, 0.01), pad=PAD, pad_normals=True, max_lag=0.003,
                         max_offset=max_offset)


def test_a_jaw_whose_first_touch_is_another_ridge_presses_elsewhere():
    gc = contacts(ridged_slab(), 0.015)
    assert gc.status[0].tolist() == [JawContact.OK, JawContact.ELSEWHERE]
    assert not gc.ok[0]


def test_the_same_grasp_keeps_its_contacts_on_the_common_ridge_when_allowed_the_offset():
    gc = contacts(ridged_slab(), 0.05)
    assert gc.ok[0]
    # both contacts lie on ridge A (z 50-60 mm), jaw 1 on its face at y = -12 mm, jaw 2 on the slab's at +10 mm
    assert gc.points[0, :, 2] == pytest.approx([0.055, 0.055], abs=0.0015)
    assert gc.points[0, :, 1] == pytest.approx([-0.012, 0.01], abs=5e-4)


def test_a_flat_face_touched_whole_shares_lines_with_the_patch():
    gc = contacts(ridged_slab(ridge_b=False), 0.015)
    assert gc.ok[0], gc.status


def test_offset_is_the_least_distance_between_first_touch_and_patch_lines():
    """On a 2 x 1 mm grid: jaw 0 first touches line (0, 0), its patch is (5, 0): 10 mm; jaw 1's first
    touch covers its patch (0); jaw 2 touches nothing (inf)."""
    lam = np.full((3, 6, 3), np.inf)
    hit = np.zeros((3, 6, 3), dtype=bool)
    lam[0, 0, 0], lam[0, 5, 0], hit[0, 5, 0] = 0.001, 0.003, True
    lam[1] = 0.002
    hit[1, 2:4, :] = True
    hit[2, 1, 1] = True
    offset = first_touch_offset(lam, hit, 0.002, 0.001, 5e-4)
    assert offset[:2] == pytest.approx([0.010, 0.0])
    assert offset[2] == np.inf
