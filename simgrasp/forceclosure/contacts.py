"""Jaw contacts from the object SDF.

Jaw 1 starts at g1 = t − (w/2)·y and closes along +y; jaw 2 starts at g2 = t + (w/2)·y and closes
along −y. Each walks λ ∈ [0, w] to the first sample with φ ≤ 0, and the crossing is refined by
bisection. The normal is inward: n = −∇φ/‖∇φ‖.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import SDFGrid


class JawContact(IntEnum):
    OK = 0
    MISSED = 1  # the jaw's line of action meets no surface within the opening
    STARTS_INSIDE = 2  # the jaw starts inside the object
    NO_NORMAL = 3  # the SDF gradient vanishes at the crossing


@dataclass(frozen=True)
class GraspContacts:
    """points and normals (N, 2, 3), object frame, jaw 1 then jaw 2; status (N, 2) JawContact."""

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    status: NDArray[np.uint8]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N,) both jaws found a contact."""
        return np.all(self.status == JawContact.OK, axis=1)


def find_contacts(grasps: Grasps, sdf: SDFGrid, tolerance: float = 1e-4, step_fraction: float = 0.5,
                  chunk: int = 4096) -> GraspContacts:
    n = len(grasps)
    ends = grasps.jaw_endpoints()  # (N,2,3)
    y = grasps.closing
    starts = ends.reshape(-1, 3)  # (2N,3): jaw1 of grasp0, jaw2 of grasp0, ...
    dirs = np.stack([y, -y], axis=1).reshape(-1, 3)
    reach = np.repeat(grasps.widths, 2)
    points = np.zeros((2 * n, 3))
    normals = np.zeros((2 * n, 3))
    status = np.zeros(2 * n, dtype=np.uint8)
    step = step_fraction * sdf.spacing
    for a in range(0, 2 * n, chunk):
        b = min(2 * n, a + chunk)
        p, nr, st = _march(sdf, starts[a:b], dirs[a:b], reach[a:b], step, tolerance)
        points[a:b], normals[a:b], status[a:b] = p, nr, st
    return GraspContacts(points.reshape(n, 2, 3), normals.reshape(n, 2, 3), status.reshape(n, 2))


def _march(sdf: SDFGrid, starts: NDArray[np.float64], dirs: NDArray[np.float64], reach: NDArray[np.float64],
           step: float, tolerance: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint8]]:
    """Rays (R, 3) from starts along unit dirs up to `reach` (R,)."""
    r = starts.shape[0]
    samples = int(np.ceil(reach.max() / step)) + 1
    lam = np.minimum(np.arange(samples)[None, :] * step, reach[:, None])  # (R,S), last = reach
    pts = starts[:, None, :] + lam[..., None] * dirs[:, None, :]
    phi, _ = sdf.query(pts)
    inside = phi <= 0.0
    status = np.full(r, JawContact.OK, dtype=np.uint8)
    status[inside[:, 0]] = JawContact.STARTS_INSIDE
    hit = inside.any(axis=1)
    status[~hit] = JawContact.MISSED
    active = status == JawContact.OK
    first = np.argmax(inside, axis=1)
    rows = np.arange(r)
    lo = np.where(active, lam[rows, np.maximum(first - 1, 0)], 0.0)
    hi = np.where(active, lam[rows, first], 0.0)
    iterations = int(np.ceil(np.log2(max(step, tolerance) / tolerance))) + 1
    for _ in range(max(iterations, 1)):
        mid = 0.5 * (lo + hi)
        phi_mid, _ = sdf.query(starts + mid[:, None] * dirs)
        in_mid = phi_mid <= 0.0
        hi = np.where(in_mid, mid, hi)
        lo = np.where(in_mid, lo, mid)
    # the crossing lies in [lo, hi], hi - lo < tolerance; take the linear zero of φ in the bracket
    phi_lo, _ = sdf.query(starts + lo[:, None] * dirs)
    phi_hi, _ = sdf.query(starts + hi[:, None] * dirs)
    denom = phi_lo - phi_hi
    frac = np.where(denom > 0, phi_lo / np.where(denom > 0, denom, 1.0), 0.5)
    lam_c = lo + np.clip(frac, 0.0, 1.0) * (hi - lo)
    contact = starts + lam_c[:, None] * dirs
    _, grad = sdf.query(contact)
    norm = np.linalg.norm(grad, axis=1)
    no_normal = active & (norm < 1e-6)
    status[no_normal] = JawContact.NO_NORMAL
    normal = -grad / np.where(norm > 0, norm, 1.0)[:, None]
    good = status == JawContact.OK
    contact[~good] = 0.0
    normal[~good] = 0.0
    return contact, normal, status
