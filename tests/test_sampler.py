"""The antipodal sampler, checked against the mesh itself (ray casts, face normals, point containment)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from simgrasp.config import Config, SamplerConfig, SDFConfig
from simgrasp.forceclosure.contacts import JawContact, find_contacts
from simgrasp.grasps.array import validate_grasp_array
from simgrasp.grasps.nms import rotation_angles
from simgrasp.gripper.placement import gripper_parts
from simgrasp.objects.model import make_object
from simgrasp.objects.shipped import load_shipped
from simgrasp.sampler import approach_rotations, mu_min_index, sample_grasps

CYLINDER_SECTIONS = 256
FACET_DEG = 360.0 / CYLINDER_SECTIONS  # angle between neighbouring side facets of the cylinder
SHAPES = {
    "box": lambda: trimesh.creation.box(extents=(0.05, 0.07, 0.12)),
    "cylinder": lambda: trimesh.creation.cylinder(radius=0.03, height=0.12, sections=CYLINDER_SECTIONS),
}


def _cfg(cache: str, **sampler) -> Config:
    base = dict(grasps=80, surface_samples=400, max_rounds=2, axis_jitter_deg=20.0)
    base.update(sampler)
    return dataclasses.replace(Config(), sdf=SDFConfig(cache_dir=cache), sampler=SamplerConfig(**base))


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("sdf"))


@pytest.fixture(scope="module", params=sorted(SHAPES))
def sampled(request, cache):
    cfg = _cfg(cache)
    obj = make_object(SHAPES[request.param](), cfg, name=request.param, mass=0.3)
    result = sample_grasps(obj, cfg, np.random.default_rng(0))
    assert len(result.grasps) >= 20
    return request.param, obj, cfg, result.grasps


def _first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First surface point (R, 3) and its face (R,) along each ray (exact trimesh ray casting)."""
    locs, ray, tri = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
    dist = np.sum((locs - origins[ray]) * dirs[ray], axis=1)
    points = np.full(origins.shape, np.nan)
    faces = np.full(len(origins), -1)
    best = np.full(len(origins), np.inf)
    for r, d, loc, f in zip(ray, dist, locs, tri):
        if d < best[r]:
            best[r], points[r], faces[r] = d, loc, f
    return points, faces


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))


def _jaw_contacts(mesh, grasps):
    """Where each jaw, closing from its endpoint, first touches the mesh, and the inward face normal there."""
    ends = grasps.jaw_endpoints()
    y = grasps.closing
    p1, f1 = _first_hits(mesh, ends[:, 0], y)
    p2, f2 = _first_hits(mesh, ends[:, 1], -y)
    assert np.all(f1 >= 0) and np.all(f2 >= 0), "a jaw line misses the mesh"
    return p1, p2, -mesh.face_normals[f1], -mesh.face_normals[f2]


def test_every_jaw_meets_the_surface(sampled):
    _, obj, cfg, grasps = sampled
    gc = find_contacts(grasps, obj.sdf, cfg.contacts.tolerance, cfg.contacts.step_fraction)
    assert np.all(gc.status == JawContact.OK)
    # the SDF contacts lie on the true surface, where the jaw lines first meet the mesh
    p1, p2, _, _ = _jaw_contacts(obj.mesh, grasps)
    assert np.max(np.linalg.norm(gc.points[:, 0] - p1, axis=1)) < 1e-3
    assert np.max(np.linalg.norm(gc.points[:, 1] - p2, axis=1)) < 1e-3
    _, dist, _ = trimesh.proximity.closest_point(obj.mesh, gc.points.reshape(-1, 3))
    assert dist.max() < 5e-4
    # the jaws open wider than the contacts are apart, within the gripper
    assert np.all(np.linalg.norm(p2 - p1, axis=1) < grasps.widths)
    assert np.all(grasps.widths <= cfg.gripper.max_width + 1e-12)


