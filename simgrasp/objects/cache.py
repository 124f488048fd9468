"""On-disk caches of things derived from a mesh (SDF grids, convex decompositions).

An entry is one `.npz` named by a hash of the mesh's vertices and faces and of a tag that holds
the parameters. Entries are written atomically; one that cannot be read is rebuilt, never trusted.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING, Callable, TypeVar, Union

import numpy as np

from simgrasp.fileio.progress import status

if TYPE_CHECKING:
    import trimesh

    from simgrasp.objects.solid import SolidMesh

    MeshLike = Union[trimesh.Trimesh, SolidMesh]  # anything with vertices (V, 3) and faces (F, 3)

T = TypeVar("T")


def _mesh_hash(mesh: MeshLike, tag: str = "") -> "hashlib._Hash":
    h = hashlib.sha256()
    if tag:
        h.update(f"{tag}|".encode())
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h


def mesh_key(mesh: MeshLike, tag: str) -> str:
    """32 hex digits from the tag (parameters, format version) and the mesh content."""
    return _mesh_hash(mesh, tag).hexdigest()[:32]


def mesh_sha256(mesh: MeshLike) -> str:
    """SHA-256 of the mesh content: float64 vertices (V, 3) then int64 faces (F, 3), C order."""
    return _mesh_hash(mesh).hexdigest()


def cached(cache_dir: str | Path | None, key: str, build: Callable[[], T],
           read: Callable[[Path], T | None], write: Callable[[Path, T], None], what: str = "building") -> T:
    """The entry `key` from `cache_dir` when readable, else `build()` stored there. No dir: no cache.

    A build shows the status line `what` (simgrasp.fileio.progress), a cache hit nothing."""
    if cache_dir:
        path = Path(cache_dir).expanduser() / f"{key}.npz"
        if path.is_file():
            value = read(path)
            if value is not None:
                return value
    with status(what):
        value = build()
    if cache_dir:
        write(path, value)
    return value
