"""Pose arithmetic for the trial: 4x4 rigid transforms, MuJoCo's [x y z qw qx qy qz] poses, the motion
of object-frame points between two poses, a world direction's turn in the body frame, and distances
in a jaw's plane."""

from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray


def quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(w, x, y, z) of a rotation matrix (3, 3)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).reshape(9))
    return q


def pose7(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """[x y z qw qx qy qz] of a transform (4, 4)."""
    return np.concatenate([T[:3, 3], quat(T[:3, :3])])


def rigid_inverse(T: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def rotation_angle(R: NDArray[np.float64]) -> float:
    """The rotation angle (rad) of a rotation matrix (3, 3)."""
    cos = 0.5 * (float(np.trace(R)) - 1.0)
    return float(np.arccos(min(1.0, max(-1.0, cos))))


def direction_turn(ref: NDArray[np.float64], now: NDArray[np.float64], world_direction: NDArray[np.float64]) -> float:
    """rad: how far a world direction (3,) turned in the body's own frame between two of its poses (4, 4);
    a turn about that direction is none."""
    before = ref[:3, :3].T @ world_direction
    after = now[:3, :3].T @ world_direction
    cos = float(before @ after) / float(np.linalg.norm(before) * np.linalg.norm(after))
    return float(np.arccos(min(1.0, max(-1.0, cos))))


def relative_motion(ref: NDArray[np.float64], now: NDArray[np.float64]) -> tuple[float, float]:
    """Translation (m) and rotation (rad) between two poses (4, 4)."""
    return float(np.linalg.norm(now[:3, 3] - ref[:3, 3])), rotation_angle(ref[:3, :3].T @ now[:3, :3])


def points_motion(ref: NDArray[np.float64], now: NDArray[np.float64], points: NDArray[np.float64]) -> float:
    """The largest displacement (m) of object-frame points (P, 3) between two object poses (4, 4).

    The object's motion measured where the grippers hold it, not at its frame origin: a mesh's
    origin can lie far from the grasps (the hammer's at the handle's end, 17 cm from the head), where a
    4° turn about the grasps moves it 13 mm while the contacts move 2 mm."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    moved = p @ (now[:3, :3] - ref[:3, :3]).T + (now[:3, 3] - ref[:3, 3])
    return float(np.linalg.norm(moved, axis=1).max())


def in_plane(normal: NDArray[np.float64]) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """The projection onto the plane through the origin perpendicular to `normal` (3,), for points (..., 3)."""
    n = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    return lambda p: np.asarray(p, dtype=np.float64) - (np.asarray(p, dtype=np.float64) @ n)[..., None] * n


def _segment_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom <= 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.linalg.norm(p - (a + t * ab)))


def _triangle_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                       c: NDArray[np.float64]) -> float:
    """Distance from p to the triangle abc (its inside if p projects there, else its edges)."""
    n = np.cross(b - a, c - a)
    area2 = float(n @ n)
    if area2 <= 1e-18:
        return min(_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, a, c))
    q = p - float((p - a) @ n) / area2 * n  # projection onto the plane
    inside = all(float(np.cross(v1 - v0, q - v0) @ n) >= 0.0 for v0, v1 in ((a, b), (b, c), (c, a)))
    if inside:
        return float(np.linalg.norm(p - q))
    return min(_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, a, c))


def hull_distance(p: NDArray[np.float64], vertices: NDArray[np.float64]) -> float:
    """Distance from p (3,) to the convex hull of up to four points (V, 3): 0 inside it."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    best = min(float(np.linalg.norm(p - x)) for x in v)
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            best = min(best, _segment_distance(p, v[i], v[j]))
            for k in range(j + 1, len(v)):
                best = min(best, _triangle_distance(p, v[i], v[j], v[k]))
    return best