def test_closing_axis_lies_in_both_friction_cones(sampled):
    name, obj, _, grasps = sampled
    _, _, n1, n2 = _jaw_contacts(obj.mesh, grasps)
    mu_min = 1.1 - grasps.scores
    limit = np.degrees(np.arctan(mu_min))
    tol = 1e-6 if name == "box" else FACET_DEG  # neighbouring facets of the cylinder differ by this
    y = grasps.closing
    assert np.all(_angle_deg(n1, y) <= limit + tol)
    assert np.all(_angle_deg(n2, -y) <= limit + tol)
    assert np.all(limit <= 45.0 + 1e-9)


def test_score_is_graspnets_one_point_one_minus_mu_min(sampled):
    """μ_min by hand: the smallest μ in {0.1, ..., 1.0} with tan(worst cone angle) ≤ μ."""
    name, obj, _, grasps = sampled
    _, _, n1, n2 = _jaw_contacts(obj.mesh, grasps)
    y = grasps.closing
    worst = np.radians(np.maximum(_angle_deg(n1, y), _angle_deg(n2, -y)))
    mu_hand = np.maximum(np.ceil(np.round(10 * np.tan(worst), 9)) / 10, 0.1)
    expected = 1.1 - mu_hand
    if name == "box":  # exact normals: exact scores
        assert np.allclose(grasps.scores, expected, atol=1e-9)
    else:  # a jaw may meet the facet next to the sampled one
        assert np.all(np.abs(grasps.scores - expected) <= 0.1 + 1e-9)
        assert np.mean(np.isclose(grasps.scores, expected, atol=1e-9)) >= 0.9
    assert len(np.unique(grasps.scores)) > 1  # the jitter gives a spread of scores


def test_rows_are_valid_and_nms_separated(sampled):
    _, _, cfg, grasps = sampled
    validate_grasp_array(grasps.array, "sampled", cfg.gripper.max_width)
    rot = grasps.rotations
    assert np.allclose(np.sum(rot[:, :, 0] * rot[:, :, 1], axis=1), 0, atol=1e-9)  # x ⟂ y
    assert np.allclose(np.cross(rot[:, :, 0], rot[:, :, 1]), rot[:, :, 2], atol=1e-9)  # z = x × y
    assert np.allclose(grasps.depths, cfg.sampler.depth) and np.all(grasps.object_ids == 0)
    assert np.all(np.diff(grasps.scores) <= 0)  # best first
    t = grasps.translations
    for i in range(len(grasps)):
        near = np.linalg.norm(t[i + 1:] - t[i], axis=1) < cfg.nms.translation
        close = rotation_angles(rot[i], rot[i + 1:]) < np.radians(cfg.nms.rotation_deg)
        assert not np.any(near & close)


def _box_points(centre, rotation, half, shrink, steps=5):
    """Lattice points (N, K, 3) inside boxes shrunk by `shrink` on every side."""
    u = np.linspace(-1, 1, steps)
    grid = np.stack(np.meshgrid(u, u, u, indexing="ij"), -1).reshape(-1, 3)
    inner = np.maximum(half - shrink, 0.0)
    return centre[:, None, :] + np.einsum("nij,nkj->nki", rotation, grid[None] * inner[:, None, :])


@pytest.mark.parametrize("name", ["box", "cylinder", "mug"])
def test_no_sampled_gripper_sinks_into_the_object(name, cache):
    """Fingers, palm and wrist proxy, shrunk by the penetration tolerance, hold no point of the solid."""
    cfg = _cfg(cache, surface_samples=300, max_rounds=1)
    if name == "mug":
        mesh, meta = load_shipped("mug")
        obj = make_object(mesh, cfg, name=name, mass=meta.mass)
    else:
        obj = make_object(SHAPES[name](), cfg, name=name, mass=0.3)
    grasps = sample_grasps(obj, cfg, np.random.default_rng(1)).grasps
    parts = gripper_parts(grasps, load_gripper_default(cfg), cfg.gripper.opening_margin)
    tol = cfg.collision.penetration_tolerance
    b = parts.boxes
    pts = [_box_points(b.centre[:, k], b.rotation[:, k], b.half[:, k], tol) for k in range(3)]
    s = np.linspace(0, 1, 9)[None, :, None]
    pts.append(parts.wrist.ends[:, :1] + s * (parts.wrist.ends[:, 1:] - parts.wrist.ends[:, :1]))
    pts = np.concatenate(pts, axis=1).reshape(-1, 3)
    assert not np.any(obj.mesh.contains(pts))


