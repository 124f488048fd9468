"""Seeded procedural test objects: household-sized closed solids in eight shape families.

The objects are drawn for a dual-arm parallel-jaw benchmark (the gripper opens at most 0.10 m,
its jaws are 2 cm tall): every family has a part between about 7 mm and 8 cm wide to close on
(a stem, a neck, a bar, an arm, a rim), the longest side stays under 20 cm and the mass, density x
volume of a household material, between 20 g and 800 g.

    objects = generate_objects(seed=0, count=40)   # 5 of each family, round-robin
    objects[0].name, objects[0].family, objects[0].mass   # ('wedge_00', 'wedge', <kg>)

Every mesh is in metres, closed (watertight, consistently wound outward, positive volume), one
connected body, at most MAX_FACES triangles, resting on z = 0 with its volume centroid over the
origin in x and y. Gravity is world -z; some families are laid on their side (pens and dumbbells
along x or y, brackets flat, prisms on their end), so gravity falls along different object axes.

All randomness comes from the `np.random.Generator` handed in: the same seed gives bit-identical
vertices and faces. A draw that fails the checks is redrawn from the same generator (so still
deterministically), at most MAX_TRIES times, then RuntimeError.

Multi-part shapes are boolean unions / differences with the manifold engine (manifold3d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh
from numpy.typing import NDArray

FAMILIES: tuple[str, ...] = ("wedge", "revolved", "plate", "bracket", "dumbbell", "pen", "ring", "blob")

MAX_FACES = 6000
MAX_TRIES = 40
MASS_RANGE = (0.020, 0.800)  # kg, the promise
_MASS_DRAW = (0.022, 0.780)  # kg, the window densities are drawn for (a margin inside the promise)
MAX_EXTENT = 0.20  # m, longest side of the bounding box
MIN_EXTENT = 0.004  # m, thinnest side (the thinnest plate)
GRASP_MAX = 0.08  # m, every object has a part at most this wide (the gripper opens 0.10 m)

# kg/m^3 ranges of household materials; metals only for small parts (METAL_MAX_MASS)
MATERIALS: dict[str, tuple[float, float]] = {
    "plastic": (900.0, 1200.0),
    "wood": (500.0, 700.0),
    "ceramic": (1900.0, 2300.0),
    "glass": (2400.0, 2600.0),
    "aluminium": (2700.0, 2700.0),
    "steel": (7850.0, 7850.0),
}
METALS = ("aluminium", "steel")
METAL_MAX_MASS = 0.25  # kg

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class ProceduralObject:
    """One generated object; `mesh` in metres (object frame, z up, resting on z = 0)."""

    name: str  # "<family>_<index within the family in this seed's list>", e.g. "wedge_03"
    family: str
    mesh: trimesh.Trimesh
    density: float  # kg/m^3
    material: str = ""  # a key of MATERIALS

    @property
    def mass(self) -> float:
        """kg, density x volume."""
        return float(self.density * self.mesh.volume)


class _Redraw(Exception):
    """A draw that does not meet the family's constraints; the caller draws again."""


# ----------------------------------------------------------------------------------------------
# public API


def generate_objects(seed: int, count: int = 40) -> list[ProceduralObject]:
    """`count` objects, families round-robin over FAMILIES, drawn from np.random.default_rng(seed).

    Parameters
    ----------
    seed : the seed of the one generator every draw comes from.
    count : number of objects (>= 0); each family appears at least count // len(FAMILIES) times.

    Returns
    -------
    list of ProceduralObject, named "<family>_<k>" with k counting within the family. The list for
    a smaller count is a prefix of the list for a larger one (same seed).
    """
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    rng = np.random.default_rng(seed)
    seen = {f: 0 for f in FAMILIES}
    out: list[ProceduralObject] = []
    for i in range(count):
        family = FAMILIES[i % len(FAMILIES)]
        mesh, material, density = _draw(family, rng)
        out.append(ProceduralObject(f"{family}_{seen[family]:02d}", family, mesh, density, material))
        seen[family] += 1
    return out


