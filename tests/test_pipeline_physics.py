"""The whole analytic pipeline (SDF contacts → grasp map → SOCP) on hand-derivable cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import FMAX, MU, G, critical_mass, grasp_row
from scipy.spatial.transform import Rotation

from simgrasp.config import CollisionConfig
from simgrasp.demo.data import box_face_grasps
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs


def run(mesh, grasps, cfg, mass, gravity=None):
    obj = make_object(mesh, cfg, mass=mass, gravity=gravity)
    return obj, run_pairs(obj, grasps, cfg)


def no_collision(cfg):
    """For tests of the later stages on grasps a real gripper could not take (collision: tests/test_collision*.py)."""
    return dataclasses.replace(cfg, collision=CollisionConfig(enabled=False))


def line_model(cfg):
    """The point-finger contact model: the jaw line's first crossing, mesh normals."""
    return dataclasses.replace(cfg, contacts=dataclasses.replace(cfg.contacts, jaw="line", normals="mesh"))


def test_box_two_perpendicular_antipodal_pairs(tall_box, perpendicular_pair, cfg):
    _, ok = run(tall_box, perpendicular_pair, cfg, 0.95 * critical_mass())
    assert len(ok.pairs) == 1 and ok.fc.passed[0]
    # the pad model: each jaw face (x from the fingertip 2 cm beyond t back to 4 cm behind it, z ±1 cm)
    # lies flat on a 6 cm face; the patch is their overlap, along the approach [-3, +2] cm of t
    # (centroid -0.5 cm; the 2 mm line grid misses the face's edge line: -0.4 cm), normals inward
    expected = np.array([[-0.03, -0.004, 0.05], [0.03, -0.004, 0.05], [-0.004, -0.03, -0.05], [-0.004, 0.03, -0.05]])
    assert np.allclose(ok.contacts[0], expected, atol=2e-4)
    assert np.allclose(ok.normals[0], [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], atol=1e-3)
    patch = ok.patches[0]  # (4, V, 3): the patch's corners, 20 mm x 48 mm
    assert patch.shape[1] == 4
    assert np.ptp(patch[0], axis=0) == pytest.approx([0, 0.048, 0.02], abs=1e-9)
    # the line model finds the face centres
    _, line = run(tall_box, perpendicular_pair, line_model(cfg), 0.95 * critical_mass())
    assert np.allclose(line.contacts[0], [[-0.03, 0, 0.05], [0.03, 0, 0.05], [0, -0.03, -0.05], [0, 0.03, -0.05]],
                       atol=1e-4)
    assert line.patches is None
    heavy_mass = 1.05 * critical_mass()
    for model in (cfg, line_model(cfg)):
        _, heavy = run(tall_box, perpendicular_pair, model, heavy_mass)
        assert not heavy.fc.passed[0]
        # each jaw presses with at most F and carries μF of friction: k* = 4μF/(mg), patch or point
        assert heavy.fc.quality[0] == pytest.approx(4 * FMAX * MU / (heavy_mass * G), rel=2e-3)


def test_normals_point_into_the_object(tall_box, cfg):
    grasps = box_face_grasps((0.06, 0.06, 0.2), 60, np.random.default_rng(0))
    _, res = run(tall_box, grasps, cfg, 0.2)
    to_centre = -res.grasp_contacts.points
    dots = np.sum(res.grasp_contacts.normals * to_centre, axis=-1)
    assert res.grasp_contacts.ok.all() and np.all(dots > 0)


def test_moving_the_mesh_origin_changes_no_decision(tall_box, cfg):
    cfg = line_model(no_collision(cfg))  # the palms of most of these grasps sit inside the box
    grasps = _noisy_box_grasps(np.random.default_rng(1))
    _, base = run(tall_box, grasps, cfg, 0.45)
    shift = np.eye(4)
    shift[:3, 3] = [0.25, -0.4, 0.13]  # the mesh origin is now far from the centre of mass
    moved_mesh = tall_box.copy().apply_transform(shift)
    obj, moved = run(moved_mesh, grasps.transformed(shift), cfg, 0.45)
    assert np.allclose(obj.com, shift[:3, 3], atol=1e-9)
    assert 0 < base.fc.passed.sum() < len(base.pairs)
    assert np.array_equal(base.pairs.index, moved.pairs.index)
    assert np.array_equal(base.fc.passed, moved.fc.passed)


