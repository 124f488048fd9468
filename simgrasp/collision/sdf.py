"""Boxes and capsules against a signed distance grid, and against a plane.

The SDF is `simgrasp.objects.sdf.SDFGrid`'s trilinear interpolant (φ < 0 inside), evaluated here by the
same formula, compiled. Inside one grid cell each partial derivative of the interpolant is a blend
of node differences divided by the spacing, each at most 1 in magnitude for a distance field, so
|φ(p) − φ(q)| ≤ ‖p − q‖₁ (grid axes). A cell of a part with centre c and half extents h along
axes A (columns, grid frame) therefore satisfies

    min over the cell of φ  ≥  φ(c) − Σ_i Σ_j |A_ij| h_j        (the cell's L1 radius)

which is the conservative bound used below. A part is subdivided (halving its longest side)
wherever this bound cannot decide whether φ < level somewhere in it, down to cells of half size
`resolution`; a cell still undecided there counts as "below". So "not below" is certain for the
interpolant, and "below" means some point lies under level + the finest cell's L1 radius (at most
3√3·resolution ≈ 5.2·resolution; 3·resolution for a cell aligned with the grid).

Shapes: K parts per call; box centres (K, 3), rotations (K, 3, 3) grid_R_box, half extents (K, 3);
capsule segment ends (K, 2, 3) and radii (K,).
"""

from __future__ import annotations

import numpy as np
from numba import prange
from numpy.typing import NDArray

from simgrasp.fileio.jit import njit
from simgrasp.gripper.placement import Boxes, Capsules
from simgrasp.objects.sdf import SDFGrid
from simgrasp.objects.sdf_kernel import phi_at

MAX_STACK = 512
MAX_CELLS = 400_000  # cells examined per part before an undecided part is called colliding
SURFACE_MIN_HALF = 1e-3  # m, finest cell when looking for object surface inside a region


@njit(cache=True)
def _point_segment_distance(px, py, pz, s0, s1):  # type: ignore[no-untyped-def]
    dx = s1[0] - s0[0]
    dy = s1[1] - s0[1]
    dz = s1[2] - s0[2]
    wx = px - s0[0]
    wy = py - s0[1]
    wz = pz - s0[2]
    ll = dx * dx + dy * dy + dz * dz
    t = 0.0
    if ll > 0.0:
        t = (wx * dx + wy * dy + wz * dz) / ll
        t = min(max(t, 0.0), 1.0)
    ex = wx - t * dx
    ey = wy - t * dy
    ez = wz - t * dz
    return np.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True)
