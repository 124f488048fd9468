"""Gripper against gripper, for every candidate pair: each of the four parts of one (two fingers,
palm, wrist capsule) against each of the four of the other, with the exact tests of
`simgrasp.collision.primitives`, compiled and parallel over pairs.

A bounding sphere per part, and one per gripper, skip the part pairs that cannot touch; the first
colliding part pair ends a pair's test. With `clearance` > 0 two parts collide when they come
closer than it: exactly for capsule–box and capsule–capsule (segment distance < radii + clearance);
box–box inflates both boxes by clearance/2 along each half extent, which errs on the side of
rejecting near edges and corners.
"""

from __future__ import annotations

import numpy as np
from numba import prange
from numpy.typing import NDArray

from simgrasp.collision.primitives import box_box_overlap, segment_box_distance_sq, segment_segment_distance_sq
from simgrasp.fileio.jit import njit
from simgrasp.gripper.placement import GripperParts

N_PARTS = 4  # finger 1, finger 2, palm, wrist


@njit(cache=True)
def _parts_collide(a, i, b, j, bc, br, bh, ce, cr, clearance):  # type: ignore[no-untyped-def]
    if i < 3 and j < 3:
        return box_box_overlap(bc[a, i], br[a, i], bh[a, i] + 0.5 * clearance,
                               bc[b, j], br[b, j], bh[b, j] + 0.5 * clearance)
    if i < 3:
        reach = cr[b] + clearance
        return segment_box_distance_sq(ce[b, 0], ce[b, 1], bc[a, i], br[a, i], bh[a, i]) < reach * reach
    if j < 3:
        reach = cr[a] + clearance
        return segment_box_distance_sq(ce[a, 0], ce[a, 1], bc[b, j], br[b, j], bh[b, j]) < reach * reach
    reach = cr[a] + cr[b] + clearance
    return segment_segment_distance_sq(ce[a, 0], ce[a, 1], ce[b, 0], ce[b, 1]) < reach * reach


@njit(cache=True)
def _spheres_apart(sc, sr, a, i, b, j, slack):  # type: ignore[no-untyped-def]
    dx = sc[a, i, 0] - sc[b, j, 0]
    dy = sc[a, i, 1] - sc[b, j, 1]
    dz = sc[a, i, 2] - sc[b, j, 2]
    reach = sr[a, i] + sr[b, j] + slack
    return dx * dx + dy * dy + dz * dz > reach * reach


@njit(parallel=True, cache=True)
def _pairs_collide(index, bc, br, bh, ce, cr, sc, sr, gc, gr, clearance, slack, out):  # type: ignore[no-untyped-def]
    for m in prange(index.shape[0]):
        a = index[m, 0]
        b = index[m, 1]
        hit = False
        dx = gc[a, 0] - gc[b, 0]
        dy = gc[a, 1] - gc[b, 1]
        dz = gc[a, 2] - gc[b, 2]
        reach = gr[a] + gr[b] + slack
        if dx * dx + dy * dy + dz * dz <= reach * reach:
            for i in range(N_PARTS):
                for j in range(N_PARTS):
                    if not _spheres_apart(sc, sr, a, i, b, j, slack) and \
                            _parts_collide(a, i, b, j, bc, br, bh, ce, cr, clearance):
                        hit = True
                        break
                if hit:
                    break
        out[m] = hit


@njit(parallel=True, cache=True)
def _part_matrix(index, bc, br, bh, ce, cr, sc, sr, clearance, slack, out):  # type: ignore[no-untyped-def]
    for m in prange(index.shape[0]):
        a = index[m, 0]
        b = index[m, 1]
        for i in range(N_PARTS):
            for j in range(N_PARTS):
                out[m, i, j] = (not _spheres_apart(sc, sr, a, i, b, j, slack)) and \
                    _parts_collide(a, i, b, j, bc, br, bh, ce, cr, clearance)


def _arrays(parts: GripperParts) -> tuple[NDArray[np.float64], ...]:
    """Contiguous part arrays and bounding spheres: per part (N, 4, 3), (N, 4); per gripper (N, 3), (N,)."""
    f64 = np.float64
    bc = np.ascontiguousarray(parts.boxes.centre, dtype=f64)  # (N, 3, 3)
    br = np.ascontiguousarray(parts.boxes.rotation, dtype=f64)  # (N, 3, 3, 3)
    bh = np.ascontiguousarray(parts.boxes.half, dtype=f64)  # (N, 3, 3)
    ce = np.ascontiguousarray(parts.wrist.ends, dtype=f64)  # (N, 2, 3)
    cr = np.ascontiguousarray(parts.wrist.radius, dtype=f64)  # (N,)
    n = bc.shape[0]
    sc = np.empty((n, N_PARTS, 3))
    sr = np.empty((n, N_PARTS))
    sc[:, :3] = bc
    sr[:, :3] = np.linalg.norm(bh, axis=-1)
    sc[:, 3] = 0.5 * (ce[:, 0] + ce[:, 1])
    sr[:, 3] = 0.5 * np.linalg.norm(ce[:, 0] - ce[:, 1], axis=-1) + cr
    lo = np.min(sc - sr[..., None], axis=1)
    hi = np.max(sc + sr[..., None], axis=1)
    gc = 0.5 * (lo + hi)
    gr = np.max(np.linalg.norm(sc - gc[:, None], axis=-1) + sr, axis=1)
    return bc, br, bh, ce, cr, sc, sr, gc, gr


def _sphere_slack(clearance: float) -> float:
    """Extra reach for the bounding-sphere tests: two boxes inflated by clearance/2 grow √3·clearance/2 each."""
    return float(np.sqrt(3.0) * clearance)


def _index(index: NDArray) -> NDArray[np.int64]:
    return np.ascontiguousarray(np.asarray(index, dtype=np.int64).reshape(-1, 2))


def grippers_collide(parts: GripperParts, index: NDArray[np.integer], clearance: float = 0.0) -> NDArray[np.bool_]:
    """(M,) the grippers of grasps index[:, 0] and index[:, 1] intersect (or come closer than clearance).

    parts: N grippers (`simgrasp.gripper.placement.gripper_parts`); index (M, 2) rows of them.
    """
    idx = _index(index)
    out = np.empty(idx.shape[0], dtype=np.bool_)
    if idx.shape[0]:
        bc, br, bh, ce, cr, sc, sr, gc, gr = _arrays(parts)
        _pairs_collide(idx, bc, br, bh, ce, cr, sc, sr, gc, gr, float(clearance), _sphere_slack(clearance), out)
    return out


def colliding_parts(parts: GripperParts, index: NDArray[np.integer], clearance: float = 0.0) -> NDArray[np.bool_]:
    """(M, 4, 4): [m, i, j] is part i of grasp index[m, 0] against part j of grasp index[m, 1].

    Parts in the order of `simgrasp.gripper.placement.PART_NAMES`: finger_1, finger_2, palm, wrist.
    For diagnostics and tests; `grippers_collide` is the fast path.
    """
    idx = _index(index)
    out = np.zeros((idx.shape[0], N_PARTS, N_PARTS), dtype=np.bool_)
    if idx.shape[0]:
        bc, br, bh, ce, cr, sc, sr, _, _ = _arrays(parts)
        _part_matrix(idx, bc, br, bh, ce, cr, sc, sr, float(clearance), _sphere_slack(clearance), out)
    return out
