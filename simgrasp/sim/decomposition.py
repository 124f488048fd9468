"""Convex decomposition with CoACD, cached on disk by mesh content and parameters.

The simulator needs convex collision geometry; CoACD (collision-aware approximate convex
decomposition) splits the object into convex hulls that follow concavities such as a mug's
cavity and handle. Results are stored as one `.npz` per (mesh, parameters), written atomically;
a cache file that cannot be read is rebuilt.

The shipped objects carry their decomposition at the default parameters as a collision model
beside the visual mesh (`models/objects/<name>/hulls-<key>.npz`, written by
`scripts/make_objects.py`), so a first run does not wait for CoACD on them. It is used exactly when
its key, the same key as the cache's (mesh content and parameters), matches: another mesh or
other `coacd.*` settings decompose as before.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from simgrasp.config import CoACDConfig
from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.objects.cache import cached, mesh_key

CACHE_VERSION = 1
SHIPPED_PREFIX = "hulls-"  # models/objects/<name>/hulls-<key>.npz: a shipped object's collision hulls


@dataclass(frozen=True)
class ConvexParts:
    """K convex hulls of one object, in the object frame: vertices[k] (V_k, 3), faces[k] (F_k, 3)."""

    vertices: tuple[NDArray[np.float64], ...]
    faces: tuple[NDArray[np.int64], ...]

    def __len__(self) -> int:
        return len(self.vertices)

    def meshes(self) -> list[trimesh.Trimesh]:
        return [trimesh.Trimesh(v, f, process=False) for v, f in zip(self.vertices, self.faces)]


def _params(cfg: CoACDConfig) -> dict[str, object]:
    return {k: v for k, v in dataclasses.asdict(cfg).items() if k != "cache_dir"}


def cache_key(mesh: trimesh.Trimesh, cfg: CoACDConfig) -> str:
    return mesh_key(mesh, f"coacd-v{CACHE_VERSION}|{json.dumps(_params(cfg), sort_keys=True)}")


def run_coacd(mesh: trimesh.Trimesh, cfg: CoACDConfig, name: str = "mesh") -> ConvexParts:
    """Decompose with CoACD; a failure is an InputError naming the mesh."""
    import coacd

    coacd.set_log_level("error")
    try:
        parts = coacd.run_coacd(
            coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)),
            threshold=cfg.threshold,
            max_convex_hull=cfg.max_convex_hull,
            preprocess_mode=cfg.preprocess_mode,
            preprocess_resolution=cfg.preprocess_resolution,
            resolution=cfg.resolution,
            mcts_iterations=cfg.mcts_iterations,
            max_ch_vertex=cfg.max_ch_vertex,
            seed=cfg.seed,
        )
    except Exception as exc:  # CoACD raises plain RuntimeErrors from C++
        raise InputError(name, f"CoACD convex decomposition failed ({exc})") from None
    if not parts:
        raise InputError(name, "CoACD convex decomposition returned no parts")
    vertices = tuple(np.asarray(v, dtype=np.float64).reshape(-1, 3) for v, _ in parts)
    faces = tuple(np.asarray(f, dtype=np.int64).reshape(-1, 3) for _, f in parts)
    for v in vertices:
        if v.shape[0] < 4 or not np.all(np.isfinite(v)):
            raise InputError(name, "CoACD returned a degenerate convex part")
    return ConvexParts(vertices, faces)


def _read(path: Path) -> ConvexParts | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            count = int(data["count"])
            vertices = tuple(np.asarray(data[f"v{k}"], dtype=np.float64) for k in range(count))
            faces = tuple(np.asarray(data[f"f{k}"], dtype=np.int64) for k in range(count))
        if count < 1 or any(v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)) for v in vertices):
            return None
        return ConvexParts(vertices, faces)
    except Exception:  # corrupt, truncated or foreign: rebuild
        return None


def _write_atomic(path: Path, parts: ConvexParts) -> None:
    arrays: dict[str, NDArray] = {"count": np.int64(len(parts))}
    for k, (v, f) in enumerate(zip(parts.vertices, parts.faces)):
        arrays[f"v{k}"] = v
        arrays[f"f{k}"] = f
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def shipped_parts(key: str) -> ConvexParts | None:
    """A shipped object's collision hulls with this cache key, if one is stored beside its mesh."""
    from simgrasp.objects.shipped import objects_dir

    for path in sorted(objects_dir().glob(f"*/{SHIPPED_PREFIX}{key}.npz")):
        parts = _read(path)
        if parts is not None:
            return parts
    return None


def write_shipped_parts(folder: Path, mesh: trimesh.Trimesh, cfg: CoACDConfig) -> Path:
    """Decompose `mesh` (as `load_mesh` reads the object's file) and store the hulls in its object
    folder as `hulls-<key>.npz`, in place of any earlier ones."""
    parts = run_coacd(mesh, cfg, str(folder))  # first: a failing CoACD leaves the earlier hulls in place
    for old in folder.glob(f"{SHIPPED_PREFIX}*.npz"):
        old.unlink()
    path = folder / f"{SHIPPED_PREFIX}{cache_key(mesh, cfg)}.npz"
    _write_atomic(path, parts)
    return path


def convex_parts(mesh: trimesh.Trimesh, cfg: CoACDConfig, name: str = "mesh") -> ConvexParts:
    """The mesh's convex decomposition: a shipped object's stored hulls, else the cache's readable
    copy, else CoACD's (then cached)."""
    key = cache_key(mesh, cfg)
    shipped = shipped_parts(key)
    if shipped is not None:
        return shipped
    what = f"decomposing {Path(name).name} into convex hulls (CoACD, cached afterwards)"
    return cached(cfg.cache_dir, key, lambda: run_coacd(mesh, cfg, name), _read, _write_atomic, what)
