"""GraspNet-1B's grasp parameterisation: the 300 approach views, template rotations, poses.

Everything here follows ``graspnet-1b-format.md`` (beside DESIGN.md). The views and the template
rotations are computed in float32 on purpose, as graspnetAPI computes them: the float64 values of
the views differ by up to 5e-5 rad, which would move every decoded grasp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

NUM_VIEWS = 300
NUM_ANGLES = 12
NUM_DEPTHS = 4
GOLDEN_PHI = (np.sqrt(5.0) - 1.0) / 2.0


def approach_views(num_views: int = NUM_VIEWS) -> NDArray[np.float32]:
    """(num_views, 3) float32 Fibonacci-lattice view points on the unit sphere.

    i = arange(V) (float32), z = (2i+1)/V − 1, x = √(1−z²)·cos(2iπφ), y = √(1−z²)·sin(2iπφ),
    every operation in float32 (constants rounded to float32 first, left to right as written).
    """
    f32 = np.float32
    i = np.arange(num_views, dtype=f32)
    z = (f32(2) * i + f32(1)) / f32(num_views) - f32(1)
    arg = f32(2) * i * f32(np.pi) * f32(GOLDEN_PHI)
    radius = np.sqrt(f32(1) - z * z)
    views = np.stack([radius * np.cos(arg), radius * np.sin(arg), z], axis=1)
    return views.astype(f32, copy=False)


def template_rotations(approach: NDArray[np.float32], angle: NDArray[np.float32]) -> NDArray[np.float32]:
    """(M, 3, 3) float32 gripper rotations from approach vectors (M, 3) and in-plane angles (M,).

    ax = a/|a|; ay = normalize([−a_y, a_x, 0]) ([0, 1, 0] where that is zero); az = ax × ay;
    R = [ax ay az] · Rx(θ), Rx = [[1,0,0],[0,c,−s],[0,s,c]]. Computed in float32.
    """
    a = np.asarray(approach, dtype=np.float32).reshape(-1, 3)
    theta = np.asarray(angle, dtype=np.float32).reshape(-1)
    zeros = np.zeros(a.shape[0], dtype=np.float32)
    ay = np.stack([-a[:, 1], a[:, 0], zeros], axis=1)
    degenerate = np.linalg.norm(ay, axis=1) == 0
    ay[degenerate] = np.array([0, 1, 0], dtype=np.float32)
    ax = a / np.linalg.norm(a, axis=1, keepdims=True)
    ay = ay / np.linalg.norm(ay, axis=1, keepdims=True)
    az = np.cross(ax, ay)
    frame = np.stack([ax, ay, az], axis=2)  # columns ax, ay, az
    c, s = np.cos(theta), np.sin(theta)
    rx = np.zeros((a.shape[0], 3, 3), dtype=np.float32)
    rx[:, 0, 0] = 1
    rx[:, 1, 1] = c
    rx[:, 1, 2] = -s
    rx[:, 2, 1] = s
    rx[:, 2, 2] = c
    return np.matmul(frame, rx).astype(np.float32, copy=False)


def quaternion_wxyz_to_matrix(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3, 3) rotation of a quaternion (w, x, y, z), normalised first. Raises ValueError on zero."""
    q = np.asarray(quat, dtype=np.float64)
    norm = float(np.linalg.norm(q))
    if not norm > 0 or not np.isfinite(norm):
        raise ValueError("quaternion has zero or non-finite norm")
    w, x, y, z = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rigid(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> NDArray[np.float64]:
    """(4, 4) homogeneous transform [R | t]."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def invert_rigid(a_T_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """b_T_a for a rigid a_T_b (4, 4): [Rᵀ | −Rᵀt]."""
    rot = a_T_b[:3, :3]
    return rigid(rot.T, -rot.T @ a_T_b[:3, 3])


def rigid_error(a_T_b: NDArray[np.float64]) -> float:
    """How far a (4, 4) is from a proper rigid transform: max of |RᵀR − I|, |det R − 1|, |last row − e4|."""
    m = np.asarray(a_T_b, dtype=np.float64)
    rot = m[:3, :3]
    return float(max(np.abs(rot.T @ rot - np.eye(3)).max(), abs(np.linalg.det(rot) - 1.0),
                     np.abs(m[3] - np.array([0.0, 0.0, 0.0, 1.0])).max()))


def table_gravity_in(table_R_frame: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3,) unit gravity in a frame, from that frame's rotation into the z-up table frame: −R[2, :]."""
    g = -np.asarray(table_R_frame, dtype=np.float64)[2, :]
    return g / np.linalg.norm(g)