def _region_below(values, origin, spacing, centre, axes, half, is_capsule, s0, s1, radius,
                  threshold, min_half, undecided):  # type: ignore[no-untyped-def]
    """True when the region holds a point with φ < threshold, by subdivision (see module doc).

    The region is the box (centre, axes, half), or, with is_capsule, the capsule (s0, s1, radius)
    inside that enclosing box. A cell that the bound cannot decide at the finest size (min_half),
    or a search past MAX_CELLS, answers `undecided`: True for collision checks (err on rejecting),
    False for the surface search (a point must be found).
    """
    lc = np.empty((MAX_STACK, 3))
    lh = np.empty((MAX_STACK, 3))
    lc[0, 0] = 0.0
    lc[0, 1] = 0.0
    lc[0, 2] = 0.0
    lh[0, 0] = half[0]
    lh[0, 1] = half[1]
    lh[0, 2] = half[2]
    top = 1
    cells = 0
    while top > 0:
        top -= 1
        cells += 1
        if cells > MAX_CELLS:
            return undecided
        c0 = lc[top, 0]
        c1 = lc[top, 1]
        c2 = lc[top, 2]
        h0 = lh[top, 0]
        h1 = lh[top, 1]
        h2 = lh[top, 2]
        x = centre[0] + axes[0, 0] * c0 + axes[0, 1] * c1 + axes[0, 2] * c2
        y = centre[1] + axes[1, 0] * c0 + axes[1, 1] * c1 + axes[1, 2] * c2
        z = centre[2] + axes[2, 0] * c0 + axes[2, 1] * c1 + axes[2, 2] * c2
        inside = True
        if is_capsule:
            dseg = _point_segment_distance(x, y, z, s0, s1)
            if dseg - np.sqrt(h0 * h0 + h1 * h1 + h2 * h2) > radius:
                continue  # the cell misses the capsule
            inside = dseg <= radius
        phi = phi_at(values, origin, spacing, x, y, z)
        r1 = 0.0
        for a in range(3):
            r1 += abs(axes[a, 0]) * h0 + abs(axes[a, 1]) * h1 + abs(axes[a, 2]) * h2
        if phi - r1 >= threshold:
            continue  # the whole cell is above the threshold
        if inside and phi < threshold:
            return True  # a point of the region is below it
        k = 0
        if h1 > h0:
            k = 1
        if h2 > lh[top, k]:
            k = 2
        hk = lh[top, k]
        if hk <= min_half or top + 2 > MAX_STACK:
            if undecided:
                return True  # undecided at the finest cell: count it as colliding
            continue
        for sign in (-1.0, 1.0):
            lc[top, 0] = c0
            lc[top, 1] = c1
            lc[top, 2] = c2
            lh[top, 0] = h0
            lh[top, 1] = h1
            lh[top, 2] = h2
            lc[top, k] += sign * 0.5 * hk
            lh[top, k] = 0.5 * hk
            top += 1
    return False


@njit(cache=True)
def _region_touches(values, origin, spacing, centre, axes, half, min_half):  # type: ignore[no-untyped-def]
    """True when the box holds a point with φ ≤ 0 found at cells no smaller than min_half."""
    no_segment = np.zeros(3)
    # φ < the smallest positive double ⇔ φ ≤ 0
    return _region_below(values, origin, spacing, centre, axes, half, np.bool_(False), no_segment, no_segment, 0.0,
                         5e-324, min_half, np.bool_(False))


@njit(parallel=True, cache=True)
def _boxes_below(values, origin, spacing, centre, axes, half, threshold, min_half, out):  # type: ignore[no-untyped-def]
    dummy = np.zeros(3)
    for k in prange(out.shape[0]):
        out[k] = _region_below(values, origin, spacing, centre[k], axes[k], half[k], np.bool_(False), dummy, dummy,
                               0.0, threshold, min_half, np.bool_(True))