def make_object(family: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """One checked, placed mesh of `family` drawn from `rng` (ValueError for an unknown family)."""
    return _draw(family, rng)[0]


# ----------------------------------------------------------------------------------------------
# drawing, checking, placing


def _draw(family: str, rng: np.random.Generator) -> tuple[trimesh.Trimesh, str, float]:
    if family not in _BUILDERS:
        raise ValueError(f"unknown family {family!r}; known: {', '.join(FAMILIES)}")
    build = _BUILDERS[family]
    last = ""
    for _ in range(MAX_TRIES):
        try:
            mesh, materials = build(rng)
            mesh = _finish(mesh)
            material, density = _pick_density(float(mesh.volume), materials, rng)
        except _Redraw as exc:
            last = str(exc)
            continue
        return mesh, material, density
    raise RuntimeError(f"{family}: no valid draw in {MAX_TRIES} tries (last: {last})")


def _finish(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Clean (merge, drop degenerate faces, fix normals), check, and place on z = 0."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise _Redraw("empty mesh")
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64),
                           process=True, validate=True)
    mesh.merge_vertices()
    mesh.remove_unreferenced_vertices()
    mesh.fix_normals()
    if not mesh.is_watertight:
        raise _Redraw("not watertight")
    if not mesh.is_winding_consistent:
        raise _Redraw("winding not consistent")
    if not mesh.volume > 0:
        raise _Redraw("volume not positive")
    if mesh.body_count != 1:
        raise _Redraw(f"{mesh.body_count} bodies")
    if len(mesh.faces) > MAX_FACES:
        raise _Redraw(f"{len(mesh.faces)} faces")
    com = mesh.center_mass
    lo = mesh.bounds[0]
    mesh.apply_translation((-com[0], -com[1], -lo[2]))
    ext = mesh.extents
    if ext.max() > MAX_EXTENT or ext.min() < MIN_EXTENT or ext.min() > GRASP_MAX:
        raise _Redraw(f"extents {np.round(ext, 4)}")
    return mesh


def _pick_density(volume: float, materials: tuple[str, ...], rng: np.random.Generator) -> tuple[str, float]:
    """A material of `materials` and a density in its range that put the mass in _MASS_DRAW.

    Names after a "|" in `materials` are fallbacks, used only where none before it fits (a steel
    pen where a plastic one would weigh under 20 g).
    """
    if "|" in materials:
        cut = materials.index("|")
        try:
            return _pick_density(volume, materials[:cut], rng)
        except _Redraw:
            return _pick_density(volume, materials[cut + 1:], rng)
    options = []
    for name in materials:
        lo, hi = MATERIALS[name]
        top = min(_MASS_DRAW[1], METAL_MAX_MASS) if name in METALS else _MASS_DRAW[1]
        a, b = max(lo, _MASS_DRAW[0] / volume), min(hi, top / volume)
        if a <= b:
            options.append((name, a, b))
    if not options:
        raise _Redraw(f"no material of {materials} gives a mass in range for {volume * 1e6:.1f} cm^3")
    name, a, b = options[int(rng.integers(len(options)))]
    return name, float(rng.uniform(a, b)) if b > a else float(a)


# ----------------------------------------------------------------------------------------------
# geometry helpers


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """Uniform in [lo, hi); an empty range is a draw to redo."""
    if hi < lo:
        raise _Redraw(f"empty range [{lo:.4g}, {hi:.4g}]")
    return float(rng.uniform(lo, hi))


def _chance(rng: np.random.Generator, p: float) -> bool:
    return bool(rng.random() < p)


def _pick(rng: np.random.Generator, options: tuple | list):  # noqa: ANN202 - any element type
    return options[int(rng.integers(len(options)))]


def _rot(axis: str, degrees: float) -> Vec:
    vec = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}[axis]
    return trimesh.transformations.rotation_matrix(math.radians(degrees), vec)


def _turn(mesh: trimesh.Trimesh, *steps: tuple[str, float]) -> trimesh.Trimesh:
    """Apply proper rotations in order (the winding stays outward)."""
    for axis, degrees in steps:
        mesh.apply_transform(_rot(axis, degrees))
    return mesh


def _union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")


def _difference(base: trimesh.Trimesh, *cutters: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([base, *cutters], engine="manifold")


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return trimesh.creation.box(extents=hi_a - lo_a, transform=trimesh.transformations.translation_matrix((lo_a + hi_a) / 2))


def _cylinder(radius: float, lo: float, hi: float, sections: int, axis: str = "z",
              at: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """A cylinder along `axis` from lo to hi (along that axis), then shifted by `at`."""
    cyl = trimesh.creation.cylinder(radius=radius, height=hi - lo, sections=sections)
    cyl.apply_translation((0.0, 0.0, 0.5 * (lo + hi)))
    if axis == "x":
        _turn(cyl, ("y", 90.0))
    elif axis == "y":
        _turn(cyl, ("x", -90.0))
    cyl.apply_translation(at)
    return cyl


def _hull(points: Vec) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))


def _prism(outline: Vec, z0: float, z1: float) -> trimesh.Trimesh:
    """A convex 2-D outline (n, 2) extruded from z0 to z1 (hull of the two copies)."""
    n = len(outline)
    pts = np.concatenate([np.column_stack([outline, np.full(n, z0)]), np.column_stack([outline, np.full(n, z1)])])
    return _hull(pts)


def _polygon(n: int, circumradius: float, phase: float = 0.0) -> Vec:
    t = phase + 2.0 * np.pi * np.arange(n) / n
    return circumradius * np.column_stack([np.cos(t), np.sin(t)])