def load_gripper_default(cfg):
    from simgrasp.gripper.geometry import gripper_for

    return gripper_for(cfg.gripper.model, cfg.gripper.max_width)


@pytest.mark.parametrize("name, pinch", [("mug", 0.02), ("spatula", 0.015)])
def test_thin_parts_are_grasped_and_their_jaws_meet_the_surface(name, pinch, cache):
    """Pinches of the thin parts (mug: 9 mm handle, 3.5 mm wall; spatula: 2.5 mm blade; + 1 cm margin)
    are found, and even there every jaw meets the surface on the 2 mm SDF."""
    cfg = _cfg(cache, grasps=100, surface_samples=500, max_rounds=1, axis_jitter_deg=10.0)
    mesh, meta = load_shipped(name)
    obj = make_object(mesh, cfg, name=name, mass=meta.mass)
    grasps = sample_grasps(obj, cfg, np.random.default_rng(0)).grasps
    assert np.any(grasps.widths < pinch)
    gc = find_contacts(grasps, obj.sdf, cfg.contacts.tolerance, cfg.contacts.step_fraction)
    assert np.all(gc.status == JawContact.OK)


def test_sampler_is_deterministic_for_a_seed(cache):
    cfg = _cfg(cache, grasps=40, surface_samples=200, max_rounds=1)
    obj = make_object(SHAPES["cylinder"](), cfg, name="cylinder", mass=0.3)
    a = sample_grasps(obj, cfg, np.random.default_rng(7)).grasps.array
    b = sample_grasps(obj, cfg, np.random.default_rng(7)).grasps.array
    c = sample_grasps(obj, cfg, np.random.default_rng(8)).grasps.array
    assert a.shape[0] > 0 and np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_mu_min_of_hand_made_contacts():
    y = np.tile([[0.0, 1.0, 0.0]], (5, 1))

    def tilted(deg: float) -> np.ndarray:
        r = np.radians(deg)
        return np.array([np.sin(r), np.cos(r), 0.0])

    n1 = np.stack([tilted(0), tilted(np.degrees(np.arctan(0.35))), tilted(10), tilted(0), tilted(46)])
    n2 = np.stack([-tilted(0), -tilted(0), -tilted(-np.degrees(np.arctan(0.3)) + 1e-9), -tilted(44), -tilted(0)])
    assert mu_min_index(n1, n2, y).tolist() == [1, 4, 3, 10, 11]


def test_approach_sweep_is_even_and_perpendicular():
    closing = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]])
    rot = approach_rotations(closing, 12, np.random.default_rng(0))  # (2, 12, 3, 3)
    x = rot[..., 0]
    assert np.allclose(np.einsum("kai,ki->ka", x, closing), 0)
    assert np.allclose(np.linalg.det(rot), 1)
    step = np.degrees(np.arccos(np.clip(np.einsum("kai,kai->ka", x, np.roll(x, -1, axis=1)), -1, 1)))
    assert np.allclose(step, 30.0)


def test_an_object_wider_than_the_gripper_gives_no_grasps(cache):
    cfg = _cfg(cache, surface_samples=200, max_rounds=2)
    obj = make_object(trimesh.creation.box(extents=(0.12, 0.12, 0.12)), cfg, name="big", mass=0.3)
    result = sample_grasps(obj, cfg, np.random.default_rng(0))
    # corner-cutting rays find partners on a neighbouring face, but none inside the friction cones
    assert result.grasps.array.shape == (0, 17) and result.partners == result.rejected_friction
