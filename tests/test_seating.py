"""Seating: two parallel jaws turn a tilted surface pair flush before the patch is taken.

Hand-derived cases on a 3 mm plate held from above by one grasp (approach −z, closing y, so the
pad's length runs along z and its height along x):
- tilted by α about x (against the pad's length), the jaws first touch it at opposite ends, and
  a row's lag is the larger of its distances past the two first touches, tan α · |z − z_end|. The
  least lag is midway, and the rows within pad_tolerance (0.5 mm) of it form a band
  2 · 0.5 mm / tan α long: 9.5 mm at 6° with no turn;
- with a turn allowed up to 10° the plate lies flush and the patch covers the plate under the
  whole pad; a turn capped at 3° leaves a 3° tilt: a band 2 · 0.5 mm / tan 3° = 19 mm long;
- a wedge (faces 1 mm apart at the top, 7 mm at the bottom) has no tilt to remove: no turn lets
  two parallel jaws press it flush. Its faces open by 1.5 mm per 40 mm each, so its patch stays
  the band 0.5 mm / 0.0375 = 13 mm long at its thick end, the pad's fingertips.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import grasp_row

from simgrasp.config import config_from_dict
from simgrasp.errors import InputError
from simgrasp.forceclosure.contacts import PadFace, find_contacts, seated
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import build_sdf

PAD = PadFace(0.06, 0.02)
PLATE_TOP = 0.04  # m, the plate spans z ∈ [−0.04, 0.04]


def tilted_plate(tilt_deg: float, axis: tuple[float, float, float] = (1, 0, 0)) -> trimesh.Trimesh:
    """A 80 x 3 x 80 mm plate (thin along y) turned by tilt_deg about `axis`."""
    plate = trimesh.creation.box(extents=(0.08, 0.003, 2 * PLATE_TOP))
    plate.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(tilt_deg), axis))
    return plate


def from_above() -> Grasps:
    """One grasp closing along y across the plate; its fingertips reach 3.5 cm below the top."""
    return Grasps(grasp_row([0.0, 0.0, 0.03], x=[0, 0, -1], y=[0, 1, 0], width=0.03, depth=0.025)[None])


def patch_length(mesh: trimesh.Trimesh, seat_turn_deg: float, along: int = 2) -> tuple[float, np.ndarray]:
    """The patch's extent along world axis `along` (2: the pad's length, 0: its height) and the
    contacts (2, 3)."""
    sdf = build_sdf(mesh, 0.001, 0.01)
    gc = find_contacts(from_above(), sdf, pad=PAD, pad_normals=True, max_lag=0.003, seat_turn_deg=seat_turn_deg)
    assert gc.ok.all(), gc.status
    c = gc.patches[0, :, :, along]  # (2 jaws, 4 points)
    return float((c.max(axis=1) - c.min(axis=1)).max()), gc.points[0]


def test_a_tilted_plate_seats_flush_when_the_turn_is_allowed():
    unseated, _ = patch_length(tilted_plate(6.0), 0.0)
    seated, points = patch_length(tilted_plate(6.0), 10.0)
    assert unseated == pytest.approx(2 * 0.0005 / np.tan(np.deg2rad(6.0)), abs=0.0025)  # 2 mm rows
    # flush: the patch runs from the fingertips (z = 5 mm) up to the plate's top edge (about 40 mm)
    assert 0.03 < seated < 0.04
    # the contacts are still points of the plate's two faces, 3 mm apart across it
    gap = (points[1] - points[0]) @ np.array([0.0, np.cos(np.deg2rad(6.0)), np.sin(np.deg2rad(6.0))])
    assert gap == pytest.approx(0.003, abs=4e-4)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 0, 1)])
@pytest.mark.parametrize("tilt_deg", [6.0, -6.0, 15.0])
def test_the_seated_jaw_presses_along_the_face_normal_within_the_turn(axis, tilt_deg):
    """Turned flush, the jaw's normal in the object's frame is the plate's face normal; tilted 15°,
    the 10° turn leaves 5° between them (the unturned jaw normal, y, is 6° or 15° off)."""
    plate = tilted_plate(tilt_deg, axis)
    gc = find_contacts(from_above(), build_sdf(plate, 0.001, 0.01), pad=PAD, pad_normals=True, max_lag=0.003,
                       seat_turn_deg=10.0)
    assert gc.ok.all()
    rot = trimesh.transformations.rotation_matrix(np.deg2rad(tilt_deg), axis)[:3, :3]
    face = rot @ np.array([0.0, 1.0, 0.0])  # the inward normal of the face jaw 1 presses
    angle = np.degrees(np.arccos(np.clip(gc.normals[0] @ face * [1, -1], -1, 1)))  # jaw 2 presses the other face
    assert angle == pytest.approx(np.full(2, max(0.0, abs(tilt_deg) - 10.0)), abs=0.1)


@pytest.mark.parametrize("tilt_deg", [6.0, -6.0])
def test_a_plate_tilted_across_the_pad_seats_over_the_pad_height(tilt_deg):
    # turned about z (the approach axis), the plate tilts along the pad's 20 mm height (world x)
    unseated, _ = patch_length(tilted_plate(tilt_deg, (0, 0, 1)), 0.0, along=0)
    seated, _ = patch_length(tilted_plate(tilt_deg, (0, 0, 1)), 10.0, along=0)
    assert unseated == pytest.approx(2 * 0.0005 / np.tan(np.deg2rad(6.0)), abs=0.0025)
    assert seated == pytest.approx(PAD.height, abs=1e-3)  # the pad's whole height lies flush


def test_a_turn_capped_below_the_tilt_leaves_a_band_set_by_the_residual_tilt():
    capped, _ = patch_length(tilted_plate(6.0), 3.0)
    band = 2 * 0.0005 / np.tan(np.deg2rad(3.0))  # 19 mm of rows within pad_tolerance of the best
    assert capped == pytest.approx(band, abs=0.0025)


def test_a_flush_plate_is_unchanged_by_seating():
    flush0, _ = patch_length(tilted_plate(0.0), 0.0)
    flush10, _ = patch_length(tilted_plate(0.0), 10.0)
    assert flush0 == pytest.approx(flush10, abs=1e-9) and flush0 > 0.03


def test_a_wedge_keeps_its_contact_at_the_thick_end():
    top, bottom = 0.0005, 0.0035  # half thicknesses at z = +40 mm and −40 mm
    corners = [[x, s * h, z] for x in (-0.04, 0.04) for z, h in ((PLATE_TOP, top), (-PLATE_TOP, bottom))
               for s in (-1, 1)]
    wedge = trimesh.convex.convex_hull(np.array(corners))
    length0, points0 = patch_length(wedge, 0.0)
    length10, points10 = patch_length(wedge, 10.0)
    assert np.allclose(points0, points10, atol=1e-9) and length0 == pytest.approx(length10, abs=1e-9)
    band = 0.0005 / ((bottom - top) / (2 * PLATE_TOP))  # 13 mm
    assert length10 == pytest.approx(band, abs=0.0025)
    # from the thickest part that the pad reaches, the row of its fingertips at z = 5 mm, up
    assert points10[:, 2] == pytest.approx(0.005 + 0.5 * length10, abs=0.0015)


@pytest.mark.parametrize("value", [-1.0, 45.0, float("nan")])
def test_seat_turn_outside_its_range_is_a_config_error(value):
    with pytest.raises(InputError, match="seat_turn_deg"):
        config_from_dict({"contacts": {"seat_turn_deg": value}}, "test.yaml")


def _synthetic(a: float, b: float, thickness: np.ndarray | float = 0.003) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """lam (1, 2, 31, 11) of a flat surface pair whose mid-surface tilts by (a, b) along x and z,
    on the pad's 2 mm grid; xo (1, 31), zo (11,)."""
    xo = np.linspace(-0.03, 0.03, 31)[None, :]
    zo = np.linspace(-0.01, 0.01, 11)
    mid = a * xo[0, :, None] + b * zo[None, :]
    opening = 0.05
    gap = np.broadcast_to(np.asarray(thickness, dtype=float), mid.shape)
    lam1 = 0.5 * (opening - gap) + mid  # jaw 1 at y = −w/2 closing along +y meets the surface at m − gap/2
    lam2 = 0.5 * (opening - gap) - mid
    return np.stack([lam1, lam2])[None], xo, zo


