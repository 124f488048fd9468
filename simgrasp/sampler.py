"""Antipodal single-arm grasp sampler for meshes without labels.

One round, all batched (shapes in the comments; P surface points, K antipodal candidates,
A approach angles):
1. **Surface points.** P points, area-weighted, from an explicit np.random.Generator; the inward
   normal n1 is minus the sampled face's outward normal.
2. **Closing direction.** d is drawn uniformly in a cone of half-angle `sampler.axis_jitter_deg`
   about n1 (0: exactly along the inward normal), as Dex-Net's antipodal sampler does.
3. **Partners.** A ray from p along d through the object (trimesh ray casting); every point where
   it *leaves* the solid within the opening (distance + width_margin ≤ gripper.max_width) is a
   partner q, with inward normal n2 at its face. Across a hollow mug this gives both the wall
   pinch and the grasp across the whole body.
4. **Score, GraspNet's way.** For two point contacts with Coulomb friction the grasp is in force
   closure at μ when the line between the contacts lies in both friction cones:
   max(∠(n1, d), ∠(n2, −d)) ≤ atan μ. μ_min is the smallest μ in {0.1, …, 1.0} that passes;
   score = 1.1 − μ_min. Pairs that fail at μ = 1 are dropped.
5. **Jaws meet the surface.** The grasp centre is t = (p + q)/2, y = d, width = |q − p| + margin,
   so the jaws start margin/2 outside p and q. The pipeline's own SDF contact search
   (simgrasp.forceclosure.contacts) must find both jaws' contacts, within `sampler.contact_match` of p and q.
6. **Approach sweep.** A approach directions x ⟂ y, evenly spaced about y from a random phase;
   R = [x, y, x × y], depth = `sampler.depth`.
7. **Collision.** The configured gripper (simgrasp.gripper.geometry, placed by simgrasp.gripper.placement) must pass
   the pipeline's per-grasp collision rules against the object (simgrasp.collision.rules.check_grasps:
   fingers, palm and wrist proxy, and the approach path), so the pipeline's collision stage keeps
   what the sampler emits.

Rounds repeat until NMS (simgrasp.grasps.nms, the config's thresholds) keeps `sampler.grasps` grasps,
a round adds fewer than 1 % of that target (the object admits no more distinct grasps: a
5 x 9 x 15 cm box saturates near 120 under 3 cm / 30° NMS), or `sampler.max_rounds` rounds are
spent. The best `sampler.grasps` by score are returned as a (N, 17) simgrasp.grasps.array.Grasps in the
mesh frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from simgrasp.collision.rules import CollisionScene, check_grasps, support_plane
from simgrasp.config import Config
from simgrasp.fileio import progress
from simgrasp.forceclosure.contacts import PadFace, find_contacts, jaw_contacts
from simgrasp.grasps.array import Grasps
from simgrasp.grasps.nms import grasp_nms
from simgrasp.gripper.geometry import GripperGeometry, gripper_for
from simgrasp.gripper.placement import closing_regions, gripper_parts, opening_widths
from simgrasp.objects.model import ObjectModel

MU_STEPS = 10  # μ ∈ {0.1, 0.2, …, 1.0}, GraspNet's friction grid
MIN_CONTACT_DISTANCE = 0.001  # m, partners closer than this are the same surface
RAY_OFFSET = 1e-6  # m, rays start this far inside p so that p itself is not hit
SATURATION = 0.01  # stop once a round adds fewer than this fraction of the target to the NMS set


@dataclass(frozen=True)
class SampledGrasps:
    """The sampler's output and what each stage removed (counts summed over rounds)."""

    grasps: Grasps  # (N, 17), mesh frame, best score first
    rounds: int
    surface_points: int
    partners: int  # antipodal candidates (p, q) from the rays
    rejected_friction: int  # candidates outside the μ = 1 cone
    rejected_contacts: int  # candidates whose SDF jaw contacts fail or land elsewhere
    approach_grasps: int  # candidates × approach angles
    rejected_collision: int
    after_nms: int

    def summary(self) -> str:
        return (f"{self.rounds} rounds, {self.surface_points} surface points -> {self.partners} antipodal pairs "
                f"(-{self.rejected_friction} friction, -{self.rejected_contacts} contacts) -> "
                f"{self.approach_grasps} approaches (-{self.rejected_collision} collide) -> "
                f"{self.after_nms} after NMS -> {len(self.grasps)} kept")


