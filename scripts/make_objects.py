"""Generate the shipped object set in models/objects/<name>/ (mesh, metadata.yaml, collision hulls).

Every object is built here from primitives (revolved profiles, a swept tube, boolean unions with
the manifold engine), so the set carries the project's own licence (MIT) and no third-party mesh.
Object frame: metres, +z up, the object resting on z = 0, its main body centred on the z axis.

The output is deterministic: each mesh is canonicalised (vertices rounded to the 1e-8 m the OBJ
file stores, then sorted; faces rotated to start at their smallest vertex and sorted), and the
metadata floats are rounded, so running the script twice writes identical files. Beside the mesh
goes its collision model for the simulator: CoACD's convex hulls of the mesh as simgrasp reads it,
at the default `coacd.*` parameters (`hulls-<key>.npz`, simgrasp.sim.decomposition), so a first
run need not decompose the shipped objects; `--no-hulls` skips that step, `--hulls-only` rewrites
only the hulls of the meshes already there (after a change of the coacd defaults).

    python scripts/make_objects.py [--out models/objects] [--only mug,can]

Needs trimesh and manifold3d (`pip install -e '.[tools]'`).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import trimesh
import yaml
from numpy.typing import NDArray

DIGITS = 8  # decimals kept in the OBJ file (10 nm)
LICENSE = "MIT"
GENERATOR = "simgrasp scripts/make_objects.py"
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "models" / "objects"


@dataclass(frozen=True)
class ThinFeature:
    """A thin part and a ray that crosses it: the first solid chord along the ray is `thickness` (m)."""

    name: str
    thickness: float
    probe_origin: tuple[float, float, float]
    probe_direction: tuple[float, float, float]


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    description: str
    material: str
    friction: float
    hard: str  # what makes it hard for two grippers
    mesh: trimesh.Trimesh
    mass: float | None = None  # kg; when None, mass = density * volume
    density: float | None = None  # kg/m^3
    thin_features: tuple[ThinFeature, ...] = field(default_factory=tuple)


# ----------------------------------------------------------------------------------------------
# geometry helpers


def revolve(profile: list[tuple[float, float]], sections: int) -> trimesh.Trimesh:
    """Revolve a closed (r, z) profile that starts and ends on the axis (r = 0) about +z."""
    mesh = trimesh.creation.revolve(np.asarray(profile, dtype=np.float64), sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")


def difference(a: trimesh.Trimesh, b: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([a, b], engine="manifold")


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return trimesh.creation.box(extents=hi_a - lo_a, transform=trimesh.transformations.translation_matrix((lo_a + hi_a) / 2))


def cylinder_along(axis: int, radius: float, lo: float, hi: float, centre: tuple[float, float],
                   sections: int, squash: tuple[float, float] = (1.0, 1.0)) -> trimesh.Trimesh:
    """A cylinder along world axis `axis` from lo to hi; `centre` gives the other two coordinates (in
    increasing axis order) and `squash` scales the cross-section along them (an elliptic cylinder)."""
    cyl = trimesh.creation.cylinder(radius=radius, height=hi - lo, sections=sections)
    cyl.apply_translation((0.0, 0.0, 0.5 * (lo + hi)))
    if axis != 2:  # turn +z onto the wanted axis (a proper rotation keeps the winding outward)
        target = np.eye(3)[axis]
        cyl.apply_transform(trimesh.geometry.align_vectors((0.0, 0.0, 1.0), target))
    others = [i for i in range(3) if i != axis]
    scale = np.ones(3)
    scale[others[0]], scale[others[1]] = squash
    shift = np.zeros(3)
    shift[others[0]], shift[others[1]] = centre
    mat = np.diag([*scale, 1.0])
    mat[:3, 3] = shift
    cyl.apply_transform(mat)
    return cyl


def smooth_step(a: tuple[float, float], b: tuple[float, float], n: int) -> list[tuple[float, float]]:
    """n points from a to b (a excluded, b included) along a cosine blend in r, linear in z."""
    s = np.linspace(0.0, 1.0, n + 1)[1:]
    w = 0.5 - 0.5 * np.cos(np.pi * s)
    return [(a[0] + (b[0] - a[0]) * wi, a[1] + (b[1] - a[1]) * si) for wi, si in zip(w, s)]


def canonical(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Round, merge, sort vertices and faces so that equal geometry gives byte-identical files."""
    mesh = trimesh.Trimesh(np.round(np.asarray(mesh.vertices, dtype=np.float64), DIGITS),
                           np.asarray(mesh.faces, dtype=np.int64), process=True)
    mesh.remove_unreferenced_vertices()
    vertices = np.asarray(mesh.vertices) + 0.0  # drop negative zeros
    faces = np.asarray(mesh.faces)
    order = np.lexsort((vertices[:, 2], vertices[:, 1], vertices[:, 0]))
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    faces = rank[faces]
    shift = np.argmin(faces, axis=1)  # rotate each face to start at its smallest index (keeps winding)
    idx = (np.arange(3)[None, :] + shift[:, None]) % 3
    faces = np.take_along_axis(faces, idx, axis=1)
    faces = faces[np.lexsort((faces[:, 2], faces[:, 1], faces[:, 0]))]
    return trimesh.Trimesh(vertices[order], faces, process=False)


