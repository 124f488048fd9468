"""Cameras of a composed scene: GraspNet-1B's two sensors and views on a hemisphere over the table.

Camera frames follow OpenCV (and GraspNet-1B): x right, y down, z forward along the optical axis.
A pixel (u, v) sees the ray K⁻¹ (u, v, 1); `table_T_camera` maps camera points to the table frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera in pixels: width, height, focal lengths fx, fy and principal point cx, cy."""

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> NDArray[np.float64]:
        """(3, 3) the camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, factor: float) -> "Intrinsics":
        """The same sensor at `factor` times the resolution (e.g. 0.5 for a quicker render)."""
        return Intrinsics(self.name, int(round(self.width * factor)), int(round(self.height * factor)),
                          self.fx * factor, self.fy * factor, self.cx * factor, self.cy * factor)


# GraspNet-1B's cameras (camK.npy of its scenes), 1280 x 720
REALSENSE_D435 = Intrinsics("realsense", 1280, 720, 927.17, 927.37, 651.32, 349.62)
KINECT_AZURE = Intrinsics("kinect", 1280, 720, 631.55, 631.21, 638.43, 366.50)
SENSORS = {"realsense": REALSENSE_D435, "kinect": KINECT_AZURE}


def look_at(eye: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """(4, 4) table_T_camera of a camera at `eye` whose optical axis passes through `target`, image
    rows along the table's downward direction (no roll)."""
    z = target - eye
    z = z / np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight down: any right vector will do
        x = np.array([1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    out = np.eye(4)
    out[:3, :3] = np.stack([x, y, z], axis=1)
    out[:3, 3] = eye
    return out


def hemisphere_views(count: int, radius: float, elevation_deg: tuple[float, float], rng: np.random.Generator,
                     target: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """(count, 4, 4) table_T_camera on a hemisphere: azimuths evenly spread with a random offset,
    elevations drawn in the given range (degrees above the table)."""
    target = np.zeros(3) if target is None else target
    offset = rng.uniform(0.0, 2 * np.pi)
    views = np.empty((count, 4, 4))
    for i in range(count):
        azimuth = offset + 2 * np.pi * i / count
        elevation = np.deg2rad(rng.uniform(*elevation_deg))
        eye = target + radius * np.array([np.cos(elevation) * np.cos(azimuth),
                                          np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
        views[i] = look_at(eye, target)
    return views


def project(K: NDArray[np.float64], camera_T_points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixels (..., 2) (u right, v down; pixel centres at integer + 0.5) and depths (...,) of camera-frame points (..., 3)."""
    z = camera_T_points[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * camera_T_points[..., 0] / z + K[0, 2]
        v = K[1, 1] * camera_T_points[..., 1] / z + K[1, 2]
    return np.stack([u, v], axis=-1), z