# ----------------------------------------------------------------------------------------------
# geometry


def sample_surface(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Area-weighted surface points (count, 3) and their face indices (count,)."""
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    faces = rng.choice(len(area), size=count, p=area / area.sum())
    u = rng.random((count, 2))
    flip = u.sum(axis=1) > 1.0
    u[flip] = 1.0 - u[flip]
    tri = np.asarray(mesh.triangles)[faces]  # (count, 3, 3)
    points = tri[:, 0] + u[:, :1] * (tri[:, 1] - tri[:, 0]) + u[:, 1:] * (tri[:, 2] - tri[:, 0])
    return points, faces.astype(np.int64)


def perpendicular_basis(axis: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vectors u, v (N, 3) with (u, v, axis) right-handed and orthonormal, for unit axis (N, 3)."""
    helper = np.eye(3)[np.argmin(np.abs(axis), axis=1)]
    u = helper - np.sum(helper * axis, axis=1, keepdims=True) * axis
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(axis, u)


def jitter_in_cone(axis: NDArray[np.float64], half_angle: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """Unit directions (N, 3) uniform on the spherical cap of `half_angle` (rad) about unit axis (N, 3)."""
    n = axis.shape[0]
    if half_angle <= 0:
        return axis.copy()
    cos_t = 1.0 - rng.random(n) * (1.0 - np.cos(half_angle))
    sin_t = np.sqrt(np.clip(1.0 - cos_t**2, 0.0, None))
    phi = 2 * np.pi * rng.random(n)
    u, v = perpendicular_basis(axis)
    out = cos_t[:, None] * axis + sin_t[:, None] * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def exit_partners(mesh: trimesh.Trimesh, points: NDArray[np.float64], dirs: NDArray[np.float64],
                  max_distance: float) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """Where rays from points (P, 3) along unit dirs (P, 3) leave the solid within max_distance.

    Returns ray index (K,), partner point (K, 3) and partner face (K,), ordered by ray then distance.
    A ray whose hits do not alternate leave / enter (a grazing or edge hit) gives no partner.
    """
    empty = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0, np.int64))
    if len(points) == 0:
        return empty
    locs, ray, tri = mesh.ray.intersects_location(points + RAY_OFFSET * dirs, dirs, multiple_hits=True)
    if len(ray) == 0:
        return empty
    ray = np.asarray(ray, dtype=np.int64)
    tri = np.asarray(tri, dtype=np.int64)
    dist = np.sum((locs - points[ray]) * dirs[ray], axis=1)
    order = np.lexsort((tri, dist, ray))
    ray, tri, dist, locs = ray[order], tri[order], dist[order], locs[order]
    # drop duplicate hits on shared edges / vertices (same ray, same distance)
    dup = np.zeros(len(ray), dtype=bool)
    dup[1:] = (ray[1:] == ray[:-1]) & (np.abs(dist[1:] - dist[:-1]) < 1e-9)
    ray, tri, dist, locs = ray[~dup], tri[~dup], dist[~dup], locs[~dup]
    leaving = np.sum(np.asarray(mesh.face_normals)[tri] * dirs[ray], axis=1) > 0
    # k-th hit along its ray: the ray starts inside, so hits must go leave, enter, leave, ...
    first = np.r_[True, ray[1:] != ray[:-1]]
    start = np.maximum.accumulate(np.where(first, np.arange(len(ray)), 0))
    k = np.arange(len(ray)) - start
    consistent = leaving == (k % 2 == 0)
    bad_rays = np.unique(ray[~consistent])
    keep = leaving & ~np.isin(ray, bad_rays) & (dist >= MIN_CONTACT_DISTANCE) & (dist <= max_distance)
    return ray[keep], locs[keep], tri[keep]


