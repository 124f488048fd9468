"""Grasp non-maximum suppression with GraspNet's semantics.

Greedy by descending score: a grasp is suppressed when a kept grasp lies within `translation`
(m) of it **and** within `rotation` (rad) of it, the rotation distance being the angle of R_iᵀR_j.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from simgrasp.grasps.array import Grasps


def rotation_angles(rotation: NDArray[np.float64], others: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (M,) of R_iᵀ R_j between one rotation (3, 3) and others (M, 3, 3)."""
    trace = np.einsum("ij,mij->m", rotation, others)
    return np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))


def nms_indices(grasps: Grasps, translation: float, rotation: float) -> NDArray[np.int64]:
    """Indices of the kept grasps, in descending score order (ties keep input order)."""
    order = np.argsort(-grasps.scores, kind="stable")
    t = grasps.translations[order]
    rot = grasps.rotations[order]
    alive = np.ones(len(order), dtype=bool)
    kept: list[int] = []
    for i in range(len(order)):
        if not alive[i]:
            continue
        kept.append(i)
        rest = np.flatnonzero(alive[i + 1 :]) + i + 1
        if rest.size == 0:
            break
        near = np.linalg.norm(t[rest] - t[i], axis=1) < translation
        cand = rest[near]
        if cand.size:
            alive[cand[rotation_angles(rot[i], rot[cand]) < rotation]] = False
    return order[np.asarray(kept, dtype=np.int64)]


def grasp_nms(grasps: Grasps, translation: float = 0.03, rotation_deg: float = 30.0) -> Grasps:
    """The grasps kept by NMS, highest score first."""
    return grasps[nms_indices(grasps, translation, np.deg2rad(rotation_deg))]
