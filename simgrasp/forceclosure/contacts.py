"""Jaw contacts: where each jaw first touches the object, and the inward normal there.

Jaw 1 starts at g1 = t − (w/2)·y and closes along +y; jaw 2 starts at g2 = t + (w/2)·y and closes
along −y. Two jaw models (`contacts.jaw`):

- **pad** (default): the jaw is the finger's flat inner face, a rectangle of the finger's length
  (from the fingertip at x = d back to x = d − L_f) and height (z ∈ [−H_f/2, H_f/2]) around the
  jaw line, as the gripper definition gives them. A grid of parallel lines (`pad_spacing`) covers
  the face; each walks λ ∈ [0, w] to the first SDF crossing, refined by bisection. The face first
  touches at the smallest λ; the contact is the centroid of the crossings within `pad_tolerance`
  of it (a point, a line or a patch, as a flat pad touches: a patch's centroid is where its normal
  force acts under an even pressure). This is where the simulated pads touch. Before the patch is
  taken the object turns, by up to `seat_turn_deg`, to lie flush between the two jaws (`seated`):
  squeezed, a surface pair tilted against the jaws turns until it seats, as in the simulator. A
  jaw whose own first touch lies wholly farther than `max_offset` from that patch presses another
  feature (`first_touch_offset`): it has no contact (ELSEWHERE), as a grasp whose jaws reach the
  patch more than `max_lag` after a first touch elsewhere has none (UNBALANCED).
- **line**: the jaw is its line of action through g1 or g2 (the point-finger model): the first
  crossing on that one line.

Normals (`contacts.normals`): **rigid** (default, pad model): two rigid bodies press along the
normal of the one that is smooth where they touch (`touches_inside`). Where the object meets the
flat jaw face inside its rim (a tangent point, or an edge, corner or narrow rib of the object), the
face is that side: the jaw presses along its own normal as the seated object sees it
(`seated_normals`), whatever the object's facets there. Where only the face's rim meets the object
and the object's surface rises past the rim (a face tilted against the jaw, met by the jaw's
edge), the object's face is: the mesh normal, as below. **pad** is the jaw face's own normal
everywhere: a flat jaw presses along its normal once the object has seated on it, which the
squeeze does (the simulated objects turn a median 2° while the jaws close). **seat** keeps the
mesh normal where the object would have to turn more than a little to seat (no surface under the
face within `seat_depth` turns within `seat_angle_deg` of the jaw: a flat face tilted against it).
**mesh** takes the inward normal from the triangle mesh:
the closest face to each crossing, among the faces that face the jaw, with its normal smoothed over
the faces around it that turn less than `feature_angle_deg` from it (so a tessellated curve gives
a smooth normal and a sharp edge stays sharp), averaged over the contact's crossings. **sdf**
takes n = −∇φ/‖∇φ‖ at the contact, which a thin wall on a coarse grid bends (a 3.5 mm wall on a
2 mm grid: 20–47°).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from simgrasp.fileio.jit import njit, run_chunks
from simgrasp.fileio.noalias import NoAliasCompiler
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import SDFGrid
from simgrasp.objects.sdf_kernel import phi_at

if TYPE_CHECKING:
    import trimesh


class JawContact(IntEnum):
    OK = 0
    MISSED = 1  # the jaw's line of action (or face) meets no surface within the opening
    STARTS_INSIDE = 2  # the jaw starts inside the object
    NO_NORMAL = 3  # no normal could be taken at the crossing
    UNBALANCED = 4  # pad model: the two jaws first touch apart, so closing would push or turn the object
    ELSEWHERE = 5  # pad model: the jaw first touches the object far from the patch both jaws press, and presses there


PATCH_POINTS = 4  # a jaw's patch is summarised by its extremes along the pad's diagonals


@dataclass(frozen=True)
class GraspContacts:
    """points and normals (N, 2, 3), object frame, jaw 1 then jaw 2; status (N, 2) JawContact.

    patches (N, 2, V, 3): the points of each jaw's contact patch that the force analysis uses (the
    pad model: its extremes along the pad's diagonals, V = 4, equal for a point contact);
    None for the line model, whose contacts are points."""

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    status: NDArray[np.uint8]
    patches: NDArray[np.float64] | None = None

    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N,) both jaws found a contact."""
        return np.all(self.status == JawContact.OK, axis=1)