def mu_min_index(n1: NDArray[np.float64], n2: NDArray[np.float64], closing: NDArray[np.float64]) -> NDArray[np.int64]:
    """k (N,) such that μ_min = k/10: the smallest μ in {0.1, …, 1.0} for which the line from contact 1
    along `closing` to contact 2 lies in both friction cones (inward unit normals n1, n2 (N, 3)).
    MU_STEPS + 1 where even μ = 1 fails."""
    cos1 = np.sum(n1 * closing, axis=1)
    cos2 = -np.sum(n2 * closing, axis=1)
    cos_worst = np.minimum(cos1, cos2)
    mu = np.arange(1, MU_STEPS + 1) / MU_STEPS  # (10,)
    # angle ≤ atan μ  ⇔  cos(angle) ≥ 1/√(1+μ²)
    ok = cos_worst[:, None] >= 1.0 / np.sqrt(1.0 + mu[None, :] ** 2) - 1e-12  # (N, 10)
    return np.where(ok.any(axis=1), np.argmax(ok, axis=1) + 1, MU_STEPS + 1).astype(np.int64)


def score_from_mu_index(k: NDArray[np.int64]) -> NDArray[np.float64]:
    """GraspNet's score 1.1 − μ_min for μ_min = k/10, as an exact decimal."""
    return (11 - k) / 10.0


