"""The rigid object: mesh, mass properties, friction, gravity direction and SDF, in the object frame."""

from __future__ import annotations

import hashlib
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


def merged_bodies(mesh: trimesh.Trimesh, source: str | Path) -> trimesh.Trimesh:
    """One solid from a mesh of several closed bodies (convex pieces that overlap, as VHACD writes).

    Overlapping bodies would give a wrong SDF (inside one body, outside another: φ > 0 in the
    solid) and a wrong mass. Their boolean union (manifold3d) is the solid they describe; disjoint
    bodies come through unchanged.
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
    try:
        union = trimesh.boolean.union(bodies, engine="manifold")
    except Exception as exc:  # noqa: BLE001 - the union engine raises its own types
        raise InputError(source, f"mesh has {len(bodies)} separate bodies and their union failed "
                         f"({type(exc).__name__}); merge them into one closed solid") from None
    if not isinstance(union, trimesh.Trimesh) or not union.is_watertight:
        raise InputError(source, f"mesh has {len(bodies)} separate bodies whose union is not a closed solid; "
                         "merge them into one")
    return union


def checked_solid(mesh: trimesh.Trimesh, source: str | Path, repair: bool = False) -> trimesh.Trimesh:
    """Return a watertight, outward-wound mesh with positive volume, or raise InputError.

    Refuses an object larger than MAX_EXTENT (a mesh in millimetres, most often); several closed
    bodies are merged into their union first (`merged_bodies`).
    """
    import trimesh

    extent = float(np.max(mesh.extents))
    if not extent <= MAX_EXTENT:
        raise InputError(source, f"mesh is {extent:.4g} m across, more than any parallel-jaw gripper holds "
                         f"(limit {MAX_EXTENT} m); if it is in millimetres, pass --scale 0.001")
    if not mesh.is_watertight and repair:
        mesh = mesh.copy()
        mesh.merge_vertices()
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_normals(mesh)
    if not mesh.is_watertight:
        holes, edges = open_edge_loops(mesh)
        where = f"{holes} holes ({edges} open edges)" if edges else "non-manifold edges"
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
