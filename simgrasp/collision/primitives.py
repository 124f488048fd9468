"""Exact narrow-phase tests between oriented boxes and capsules, compiled with numba.

- box–box: the separating axis theorem over the 15 candidate axes (3 + 3 face normals, 9 edge
  cross products). Near-parallel edge pairs are made safe by adding `SAT_EPS` to |R|, which can only
  report an overlap for boxes closer than ~1e-9 m, never miss one.
- segment–box: the squared distance from a segment to a box is a convex, piecewise-quadratic
  function of the segment parameter; it is minimised exactly on each piece between the points
  where the segment crosses a slab face.
- segment–segment: closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9).

A capsule collides with a box when its segment is closer to the box than its radius, and two
capsules collide when their segments are closer than the sum of their radii.

Shapes: a box is a centre (3,), a rotation frame_R_box (3, 3) whose columns are its axes, and half
extents (3,). The `*_batch` wrappers take K of each (for checks and tests; the pipeline calls the single tests from
`collision.pairs`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from simgrasp.fileio.jit import njit

SAT_EPS = 1e-9


@njit(cache=True, fastmath=False)
def box_box_overlap(c1, r1, h1, c2, r2, h2):  # type: ignore[no-untyped-def]
    """True when two oriented boxes intersect (touching counts as intersecting)."""
    rot = np.empty((3, 3))
    absr = np.empty((3, 3))
    t = np.empty(3)
    for i in range(3):
        t[i] = r1[0, i] * (c2[0] - c1[0]) + r1[1, i] * (c2[1] - c1[1]) + r1[2, i] * (c2[2] - c1[2])
        for j in range(3):
            v = r1[0, i] * r2[0, j] + r1[1, i] * r2[1, j] + r1[2, i] * r2[2, j]
            rot[i, j] = v
            absr[i, j] = abs(v) + SAT_EPS
    for i in range(3):  # box 1's face normals
        rb = h2[0] * absr[i, 0] + h2[1] * absr[i, 1] + h2[2] * absr[i, 2]
        if abs(t[i]) > h1[i] + rb:
            return False
    for j in range(3):  # box 2's face normals
        ra = h1[0] * absr[0, j] + h1[1] * absr[1, j] + h1[2] * absr[2, j]
        tj = t[0] * rot[0, j] + t[1] * rot[1, j] + t[2] * rot[2, j]
        if abs(tj) > ra + h2[j]:
            return False
    for i in range(3):  # edge cross products A_i x B_j
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        for j in range(3):
            j1 = (j + 1) % 3
            j2 = (j + 2) % 3
            ra = h1[i1] * absr[i2, j] + h1[i2] * absr[i1, j]
            rb = h2[j1] * absr[i, j2] + h2[j2] * absr[i, j1]
            if abs(t[i2] * rot[i1, j] - t[i1] * rot[i2, j]) > ra + rb:
                return False
    return True


@njit(cache=True)
def _box_excess_sq(p, d, s, h):  # type: ignore[no-untyped-def]
    """Squared distance from the point p + s·d (box frame) to the box of half extents h."""
    total = 0.0
    for i in range(3):
        e = abs(p[i] + s * d[i]) - h[i]
        if e > 0.0:
            total += e * e
    return total


@njit(cache=True)
def segment_box_distance_sq(p0, p1, c, r, h):  # type: ignore[no-untyped-def]
    """Squared distance between the segment p0–p1 and an oriented box (0 when they intersect)."""
    p = np.empty(3)
    d = np.empty(3)
    for i in range(3):
        p[i] = r[0, i] * (p0[0] - c[0]) + r[1, i] * (p0[1] - c[1]) + r[2, i] * (p0[2] - c[2])
        d[i] = r[0, i] * (p1[0] - p0[0]) + r[1, i] * (p1[1] - p0[1]) + r[2, i] * (p1[2] - p0[2])
    breaks = np.empty(8)
    breaks[0] = 0.0
    breaks[1] = 1.0
    nb = 2
    for i in range(3):
        if d[i] != 0.0:
            for sign in (-1.0, 1.0):
                s = (sign * h[i] - p[i]) / d[i]
                if 0.0 < s < 1.0:
                    breaks[nb] = s
                    nb += 1
    # insertion sort of the few breakpoints
    for a in range(1, nb):
        v = breaks[a]
        b = a - 1
        while b >= 0 and breaks[b] > v:
            breaks[b + 1] = breaks[b]
            b -= 1
        breaks[b + 1] = v
    best = _box_excess_sq(p, d, 1.0, h)
    for k in range(nb - 1):
        sa = breaks[k]
        sb = breaks[k + 1]
        fa = _box_excess_sq(p, d, sa, h)
        if fa < best:
            best = fa
        sm = 0.5 * (sa + sb)
        qa = 0.0
        qb = 0.0
        for i in range(3):  # on this piece each axis is either inside its slab or beyond one face
            u = p[i] + sm * d[i]
            if u > h[i]:
                e = p[i] - h[i]
            elif u < -h[i]:
                e = p[i] + h[i]
            else:
                continue
            qa += d[i] * d[i]
            qb += d[i] * e
        if qa > 0.0:
            s = -qb / qa
            if s < sa:
                s = sa
            elif s > sb:
                s = sb
            fs = _box_excess_sq(p, d, s, h)
            if fs < best:
                best = fs
    return best


@njit(cache=True)
def segment_segment_distance_sq(p1, q1, p2, q2):  # type: ignore[no-untyped-def]
    """Squared distance between the segments p1–q1 and p2–q2."""
    d1 = q1 - p1
    d2 = q2 - p2
    rr = p1 - p2
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * rr[0] + d2[1] * rr[1] + d2[2] * rr[2]
    eps = 1e-18
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1[0] * rr[0] + d1[1] * rr[1] + d1[2] * rr[2]
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    total = 0.0
    for i in range(3):
        v = p1[i] + s * d1[i] - p2[i] - t * d2[i]
        total += v * v
    return total


@njit(cache=True)
def _box_box_batch(c1, r1, h1, c2, r2, h2, out):  # type: ignore[no-untyped-def]
    for k in range(out.shape[0]):
        out[k] = box_box_overlap(c1[k], r1[k], h1[k], c2[k], r2[k], h2[k])


@njit(cache=True)
def _segment_box_batch(p0, p1, c, r, h, out):  # type: ignore[no-untyped-def]
    for k in range(out.shape[0]):
        out[k] = np.sqrt(segment_box_distance_sq(p0[k], p1[k], c[k], r[k], h[k]))


@njit(cache=True)
def _segment_segment_batch(p1, q1, p2, q2, out):  # type: ignore[no-untyped-def]
    for k in range(out.shape[0]):
        out[k] = np.sqrt(segment_segment_distance_sq(p1[k], q1[k], p2[k], q2[k]))


def _f64(a: NDArray) -> NDArray[np.float64]:
    return np.ascontiguousarray(a, dtype=np.float64)


def boxes_overlap(c1: NDArray, r1: NDArray, h1: NDArray, c2: NDArray, r2: NDArray, h2: NDArray) -> NDArray[np.bool_]:
    """(K,) box 1 intersects box 2. centres (K, 3), rotations (K, 3, 3), half extents (K, 3)."""
    out = np.empty(len(c1), dtype=np.bool_)
    _box_box_batch(_f64(c1), _f64(r1), _f64(h1), _f64(c2), _f64(r2), _f64(h2), out)
    return out


def segment_box_distance(p0: NDArray, p1: NDArray, c: NDArray, r: NDArray, h: NDArray) -> NDArray[np.float64]:
    """(K,) distance from segments p0–p1 (K, 3) to boxes (centre (K, 3), rotation (K, 3, 3), half (K, 3))."""
    out = np.empty(len(p0))
    _segment_box_batch(_f64(p0), _f64(p1), _f64(c), _f64(r), _f64(h), out)
    return out


def segment_segment_distance(p1: NDArray, q1: NDArray, p2: NDArray, q2: NDArray) -> NDArray[np.float64]:
    """(K,) distance between segments p1–q1 and p2–q2, all (K, 3)."""
    out = np.empty(len(p1))
    _segment_segment_batch(_f64(p1), _f64(q1), _f64(p2), _f64(q2), out)
    return out