@dataclass(frozen=True)
class PadFace:
    """The jaw face of a finger, in the grasp frame: x ∈ [depth − length, depth], z ∈ [−height/2, height/2]."""

    length: float  # m, along the approach x, back from the fingertip
    height: float  # m, along z


# ---------------------------------------------------------------------------------------------
# mesh normals


def smoothed_face_normals(mesh: trimesh.Trimesh, feature_angle_deg: float = 30.0) -> NDArray[np.float64]:
    """(F, 3) outward unit normals: each face's normal averaged (area-weighted) with the faces that
    share a vertex with it and turn less than `feature_angle_deg` from it."""
    normals = np.asarray(mesh.face_normals, dtype=np.float64)
    areas = np.asarray(mesh.area_faces, dtype=np.float64)
    vf = np.asarray(mesh.vertex_faces)  # (V, max valence), −1 padded
    ring = vf[np.asarray(mesh.faces)].reshape(len(normals), -1)  # (F, 3·valence)
    valid = ring >= 0
    idx = np.where(valid, ring, 0)
    cos = np.einsum("fk,fjk->fj", normals, normals[idx])
    keep = valid & (cos >= np.cos(np.deg2rad(feature_angle_deg)))
    summed = np.einsum("fj,fjk->fk", np.where(keep, areas[idx], 0.0), normals[idx])
    length = np.linalg.norm(summed, axis=1)
    return np.where(length[:, None] > 0, summed / np.where(length > 0, length, 1.0)[:, None], normals)


class MeshNormals:
    """Inward normals from a triangle mesh at points on (or near) its surface."""

    def __init__(self, mesh: trimesh.Trimesh, feature_angle_deg: float = 30.0) -> None:
        self.vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
        self.face_normals = np.asarray(mesh.face_normals, dtype=np.float64)
        self.smooth = smoothed_face_normals(mesh, feature_angle_deg)
        self._mesh = mesh

    def inward(self, points: NDArray[np.float64], approach: NDArray[np.float64]) -> NDArray[np.float64]:
        """(P, 3) inward unit normals at points (P, 3) that a jaw moving along approach (P, 3) touches;
        a zero row where no face facing the jaw is near.

        The closest face is taken among the faces that face the jaw (outward normal against its
        motion), so a point an SDF placed past the middle of a thin wall still gets the near side.
        """
        out = np.zeros_like(points)
        if len(points) == 0:
            return out
        import igl

        _, face, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(points), self.vertices, self.faces)
        face = np.asarray(face, dtype=np.int64).reshape(-1)
        facing = np.einsum("pk,pk->p", self.face_normals[face], approach) < 0.0
        bad = np.flatnonzero(~facing)
        if bad.size:  # the closest face looks away from the jaw (the far side of a thin wall): search again
            dirs, group = np.unique(approach[bad], axis=0, return_inverse=True)
            for k, d in enumerate(dirs):  # one search per jaw direction, among the faces facing it
                rows = bad[group.reshape(-1) == k]
                face[rows] = self._closest_facing(points[rows], d)
        good = face >= 0
        out[good] = -self.smooth[face[good]]
        return out

    def _closest_facing(self, points: NDArray[np.float64], approach: NDArray[np.float64]) -> NDArray[np.int64]:
        facing = np.flatnonzero(self.face_normals @ approach < 0.0)
        if facing.size == 0:
            return np.full(len(points), -1, dtype=np.int64)
        import igl

        sub = np.ascontiguousarray(self.faces[facing])
        _, face, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(points), self.vertices, sub)
        return facing[np.asarray(face, dtype=np.int64).reshape(-1)]


# ---------------------------------------------------------------------------------------------
# compiled SDF line search


