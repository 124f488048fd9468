"""A small built-in object with antipodal face grasps, so the pipeline runs with no download."""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray

from simgrasp.grasps.array import Grasps


def demo_box(extents: tuple[float, float, float] = (0.06, 0.08, 0.14)) -> trimesh.Trimesh:
    """A closed box centred at the origin, extents in m."""
    return trimesh.creation.box(extents=extents)


def box_face_grasps(extents: NDArray[np.float64] | tuple[float, float, float], count: int,
                    rng: np.random.Generator, margin: float = 0.01, depth: float = 0.02,
                    max_width: float = 0.1, edge_clearance: float = 0.012, tilt_deg: float = 0.0) -> Grasps:
    """Antipodal grasps across opposite box faces, with approach directions in the face planes.

    Closing axes are drawn among the box axes that fit the gripper (extent + margin ≤ max_width).
    The grasp point lies on the mid-plane between the two faces, away from the edges by
    `edge_clearance`; the approach direction is a random unit vector perpendicular to the closing axis.
    With `tilt_deg` > 0 each closing axis is turned about the approach axis by up to that angle,
    so grasps beyond the friction-cone angle are no longer antipodal.
    """
    ext = np.asarray(extents, dtype=np.float64)
    axes = np.flatnonzero(ext + margin <= max_width)
    if axes.size == 0:
        raise ValueError("no box axis fits inside the gripper opening")
    closing_axis = rng.choice(axes, size=count)
    rot = np.empty((count, 3, 3))
    t = np.empty((count, 3))
    for n, a in enumerate(closing_axis):
        y = np.zeros(3)
        y[a] = rng.choice([-1.0, 1.0])
        others = [i for i in range(3) if i != a]
        angle = rng.uniform(0, 2 * np.pi)
        x = np.zeros(3)
        x[others[0]], x[others[1]] = np.cos(angle), np.sin(angle)
        tilt = np.deg2rad(rng.uniform(-tilt_deg, tilt_deg))
        y = np.cos(tilt) * y + np.sin(tilt) * np.cross(x, y)  # rotate y about x
        rot[n] = np.stack([x, y, np.cross(x, y)], axis=1)
        p = np.zeros(3)
        for i in others:
            half = 0.5 * ext[i] - edge_clearance
            p[i] = rng.uniform(-half, half)
        t[n] = p
    cos_tilt = np.abs(rot[np.arange(count), closing_axis, 1])  # |y · box axis|
    width = np.minimum(ext[closing_axis] / np.maximum(cos_tilt, 1e-3) + margin, max_width)
    score = rng.uniform(0.1, 1.0, size=count)
    return Grasps.from_rows(score, width, np.full(count, depth), rot, t)