def test_seated_removes_a_tilt_within_the_cap_on_both_axes():
    lam, xo, zo = _synthetic(0.05, -0.08)  # |(a, b)| = 0.094 < tan 10° = 0.176
    out, tilt = seated(lam, xo, zo, np.tan(np.deg2rad(10.0)))
    assert np.allclose(out[0, 0], out[0, 0, 0, 0], atol=1e-12) and np.allclose(out[0, 1], out[0, 1, 0, 0], atol=1e-12)
    assert tilt[0] == pytest.approx([0.05, -0.08], abs=1e-12)


def test_seated_caps_the_tilt_by_its_norm_not_per_axis():
    a = b = 0.15  # each under tan 10° = 0.176, their norm 0.212 over it
    lam, xo, zo = _synthetic(a, b)
    out, _ = seated(lam, xo, zo, np.tan(np.deg2rad(10.0)))
    left = 0.5 * (out[0, 0] - out[0, 1])  # the mid-surface after the turn: the rest of the tilt
    fit = np.linalg.lstsq(np.stack([np.ones(31 * 11), np.repeat(xo[0], 11), np.tile(zo, 31)], axis=1),
                          left.reshape(-1), rcond=None)[0]
    rest = np.hypot(a, b) - np.tan(np.deg2rad(10.0))  # along (1, 1): the tilt the cap leaves
    assert fit[1:] == pytest.approx(np.full(2, rest / np.sqrt(2)), abs=1e-9)


def test_seated_ignores_lines_where_the_object_is_thinner_than_its_thickest_by_more_than_the_window():
    thickness = np.full((31, 11), 0.004)
    thickness[:5] = 0.0005  # an edge: lines that meet a far thinner part, tilted the other way
    lam, xo, zo = _synthetic(0.05, 0.0, thickness)
    lam[0, 0, :5] -= 0.3 * xo[0, :5, None]  # their mid-surface turns by −0.15 more
    lam[0, 1, :5] += 0.3 * xo[0, :5, None]
    out, _ = seated(lam, xo, zo, np.tan(np.deg2rad(10.0)), window=0.003)
    # on the thick lines the tilt 0.05 is removed exactly: the thin ones did not enter the fit
    assert np.allclose(out[0, 0, 5:], out[0, 0, 5, 0], atol=1e-12)
    skewed, _ = seated(lam, xo, zo, np.tan(np.deg2rad(10.0)))  # no window: the edge lines bend the fit
    assert not np.allclose(skewed[0, 0, 5:], skewed[0, 0, 5, 0], atol=1e-5)


def test_seated_leaves_grasps_with_fewer_than_three_common_lines_alone():
    lam, xo, zo = _synthetic(0.05, 0.0)
    lam[0, 0, :, :] = np.inf
    lam[0, 0, 3, 4] = lam[0, 1, 3, 4]  # one line both jaws cross
    lam[0, 0, 9, 4] = lam[0, 1, 9, 4]  # and a second
    out, tilt = seated(lam, xo, zo, np.tan(np.deg2rad(10.0)))
    assert np.array_equal(out, lam) and np.array_equal(tilt, np.zeros((1, 2)))