def test_moving_the_centre_of_mass_changes_decisions(tall_box, perpendicular_pair, cfg):
    # the per-jaw cap (force_limit normal), for which critical_mass is derived
    cfg = dataclasses.replace(cfg, force_closure=dataclasses.replace(cfg.force_closure, force_limit="normal"))
    obj = make_object(tall_box, cfg, mass=0.6 * critical_mass())
    for model in (line_model(cfg), cfg):
        base = run_pairs(obj, perpendicular_pair, model)
        shifted = dataclasses.replace(obj, com=np.array([0.08, 0.0, 0.0]))
        moved = run_pairs(shifted, perpendicular_pair, model)
        assert base.fc.passed[0] and moved.fc.quality[0] < 0.8 * base.fc.quality[0]
        if model.contacts.jaw == "line":  # the point contacts cannot hold it; the patches still can
            assert not moved.fc.passed[0]


def test_a_patch_resists_the_torque_a_point_contact_cannot(tall_box, perpendicular_pair, cfg):
    # the centre of mass 8 cm beside the contacts: gravity twists the jaws, which four point contacts
    # (condim 3) resist only by friction at their spacing, a 20 x 48 mm patch also by its extent
    obj = make_object(tall_box, cfg, mass=0.5 * critical_mass())
    point = run_pairs(obj, perpendicular_pair, line_model(cfg))
    patch = run_pairs(obj, perpendicular_pair, cfg)
    off = dataclasses.replace(obj, com=np.array([0.08, 0.0, 0.0]))
    point_off = run_pairs(off, perpendicular_pair, line_model(cfg))
    patch_off = run_pairs(off, perpendicular_pair, cfg)
    assert patch.fc.quality[0] == pytest.approx(point.fc.quality[0], rel=2e-3)  # no torque: the same 4μF/(mg)
    assert patch_off.fc.quality[0] > 1.2 * point_off.fc.quality[0]


@pytest.mark.parametrize("model", ["line", "pad"])
def test_rotating_object_grasps_and_gravity_together_changes_no_decision(tall_box, cfg, model):
    cfg = no_collision(cfg)  # the palms of most of these grasps sit inside the box
    # the per-jaw cap (force_limit normal), for which the bound 4μF/(mg) below is derived
    cfg = dataclasses.replace(cfg, force_closure=dataclasses.replace(cfg.force_closure, force_limit="normal"))
    if model == "line":
        cfg = line_model(cfg)
    else:  # the flat jaws' own normals: a seated face presses along the jaw, which the bound below assumes
        cfg = dataclasses.replace(cfg, contacts=dataclasses.replace(cfg.contacts, normals="pad"))
    grasps = _noisy_box_grasps(np.random.default_rng(2))
    _, base = run(tall_box, grasps, cfg, 0.45)
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_euler("xyz", [31, -47, 112], degrees=True).as_matrix()
    transform[:3, 3] = [0.01, 0.02, -0.03]
    mesh = tall_box.copy().apply_transform(transform)
    _, moved = run(mesh, grasps.transformed(transform), cfg, 0.45, gravity=transform[:3, :3] @ [0, 0, -1.0])
    if model == "line":  # tilted point contacts fail; flat jaws seat every pair on the faces (k* = 4μF/(mg))
        assert 0 < base.fc.passed.sum() < len(base.pairs)
    else:
        bound = 4 * FMAX * MU / (0.45 * G)
        assert base.fc.passed.all() and np.all(base.fc.quality <= bound * 1.002) and np.all(base.fc.quality > 0.95 * bound)
    assert np.array_equal(base.pairs.index, moved.pairs.index)
    assert np.array_equal(base.fc.passed, moved.fc.passed)
    assert np.allclose(base.fc.quality, moved.fc.quality, rtol=2e-2, atol=1e-3)


def test_a_grasp_that_misses_is_flagged_and_the_object_goes_on(tall_box, perpendicular_pair, cfg):
    miss = grasp_row([0.2, 0, 0], x=[0, 1, 0], y=[1, 0, 0], width=0.07)  # 20 cm beside the box
    grasps = Grasps(np.vstack([perpendicular_pair.array, miss]))
    _, res = run(tall_box, grasps, no_collision(cfg), 0.3)  # with collision on, EMPTY would drop it first
    assert res.stats["contact_failed_grasps"] == 1
    assert res.stats["contact_missed_jaws"] == 2
    assert res.stats["pruned_contact"] == 2  # the two pairs that include the missing grasp
    assert len(res.pairs) == 1 and res.fc.passed[0]


def _noisy_box_grasps(rng: np.random.Generator) -> Grasps:
    """Face grasps on the tall box, half of them tilted by up to 25° about their approach axis."""
    grasps = box_face_grasps((0.06, 0.06, 0.2), 40, rng, edge_clearance=0.02)
    arr = grasps.array.copy()
    rot = grasps.rotations
    for n in range(0, len(arr), 2):
        tilt = Rotation.from_rotvec(np.deg2rad(rng.uniform(-25, 25)) * rot[n][:, 0]).as_matrix()
        arr[n, 4:13] = (tilt @ rot[n]).reshape(9)
        arr[n, 1] = 0.095  # wider, so the tilted jaws still start outside the box
    return Grasps(arr)