def _rounded_rect(length: float, width: float, corner: float, per_corner: int) -> Vec:
    corner = min(corner, 0.5 * min(length, width) - 1e-4)
    cx, cy = 0.5 * length - corner, 0.5 * width - corner
    pts = []
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        for t in np.linspace(0.0, 0.5 * np.pi, per_corner) + 0.5 * np.pi * k:
            pts.append((sx * cx + corner * np.cos(t), sy * cy + corner * np.sin(t)))
    return np.asarray(pts)


def _revolve(profile: list[tuple[float, float]], sections: int) -> trimesh.Trimesh:
    """Revolve a closed (r, z) profile that starts and ends on the axis (r = 0) about +z."""
    pts = np.asarray(profile, dtype=np.float64)
    if not _simple(pts):
        raise _Redraw("profile crosses itself")
    mesh = trimesh.creation.revolve(pts, sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _simple(pts: Vec) -> bool:
    """Whether the closed polygon `pts` (n, 2) has no two non-adjacent edges that touch or cross."""
    a = pts
    b = np.roll(pts, -1, axis=0)
    n = len(pts)

    def orient(p: Vec, q: Vec, r: Vec) -> Vec:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the closing edge is adjacent to the first
    i, j = i[keep], j[keep]
    d1 = orient(a[i], b[i], a[j])
    d2 = orient(a[i], b[i], b[j])
    d3 = orient(a[j], b[j], a[i])
    d4 = orient(a[j], b[j], b[i])
    cross = (d1 * d2 <= 0) & (d3 * d4 <= 0)
    # collinear edges on one line (d's all zero) that do not overlap are not a crossing
    collinear = (d1 == 0) & (d2 == 0)
    if np.any(collinear & cross):
        ii, jj = i[collinear & cross], j[collinear & cross]
        for u, v in zip(ii, jj):
            axis = 0 if abs(b[u, 0] - a[u, 0]) >= abs(b[u, 1] - a[u, 1]) else 1
            lo1, hi1 = sorted((a[u, axis], b[u, axis]))
            lo2, hi2 = sorted((a[v, axis], b[v, axis]))
            if min(hi1, hi2) < max(lo1, lo2):
                cross[(i == u) & (j == v)] = False
    return not bool(np.any(cross))


def _segment(p0: tuple[float, float], p1: tuple[float, float], n: int, kind: str = "line") -> list[tuple[float, float]]:
    """n points from p0 (excluded) to p1 (included) in the (r, z) plane.

    kind: "line"; "cos" (r eased in and out, z linear: vertical tangents at both ends); "bowl" (a
    quarter ellipse leaving p0 horizontally and reaching p1 vertically); "dome" (leaving p0
    vertically and reaching p1 horizontally).
    """
    s = np.linspace(0.0, 1.0, n + 1)[1:]
    (r0, z0), (r1, z1) = p0, p1
    if kind == "line":
        fr, fz = s, s
    elif kind == "cos":
        fr, fz = 0.5 - 0.5 * np.cos(np.pi * s), s
    elif kind == "bowl":
        fr, fz = np.sin(0.5 * np.pi * s), 1.0 - np.cos(0.5 * np.pi * s)
    elif kind == "dome":
        fr, fz = 1.0 - np.cos(0.5 * np.pi * s), np.sin(0.5 * np.pi * s)
    else:
        raise ValueError(kind)
    return [(float(r0 + (r1 - r0) * a), float(z0 + (z1 - z0) * b)) for a, b in zip(fr, fz)]


def _inner_wall(outer: list[tuple[float, float]], wall: float, floor: float) -> list[tuple[float, float]]:
    """The inside of a wall `wall` thick under the outer polyline `outer` (going up), returned going
    down and cut at z = floor; its last point is on the axis at the floor."""
    p = np.asarray(outer, dtype=np.float64)
    tangent = np.gradient(p, axis=0)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])  # inward (towards the axis / up)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    inner = p + wall * normal
    out: list[tuple[float, float]] = []
    for r, z in inner[::-1]:
        if z <= floor or r <= 0.002:
            break
        if out and z >= out[-1][1]:  # keep the inner wall a graph going down
            continue
        out.append((float(r), float(z)))
    if len(out) < 2:
        raise _Redraw("no cavity")
    out.append((out[-1][0], floor) if out[-1][1] > floor + 1e-4 else out[-1])
    out.append((0.0, out[-1][1]))
    return out


# ----------------------------------------------------------------------------------------------
# families