@njit(parallel=True, cache=True)
def _capsules_below(values, origin, spacing, ends, radius, threshold, min_half, out):  # type: ignore[no-untyped-def]
    for k in prange(out.shape[0]):
        s0 = ends[k, 0]
        s1 = ends[k, 1]
        d = s1 - s0
        length = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        axes = np.zeros((3, 3))
        if length > 0.0:
            e0 = d / length
        else:
            e0 = np.array([1.0, 0.0, 0.0])
        # any two unit vectors completing e0 to an orthonormal frame
        helper = np.array([1.0, 0.0, 0.0]) if abs(e0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(e0, helper)
        e1 /= np.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
        e2 = np.cross(e0, e1)
        for a in range(3):
            axes[a, 0] = e0[a]
            axes[a, 1] = e1[a]
            axes[a, 2] = e2[a]
        centre = 0.5 * (s0 + s1)
        half = np.array([0.5 * length + radius[k], radius[k], radius[k]])
        out[k] = _region_below(values, origin, spacing, centre, axes, half, np.bool_(True), s0, s1, radius[k],
                               threshold, min_half, np.bool_(True))


@njit(parallel=True, cache=True)
def _boxes_touch(values, origin, spacing, centre, axes, half, min_half, out):  # type: ignore[no-untyped-def]
    for k in prange(out.shape[0]):
        out[k] = _region_touches(values, origin, spacing, centre[k], axes[k], half[k], min_half)


def _grid(sdf: SDFGrid) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    return np.ascontiguousarray(sdf.values, dtype=np.float64), np.ascontiguousarray(sdf.origin, dtype=np.float64), float(sdf.spacing)


def _f64(a: NDArray) -> NDArray[np.float64]:
    return np.ascontiguousarray(a, dtype=np.float64)


def boxes_reach_below(sdf: SDFGrid, boxes: Boxes, level: float, resolution: float) -> NDArray[np.bool_]:
    """(...,) some point of the box may have φ < level. boxes (...,) in the grid frame.

    Conservative: False is certain (for the interpolant); True means a point below `level` was
    found, or the bound could not decide on cells of half size `resolution`.
    """
    flat = boxes.reshape(-1)
    out = np.empty(flat.centre.shape[0], dtype=np.bool_)
    values, origin, spacing = _grid(sdf)
    _boxes_below(values, origin, spacing, _f64(flat.centre), _f64(flat.rotation), _f64(flat.half),
                 float(level), float(resolution), out)
    return out.reshape(boxes.centre.shape[:-1])


def capsules_reach_below(sdf: SDFGrid, capsules: Capsules, level: float, resolution: float) -> NDArray[np.bool_]:
    """(...,) some point of the capsule may have φ < level; as `boxes_reach_below`. capsules (...,), grid frame."""
    flat = capsules.reshape(-1)
    out = np.empty(flat.ends.shape[0], dtype=np.bool_)
    values, origin, spacing = _grid(sdf)
    _capsules_below(values, origin, spacing, _f64(flat.ends), _f64(flat.radius), float(level),
                    float(resolution), out)
    return out.reshape(capsules.radius.shape)


def boxes_hold_surface(sdf: SDFGrid, boxes: Boxes, min_half: float = SURFACE_MIN_HALF) -> NDArray[np.bool_]:
    """(K,) the box holds object material (a point with φ ≤ 0), searched down to cells of half size min_half."""
    flat = boxes.reshape(-1)
    out = np.empty(flat.centre.shape[0], dtype=np.bool_)
    values, origin, spacing = _grid(sdf)
    _boxes_touch(values, origin, spacing, _f64(flat.centre), _f64(flat.rotation), _f64(flat.half), min_half, out)
    return out.reshape(boxes.centre.shape[:-1])


def boxes_below_plane(boxes: Boxes, point: NDArray[np.float64], normal: NDArray[np.float64],
                      tolerance: float) -> NDArray[np.bool_]:
    """(...,) a box reaches more than `tolerance` below the plane (normal points to the free side). Exact."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    height = (boxes.centre - point) @ n
    reach = np.sum(boxes.half * np.abs(np.einsum("i,...ij->...j", n, boxes.rotation)), axis=-1)
    return height - reach < -tolerance


def capsules_below_plane(capsules: Capsules, point: NDArray[np.float64], normal: NDArray[np.float64],
                         tolerance: float) -> NDArray[np.bool_]:
    """(...,) a capsule reaches more than `tolerance` below the plane. Exact."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    height = np.min((capsules.ends - point) @ n, axis=-1)
    return height - capsules.radius < -tolerance


def sdf_values(sdf: SDFGrid, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(...,) φ at points (..., 3) with the compiled interpolant (for checks against SDFGrid.query)."""
    flat = _f64(np.asarray(points).reshape(-1, 3))
    out = np.empty(flat.shape[0])
    values, origin, spacing = _grid(sdf)
    _phi_batch(values, origin, spacing, flat, out)
    return out.reshape(np.asarray(points).shape[:-1])


@njit(parallel=True, cache=True)
def _phi_batch(values, origin, spacing, points, out):  # type: ignore[no-untyped-def]
    for k in prange(out.shape[0]):
        out[k] = phi_at(values, origin, spacing, points[k, 0], points[k, 1], points[k, 2])