@njit(cache=True, inline="always")
def _first_crossing(values, origin, spacing, sx, sy, sz, dx, dy, dz, limit, step, tol):  # type: ignore[no-untyped-def]
    """λ of the first φ ≤ 0 along s + λ d within [0, limit], bisected to tol, then the linear zero
    of φ in the last bracket; 0 if s is inside; inf if none."""
    if phi_at(values, origin, spacing, sx, sy, sz) <= 0.0:
        return 0.0
    lo = 0.0
    hi = -1.0
    lam = 0.0
    while lam < limit:
        lam = min(lam + step, limit)
        if phi_at(values, origin, spacing, sx + lam * dx, sy + lam * dy, sz + lam * dz) <= 0.0:
            hi = lam
            break
        lo = lam
    if hi < 0.0:
        return np.inf
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if phi_at(values, origin, spacing, sx + mid * dx, sy + mid * dy, sz + mid * dz) <= 0.0:
            hi = mid
        else:
            lo = mid
    plo = phi_at(values, origin, spacing, sx + lo * dx, sy + lo * dy, sz + lo * dz)
    phi_hi = phi_at(values, origin, spacing, sx + hi * dx, sy + hi * dy, sz + hi * dz)
    denom = plo - phi_hi
    frac = plo / denom if denom > 0.0 else 0.5
    return lo + min(max(frac, 0.0), 1.0) * (hi - lo)


