"""The rigid object: mesh, mass properties, friction, gravity direction and SDF, in the object frame."""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from simgrasp.config import MAX_DENSITY, MAX_FRICTION, MAX_MASS, Config
from simgrasp.errors import InputError
from simgrasp.objects.cache import cached
from simgrasp.objects.sdf import SDFGrid, cached_sdf
from simgrasp.objects.solid import SOLID_CACHE_VERSION, SolidMesh, read_solid, write_solid

if TYPE_CHECKING:
    import trimesh

MIN_VOLUME = 1e-9  # m^3 (1 mm^3): below this a mesh is treated as having no volume
MAX_EXTENT = 1.0  # m: a larger object is beyond any parallel-jaw gripper (and usually in millimetres)
MAX_SDF_NODES = 30_000_000  # about 0.7 GB of nodes and values while the grid is built
SELF_CONTAINED = {".obj", ".stl", ".ply", ".off"}  # formats whose triangles are all in the one file (load_solid)
TOUCH_TOLERANCE = 1e-6  # of the mesh's size: bodies nearer each other than this touch (merged_bodies)


@dataclass(frozen=True)
class ObjectModel:
    """Everything the analytic checks need about one object, in its own (mesh) frame. `solid` holds
    the checked mesh as arrays; `mesh`, the same triangles as a trimesh object, is built (and trimesh
    imported) only when a stage asks for it."""

    name: str
    solid: SolidMesh
    mesh_path: str
    scale: float
    mass: float  # kg
    com: NDArray[np.float64]  # (3,) centre of mass
    inertia: NDArray[np.float64]  # (3, 3) about the centre of mass, object axes, kg m^2
    friction: float
    gravity: NDArray[np.float64]  # (3,) unit vector, direction of gravity in the object frame
    sdf: SDFGrid
    world_T_object: NDArray[np.float64] | None = field(default=None)  # (4, 4) for scene objects
    trimesh_mesh: trimesh.Trimesh | None = field(default=None, repr=False, compare=False)  # see `mesh`

    @property
    def mesh(self) -> trimesh.Trimesh:
        """The object's triangles as a trimesh object: the one it was made from, else built from `solid`."""
        if self.trimesh_mesh is None:
            object.__setattr__(self, "trimesh_mesh", self.solid.to_trimesh())
        return self.trimesh_mesh  # type: ignore[return-value]


