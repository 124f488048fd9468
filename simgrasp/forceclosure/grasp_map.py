"""Contact frames and grasp maps for point contacts with friction, about the centre of mass.

Contact frame i has columns [t1 t2 n] with n the inward normal. A contact force f_i (3,) given in
that frame maps to the object wrench G_i f_i with G_i = [[R_i], [[p_i − c]× R_i]] (6, 3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def contact_frames(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 3, 3) rotations whose third column is the unit normal (..., 3)."""
    n = normals / np.linalg.norm(normals, axis=-1, keepdims=True)
    # helper axis: the coordinate axis least aligned with n
    helper = np.zeros_like(n)
    np.put_along_axis(helper, np.argmin(np.abs(n), axis=-1)[..., None], 1.0, axis=-1)
    t1 = np.cross(helper, n)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.cross(n, t1)
    return np.stack([t1, t2, n], axis=-1)


def skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 3, 3) cross-product matrices of v (..., 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def grasp_matrix(contacts: NDArray[np.float64], normals: NDArray[np.float64], com: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """G (M, 6, 3C) and contact frames (M, C, 3, 3) for contacts and inward normals (M, C, 3).

    Torques are taken about `com` (3,). Columns 3i..3i+2 of G belong to contact i.
    """
    frames = contact_frames(normals)
    arms = contacts - com
    torque_maps = skew(arms) @ frames  # (M,C,3,3)
    per_contact = np.concatenate([frames, torque_maps], axis=-2)  # (M,C,6,3)
    m, c = contacts.shape[:2]
    grasp = per_contact.transpose(0, 2, 1, 3).reshape(m, 6, 3 * c)
    return grasp, frames


def grasp_rank(grasp: NDArray[np.float64], rank_tol: float) -> NDArray[np.int64]:
    """(M,) numerical rank: singular values above rank_tol × the largest."""
    sv = np.linalg.svd(grasp, compute_uv=False)
    return np.sum(sv > rank_tol * sv[:, :1], axis=1)


def external_wrench(mass: float, gravity_dir: NDArray[np.float64], k: float, g: float) -> NDArray[np.float64]:
    """(6,) the load k·m·g·ĝ applied at the centre of mass (no torque about it)."""
    wrench = np.zeros(6)
    wrench[:3] = k * mass * g * np.asarray(gravity_dir) / np.linalg.norm(gravity_dir)
    return wrench
