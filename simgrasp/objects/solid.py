"""A checked closed mesh as plain arrays: what the analytic pipeline needs of an object's geometry.

trimesh (with the scipy and networkx it imports, about 0.7 s) loads and checks a mesh file
(`model.load_mesh`); the result is kept here as arrays and cached on disk, keyed by the file's
bytes and the loading options (`model.load_solid`), so a later run on the same file needs no
trimesh at all. `to_trimesh` rebuilds the trimesh object, unprocessed, for the stages that use it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from simgrasp.fileio.atomic import atomic_output

if TYPE_CHECKING:
    import trimesh

SOLID_CACHE_VERSION = 1


@dataclass(frozen=True)
class SolidMesh:
    """vertices (V, 3) in m and faces (F, 3), outward winding, of a watertight mesh, with its
    volume (m³), centre of mass (3,) and inertia (3, 3) about it for unit density (kg m², object axes)."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    volume: float
    center_mass: NDArray[np.float64]
    unit_inertia: NDArray[np.float64]

    @classmethod
    def from_trimesh(cls, mesh: trimesh.Trimesh) -> SolidMesh:
        props = mesh.mass_properties  # unit density
        return cls(vertices=np.ascontiguousarray(mesh.vertices, dtype=np.float64),
                   faces=np.ascontiguousarray(mesh.faces, dtype=np.int64), volume=float(mesh.volume),
                   center_mass=np.asarray(props["center_mass"], dtype=np.float64),
                   unit_inertia=np.asarray(props["inertia"], dtype=np.float64))

    def to_trimesh(self) -> trimesh.Trimesh:
        """The same triangles as a trimesh object (not processed again: vertices and faces unchanged)."""
        import trimesh

        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.faces.copy(), process=False)

    @property
    def bounds(self) -> NDArray[np.float64]:
        """(2, 3) the lowest and the highest vertex coordinates."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def extents(self) -> NDArray[np.float64]:
        """(3,) the axis-aligned bounding box's size."""
        lo, hi = self.bounds
        return hi - lo


def read_solid(path: Path) -> SolidMesh | None:
    """A cached SolidMesh, or None when the entry is unreadable or inconsistent (it is then rebuilt)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            solid = SolidMesh(vertices=np.asarray(data["vertices"], dtype=np.float64),
                              faces=np.asarray(data["faces"], dtype=np.int64), volume=float(data["volume"]),
                              center_mass=np.asarray(data["center_mass"], dtype=np.float64),
                              unit_inertia=np.asarray(data["unit_inertia"], dtype=np.float64))
    except Exception:  # a corrupt or truncated cache file is rebuilt, never trusted
        return None
    v, f = solid.vertices, solid.faces
    if (v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0
            or solid.center_mass.shape != (3,) or solid.unit_inertia.shape != (3, 3)
            or not (np.all(np.isfinite(v)) and np.isfinite(solid.volume) and solid.volume > 0)
            or f.min() < 0 or f.max() >= len(v)):
        return None
    return solid


def write_solid(path: Path, solid: SolidMesh) -> None:
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, vertices=solid.vertices, faces=solid.faces, volume=np.float64(solid.volume),
                 center_mass=solid.center_mass, unit_inertia=solid.unit_inertia)
