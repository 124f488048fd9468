"""Batched parallel-jaw grasps in the GraspNet-1B 17-column layout.

Row layout: ``[score, width, height, depth, R (9, row-major), t (3), object_id]``.
R's columns are the gripper axes: x approach (wrist toward object), y closing axis (jaw to jaw),
z = x × y. Jaw endpoints are ``t ∓ (width/2)·y``.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from simgrasp.errors import InputError

GRASP_COLUMNS = 17
ROTATION_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Grasps:
    """N grasps. `array` is (N, 17) float64 in the GraspNet-1B layout."""

    array: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.array.ndim != 2 or self.array.shape[1] != GRASP_COLUMNS:
            raise ValueError(f"grasp array must be (N, {GRASP_COLUMNS}), got {self.array.shape}")

    def __len__(self) -> int:
        return int(self.array.shape[0])

    def __getitem__(self, index: NDArray[np.bool_] | NDArray[np.int_] | slice) -> "Grasps":
        return Grasps(np.ascontiguousarray(self.array[index]).reshape(-1, GRASP_COLUMNS))

    @property
    def scores(self) -> NDArray[np.float64]:
        """(N,)"""
        return self.array[:, 0]

    @property
    def widths(self) -> NDArray[np.float64]:
        """(N,) jaw opening in m."""
        return self.array[:, 1]

    @property
    def heights(self) -> NDArray[np.float64]:
        """(N,)"""
        return self.array[:, 2]

    @property
    def depths(self) -> NDArray[np.float64]:
        """(N,) how far the fingertips reach beyond t along x."""
        return self.array[:, 3]

    @property
    def rotations(self) -> NDArray[np.float64]:
        """(N, 3, 3) frame_R_gripper; columns are the approach, closing and normal axes."""
        return self.array[:, 4:13].reshape(-1, 3, 3)

    @property
    def translations(self) -> NDArray[np.float64]:
        """(N, 3) grasp centre t."""
        return self.array[:, 13:16]

    @property
    def object_ids(self) -> NDArray[np.int64]:
        """(N,)"""
        return self.array[:, 16].astype(np.int64)

    @property
    def approach(self) -> NDArray[np.float64]:
        """(N, 3) x axis."""
        return self.rotations[:, :, 0]

    @property
    def closing(self) -> NDArray[np.float64]:
        """(N, 3) y axis, from jaw 1 toward jaw 2."""
        return self.rotations[:, :, 1]

    def jaw_endpoints(self) -> NDArray[np.float64]:
        """(N, 2, 3): jaw 1 at t − (w/2)·y, jaw 2 at t + (w/2)·y."""
        half = 0.5 * self.widths[:, None] * self.closing
        t = self.translations
        return np.stack([t - half, t + half], axis=1)

    def wrist_points(self, d_approach: float) -> NDArray[np.float64]:
        """(N, 3): t − d_approach·x."""
        return self.translations - d_approach * self.approach

    def transformed(self, a_T_b: NDArray[np.float64]) -> "Grasps":
        """Grasps given in frame b, re-expressed in frame a."""
        rot = a_T_b[:3, :3]
        out = self.array.copy()
        out[:, 4:13] = np.einsum("ij,njk->nik", rot, self.rotations).reshape(-1, 9)
        out[:, 13:16] = self.translations @ rot.T + a_T_b[:3, 3]
        return Grasps(out)

    def save(self, path: str | Path) -> None:
        """Save as GraspNet's GraspGroup.save_npy does: a plain (N, 17) float array."""
        np.save(Path(path), self.array)

    @staticmethod
    def from_rows(
        score: NDArray[np.float64],
        width: NDArray[np.float64],
        depth: NDArray[np.float64],
        rotation: NDArray[np.float64],
        translation: NDArray[np.float64],
        object_id: int | NDArray[np.int_] = 0,
        height: float = 0.02,
    ) -> "Grasps":
        n = len(score)
        arr = np.empty((n, GRASP_COLUMNS))
        arr[:, 0] = score
        arr[:, 1] = width
        arr[:, 2] = height
        arr[:, 3] = depth
        arr[:, 4:13] = np.asarray(rotation, dtype=np.float64).reshape(n, 9)
        arr[:, 13:16] = translation
        arr[:, 16] = object_id
        return Grasps(arr)


def validate_grasp_array(array: NDArray, source: str, max_width: float) -> None:
    """Raise InputError naming `source` and the first bad row."""
    if array.ndim != 2 or array.shape[1] != GRASP_COLUMNS:
        raise InputError(source, f"grasp array must have shape (N, {GRASP_COLUMNS}), got {array.shape}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise InputError(source, f"grasp array must be real numbers, got dtype {array.dtype}")
    if array.shape[0] == 0:
        raise InputError(source, "grasp array is empty")
    arr = array.astype(np.float64)

    def first(bad: NDArray[np.bool_], what: str) -> None:
        rows = np.flatnonzero(bad)
        if rows.size:
            raise InputError(source, f"row {rows[0]}: {what}")

    first(~np.isfinite(arr).all(axis=1), "non-finite value (NaN or inf)")
    rot = arr[:, 4:13].reshape(-1, 3, 3)
    ortho_err = np.abs(np.einsum("nji,njk->nik", rot, rot) - np.eye(3)).max(axis=(1, 2))
    first(ortho_err > ROTATION_TOLERANCE, f"rotation is not orthonormal (tolerance {ROTATION_TOLERANCE})")
    first(np.abs(np.linalg.det(rot) - 1.0) > ROTATION_TOLERANCE, "rotation has det != +1")
    first(arr[:, 1] <= 0, "width must be > 0")
    first(arr[:, 1] > max_width + 1e-9, f"width exceeds the gripper's maximum opening {max_width} m")
    first(arr[:, 3] < 0, "depth must be >= 0")
    first(arr[:, 16] != np.round(arr[:, 16]), "object id is not an integer")


def load_grasps(path: str | Path, max_width: float) -> Grasps:
    """Load a GraspGroup `.npy` (N, 17) array and validate it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "grasp file not found")
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "pickle" in text:  # numpy's guess for any file without a .npy header
            text = "no .npy header"
        raise InputError(path, f"not an (N, 17) .npy grasp array ({text})") from None
    if not isinstance(array, np.ndarray):
        raise InputError(path, "expected a single .npy array, got an .npz archive")
    validate_grasp_array(array, str(path), max_width)
    return Grasps(np.ascontiguousarray(array, dtype=np.float64))