def approach_rotations(closing: NDArray[np.float64], angles: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """Rotations (K, A, 3, 3): columns x (approach ⟂ y), y = closing (K, 3), z = x × y; the A approach
    directions are evenly spaced about y from a random phase per candidate."""
    u, v = perpendicular_basis(closing)
    phase = rng.random(closing.shape[0]) * (2 * np.pi / angles)
    theta = phase[:, None] + 2 * np.pi * np.arange(angles)[None, :] / angles  # (K, A)
    x = np.cos(theta)[..., None] * u[:, None, :] + np.sin(theta)[..., None] * v[:, None, :]
    y = np.broadcast_to(closing[:, None, :], x.shape)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def collision_status(grasps: Grasps, obj: ObjectModel, cfg: Config, gripper: GripperGeometry,
                     scene: CollisionScene | None = None) -> NDArray[np.uint8]:
    """(N,) simgrasp.collision.rules.Rule per grasp (0 free): the pipeline's own per-grasp rules.

    The gripper (fingers, palm, wrist proxy; `gripper.model`) opened to width + gripper.opening_margin
    must not penetrate the object beyond collision.penetration_tolerance, must hold the object between
    its fingers, and must back off along −x by collision.approach_distance freely; in a scene it
    must clear the scene's table and neighbours, and a lone object's support plane with
    object.table. Run whatever collision.enabled says: the sampler never emits a grasp its own
    gripper cannot take.
    """
    if len(grasps) == 0:
        return np.zeros(0, dtype=np.uint8)
    parts = gripper_parts(grasps, gripper, cfg.gripper.opening_margin)
    regions = closing_regions(grasps, gripper, cfg.gripper.opening_margin)
    table = scene.table if scene is not None else None
    if table is None and cfg.object.table:
        table = support_plane(obj.mesh.vertices, obj.gravity)
    return check_grasps(parts, regions, obj.sdf, cfg.collision, table, scene.obstacles if scene is not None else ())


# ----------------------------------------------------------------------------------------------
# the sampler


@dataclass(frozen=True)
class _Round:
    grasps: Grasps
    surface_points: int
    partners: int
    rejected_friction: int
    rejected_contacts: int
    approach_grasps: int
    rejected_collision: int


def _one_round(obj: ObjectModel, cfg: Config, rng: np.random.Generator, gripper: GripperGeometry,
               object_id: int, scene: CollisionScene | None = None) -> _Round:
    sc = cfg.sampler
    mesh = obj.mesh
    margin = sc.width_margin
    face_normals = np.asarray(mesh.face_normals)
    points, faces = sample_surface(mesh, sc.surface_samples, rng)  # (P, 3), (P,)
    normals = -face_normals[faces]  # (P, 3) inward
    dirs = jitter_in_cone(normals, np.deg2rad(sc.axis_jitter_deg), rng)  # (P, 3)
    ray, q, q_face = exit_partners(mesh, points, dirs, cfg.gripper.max_width - margin)  # (K,), (K, 3), (K,)
    p, d, n1, n2 = points[ray], dirs[ray], normals[ray], -face_normals[q_face]
    k_mu = mu_min_index(n1, n2, d)  # (K,)
    fc = k_mu <= MU_STEPS
    p, q, d, k_mu = p[fc], q[fc], d[fc], k_mu[fc]
    # the jaws must meet p and q through the pipeline's own SDF contact search
    centre = 0.5 * (p + q)
    width = np.linalg.norm(q - p, axis=1) + margin
    height = gripper.fingers.height
    u, _ = perpendicular_basis(d)
    probe = Grasps.from_rows(np.ones(len(d)), width, np.full(len(d), sc.depth),
                             np.stack([u, d, np.cross(u, d)], axis=-1), centre, object_id, height)
    gc = find_contacts(probe, obj.sdf, cfg.contacts.tolerance, cfg.contacts.step_fraction)
    near = (np.linalg.norm(gc.points[:, 0] - p, axis=1) <= sc.contact_match) & \
           (np.linalg.norm(gc.points[:, 1] - q, axis=1) <= sc.contact_match)
    good = gc.ok & near
    d, k_mu, centre, width = d[good], k_mu[good], centre[good], width[good]
    a = sc.approach_angles
    rot = approach_rotations(d, a, rng).reshape(-1, 3, 3)  # (K·A, 3, 3)
    grasps = Grasps.from_rows(np.repeat(score_from_mu_index(k_mu), a), np.repeat(width, a),
                              np.full(len(rot), sc.depth), rot, np.repeat(centre, a, axis=0), object_id, height)
    free = collision_status(grasps, obj, cfg, gripper, scene) == 0
    # and the pipeline's own jaw contacts (pad model: the jaws close on a common patch) must be found
    closes = np.zeros(len(grasps), dtype=bool)
    if free.any():
        rows = np.flatnonzero(free)
        jc = jaw_contacts(grasps[rows], obj.sdf, obj.mesh, cfg.contacts,
                          PadFace(gripper.fingers.length, gripper.fingers.height),
                          opening_widths(grasps[rows], gripper, cfg.gripper.opening_margin))
        closes[rows] = jc.ok
    return _Round(grasps[free & closes], len(points), len(ray), int(np.count_nonzero(~fc)),
                  int(np.count_nonzero(~good)) + int(np.count_nonzero(free & ~closes)),
                  len(grasps), int(np.count_nonzero(~free)))


def sample_grasps(obj: ObjectModel, cfg: Config, rng: np.random.Generator, count: int | None = None,
                  object_id: int = 0, gripper: GripperGeometry | None = None,
                  scene: CollisionScene | None = None) -> SampledGrasps:
    """Antipodal grasps on the object's closed mesh (object frame), checked on its SDF; see the module doc.

    `count` overrides `cfg.sampler.grasps`; `gripper` defaults to the configured `gripper.model`;
    `scene`: the table and neighbours the grasps must clear (a composed scene's object).
    Deterministic for a given generator state.
    """
    if gripper is None:
        gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    target = cfg.sampler.grasps if count is None else count
    rounds: list[_Round] = []
    kept = Grasps(np.zeros((0, 17)))
    with progress.bar(target, f"sampling {obj.name}", unit="grasp", leave=False) as shown:
        for _ in range(cfg.sampler.max_rounds):
            rounds.append(_one_round(obj, cfg, rng, gripper, object_id, scene))
            pool = Grasps(np.concatenate([r.grasps.array for r in rounds]))
            before = len(kept)
            kept = grasp_nms(pool, cfg.nms.translation, cfg.nms.rotation_deg) if len(pool) else pool
            shown.set_postfix_str(f"round {len(rounds)} of at most {cfg.sampler.max_rounds}", refresh=False)
            shown.update(min(len(kept), target) - shown.n)
            if len(kept) >= target or (len(rounds) > 1 and len(kept) - before < SATURATION * target):
                break
    return SampledGrasps(
        grasps=kept[: min(target, len(kept))],
        rounds=len(rounds),
        surface_points=sum(r.surface_points for r in rounds),
        partners=sum(r.partners for r in rounds),
        rejected_friction=sum(r.rejected_friction for r in rounds),
        rejected_contacts=sum(r.rejected_contacts for r in rounds),
        approach_grasps=sum(r.approach_grasps for r in rounds),
        rejected_collision=sum(r.rejected_collision for r in rounds),
        after_nms=len(kept),
    )
