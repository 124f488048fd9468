"""Signed distance grids: build (libigl), cache on disk, read SDFGen files, query batched.

Convention: φ < 0 inside the object. Node (i, j, k) sits at ``origin + spacing·(i, j, k)``.
Queries interpolate trilinearly; the gradient is the exact gradient of that interpolant.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.objects.cache import cached, mesh_key

if TYPE_CHECKING:
    from simgrasp.objects.cache import MeshLike

SDF_CACHE_VERSION = 1


@dataclass(frozen=True)
class SDFGrid:
    """values (nx, ny, nz) in m on a regular grid; origin (3,) is the min corner node."""

    values: NDArray[np.float64]
    origin: NDArray[np.float64]
    spacing: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.values.shape)  # type: ignore[return-value]

    @property
    def upper(self) -> NDArray[np.float64]:
        """(3,) the max corner node."""
        return self.origin + self.spacing * (np.asarray(self.shape) - 1)

    def query(self, points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """φ (...,) and ∇φ (..., 3) at points (..., 3).

        Outside the grid, φ is the boundary value plus the distance to the grid box, so it stays
        positive and grows away from the object.
        """
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 3)
        clamped = np.clip(flat, self.origin, self.upper)
        u = (clamped - self.origin) / self.spacing
        shape = np.asarray(self.shape)
        i0 = np.clip(np.floor(u).astype(np.int64), 0, shape - 2)
        f = u - i0
        v = self.values
        x0, y0, z0 = i0[:, 0], i0[:, 1], i0[:, 2]
        c = np.empty((flat.shape[0], 2, 2, 2))
        for a in (0, 1):
            for b in (0, 1):
                for d in (0, 1):
                    c[:, a, b, d] = v[x0 + a, y0 + b, z0 + d]
        fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
        # interpolate along z, then y, then x
        cz = c[:, :, :, 0] * (1 - fz)[:, None, None] + c[:, :, :, 1] * fz[:, None, None]  # (P,2,2)
        cyz = cz[:, :, 0] * (1 - fy)[:, None] + cz[:, :, 1] * fy[:, None]  # (P,2)
        phi = cyz[:, 0] * (1 - fx) + cyz[:, 1] * fx
        d_dx = cyz[:, 1] - cyz[:, 0]
        d_dy = (cz[:, 0, 1] - cz[:, 0, 0]) * (1 - fx) + (cz[:, 1, 1] - cz[:, 1, 0]) * fx
        dz = c[:, :, :, 1] - c[:, :, :, 0]  # (P,2,2)
        dzy = dz[:, :, 0] * (1 - fy)[:, None] + dz[:, :, 1] * fy[:, None]
        d_dz = dzy[:, 0] * (1 - fx) + dzy[:, 1] * fx
        grad = np.stack([d_dx, d_dy, d_dz], axis=1) / self.spacing
        outside = flat - clamped
        dist_out = np.linalg.norm(outside, axis=1)
        is_out = dist_out > 0
        if np.any(is_out):
            phi = phi + dist_out
            grad[is_out] = outside[is_out] / dist_out[is_out, None]
        return phi.reshape(pts.shape[:-1]), grad.reshape(pts.shape)


def build_sdf(mesh: MeshLike, spacing: float, padding: float) -> SDFGrid:
    """Exact signed distance (libigl, pseudonormal sign) at the nodes of a padded grid."""
    import igl  # with the scipy.sparse it imports, 0.3 s: only where a grid is built

    lo = mesh.bounds[0] - padding
    hi = mesh.bounds[1] + padding
    counts = np.maximum(np.ceil((hi - lo) / spacing).astype(np.int64) + 1, 2)
    axes = [lo[i] + spacing * np.arange(counts[i]) for i in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    signed, _, _, _ = igl.signed_distance(
        nodes,
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        np.ascontiguousarray(mesh.faces, dtype=np.int64),
        sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL,
    )
    return SDFGrid(values=np.asarray(signed).reshape(*counts), origin=lo.astype(np.float64), spacing=float(spacing))


def mesh_cache_key(mesh: MeshLike, spacing: float, padding: float) -> str:
    return mesh_key(mesh, f"sdf-v{SDF_CACHE_VERSION}|{spacing:.9g}|{padding:.9g}")


def _read_cached(path: Path) -> SDFGrid | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            values = np.asarray(data["values"], dtype=np.float64)
            origin = np.asarray(data["origin"], dtype=np.float64)
            spacing = float(data["spacing"])
        if values.ndim != 3 or origin.shape != (3,) or not np.all(np.isfinite(values)) or spacing <= 0:
            return None
        return SDFGrid(values, origin, spacing)
    except Exception:  # a corrupt or truncated cache file is rebuilt, never trusted
        return None


def _write_atomic(path: Path, grid: SDFGrid) -> None:
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, values=grid.values, origin=grid.origin, spacing=np.float64(grid.spacing))


def cached_sdf(mesh: MeshLike, spacing: float, padding: float, cache_dir: str | Path | None,
               name: str = "") -> SDFGrid:
    """The mesh's SDF grid, from the cache keyed by mesh content and resolution when possible."""
    what = f"building the SDF{f' of {name}' if name else ''} ({spacing * 1000:g} mm grid, cached afterwards)"
    return cached(cache_dir, mesh_cache_key(mesh, spacing, padding),
                  lambda: build_sdf(mesh, spacing, padding), _read_cached, _write_atomic, what)


def read_sdfgen(path: str | Path) -> SDFGrid:
    """Read a Dex-Net / GraspNet `textured.sdf` (SDFGen text format; x varies fastest)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "SDF file not found")
    try:
        lines = path.read_text().split("\n", 3)
        dims = np.array(lines[0].split(), dtype=np.int64)
        origin = np.array(lines[1].split(), dtype=np.float64)
        spacing = float(lines[2].split()[0])
        values = np.array(lines[3].split(), dtype=np.float64) if len(lines) > 3 else np.empty(0)
    except (ValueError, IndexError) as exc:
        raise InputError(path, f"malformed SDFGen header ({exc})") from None
    if dims.shape != (3,) or np.any(dims < 2) or origin.shape != (3,) or not spacing > 0:
        raise InputError(path, "malformed SDFGen header: need 'nx ny nz', an origin and a spacing > 0")
    expected = int(np.prod(dims))
    if values.size != expected:
        raise InputError(path, f"expected {expected} SDF values for {tuple(dims)}, found {values.size}")
    if not np.all(np.isfinite(values)):
        raise InputError(path, "SDF values contain NaN or inf")
    nx, ny, nz = (int(d) for d in dims)
    return SDFGrid(values.reshape(nz, ny, nx).transpose(2, 1, 0).copy(), origin, spacing)