@njit(cache=True, nogil=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _face_search(values, origin, spacing, starts, dirs, ax, az, reach, xo, zo, step, tol, lam):  # type: ignore[no-untyped-def]
    """lam (J, nx, nz): the first crossing λ of every line of every jaw face (inf: none within reach)."""
    jaws = starts.shape[0]
    nx = xo.shape[1]
    nz = zo.shape[0]
    for j in range(jaws):
        for a in range(nx):
            for b in range(nz):
                sx = starts[j, 0] + xo[j, a] * ax[j, 0] + zo[b] * az[j, 0]
                sy = starts[j, 1] + xo[j, a] * ax[j, 1] + zo[b] * az[j, 1]
                sz = starts[j, 2] + xo[j, a] * ax[j, 2] + zo[b] * az[j, 2]
                lam[j, a, b] = _first_crossing(values, origin, spacing, sx, sy, sz, dirs[j, 0], dirs[j, 1],
                                               dirs[j, 2], reach[j], step, tol)


def _face_grid(grasps: Grasps, pad: PadFace, spacing: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Offsets along x (N, nx) and z (nz,) of the face's lines, the jaw line (x = 0, z = 0) among them
    when it lies on the face."""
    nx = max(2, int(np.ceil(pad.length / spacing)) + 1)
    nz = max(2, int(np.ceil(pad.height / spacing)) + 1)
    frac = np.linspace(0.0, 1.0, nx)
    xo = grasps.depths[:, None] - pad.length * (1.0 - frac[None, :])
    zo = np.linspace(-0.5, 0.5, nz) * pad.height
    return np.ascontiguousarray(xo), np.ascontiguousarray(zo)


def find_contacts(grasps: Grasps, sdf: SDFGrid, tolerance: float = 1e-4, step_fraction: float = 0.5,
                  chunk: int = 512, *, mesh: trimesh.Trimesh | MeshNormals | None = None,
                  pad: PadFace | None = None, pad_spacing: float = 0.002, pad_tolerance: float = 5e-4,
                  feature_angle_deg: float = 30.0, opening: NDArray[np.float64] | None = None,
                  pad_normals: bool | str = False, max_lag: float = np.inf, seat_angle_deg: float = 5.0,
                  seat_depth: float = 0.01, seat_turn_deg: float = 0.0, max_offset: float = np.inf) -> GraspContacts:
    """Each jaw's contact point and inward normal, object frame.

    pad: the jaw face (the pad model); None: the line model. mesh: normals from this mesh (the
    mesh model); None: from the SDF gradient. pad_normals (with a mesh): True: the normal is the jaw
    face's (the closing direction), as a flat jaw presses once the object has seated on it; "seat":
    only where the object can seat without turning much (`_seats`), else the mesh's; "rigid": only
    where the object meets the face inside its rim (`touches_inside`), else the mesh's (the line
    model's point finger: the mesh's). max_lag (pad model): a grasp whose best common lines lag
    more than this behind a jaw's first touch is UNBALANCED. seat_turn_deg (pad model): the object
    turns up to this to seat flush between the jaws before the patch and the lag are taken
    (`seated`; 0: where the jaws first touch). max_offset (pad model): a jaw whose own first touch lies
    wholly farther than this from the common patch, in the jaw's plane, is ELSEWHERE (`first_touch_offset`).
    opening (N,): where the jaws start, t ∓ (opening/2)·y
    (the gripper's pre-grasp opening, so a face that touches before the jaw line does is seen);
    default the grasp widths.
    """
    n = len(grasps)
    y = grasps.closing
    width = grasps.widths if opening is None else np.asarray(opening, dtype=np.float64).reshape(n)
    ends = np.stack([grasps.translations - 0.5 * width[:, None] * y, grasps.translations + 0.5 * width[:, None] * y],
                    axis=1)  # (N,2,3)
    starts = np.ascontiguousarray(ends.reshape(-1, 3))  # (2N,3): jaw1 of grasp0, jaw2 of grasp0, ...
    dirs = np.ascontiguousarray(np.stack([y, -y], axis=1).reshape(-1, 3))
    reach = np.ascontiguousarray(np.repeat(width, 2))
    step = step_fraction * sdf.spacing
    status = np.zeros(2 * n, dtype=np.uint8)
    phi0, _ = sdf.query(starts)
    status[phi0 <= 0.0] = JawContact.STARTS_INSIDE
    values = np.ascontiguousarray(sdf.values, dtype=np.float64)
    origin = np.ascontiguousarray(sdf.origin, dtype=np.float64)
    if pad is None:
        xo = np.zeros((2 * n, 1))
        zo = np.zeros(1)
        ax = az = np.zeros((2 * n, 3))
    else:
        xo1, zo = _face_grid(grasps, pad, pad_spacing)
        xo = np.repeat(xo1, 2, axis=0)
        ax = np.ascontiguousarray(np.repeat(grasps.approach, 2, axis=0))
        az = np.ascontiguousarray(np.repeat(np.cross(grasps.approach, grasps.closing), 2, axis=0))
    mn = None
    if mesh is not None:
        mn = mesh if isinstance(mesh, MeshNormals) else MeshNormals(mesh, feature_angle_deg)
    points = np.zeros((2 * n, 3))
    normals = np.zeros((2 * n, 3))
    patches = np.zeros((2 * n, PATCH_POINTS, 3)) if pad is not None else None
    grasp_chunk = max(1, chunk // 2)
    for g0 in range(0, n, grasp_chunk):
        g1 = min(n, g0 + grasp_chunk)
        a, b = 2 * g0, 2 * g1
        lam = np.full((b - a, xo.shape[1], zo.shape[0]), np.inf)
        jaw_arrays = (starts[a:b], dirs[a:b], ax[a:b], az[a:b], reach[a:b], np.ascontiguousarray(xo[a:b]))
        run_chunks(lambda j0, j1: _face_search(values, origin, float(sdf.spacing),
                                               *(array[j0:j1] for array in jaw_arrays), zo, step, tolerance,
                                               lam[j0:j1]), b - a, 16)
        lam4 = lam.reshape(g1 - g0, 2, xo.shape[1], zo.shape[0])
        tilt = np.zeros((b - a, 2))  # (J, 2) each jaw's seating turn, the same for both jaws of a grasp
        if pad is not None and seat_turn_deg > 0.0:
            lam4, slope = seated(lam4, xo[a:b:2], zo, np.tan(np.deg2rad(seat_turn_deg)), max_lag)
            tilt = np.repeat(slope, 2, axis=0)
        hit, lag = _common_region(lam4, pad_tolerance)
        hit = np.repeat(hit, 2, axis=0)  # (J, nx, nz): the same lines for both jaws of a grasp
        st = status[a:b]
        st[(st == JawContact.OK) & ~hit.reshape(b - a, -1).any(axis=1)] = JawContact.MISSED
        st[(st == JawContact.OK) & (np.repeat(lag, 2) > max_lag)] = JawContact.UNBALANCED
        if pad is not None and np.isfinite(max_offset):
            offset = first_touch_offset(lam, hit, float(xo[0, 1] - xo[0, 0]), float(zo[1] - zo[0]), pad_tolerance)
            st[(st == JawContact.OK) & (offset > max_offset)] = JawContact.ELSEWHERE
        line_starts = (starts[a:b, None, None, :] + xo[a:b, :, None, None] * ax[a:b, None, None, :]
                       + zo[None, None, :, None] * az[a:b, None, None, :])  # (J, nx, nz, 3)
        crossing = line_starts + np.where(hit, lam, 0.0)[..., None] * dirs[a:b, None, None, :]
        count = hit.sum(axis=(1, 2))
        points[a:b] = np.where(hit[..., None], crossing, 0.0).sum(axis=(1, 2)) / np.maximum(count, 1)[:, None]
        if patches is not None:
            patches[a:b] = _patch_extremes(hit, crossing)
        good = st == JawContact.OK
        if pad_normals is True:  # a flat jaw presses along its own normal: the closing direction, turned by the seat
            normals[a:b][good] = seated_normals(dirs[a:b], ax[a:b], az[a:b], tilt)[good]
        elif mn is not None and good.any():
            jaw, ia, ib = np.nonzero(hit & good[:, None, None])
            inward = mn.inward(crossing[jaw, ia, ib], dirs[a:b][jaw])
            summed = np.zeros((b - a, 3))
            np.add.at(summed, jaw, inward)
            length = np.linalg.norm(summed, axis=1)
            normals[a:b] = summed / np.where(length > 0, length, 1.0)[:, None]
            st[good & (length < 1e-9)] = JawContact.NO_NORMAL
            if pad_normals == "seat":
                seats = _seats(lam, crossing, dirs[a:b], good, mn, seat_depth, seat_angle_deg)
                normals[a:b][seats] = dirs[a:b][seats]
            elif pad_normals == "rigid" and pad is not None:  # a point finger (line model) is the sharp side
                inside = touches_inside(lam4.reshape(b - a, xo.shape[1], zo.shape[0]), float(xo[0, 1] - xo[0, 0]),
                                        float(zo[1] - zo[0]), np.tan(np.deg2rad(seat_angle_deg))) & good
                normals[a:b][inside] = seated_normals(dirs[a:b], ax[a:b], az[a:b], tilt)[inside]
        elif good.any():
            _, grad = sdf.query(points[a:b])
            norm = np.linalg.norm(grad, axis=1)
            st[good & (norm < 1e-6)] = JawContact.NO_NORMAL
            normals[a:b] = -grad / np.where(norm > 0, norm, 1.0)[:, None]
        status[a:b] = st
    good = status == JawContact.OK
    points[~good] = 0.0
    normals[~good] = 0.0
    if patches is not None:
        patches[~good] = 0.0
        patches = patches.reshape(n, 2, PATCH_POINTS, 3)
    return GraspContacts(points.reshape(n, 2, 3), normals.reshape(n, 2, 3), status.reshape(n, 2), patches)


def _seats(lam: NDArray[np.float64], crossing: NDArray[np.float64], dirs: NDArray[np.float64],
           good: NDArray[np.bool_], mn: MeshNormals, depth: float, angle_deg: float) -> NDArray[np.bool_]:
    """(J,) whether the object can seat flat on each jaw's face.

    A flat jaw presses along its own normal wherever the object's surface under it is parallel to
    it: at an interior tangent point, or on a face lying flat on it. Where the jaw first touches the
    object with an edge of its face (a surface sloping away under it), the object seats if a small
    push or turn brings a parallel patch under the face: some crossing within `depth` of the jaw's
    first touch has a normal within `angle_deg` of the jaw's. A flat face tilted against the jaw
    has none, and keeps its own normal (an edge contact).
    """
    first = lam.min(axis=(1, 2), keepdims=True)
    near = np.isfinite(lam) & (lam <= first + depth) & good[:, None, None]
    jaw, ia, ib = np.nonzero(near)
    if jaw.size == 0:
        return np.zeros(len(lam), dtype=bool)
    inward = mn.inward(crossing[jaw, ia, ib], dirs[jaw])
    aligned = np.einsum("pk,pk->p", inward, dirs[jaw]) >= np.cos(np.deg2rad(angle_deg))
    out = np.zeros(len(lam), dtype=bool)
    out[jaw[aligned]] = True
    return out


def touches_inside(lam: NDArray[np.float64], dx: float, dz: float, min_slope: float) -> NDArray[np.bool_]:
    """(J,) whether each jaw's face first touches the object inside its rim, from its (seated)
    crossings lam (J, nx, nz) on face lines spaced dx and dz.

    Two rigid bodies touching press along the normal of the one whose surface is smooth there. A
    flat jaw face meets the object first at its nearest point: where that lies inside the face (a
    tangent point, or an edge, corner or narrow rib of the object pressed on the flat face), the
    face is the smooth side and the jaw presses along its own normal, whatever the object's facets
    there. Where it lies only on the face's rim and the object's surface still rises towards the jaw
    past the rim (a face tilted against the jaw, met by the jaw's edge), the object's face is the
    smooth side and the contact presses along the object's normal. The rim is the outermost ring of
    lines; the object rises past it where the nearest inner line meets it later by more than
    min_slope times a line spacing (the tan of `seat_angle_deg`: a face tilted less seats flat)."""
    first = lam.min(axis=(1, 2))
    if lam.shape[1] < 3 or lam.shape[2] < 3:
        return np.zeros(len(lam), dtype=bool)
    inner = lam[:, 1:-1, 1:-1].min(axis=(1, 2))
    with np.errstate(invalid="ignore"):
        return np.isfinite(first) & (inner - first <= min_slope * min(abs(dx), abs(dz)))


def _patch_extremes(hit: NDArray[np.bool_], crossing: NDArray[np.float64]) -> NDArray[np.float64]:
    """(J, 4, 3): per jaw, the region's crossings farthest along the pad's four diagonal directions
    (±x ± z in grid steps): a rectangular patch gives its corners, a line its two ends, a point
    itself four times. Their convex hull is the patch the jaw's pressure can sit anywhere on."""
    j, nx, nz = hit.shape
    a = np.arange(nx)[None, :, None].astype(np.float64)
    b = np.arange(nz)[None, None, :].astype(np.float64)
    out = np.zeros((j, PATCH_POINTS, 3))
    rows = np.arange(j)
    flat = crossing.reshape(j, -1, 3)
    for k, (sa, sb) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
        score = np.where(hit, -(sa * a + sb * b) + 1e-3 * (sa * a), np.inf).reshape(j, -1)
        out[:, k] = flat[rows, np.argmin(score, axis=1)]
    return out


def seated(lam: NDArray[np.float64], xo: NDArray[np.float64], zo: NDArray[np.float64], max_slope: float,
           window: float = np.inf) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The crossings lam (N, 2, nx, nz) of each grasp's two jaws as they are once the object has
    turned to seat between them, and the turn as the tilt (N, 2) (a, b) it removed; xo (N, nx) and
    zo (nz,) are the face lines' offsets along x and z.

    Two parallel jaws closing on a surface pair tilted against them first touch it at opposite
    ends, and the couple of their forces turns the object until it lies flush. A turn of the object
    by small angles moves the surface under line (x, z) along the closing axis by δ = a·x + b·z: one
    jaw meets it δ later and the other δ earlier, while the thickness between them, λ1 + λ2, stays.
    So the turn that seats it is the tilt of the mid-surface m = (λ1 − λ2)/2, fitted by least squares
    over the lines that both jaws cross where the object is within `window` of its thickest (the
    smallest λ1 + λ2): the lines the jaws can still press once it has turned, not those that slip
    past an edge onto another face (the window is `max_lag`, so raising it widens the fit too).
    The seated crossings are λ1 − δ and λ2 + δ. The tilt's norm is capped at `max_slope` (tan of
    the largest turn): a surface tilted more turns by the cap and keeps the rest of its tilt. A
    symmetric wedge (faces opening equally about a mid-plane parallel to the jaws) has a flat
    mid-surface and keeps its contact at its thick end, as no turn lets two parallel jaws press it
    flush; an asymmetric one turns by half its opening angle. In the object's frame the turned jaw
    presses along y − a·x̂ − b·ẑ (jaw 1; jaw 2 the opposite): `seated_normals`.
    """
    both = np.isfinite(lam[:, 0]) & np.isfinite(lam[:, 1])  # (N, nx, nz)
    span = np.where(both, lam[:, 0] + lam[:, 1], np.inf)  # how far both jaws travel: less where it is thicker
    both &= span <= span.min(axis=(1, 2), keepdims=True) + window
    weight = both.astype(np.float64)
    count = weight.sum(axis=(1, 2))  # (N,)
    mid = 0.5 * (np.where(both, lam[:, 0], 0.0) - np.where(both, lam[:, 1], 0.0))  # 0 off the fit's lines
    x = np.broadcast_to(xo[:, :, None], both.shape)
    z = np.broadcast_to(zo[None, None, :], both.shape)
    safe = np.maximum(count, 1.0)
    xc = x - ((weight * x).sum(axis=(1, 2)) / safe)[:, None, None]  # centred on the lines that count,
    zc = z - ((weight * z).sum(axis=(1, 2)) / safe)[:, None, None]  # so the tilt is apart from the shift
    normal = np.empty((len(lam), 2, 2))  # (N, 2, 2) the normal equations of m ≈ c + a·x + b·z in (a, b)
    normal[:, 0, 0] = (weight * xc * xc).sum(axis=(1, 2))
    normal[:, 0, 1] = normal[:, 1, 0] = (weight * xc * zc).sum(axis=(1, 2))
    normal[:, 1, 1] = (weight * zc * zc).sum(axis=(1, 2))
    rhs = np.stack([(weight * xc * mid).sum(axis=(1, 2)), (weight * zc * mid).sum(axis=(1, 2))], axis=1)
    slope = np.einsum("nij,nj->ni", np.linalg.pinv(normal, rcond=1e-8), rhs)  # (N, 2); 0 along an unseen axis
    slope[count < 3] = 0.0
    size = np.linalg.norm(slope, axis=1)
    slope *= (np.minimum(size, max_slope) / np.where(size > 0, size, 1.0))[:, None]
    shift = slope[:, 0, None, None] * x + slope[:, 1, None, None] * z  # (N, nx, nz) δ
    out = lam.copy()
    out[:, 0] -= shift
    out[:, 1] += shift
    return out, slope


def seated_normals(dirs: NDArray[np.float64], approach: NDArray[np.float64], across: NDArray[np.float64],
                   tilt: NDArray[np.float64]) -> NDArray[np.float64]:
    """(J, 3) each jaw's face normal in the object's frame once the object has turned by `tilt` (J, 2)
    (a, b) from `seated`: the mid-surface m = c + a·x + b·z of the fit has the normal
    y − a·x̂ − b·ẑ, and the turn lays it on the jaw. dirs (J, 3) the jaws' closing directions
    (+y for jaw 1, −y for jaw 2), approach x̂ and across ẑ = x̂ × y (J, 3)."""
    sign = np.einsum("jk,jk->j", dirs, np.cross(across, approach))[:, None]  # +1 jaw 1 (y = ẑ × x̂), −1 jaw 2
    turned = dirs - sign * (tilt[:, :1] * approach + tilt[:, 1:] * across)
    return turned / np.linalg.norm(turned, axis=1, keepdims=True)


def _common_region(lam: NDArray[np.float64], tolerance: float) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """(N, nx, nz) the lines both jaws press on, from their crossings lam (N, 2, nx, nz), and (N,)
    their lag: how far the object must be pushed or turned, after a jaw first touches, before both
    jaws press there (inf: no line is touched by both).

    Each jaw first touches at its smallest λ; a line's lag is the larger of the two jaws' distances
    past their own first touch there. Squeezed between two parallel faces, the object settles where
    the two jaw forces are collinear, so the contact is the set of lines with the least lag (up to
    `tolerance`): the overlap of the two touching patches when they overlap, else the common lines
    nearest to both (where a tilted flat face turns to once the jaws press it).
    """
    first = lam.min(axis=(2, 3), keepdims=True)  # (N, 2, 1, 1)
    with np.errstate(invalid="ignore"):  # inf − inf where a jaw misses every line: no region
        lag = np.max(lam - first, axis=1)  # (N, nx, nz); inf where a jaw misses the line
    best = lag.min(axis=(1, 2), keepdims=True)
    return np.isfinite(lag) & (lag <= best + tolerance), best.reshape(-1)


def first_touch_offset(lam: NDArray[np.float64], hit: NDArray[np.bool_], dx: float, dz: float,
                       tolerance: float) -> NDArray[np.float64]:
    """(J,) how far each jaw's own first touch lies from its common patch, in the jaw's plane: the
    least distance between a line of the one and a line of the other (m; 0 where they share a line,
    inf where the jaw touches nothing or has no common line). lam (J, nx, nz) the jaws' unseated
    crossings, hit (J, nx, nz) the common patch (`_common_region`), dx and dz the spacing of the
    face's lines along x and z.

    A jaw first touches where the object is nearest it: the lines within `tolerance` of its smallest
    λ, before the object moves or turns. Where none of them lies near the patch both jaws press (a
    bump the other jaw does not face), the jaw presses the object there first and goes on pressing
    there, so its force acts on another feature than the patch the analysis takes: what the
    simulator scores *displaced*, a pad's pressure centre beyond `sim.patch_tolerance` of the patch.
    A flat jaw that touches a whole face at once shares lines with the patch: offset 0.
    """
    from scipy.ndimage import distance_transform_edt

    first = lam.min(axis=(1, 2), keepdims=True)
    own = np.isfinite(lam) & (lam <= first + tolerance)
    has_patch = hit.any(axis=(1, 2))
    if not has_patch.any():
        return np.full(len(lam), np.inf)
    # every line's distance to the nearest common line of its own jaw: the jaws lie apart along the
    # first axis, farther than any face is wide, so no jaw's distance reaches another jaw's lines
    apart = 1e3 * (lam.shape[1] * dx + lam.shape[2] * dz)
    to_patch = distance_transform_edt(~hit, sampling=(apart, dx, dz))
    offset = np.where(own, to_patch, np.inf).min(axis=(1, 2))
    offset[~has_patch | ~own.any(axis=(1, 2))] = np.inf
    return offset


def uses_mesh_normals(cfg) -> bool:  # type: ignore[no-untyped-def]
    """Whether the configured contact search (`contacts.normals`) takes normals from the mesh."""
    return cfg.normals in ("mesh", "seat", "rigid")


def jaw_contacts(grasps: Grasps, sdf: SDFGrid, mesh: trimesh.Trimesh | MeshNormals | None, cfg, pad: PadFace,
                 opening: NDArray[np.float64] | None = None) -> GraspContacts:  # type: ignore[no-untyped-def]
    """The configured contact search (`contacts.*`: jaw model, normals) for the pipeline; the pad
    model starts at the gripper's pre-grasp opening (N,), the line model at the jaw endpoints."""
    use_pad = cfg.jaw == "pad"
    return find_contacts(grasps, sdf, cfg.tolerance, cfg.step_fraction,
                         mesh=mesh if uses_mesh_normals(cfg) else None,
                         pad=pad if use_pad else None, pad_spacing=cfg.pad_spacing,
                         pad_tolerance=cfg.pad_tolerance, feature_angle_deg=cfg.feature_angle_deg,
                         opening=opening if use_pad else None,
                         pad_normals={"pad": True, "seat": "seat", "rigid": "rigid"}.get(cfg.normals, False),
                         max_lag=cfg.max_lag if use_pad else np.inf, seat_angle_deg=cfg.seat_angle_deg,
                         seat_depth=cfg.seat_depth, seat_turn_deg=cfg.seat_turn_deg,
                         max_offset=cfg.max_offset if use_pad else np.inf)