def load_mesh(path: str | Path, scale: float = 1.0, repair: bool = False) -> trimesh.Trimesh:
    """Load a closed triangle mesh, scaled. Refuses (InputError) what cannot give a true centre of mass.

    With ``repair=True`` the documented repair is: merge duplicate vertices, fill holes, and make
    the winding consistent and outward. If the result is still not watertight it is refused.
    An inside-out (negative volume) closed mesh is always re-oriented.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "mesh file not found")
    if not scale > 0:
        raise InputError(path, f"scale must be > 0, got {scale}")
    try:
        loaded = trimesh.load(path, force="mesh", process=True)
    except OSError as exc:  # unreadable: permissions, a device error
        raise InputError(path, f"cannot read mesh file ({exc.strerror or type(exc).__name__})") from None
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError(path, f"cannot read mesh ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(path, "file holds no triangles")
    mesh = loaded.copy()
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError(path, "mesh has non-finite vertex coordinates")
    if scale != 1.0:
        mesh.apply_scale(scale)
    return checked_solid(mesh, path, repair)


def open_edge_loops(mesh: trimesh.Trimesh) -> tuple[int, int]:
    """(holes, open edges): boundary edges (used by one face) and the loops they form."""
    import trimesh

    edges = mesh.edges_sorted
    open_rows = trimesh.grouping.group_rows(edges, require_count=1)
    if len(open_rows) == 0:
        return 0, 0
    boundary = edges[open_rows]
    loops = trimesh.graph.connected_components(boundary, min_len=1)
    return len(loops), len(boundary)


def warn(source: str | Path, message: str) -> None:
    """'simgrasp: warning: SOURCE: message' on one line of stderr (below an open status line)."""
    from simgrasp.fileio import progress

    progress._break_open_line()
    print(f"simgrasp: warning: {source}: {' '.join(message.split())}", file=sys.stderr, flush=True)


def _manifold(body: trimesh.Trimesh):  # type: ignore[no-untyped-def]
    """The body as a manifold3d Manifold, converted as trimesh.boolean converts it (float32)."""
    from manifold3d import Manifold, Mesh

    return Manifold(mesh=Mesh(vert_properties=np.asarray(body.vertices, np.float32),
                              tri_verts=np.asarray(body.faces, np.uint32)))


def _gap(a: trimesh.Trimesh, b: trimesh.Trimesh, ma, mb, search: float) -> float:  # type: ignore[no-untyped-def]
    """The distance between two bodies, at most `search` (manifold3d's min_gap; before manifold3d 3,
    the vertices of each to the surface of the other)."""
    if hasattr(ma, "min_gap"):
        return float(ma.min_gap(mb, search))
    import trimesh

    d_ab = trimesh.proximity.closest_point(b, a.vertices)[1].min()
    d_ba = trimesh.proximity.closest_point(a, b.vertices)[1].min()
    return float(min(search, d_ab, d_ba))


def merged_bodies(mesh: trimesh.Trimesh, source: str | Path) -> trimesh.Trimesh:
    """One solid from a mesh of several closed bodies, by how they meet:

    - bodies that overlap (a volume in common: convex pieces as VHACD writes them) are merged into
      their boolean union (manifold3d), silently. Overlapping bodies would give a wrong SDF (inside one
      body, outside another: φ > 0 in the solid) and a wrong mass; their union is the solid they describe;
    - bodies that only touch along a face (an area in common, no volume) are merged into their union
      too, with a warning on stderr (`warn`): the face inside would otherwise stay in the mesh, a surface
      inside the solid (sampled contacts on it, φ ≈ 0 in the solid); the warning says so in case the
      pieces were meant apart. Bodies that share the face's vertices as well are joined before this, in
      `checked_solid` (`shared_walls_removed`);
    - bodies that touch only along an edge or at a point (no face, no volume in common, after the union)
      are refused (InputError): no closed solid holds them as one, and as separate bodies they would be
      one rigid object held together by nothing. Let them overlap, or move them apart;
    - bodies apart (nearer than TOUCH_TOLERANCE of the mesh's size counts as touching) come through
      unchanged: several bodies of one rigid object.
    """
    import trimesh

    bodies = mesh.split(only_watertight=False)
    if len(bodies) <= 1:
        return mesh
    if not all(b.is_watertight for b in bodies):
        return mesh  # an open piece: the watertightness check below refuses it with its holes
    for body in bodies:
        if body.volume < 0:
            trimesh.repair.fix_inversion(body)
    tol = TOUCH_TOLERANCE * float(max(np.max(mesh.extents), np.max(np.abs(mesh.vertices))))
    try:
        union = trimesh.boolean.union(bodies, engine="manifold")
        touching, edge_only = _touching_bodies(bodies, tol)
    except Exception as exc:  # noqa: BLE001 - the union engine raises its own types
        raise InputError(source, f"mesh has {len(bodies)} separate bodies and their union failed "
                         f"({type(exc).__name__}); merge them into one closed solid") from None
    if not isinstance(union, trimesh.Trimesh) or not union.is_watertight:
        raise InputError(source, f"mesh has {len(bodies)} separate bodies whose union is not a closed solid; "
                         "merge them into one")
    if edge_only:
        raise InputError(source, f"mesh has {len(bodies)} separate bodies, {_pairs(edge_only)} of them touching "
                         "only along an edge or at a point (no face or volume in common): no closed solid holds "
                         "them as one. Bodies that overlap or share a face are merged into their union, bodies "
                         "that touch only along an edge or at a point are refused: let them overlap, or move them "
                         "apart")
    if touching:
        warn(source, f"mesh has {len(bodies)} separate bodies, {_pairs(touching)} of them only touching (they share "
                     "a face, or part of one, but no volume); merged into their union, as overlapping bodies are: "
                     "check that they were meant as one solid")
    return union


def _pairs(count: int) -> str:
    return "a pair" if count == 1 else f"{count} pairs"


def _touching_bodies(bodies: list[trimesh.Trimesh], tol: float) -> tuple[int, int]:
    """(touching, edge_only): how many pairs of the closed bodies touch without a volume in common, and
    how many of those touch only along an edge or at a point (their union is two pieces) with nothing else
    joining them (no chain of overlapping or face-sharing bodies between them)."""
    manifolds = [_manifold(b) for b in bodies]
    lo = np.array([b.bounds[0] for b in bodies]) - tol
    hi = np.array([b.bounds[1] for b in bodies]) + tol
    group = list(range(len(bodies)))  # union-find over bodies joined by a volume or a face

    def root(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    touching = 0
    apart_pairs: list[tuple[int, int]] = []
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            if np.any(lo[i] > hi[j]) or np.any(lo[j] > hi[i]):
                continue  # their boxes are apart
            common = (manifolds[i] ^ manifolds[j]).volume()
            if common > TOUCH_TOLERANCE * min(bodies[i].volume, bodies[j].volume):
                group[root(i)] = root(j)  # overlapping
                continue
            if _gap(bodies[i], bodies[j], manifolds[i], manifolds[j], 2 * tol) > tol:
                continue
            touching += 1
            if len((manifolds[i] + manifolds[j]).decompose()) == 1:
                group[root(i)] = root(j)  # a face in common: their union is one piece
            else:
                apart_pairs.append((i, j))
    return touching, sum(1 for i, j in apart_pairs if root(i) != root(j))


def shared_walls_removed(mesh: trimesh.Trimesh, source: str | Path) -> trimesh.Trimesh | None:
    """A mesh that is not watertight only because closed pieces touch with their vertices shared (as a
    file with merged vertices holds two boxes side by side), made one that `merged_bodies` can judge;
    None when that does not explain it (the caller refuses the mesh as not watertight).

    Such pieces meet at edges of more than two faces. A face they share is in the mesh twice, once each
    way round (triangulated alike or not): two patches bounded by the same loop of edges, enclosing no
    volume. Both are removed and the pieces become one solid, the union, with a warning (`warn`), as
    `merged_bodies` merges bodies that share a face. Pieces that still meet at edges of more than two
    faces (touching along an edge or at a corner) are separated, each with its own vertices, for
    `merged_bodies` to refuse."""
    import trimesh

    faces = np.asarray(mesh.faces, np.int64)
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    if not len(faces) or np.any(counts == 1) or not np.any(counts > 2):
        return None  # holes, or no edge of more than two faces
    n = len(mesh.vertices)
    patches = trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(faces)), min_len=1)
    loops: dict[frozenset[int], list[int]] = {}  # a patch's boundary (directed edges as a*n+b) -> patches
    boundary = []
    for k, patch in enumerate(patches):
        directed = faces[patch][:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        keys = directed[:, 0] * n + directed[:, 1]
        edge = directed[~np.isin(directed[:, 1] * n + directed[:, 0], keys)]
        boundary.append(edge)
        if len(edge):
            loops.setdefault(frozenset((edge[:, 0] * n + edge[:, 1]).tolist()), []).append(k)
    size = float(max(np.max(mesh.extents), np.max(np.abs(mesh.vertices))))
    walls: set[int] = set()
    for k, patch in enumerate(patches):
        if k in walls or not len(boundary[k]):
            continue
        reverse = frozenset((boundary[k][:, 1] * n + boundary[k][:, 0]).tolist())
        for other in loops.get(reverse, []):
            if other in walls or other == k:
                continue
            tri = np.asarray(mesh.vertices, np.float64)[faces[np.concatenate([patch, patches[other]])]]
            volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
            area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
            if abs(volume) <= TOUCH_TOLERANCE * size * area:  # the two sides of one face between pieces
                walls.update((k, other))
                break
    kept = np.setdiff1d(np.arange(len(faces)), np.concatenate([patches[k] for k in walls]) if walls else [])
    joined = trimesh.Trimesh(mesh.vertices, faces[kept], process=False)
    joined.remove_unreferenced_vertices()
    if not joined.is_watertight:  # pieces still touching along an edge or at a corner: each on its own
        patches = trimesh.graph.connected_components(joined.face_adjacency, nodes=np.arange(len(joined.faces)),
                                                     min_len=1)
        pieces = [trimesh.Trimesh(joined.vertices, joined.faces[p], process=False) for p in patches]
        for piece in pieces:
            piece.remove_unreferenced_vertices()
        if not all(piece.is_watertight for piece in pieces):
            return None
        joined = trimesh.util.concatenate(pieces)
    if walls:
        shared = "a face" if len(walls) == 2 else f"{len(walls) // 2} faces"
        warn(source, f"mesh holds closed pieces that share {shared} (vertices and all, no volume in common); "
                     "merged into one solid, the face inside removed, as bodies that overlap or share a face "
                     "are merged: check that they were meant as one solid")
    return joined


def checked_solid(mesh: trimesh.Trimesh, source: str | Path, repair: bool = False) -> trimesh.Trimesh:
    """Return a watertight, outward-wound mesh with positive volume, or raise InputError.

    Refuses an object larger than MAX_EXTENT (a mesh in millimetres, most often); several closed
    bodies are merged into their union first, or refused where they touch only along an edge or at a
    point (`merged_bodies`; pieces that share vertices where they touch: `shared_walls_removed`).
    """
    import trimesh

    extent = float(np.max(mesh.extents))
    if not extent <= MAX_EXTENT:
        raise InputError(source, f"mesh is {extent:.4g} m across, more than any parallel-jaw gripper holds "
                         f"(limit {MAX_EXTENT} m); if it is in millimetres, pass --scale 0.001")
    if not mesh.is_watertight:
        separated = shared_walls_removed(mesh, source)
        mesh = mesh if separated is None else separated
    if not mesh.is_watertight and repair:
        mesh = mesh.copy()
        mesh.merge_vertices()
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_normals(mesh)
    if not mesh.is_watertight:
        holes, edges = open_edge_loops(mesh)
        _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
        where = (f"{holes} holes ({edges} open edges)" if edges else
                 f"non-manifold edges ({int(np.count_nonzero(counts > 2))} edges of more than two faces)")
        hint = ("object.repair could not close them; fix the mesh" if repair
                else "fix the mesh or set object.repair: true")
        raise InputError(source, f"mesh is not watertight: {where}; its centre of mass would be wrong. {hint}")
    if not mesh.is_winding_consistent:
        raise InputError(source, "mesh winding is inconsistent; " + (
            "object.repair could not fix it" if repair else "set object.repair: true to fix it"))
    mesh = merged_bodies(mesh, source)
    if mesh.volume < 0:
        mesh = mesh.copy()
        trimesh.repair.fix_inversion(mesh)
    if not mesh.volume > MIN_VOLUME:
        raise InputError(source, f"mesh encloses no volume ({mesh.volume:.3g} m^3); it is flat or degenerate")
    return mesh


def load_solid(path: str | Path, scale: float = 1.0, repair: bool = False,
               cache_dir: str | Path | None = None) -> SolidMesh:
    """`load_mesh`'s checked mesh as a SolidMesh, from the on-disk cache when this file's bytes were
    loaded before with the same scale and repair (no trimesh import then), else loaded and cached.
    Only formats that hold all their triangles in the one file (SELF_CONTAINED) are cached; an
    entry's key also holds trimesh's version, whose processing it reflects."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "mesh file not found")
    if not scale > 0:
        raise InputError(path, f"scale must be > 0, got {scale}")
    if path.suffix.lower() not in SELF_CONTAINED:
        cache_dir = None
    key = ""
    if cache_dir:
        digest = hashlib.sha256(f"solid-v{SOLID_CACHE_VERSION}|{scale!r}|{bool(repair)}|"
                                f"trimesh {metadata.version('trimesh')}|".encode())
        try:
            digest.update(path.read_bytes())
        except OSError as exc:  # unreadable: permissions, a device error
            raise InputError(path, f"cannot read mesh file ({exc.strerror or type(exc).__name__})") from None
        key = f"solid-{digest.hexdigest()[:32]}"
    return cached(cache_dir, key, lambda: SolidMesh.from_trimesh(load_mesh(path, scale, repair)), read_solid,
                  write_solid, f"loading {path.name}")


def check_sdf_size(mesh: trimesh.Trimesh | SolidMesh, spacing: float, padding: float,
                   source: str | Path | None) -> None:
    """Refuse, before allocating it, an SDF grid over MAX_SDF_NODES; name the spacing that fits."""
    counts = np.maximum(np.ceil((mesh.extents + 2 * padding) / spacing) + 1, 2)
    nodes = float(np.prod(counts))
    if nodes > MAX_SDF_NODES:
        fits = spacing * (nodes / MAX_SDF_NODES) ** (1 / 3) * 1.05
        raise InputError(source, f"SDF grid of {' x '.join(str(int(c)) for c in counts)} nodes at sdf.spacing "
                         f"{spacing:g} m is over the limit of {MAX_SDF_NODES:,}; raise sdf.spacing to about "
                         f"{fits:.2g} m")


def check_mass_density(mass: float | None, density: float | None, source: str | Path | None,
                       names: tuple[str, str] = ("mass", "density")) -> None:
    """Refuse (InputError naming `source` and `names`) a mass outside (0, MAX_MASS] kg or a density
    outside (0, MAX_DENSITY] kg/m^3, or both given."""
    if mass is not None and density is not None:
        raise InputError(source, f"give {names[0]} or {names[1]}, not both")
    if mass is not None and not (np.isfinite(mass) and 0 < mass <= MAX_MASS):
        raise InputError(source, f"{names[0]} must be > 0 and at most {MAX_MASS:g} kg, got {mass:g}")
    if density is not None and not (np.isfinite(density) and 0 < density <= MAX_DENSITY):
        raise InputError(source, f"{names[1]} must be > 0 and at most {MAX_DENSITY:g} kg/m^3, got {density:g}")


def check_load(mass: float, friction: float, cfg: Config, source: str | Path | None) -> None:
    """Refuse a friction outside (0, MAX_FRICTION] and a mass whose load k * m * g is not finite."""
    if not (np.isfinite(friction) and 0 < friction <= MAX_FRICTION):
        raise InputError(source, f"friction (object.friction) must be in (0, {MAX_FRICTION:g}], got {friction}")
    load = cfg.force_closure.k * mass * cfg.force_closure.g
    if not (np.isfinite(load) and load > 0):
        raise InputError(source, f"the load k * m * g = {cfg.force_closure.k:g} x {mass:g} kg x "
                         f"{cfg.force_closure.g:g} m/s^2 is not a finite positive force")


def make_object(
    mesh: trimesh.Trimesh | SolidMesh,
    cfg: Config,
    *,
    name: str = "object",
    mesh_path: str = "",
    scale: float = 1.0,
    mass: float | None = None,
    density: float | None = None,
    gravity: NDArray[np.float64] | None = None,
    world_T_object: NDArray[np.float64] | None = None,
    sdf: SDFGrid | None = None,
) -> ObjectModel:
    """Mass properties from the closed mesh (a checked trimesh or a SolidMesh); mass is given, or density × volume."""
    check_mass_density(mass, density, mesh_path or None)
    solid = mesh if isinstance(mesh, SolidMesh) else SolidMesh.from_trimesh(mesh)
    if mass is None:
        mass = (cfg.object.density if density is None else density) * solid.volume
    check_load(mass, cfg.object.friction, cfg, mesh_path or name)
    # the unit-density inertia about the centre of mass, rescaled to the real mass
    inertia = solid.unit_inertia * (mass / solid.volume)
    g = np.asarray(cfg.object.gravity if gravity is None else gravity, dtype=np.float64)
    norm = np.linalg.norm(g)
    if not (np.all(np.isfinite(g)) and norm > 0):
        raise InputError(mesh_path or None, "gravity direction must be a finite non-zero vector")
    if sdf is None:
        check_sdf_size(solid, cfg.sdf.spacing, cfg.sdf.padding, mesh_path or name)
        sdf = cached_sdf(solid, cfg.sdf.spacing, cfg.sdf.padding, cfg.sdf.cache_dir, name)
    return ObjectModel(
        name=name,
        solid=solid,
        mesh_path=mesh_path,
        scale=scale,
        mass=float(mass),
        com=solid.center_mass.copy(),
        inertia=inertia,
        friction=cfg.object.friction,
        gravity=g / norm,
        sdf=sdf,
        world_T_object=world_T_object,
        trimesh_mesh=None if isinstance(mesh, SolidMesh) else mesh,
    )