def _wedge(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Tapered faces: tall pyramids, frusta (3, 4, 6 sides or round), triangular/trapezoid prisms."""
    kind = _pick(rng, ("pyramid", "frustum", "prism"))
    materials = ("wood", "plastic", "ceramic")
    if kind == "pyramid":
        n = int(_pick(rng, (3, 4)))
        base = _u(rng, 0.03, 0.08)  # side length
        apothem = base / (2.0 * math.tan(math.pi / n))
        lo, hi = max(0.05, apothem / math.tan(math.radians(25))), min(0.15, apothem / math.tan(math.radians(5)))
        height = _u(rng, lo, hi)
        outline = _polygon(n, apothem / math.cos(math.pi / n), _u(rng, 0.0, np.pi))
        pts = np.vstack([np.column_stack([outline, np.zeros(n)]), [[0.0, 0.0, height]]])
        return _hull(pts), materials
    if kind == "frustum":
        n = int(_pick(rng, (3, 4, 6, 32)))
        width = _u(rng, 0.03, 0.08)  # across the flats (the side for a triangle)
        apothem = width / (2.0 * math.tan(math.pi / 3)) if n == 3 else 0.5 * width
        height = _u(rng, 0.04, 0.12)
        max_tilt = math.degrees(math.atan((apothem - 0.006) / height))
        if max_tilt < 5.0:
            raise _Redraw("frustum too narrow for a 5 degree taper")
        tilt = _u(rng, 5.0, min(25.0, max_tilt))
        top = apothem - height * math.tan(math.radians(tilt))
        phase = _u(rng, 0.0, np.pi)
        lower = _polygon(n, apothem / math.cos(math.pi / n), phase)
        upper = lower * (top / apothem)
        mesh = _hull(np.vstack([np.column_stack([lower, np.zeros(n)]), np.column_stack([upper, np.full(n, height)])]))
        if _chance(rng, 0.3):  # standing on the narrow end: the faces lean outwards
            _turn(mesh, ("x", 180.0))
        return mesh, materials
    # prism: a triangle or trapezoid in xz, its two slanted faces tilted 5-25 degrees from vertical
    base = _u(rng, 0.03, 0.08)
    t1, t2 = (math.tan(math.radians(_u(rng, 5.0, 25.0))) for _ in range(2))
    apex_height = base / (t1 + t2)
    height = min(apex_height, _u(rng, 0.04, 0.12)) if _chance(rng, 0.6) else apex_height
    if not 0.03 <= height <= 0.15:
        raise _Redraw(f"prism height {height:.3f}")
    left, right = -0.5 * base + height * t1, 0.5 * base - height * t2
    section = [(-0.5 * base, 0.0), (0.5 * base, 0.0)]
    section += [(left, height)] if right - left < 0.004 else [(left, height), (right, height)]
    length = _u(rng, 0.05, 0.15)
    pts = np.asarray([(x, y, z) for x, z in section for y in (-0.5 * length, 0.5 * length)])
    mesh = _hull(pts)
    if _chance(rng, 0.3):  # standing on a triangular end
        _turn(mesh, ("x", 90.0))
    return mesh, materials


def _revolved(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Profiles revolved about z: goblets, vases, bottles, candlesticks."""
    kind = _pick(rng, ("goblet", "vase", "bottle", "candlestick"))
    sections = int(rng.integers(16, 49))
    if kind == "goblet":
        foot_r, foot_t = _u(rng, 0.025, 0.04), _u(rng, 0.004, 0.008)
        stem_r, stem_h = _u(rng, 0.004, 0.007), _u(rng, 0.03, 0.08)
        bowl_r, bowl_h = _u(rng, 0.025, 0.04), _u(rng, 0.04, 0.09)
        rim_r = bowl_r * _u(rng, 0.75, 1.0)  # a tulip closes in at the rim
        z_stem = foot_t + 0.008
        z_bowl = z_stem + stem_h
        belly = z_bowl + _u(rng, 0.45, 0.75) * bowl_h
        top = z_bowl + bowl_h
        outer = [(0.0, 0.0), (foot_r, 0.0), (foot_r, foot_t * 0.6)]
        outer += _segment((foot_r, foot_t * 0.6), (stem_r, z_stem), 6, "bowl")
        outer += [(stem_r, z_bowl)]
        outer += _segment((stem_r, z_bowl), (bowl_r, belly), 10, "bowl")
        outer += _segment((bowl_r, belly), (rim_r, top), 6, "cos")
        if _chance(rng, 0.6):
            wall = _u(rng, 0.004, 0.007)
            bowl = [p for p in outer if p[1] >= z_bowl]
            profile = outer + _inner_wall(bowl, wall, z_bowl + max(wall, 0.006))
        else:
            profile = outer + [(0.0, top)]
        return _revolve(profile, sections), ("glass", "plastic", "ceramic")
    if kind == "vase":
        height = _u(rng, 0.08, 0.20)
        base_r = _u(rng, 0.02, 0.04)
        belly_r = _u(rng, max(base_r, 0.025), 0.045)
        neck_r = _u(rng, 0.008, min(0.025, 0.7 * belly_r))
        lip_r = _u(rng, neck_r, min(neck_r + 0.012, belly_r))
        z_belly, z_neck = _u(rng, 0.25, 0.6) * height, _u(rng, 0.75, 0.9) * height
        outer = [(0.0, 0.0), (base_r - 0.002, 0.0), (base_r, 0.002)]
        outer += _segment((base_r, 0.002), (belly_r, z_belly), 8, "cos")
        outer += _segment((belly_r, z_belly), (neck_r, z_neck), 10, "cos")
        outer += _segment((neck_r, z_neck), (lip_r, height), 5, "cos")
        wall = _u(rng, 0.004, 0.007)
        if neck_r - wall >= 0.005 and _chance(rng, 0.6):
            profile = outer + _inner_wall(outer[2:], wall, _u(rng, 0.006, 0.012))
        else:
            profile = outer + [(0.0, height)]
        return _revolve(profile, sections), ("ceramic", "glass", "plastic", "wood")
    if kind == "bottle":
        height = _u(rng, 0.10, 0.20)
        body_r = _u(rng, 0.02, 0.04)
        neck_r = _u(rng, 0.008, 0.015)
        neck_len = _u(rng, 0.02, 0.05)
        z_shoulder = _u(rng, 0.45, 0.7) * height
        z_neck = min(height - neck_len, z_shoulder + _u(rng, 0.01, 0.04))
        if z_neck <= z_shoulder + 0.005:
            raise _Redraw("bottle neck too long")
        bead = _u(rng, 0.0015, 0.003)
        z_bead = height - _u(rng, 0.004, 0.008)
        profile = [(0.0, 0.0), (body_r - 0.003, 0.0), (body_r, 0.003), (body_r, z_shoulder)]
        profile += _segment((body_r, z_shoulder), (neck_r, z_neck), 10, _pick(rng, ("cos", "dome")))
        profile += [(neck_r, z_bead - 0.003), (neck_r + bead, z_bead - 0.002), (neck_r + bead, z_bead),
                    (neck_r, z_bead + 0.001), (neck_r, height - 0.001), (neck_r - 0.001, height), (0.0, height)]
        return _revolve(profile, sections), ("plastic", "glass", "wood", "ceramic")
    # candlestick: a base disc, a stem with knops, a cup with a candle hole
    height = _u(rng, 0.10, 0.20)
    base_r, base_t = _u(rng, 0.03, 0.045), _u(rng, 0.008, 0.015)
    stem_r = _u(rng, 0.006, 0.012)
    cup_r, cup_h = _u(rng, max(0.012, stem_r + 0.003), 0.02), _u(rng, 0.01, 0.02)
    hole_r, hole_d = _u(rng, 0.006, min(0.010, cup_r - 0.004)), _u(rng, 0.01, 0.015)
    z_stem, z_cup = base_t + 0.01, height - cup_h
    profile = [(0.0, 0.0), (base_r, 0.0), (base_r, base_t * 0.5)]
    profile += _segment((base_r, base_t * 0.5), (stem_r, z_stem), 6, "bowl")
    knops = int(rng.integers(1, 4))
    span = z_cup - 0.01 - z_stem
    if span < 0.02 * knops:
        raise _Redraw("candlestick stem too short for its knops")
    z = z_stem
    for k in range(knops):
        zc = z_stem + span * (k + 0.5) / knops
        kr = stem_r + _u(rng, 0.004, 0.012)
        kh = min(_u(rng, 0.008, 0.016), span / knops * 0.8)
        profile += [(stem_r, zc - kh / 2)]
        profile += _segment((stem_r, zc - kh / 2), (kr, zc), 4, "cos")
        profile += _segment((kr, zc), (stem_r, zc + kh / 2), 4, "cos")
        z = zc + kh / 2
    profile += [(stem_r, max(z + 1e-3, z_cup - 0.008))]
    profile += _segment((stem_r, max(z + 1e-3, z_cup - 0.008)), (cup_r, z_cup), 5, "bowl")
    profile += [(cup_r, height), (hole_r, height), (hole_r, height - hole_d), (0.0, height - hole_d)]
    return _revolve(profile, sections), ("wood", "ceramic", "plastic", "glass")


def _plate(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Flat plates and discs 4-15 mm thick, 6-15 cm across, some with holes through them."""
    kind = _pick(rng, ("rounded_rect", "disc", "ellipse", "polygon"))
    thick = _u(rng, 0.004, 0.015)
    length = _u(rng, 0.06, 0.15)
    width = length if kind in ("disc", "polygon") else _u(rng, 0.06, length)
    if kind == "rounded_rect":
        outline = _rounded_rect(length, width, _u(rng, 0.003, 0.02), 8)
    elif kind == "disc":
        outline = _polygon(int(rng.integers(32, 65)), 0.5 * length)
    elif kind == "ellipse":
        outline = _polygon(48, 1.0) * (0.5 * length, 0.5 * width)
    else:
        n = int(_pick(rng, (5, 6, 8)))
        outline = _polygon(n, 0.5 * length, _u(rng, 0.0, np.pi))
    plate = _prism(outline, 0.0, thick)
    # holes: needed where the plate is too wide to close on (a jaw goes through one to hold the rim)
    ext = np.ptp(outline, axis=0)
    need = float(ext.min()) > GRASP_MAX
    count = max(int(need), int(_pick(rng, (0, 0, 0, 1, 1, 2))))
    edges = np.roll(outline, -1, axis=0) - outline
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, outline)  # the outline is counter-clockwise: inside <=> n.p < offset

    holes: list[tuple[float, float, float]] = []
    for k in range(count):
        r = _u(rng, 0.0125, 0.02) if need and k == 0 else _u(rng, 0.004, 0.015)
        for _ in range(20):
            c = rng.uniform(-0.5, 0.5, 2) * ext * (0.3 if need and k == 0 else 1.0)
            margin = float(np.min(offsets - normals @ c))
            if margin >= r + 0.008 and all(np.hypot(c[0] - x, c[1] - y) >= r + rh + 0.008 for x, y, rh in holes):
                holes.append((float(c[0]), float(c[1]), r))
                break
    if need and not holes:
        raise _Redraw("wide plate without a hole")
    if holes:
        sections = int(rng.integers(20, 33))
        cutters = [_cylinder(r, -0.005, thick + 0.005, sections, at=(x, y, 0.0)) for x, y, r in holes]
        plate = _difference(plate, *cutters)
    return plate, ("wood", "plastic", "ceramic", "aluminium")


def _bracket(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """L and T brackets: two boxes unioned, sometimes a corner gusset and mounting holes."""
    kind = _pick(rng, ("L", "T"))
    t = _u(rng, 0.005, 0.02)
    w = _u(rng, 0.015, 0.05)
    a1, a2 = _u(rng, 0.04, 0.12), _u(rng, 0.04, 0.12)
    hw = 0.5 * w
    if kind == "L":
        arm1 = _box((0.0, -hw, 0.0), (a1, hw, t))
        arm2 = _box((0.0, -hw, 0.0), (t, hw, a2))
        corners = [(t, 1.0)]
    else:
        arm1 = _box((-0.5 * a1, -hw, 0.0), (0.5 * a1, hw, t))
        arm2 = _box((-0.5 * t, -hw, 0.0), (0.5 * t, hw, a2))
        corners = [(0.5 * t, 1.0), (-0.5 * t, -1.0)]
    parts = [arm1, arm2]
    if _chance(rng, 0.4):  # triangular gussets in the inner corners
        g_max = min(0.03, a2 - t - 0.005, 0.5 * a1 - t)
        g = _u(rng, 0.01, g_max) if g_max > 0.01 else 0.0
        gw = _u(rng, 0.003, min(w, 0.008))
        if g > 0.0:
            for x0, sx in corners:
                pts = [(x0 - sx * 0.0005, y, t - 0.0005) for y in (-0.5 * gw, 0.5 * gw)]
                pts += [(x0 + sx * g, y, t - 0.0005) for y in (-0.5 * gw, 0.5 * gw)]
                pts += [(x0 - sx * 0.0005, y, t + g) for y in (-0.5 * gw, 0.5 * gw)]
                parts.append(_hull(np.asarray(pts)))
    mesh = _union(*parts)
    if w >= 0.025 and _chance(rng, 0.4):  # a mounting hole through the horizontal arm
        r = _u(rng, 0.002, 0.004)
        x = (0.5 * (a1 + t)) if kind == "L" else (0.25 * a1 + 0.25 * t)
        if (kind == "L" and a1 - t > 2 * r + 0.008) or (kind == "T" and 0.5 * a1 - t > 2 * r + 0.008):
            mesh = _difference(mesh, _cylinder(r, -0.005, t + 0.005, 24, at=(x, 0.0, 0.0)))
    if _chance(rng, 0.4):  # lying flat: the L / T in the table plane
        _turn(mesh, ("x", 90.0))
    return mesh, ("aluminium", "plastic", "wood")


def _dumbbell(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """A bar (8-20 mm, 6-14 cm) with a knob at each end: spheres, discs or boxes 2.5-5 cm."""
    d = _u(rng, 0.008, 0.02)
    length = _u(rng, 0.06, 0.14)  # knob centre to knob centre, along x
    knob = _pick(rng, ("sphere", "cylinder", "box"))
    size = _u(rng, max(0.025, d + 0.01), 0.05)
    sizes = (size, size * _u(rng, 0.8, 1.0) if _chance(rng, 0.3) else size)
    along = [s if knob != "cylinder" else _u(rng, 0.012, min(0.03, s)) for s in sizes]
    if length - 0.5 * (along[0] + along[1]) < 0.03:
        raise _Redraw("bar too short between its knobs")
    parts = [_cylinder(0.5 * d, -0.5 * length, 0.5 * length, int(rng.integers(16, 33)), axis="x")]
    for sign, s, a in zip((-1.0, 1.0), sizes, along):
        x = sign * 0.5 * length
        if knob == "sphere":
            ball = trimesh.creation.icosphere(subdivisions=int(_pick(rng, (2, 3))), radius=0.5 * s)
            ball.apply_translation((x, 0.0, 0.0))
            parts.append(ball)
        elif knob == "cylinder":
            parts.append(_cylinder(0.5 * s, x - 0.5 * a, x + 0.5 * a, int(rng.integers(24, 49)), axis="x"))
        else:
            sy, sz = s, s * _u(rng, 0.7, 1.0)
            parts.append(_box((x - 0.5 * a, -0.5 * sy, -0.5 * sz), (x + 0.5 * a, 0.5 * sy, 0.5 * sz)))
    mesh = _union(*parts)
    if knob != "sphere" and _chance(rng, 0.25):  # standing on a flat knob
        _turn(mesh, ("y", -90.0))
    elif _chance(rng, 0.4):  # lying along y instead of x
        _turn(mesh, ("z", 90.0))
    return mesh, ("plastic", "wood", "aluminium")


def _pen(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Long thin round or hexagonal barrels, sometimes a tapered tip and a clip."""
    d = _u(rng, 0.007, 0.014)
    length = _u(rng, 0.10, 0.16)
    n = 6 if _chance(rng, 0.4) else int(rng.integers(16, 33))
    r = 0.5 * d / math.cos(math.pi / n)  # circumradius: d is across the flats
    ring = _polygon(n, r, 0.0)
    rings = [np.column_stack([ring, np.zeros(n)])]
    if _chance(rng, 0.6):  # a conical tip (a sharpened pencil, a ballpoint cone)
        tip = _u(rng, 0.01, 0.025)
        end = _u(rng, 0.0005, 0.0015)
        rings.append(np.column_stack([ring, np.full(n, length - tip)]))
        rings.append(np.column_stack([_polygon(max(n, 8), end), np.full(max(n, 8), length)]))
    else:
        rings.append(np.column_stack([ring, np.full(n, length)]))
    mesh = _hull(np.vstack(rings))
    if _chance(rng, 0.4):  # a clip on the cap end
        cl, cw, ct = _u(rng, 0.03, 0.05), _u(rng, 0.003, 0.004), _u(rng, 0.0015, 0.003)
        inner = 0.5 * d - 0.0007
        clip = _box((inner, -0.5 * cw, 0.006), (inner + ct + 0.0007, 0.5 * cw, 0.006 + cl))
        mesh = _union(mesh, clip)
    roll = _pick(rng, (("x", 0.0), ("z", 90.0), ("z", 180.0)))  # which side faces down once lying
    _turn(mesh, roll)
    u = rng.random()
    if u < 0.5:
        _turn(mesh, ("y", 90.0))  # lying along x
    elif u < 0.85:
        _turn(mesh, ("x", -90.0))  # lying along y
    # else standing on its flat end
    return mesh, ("plastic", "aluminium", "|", "steel")


def _ring(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Tori, thick washers, a cup with a torus handle, a body with a loop handle on top."""
    kind = _pick(rng, ("torus", "washer", "cup", "loop"))
    if kind == "torus":
        outer, tube = _u(rng, 0.04, 0.10), _u(rng, 0.006, 0.015)
        mesh = trimesh.creation.torus(0.5 * (outer - tube), 0.5 * tube, major_sections=int(rng.integers(32, 49)),
                                      minor_sections=int(rng.integers(12, 21)))
        if _chance(rng, 0.2):  # standing on its rim
            _turn(mesh, ("x", 90.0))
        return mesh, ("plastic", "wood", "ceramic", "|", "steel", "aluminium")
    if kind == "washer":
        outer, thick = _u(rng, 0.04, 0.10), _u(rng, 0.006, 0.015)
        r_out = 0.5 * outer
        width = _u(rng, 0.006, min(0.025, 0.5 * r_out))  # the hole at least half the outer diameter
        mesh = trimesh.creation.annulus(r_min=r_out - width, r_max=r_out, height=thick,
                                        sections=int(rng.integers(32, 65)))
        return mesh, ("plastic", "wood", "steel", "aluminium", "ceramic")
    tube = _u(rng, 0.006, 0.015)
    rh = _u(rng, 0.015, 0.03)  # loop radius (to the tube's centre line)
    minor = int(rng.integers(12, 21))
    if kind == "cup":
        rc, hc = _u(rng, 0.025, 0.04), _u(rng, 0.06, 0.11)
        wall, bottom = _u(rng, 0.004, 0.007), _u(rng, 0.005, 0.01)
        sections = int(rng.integers(32, 49))
        off = _u(rng, 0.3, 0.7) * rh  # loop centre outside the wall
        half = math.sqrt(rh**2 - off**2)  # half the distance between the two joints
        zc = _u(rng, 0.5, 0.65) * hc
        if zc - half - 0.5 * tube < 0.008 or zc + half + 0.5 * tube > hc:
            raise _Redraw("handle does not fit the cup")
        handle = trimesh.creation.torus(rh, 0.5 * tube, major_sections=32, minor_sections=minor)
        _turn(handle, ("x", 90.0))  # loop in the xz plane
        handle.apply_translation((rc + off, 0.0, zc))
        body = _union(_cylinder(rc, 0.0, hc, sections), handle)
        mesh = _difference(body, _cylinder(rc - wall, bottom, hc + 0.01, sections))
        return mesh, ("ceramic", "plastic")
    # loop: a flattened ball or a box with a loop standing on top (a kettlebell, a bag)
    handle = trimesh.creation.torus(rh, 0.5 * tube, major_sections=32, minor_sections=minor)
    _turn(handle, ("x", 90.0))
    if _chance(rng, 0.5):
        rb = _u(rng, 0.025, 0.04)
        ball = trimesh.creation.icosphere(subdivisions=3, radius=rb)
        body = _difference(ball, _box((-rb, -rb, -rb - 0.01), (rb, rb, -0.75 * rb)))
        handle.apply_translation((0.0, 0.0, 0.8 * rb + 0.3 * rh))
    else:
        sx, sy, sz = _u(rng, 0.04, 0.08), _u(rng, 0.03, 0.06), _u(rng, 0.03, 0.07)
        body = _box((-0.5 * sx, -0.5 * sy, 0.0), (0.5 * sx, 0.5 * sy, sz))
        if 2 * (rh + 0.5 * tube) > sx or sz - 1.3 * rh - 0.5 * tube < 0.003:
            raise _Redraw("loop does not fit its box")
        handle.apply_translation((0.0, 0.0, sz - 0.3 * rh))
    return _union(body, handle), ("plastic", "wood", "ceramic")


def _blob(rng: np.random.Generator) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Smooth organic shapes: radially displaced, anisotropically scaled icospheres; sometimes a
    body and a head unioned (a duck or bunny), sometimes a flattened bottom."""
    two = _chance(rng, 0.35)
    ext = np.array([_u(rng, 0.05, 0.12), _u(rng, 0.04, 0.08), _u(rng, 0.04, 0.10)])
    ext = ext[rng.permutation(3)] if not two else ext
    if min(ext[0], ext[1]) > GRASP_MAX:
        raise _Redraw("blob too wide to close on")
    body = _lumpy(rng, 3 if two else int(_pick(rng, (3, 4))), ext)
    if two:
        head_size = min(ext) * _u(rng, 0.5, 0.75)
        head = _lumpy(rng, 3, head_size * np.array([_u(rng, 0.9, 1.2), _u(rng, 0.8, 1.0), 1.0]))
        head.apply_translation((_pick(rng, (-1.0, 1.0)) * _u(rng, 0.25, 0.4) * ext[0], 0.0, _u(rng, 0.3, 0.45) * ext[2]))
        body = _union(body, head)
    if _chance(rng, 0.5):  # a flat bottom to rest on
        lo, hi = body.bounds
        cut = lo[2] + _u(rng, 0.06, 0.15) * (hi[2] - lo[2])
        body = _difference(body, _box((lo[0] - 0.01, lo[1] - 0.01, lo[2] - 0.01), (hi[0] + 0.01, hi[1] + 0.01, cut)))
    return body, ("plastic", "wood", "ceramic")


def _lumpy(rng: np.random.Generator, subdivisions: int, extents: Vec) -> trimesh.Trimesh:
    """An icosphere displaced radially by a few low-degree zonal harmonics about random axes (the
    radius stays in 1 +- amp with amp < 0.35, so the surface is star-shaped and never folds), then
    scaled to `extents`."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(sphere.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    field = np.zeros(len(v))
    for _ in range(int(rng.integers(2, 6))):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        degree = int(rng.integers(1, 5))
        coef = np.zeros(degree + 1)
        coef[degree] = rng.normal()
        field += np.polynomial.legendre.legval(v @ axis, coef)
    amp = _u(rng, 0.08, 0.3)
    field *= amp / max(float(np.abs(field).max()), 1e-12)
    mesh = trimesh.Trimesh(v * (1.0 + field)[:, None], np.asarray(sphere.faces), process=False)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_transform(np.diag([*(np.asarray(extents) / mesh.extents), 1.0]))
    return mesh


_BUILDERS: dict[str, Callable[[np.random.Generator], tuple[trimesh.Trimesh, tuple[str, ...]]]] = {
    "wedge": _wedge,
    "revolved": _revolved,
    "plate": _plate,
    "bracket": _bracket,
    "dumbbell": _dumbbell,
    "pen": _pen,
    "ring": _ring,
    "blob": _blob,
}
assert tuple(_BUILDERS) == FAMILIES