def rest_on_table(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Translate so that the lowest point is at z = 0."""
    mesh = mesh.copy()
    mesh.apply_translation((0.0, 0.0, -mesh.bounds[0, 2]))
    return mesh


# ----------------------------------------------------------------------------------------------
# the objects

MUG_R, MUG_H, MUG_WALL, MUG_BOTTOM = 0.040, 0.095, 0.0035, 0.006
MUG_HANDLE_TUBE = 0.0045  # tube radius: the handle is 9 mm thick
MUG_HANDLE_RING = 0.026  # centre-line radius of the handle ring
MUG_HANDLE_X, MUG_HANDLE_Z = 0.046, 0.050  # ring centre


def make_mug() -> ObjectSpec:
    outer = revolve([(0.0, 0.0), (MUG_R - 0.002, 0.0), (MUG_R, 0.002), (MUG_R, MUG_H), (0.0, MUG_H)], 64)
    ring = trimesh.creation.torus(MUG_HANDLE_RING, MUG_HANDLE_TUBE, major_sections=48, minor_sections=16)
    ring.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1.0, 0.0, 0.0)))
    ring.apply_translation((MUG_HANDLE_X, 0.0, MUG_HANDLE_Z))
    cavity = revolve([(0.0, MUG_BOTTOM), (MUG_R - MUG_WALL, MUG_BOTTOM), (MUG_R - MUG_WALL, MUG_H + 0.01),
                      (0.0, MUG_H + 0.01)], 64)
    mesh = difference(union(outer, ring), cavity)
    handle_out = MUG_HANDLE_X + MUG_HANDLE_RING + MUG_HANDLE_TUBE
    return ObjectSpec(
        name="mug",
        description="ceramic mug, 8 cm across, 9.5 cm tall, 3.5 mm wall, a 9 mm D-ring handle",
        material="ceramic",
        density=2300.0,
        friction=0.35,
        hard="the 9 mm handle and the 3.5 mm wall are the natural pinches, and two grippers on them come within "
             "centimetres of each other; hollow, open at the top",
        mesh=mesh,
        thin_features=(
            ThinFeature("handle", 2 * MUG_HANDLE_TUBE, (handle_out + 0.02, 0.0, MUG_HANDLE_Z), (-1.0, 0.0, 0.0)),
            ThinFeature("wall", MUG_WALL, (-MUG_R - 0.02, 0.0, 0.06), (1.0, 0.0, 0.0)),
            ThinFeature("bottom", MUG_BOTTOM, (0.0, 0.0, MUG_H - 0.01), (0.0, 0.0, -1.0)),
        ),
    )


def make_bottle() -> ObjectSpec:
    body_r, neck_r, cap_r = 0.032, 0.0135, 0.015
    profile = [(0.0, 0.0), (body_r - 0.003, 0.0), (body_r, 0.003), (body_r, 0.120)]
    profile += smooth_step((body_r, 0.120), (neck_r, 0.160), 10)
    profile += [(neck_r, 0.172), (cap_r, 0.172), (cap_r, 0.190), (0.0, 0.190)]
    return ObjectSpec(
        name="bottle",
        description="filled 0.5 l water bottle, modelled solid: 6.4 cm body, 2.7 cm neck, 3 cm cap, 19 cm tall",
        material="PET + water",
        density=1000.0,
        friction=0.30,
        hard="slippery smooth body; the neck and cap are narrow and sit at the top, far from the centre of mass",
        mesh=revolve(profile, 64),
        thin_features=(ThinFeature("neck", 2 * neck_r, (0.0, -0.03, 0.166), (0.0, 1.0, 0.0)),),
    )


CAN_R, CAN_H = 0.033, 0.122
CAN_RIM_OUT, CAN_RIM_IN = 0.0275, 0.0255  # the rim is 2 mm wide


def make_can() -> ObjectSpec:
    profile = [
        (0.0, 0.0075), (0.020, 0.0030), (0.0245, 0.0), (0.0265, 0.0), (CAN_R, 0.011), (CAN_R, 0.106),
        (CAN_RIM_OUT, 0.117), (CAN_RIM_OUT, CAN_H), (CAN_RIM_IN, CAN_H), (CAN_RIM_IN, 0.1185), (0.0, 0.1185),
    ]
    return ObjectSpec(
        name="can",
        description="full 355 ml drink can, 6.6 cm across, 12.2 cm tall, domed base and a 2 mm rim",
        material="aluminium + liquid",
        mass=0.37,
        friction=0.30,
        hard="smooth, slippery cylinder; the 2 mm top rim is the only edge",
        mesh=revolve(profile, 64),
        thin_features=(ThinFeature("rim", CAN_RIM_OUT - CAN_RIM_IN, (-CAN_R - 0.01, 0.0, 0.1205), (1.0, 0.0, 0.0)),),
    )


def make_box() -> ObjectSpec:
    return ObjectSpec(
        name="box",
        description="cracker box, 5 x 9 x 15 cm",
        material="cardboard + food",
        mass=0.30,
        friction=0.40,
        hard="flat faces and sharp edges; the 15 cm side does not fit the 10 cm gripper",
        mesh=box((-0.025, -0.045, 0.0), (0.025, 0.045, 0.15)),
    )


BOWL_R, BOWL_DEPTH, BOWL_WALL, BOWL_FOOT = 0.075, 0.060, 0.0035, 0.006


def make_bowl() -> ObjectSpec:
    top = BOWL_FOOT + BOWL_DEPTH
    t = np.linspace(0.0, np.pi / 2, 13)
    outer = np.stack([BOWL_R * np.sin(t), top - BOWL_DEPTH * np.cos(t)], axis=1)  # bottom -> rim
    tangent = np.stack([BOWL_R * np.cos(t), BOWL_DEPTH * np.sin(t)], axis=1)
    inward = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)  # into the bowl's material, then the cavity
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    inner = outer + BOWL_WALL * inward
    inner[-1, 1] = top  # flat rim
    inner[0, 0] = 0.0
    foot_in, foot_out = 0.028, 0.034
    r_out = outer[:, 0]
    foot_top_in = float(np.interp(foot_in, r_out, outer[:, 1]))
    foot_top_out = float(np.interp(foot_out, r_out, outer[:, 1]))
    profile: list[tuple[float, float]] = [(0.0, float(inner[0, 1]))]
    profile += [(float(r), float(z)) for r, z in inner[1:]]
    profile += [(float(r), float(z)) for r, z in outer[::-1] if r > foot_out]
    profile += [(foot_out, foot_top_out), (foot_out, 0.0), (foot_in, 0.0), (foot_in, foot_top_in)]
    profile += [(float(r), float(z)) for r, z in outer[::-1] if 0.0 < r < foot_in]
    profile += [(0.0, float(outer[0, 1]))]
    return ObjectSpec(
        name="bowl",
        description="ceramic bowl, 15 cm across, 6.6 cm tall, 3.5 mm wall, foot ring",
        material="ceramic",
        density=2300.0,
        friction=0.35,
        hard="15 cm across, wider than the gripper: only the 3.5 mm wall (at the rim) and the 6.8 cm foot ring "
             "can be taken, so both grippers crowd the rim",
        mesh=revolve(profile, 64),
        thin_features=(
            ThinFeature("wall at the rim", BOWL_WALL, (-BOWL_R - 0.01, 0.0, top - 0.001), (1.0, 0.0, 0.0)),
            ThinFeature("bottom", BOWL_WALL, (0.0, 0.0, top - 0.01), (0.0, 0.0, -1.0)),
        ),
    )


def tube(centre: NDArray[np.float64], radius: NDArray[np.float64], ring: int,
         ridge: float = 0.0, ridges: int = 5) -> trimesh.Trimesh:
    """A closed tube along a planar centre line (S, 3) in the xy plane with radii (S,), capped by fans.

    The cross-section is a circle in the plane spanned by the in-plane normal and +z, its radius
    modulated by (1 + ridge·cos(ridges·φ)) for a ridged, banana-like section.
    """
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(tangent, up)
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    phi = 2 * np.pi * np.arange(ring) / ring
    rr = radius[:, None] * (1.0 + ridge * np.cos(ridges * phi))[None, :]  # (S, ring)
    verts = (centre[:, None, :] + rr[..., None] * (np.cos(phi)[None, :, None] * side[:, None, :]
                                                   + np.sin(phi)[None, :, None] * up[None, None, :]))
    s = centre.shape[0]
    verts = verts.reshape(-1, 3)
    faces = []
    for i in range(s - 1):
        for j in range(ring):
            a, b = i * ring + j, i * ring + (j + 1) % ring
            c, d = a + ring, b + ring
            faces += [(a, b, d), (a, d, c)]
    start, end = len(verts), len(verts) + 1
    verts = np.vstack([verts, centre[0] - 0.5 * radius[0] * tangent[0], centre[-1] + 0.5 * radius[-1] * tangent[-1]])
    last = (s - 1) * ring
    for j in range(ring):
        faces.append((start, (j + 1) % ring, j))
        faces.append((end, last + j, last + (j + 1) % ring))
    mesh = trimesh.Trimesh(verts, np.asarray(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def make_banana() -> ObjectSpec:
    stations = 48
    u = np.linspace(0.0, 1.0, stations)
    bend, arc = 0.11, 1.6  # centre-line radius of curvature (m) and swept angle (rad)
    ang = -arc / 2 + arc * u
    centre = np.stack([bend * np.sin(ang), bend * (1 - np.cos(ang)), np.zeros_like(ang)], axis=1)
    knots_u = [0.0, 0.08, 0.16, 0.35, 0.60, 0.85, 0.96, 1.0]
    knots_r = [0.0045, 0.0050, 0.0120, 0.0170, 0.0180, 0.0145, 0.0070, 0.0035]
    radius = np.interp(u, knots_u, knots_r)
    mesh = rest_on_table(tube(centre, radius, ring=20, ridge=0.05))
    mid = stations // 2
    return ObjectSpec(
        name="banana",
        description="banana: a curved, ridged tube 17.6 cm along its arc, 3.6 cm thick, with a 9 mm stalk",
        material="fruit",
        mass=0.12,
        friction=0.40,
        hard="curved and tapering: the normals turn along the body, and the stalk is only 9-10 mm thick",
        mesh=mesh,
        thin_features=(
            ThinFeature("stalk", 2 * float(radius[3]), (float(centre[3, 0]), float(centre[3, 1]), 0.05),
                        (0.0, 0.0, -1.0)),
            ThinFeature("body", 2 * float(radius[mid]), (float(centre[mid, 0]), float(centre[mid, 1]), 0.06),
                        (0.0, 0.0, -1.0)),
        ),
    )


def make_drill() -> ObjectSpec:
    body_z, body_r = 0.150, 0.028
    body = cylinder_along(0, body_r, -0.065, 0.060, (0.0, body_z), 48)
    chuck = cylinder_along(0, 0.014, 0.055, 0.095, (0.0, body_z), 32)
    handle = box((-0.036, -0.016, 0.030), (0.0, 0.016, body_z))
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(-10.0), (0.0, 1.0, 0.0), (-0.018, 0.0, 0.03)))
    battery = box((-0.060, -0.035, 0.0), (0.020, 0.035, 0.036))
    mesh = rest_on_table(union(body, chuck, handle, battery))
    return ObjectSpec(
        name="drill",
        description="cordless drill: a 5.6 cm barrel, a 3.2 cm raked grip and a battery block, a T shape 17.8 cm tall",
        material="plastic + metal",
        mass=0.75,
        friction=0.50,
        hard="heavy for its size (0.75 kg) and T-shaped: the grip is the natural place, both grippers want it",
        mesh=mesh,
        thin_features=(ThinFeature("grip", 0.032, (-0.02, -0.04, 0.08), (0.0, 1.0, 0.0)),),
    )


def make_hammer() -> ObjectSpec:
    handle = cylinder_along(0, 0.015, 0.0, 0.172, (0.0, 0.0), 32, squash=(1.0, 0.75))  # 3 (y) x 2.25 (z) cm oval
    face = cylinder_along(1, 0.0135, -0.045, -0.010, (0.180, 0.0), 32)
    neck = box((0.168, -0.012, -0.0125), (0.192, 0.030, 0.0125))
    claw = box((0.168, 0.030, -0.006), (0.192, 0.065, 0.006))
    mesh = rest_on_table(union(handle, face, neck, claw))
    return ObjectSpec(
        name="hammer",
        description="claw hammer: a 19.2 cm oval handle (2.25 x 3 cm) and an 11 cm head with a 12 mm claw",
        material="steel head, wooden handle (uniform density assumed)",
        mass=0.40,
        friction=0.40,
        hard="long and thin; the head is offset from the handle, the claw is 12 mm thick; "
             "uniform density puts the centre of mass nearer the handle than on a real hammer",
        mesh=mesh,
        thin_features=(ThinFeature("claw", 0.012, (0.18, 0.05, 0.03), (0.0, 0.0, -1.0)),),
    )


SPATULA_BLADE = 0.0025


def make_spatula() -> ObjectSpec:
    handle = cylinder_along(0, 0.011, 0.0, 0.115, (0.0, 0.0), 24, squash=(1.0, 0.6))  # 2.2 (y) x 1.3 (z) cm oval
    neck = box((0.110, -0.009, -0.003), (0.132, 0.009, 0.003))
    blade = box((0.128, -0.035, -SPATULA_BLADE / 2), (0.190, 0.035, SPATULA_BLADE / 2))
    solid = union(handle, neck, blade)
    shift = -float(solid.bounds[0, 2])  # the blade's mid-plane ends up at z = shift
    mesh = rest_on_table(solid)
    return ObjectSpec(
        name="spatula",
        description="nylon turner: a 11.5 cm oval handle and a 7 x 6 cm blade only 2.5 mm thick",
        material="nylon",
        density=1150.0,
        friction=0.35,
        hard="the blade is 2.5 mm thick: jaws must pinch it flat, and the SDF resolves it with barely a node",
        mesh=mesh,
        thin_features=(ThinFeature("blade", SPATULA_BLADE, (0.16, 0.0, shift + 0.03), (0.0, 0.0, -1.0)),),
    )


BUILDERS: dict[str, Callable[[], ObjectSpec]] = {
    "mug": make_mug,
    "bottle": make_bottle,
    "can": make_can,
    "box": make_box,
    "bowl": make_bowl,
    "banana": make_banana,
    "drill": make_drill,
    "hammer": make_hammer,
    "spatula": make_spatula,
}


# ----------------------------------------------------------------------------------------------
# output


def _r(x: float, digits: int = 6) -> float:
    return float(round(float(x), digits)) + 0.0


def metadata(spec: ObjectSpec, mesh: trimesh.Trimesh) -> dict:
    volume = float(mesh.volume)
    if (spec.mass is None) == (spec.density is None):
        raise ValueError(f"{spec.name}: give exactly one of mass and density")
    mass = spec.mass if spec.mass is not None else spec.density * volume  # type: ignore[operator]
    return {
        "name": spec.name,
        "description": spec.description,
        "mesh": f"{spec.name}.obj",
        "units": "m",
        "mass": _r(mass, 4),
        "mass_source": "given" if spec.mass is not None else "density x volume",
        "density": _r(mass / volume, 1),
        "volume": _r(volume, 9),
        "center_mass": [_r(v) for v in mesh.center_mass],
        "material": spec.material,
        "friction": spec.friction,
        "extents": [_r(v) for v in mesh.extents],
        "bounds": [[_r(v) for v in row] for row in mesh.bounds],
        "faces": int(len(mesh.faces)),
        "hard": spec.hard,
        "thin_features": [
            {"name": f.name, "thickness": _r(f.thickness), "probe_origin": [_r(v) for v in f.probe_origin],
             "probe_direction": [_r(v) for v in f.probe_direction]}
            for f in spec.thin_features
        ],
        "license": LICENSE,
        "generator": GENERATOR,
    }


def build(name: str) -> tuple[trimesh.Trimesh, dict]:
    """The canonical mesh and metadata dict of one object."""
    spec = BUILDERS[name]()
    mesh = canonical(spec.mesh)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise RuntimeError(f"{name}: generated mesh is not a closed, outward solid")
    return mesh, metadata(spec, mesh)


def obj_text(mesh: trimesh.Trimesh) -> str:
    return trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False,
                                           include_texture=False, digits=DIGITS,
                                           header="simgrasp shipped object, MIT licence, metres")


def write_object(name: str, out: Path, hulls: bool = True) -> Path:
    mesh, meta = build(name)
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / meta["mesh"]).write_text(obj_text(mesh))
    (folder / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False, allow_unicode=True))
    if hulls:
        write_hulls(folder)
    return folder


def write_hulls(folder: Path) -> Path:
    """The object's collision hulls from its mesh file, as simgrasp reads it (default coacd.*)."""
    from simgrasp.config import CoACDConfig
    from simgrasp.objects.model import load_mesh
    from simgrasp.sim.decomposition import write_shipped_parts

    meta = yaml.safe_load((folder / "metadata.yaml").read_text())
    return write_shipped_parts(folder, load_mesh(folder / meta["mesh"]), CoACDConfig())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--only", help="comma-separated object names")
    parser.add_argument("--no-hulls", action="store_true", help="write no collision hulls (CoACD)")
    parser.add_argument("--hulls-only", action="store_true",
                        help="keep the meshes in --out, (re)write only their collision hulls")
    args = parser.parse_args()
    names = args.only.split(",") if args.only else list(BUILDERS)
    for name in names:
        if args.hulls_only:
            print(f"{name:8s} -> {write_hulls(args.out / name)}")
            continue
        folder = write_object(name, args.out, hulls=not args.no_hulls)
        meta = yaml.safe_load((folder / "metadata.yaml").read_text())
        ext = " x ".join(f"{100 * e:.1f}" for e in meta["extents"])
        print(f"{name:8s} {ext:>22s} cm  {meta['mass']:.3f} kg  {meta['faces']:5d} faces  -> {folder}")


if __name__ == "__main__":
    main()
