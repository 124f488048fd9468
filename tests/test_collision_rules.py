"""Collision rules on constructed cases, derived by hand, and gripper–gripper against MuJoCo."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import trimesh
from conftest import grasp_row
from scipy.spatial.transform import Rotation

from simgrasp.collision.pairs import colliding_parts, grippers_collide
from simgrasp.collision.rules import Obstacle, Plane, Rule, prune_collisions, support_plane
from simgrasp.config import CollisionConfig, GripperConfig, PairingConfig
from simgrasp.grasps.array import Grasps
from simgrasp.grasps.pairing import form_pairs
from simgrasp.gripper.geometry import load_gripper
from simgrasp.gripper.mjcf import mjcf_path
from simgrasp.gripper.placement import (
    FINGER_1,
    FINGER_2,
    PART_NAMES,
    finger_joint_positions,
    gripper_parts,
    object_T_base,
)
from simgrasp.objects.sdf import build_sdf

G = load_gripper()
CFG = CollisionConfig()
MARGIN = GripperConfig().opening_margin
WRIST = 3


def parts_of(*rows):
    grasps = Grasps(np.stack(rows))
    return grasps, gripper_parts(grasps, G, MARGIN)


def passes_distance_pruning(grasps: Grasps) -> bool:
    pairs = form_pairs(grasps, PairingConfig())
    return len(pairs) == 1 and not pairs.used_fallback


def test_fingers_that_interpenetrate_8cm_apart_are_rejected():
    # A: at the origin, approach +x, closing y, opening 0.09 -> finger 2 fills y in [0.045, 0.055], x in [-0.04, 0.02]
    # B: 8 cm away at (0.048, 0.064, 0), approach +y, closing +x -> finger 1 fills x in [-0.007, 0.003],
    #    y in [0.024, 0.084]: the two fingers share x in [-0.007, 0.003], y in [0.045, 0.055], z in [-0.01, 0.01]
    a = grasp_row([0, 0, 0], x=[1, 0, 0], y=[0, 1, 0], width=0.08)
    b = grasp_row([0.048, 0.064, 0], x=[0, 1, 0], y=[1, 0, 0], width=0.08)
    grasps, parts = parts_of(a, b)
    assert np.linalg.norm(grasps.translations[1] - grasps.translations[0]) == pytest.approx(0.08)
    assert passes_distance_pruning(grasps)  # d_c2c = 0.08 + 0.05, d_w2w = 0.152
    assert grippers_collide(parts, np.array([[0, 1]]))[0]
    assert colliding_parts(parts, np.array([[0, 1]]))[0, FINGER_2, FINGER_1]


def test_grippers_whose_wrists_cross_are_rejected():
    # A's wrist capsule runs along -x over x in [-0.23, -0.08]; B approaches +y from far behind with its
    # wrist at x = -0.21 running down through y = 0: the two axes pass 2 cm apart, radii 4 cm each
    a = grasp_row([0, 0, 0], x=[1, 0, 0], y=[0, 1, 0], width=0.05)
    b = grasp_row([-0.21, 0.14, 0], x=[0, 1, 0], y=[0, 0, 1], width=0.05)
    grasps, parts = parts_of(a, b)
    assert passes_distance_pruning(grasps)  # d_w2w = 0.117
    assert grippers_collide(parts, np.array([[0, 1]]))[0]
    matrix = colliding_parts(parts, np.array([[0, 1]]))[0]
    expected = np.zeros((4, 4), bool)
    expected[WRIST, WRIST] = True  # nothing else touches
    assert np.array_equal(matrix, expected)


def test_far_apart_grippers_pass():
    a = grasp_row([0, 0, 0], x=[1, 0, 0], y=[0, 1, 0], width=0.08)
    b = grasp_row([0.3, 0, 0], x=[-1, 0, 0], y=[0, 1, 0], width=0.08)
    _, parts = parts_of(a, b)
    assert not grippers_collide(parts, np.array([[0, 1]]))[0]
    assert not colliding_parts(parts, np.array([[0, 1]])).any()


def test_clearance_keeps_grippers_apart():
    # facing fingertips: A's reach x = 0.02, B's (approaching -x from x = 0.045) reach x = 0.025: 5 mm gap
    a = grasp_row([0, 0, 0], x=[1, 0, 0], y=[0, 1, 0], width=0.08)
    b = grasp_row([0.045, 0, 0], x=[-1, 0, 0], y=[0, 1, 0], width=0.08)
    _, parts = parts_of(a, b)
    assert not grippers_collide(parts, np.array([[0, 1]]), clearance=0.004)[0]
    assert grippers_collide(parts, np.array([[0, 1]]), clearance=0.006)[0]


def _two_gripper_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    for prefix in ("a/", "b/"):
        mount = spec.worldbody.add_body(name=prefix + "mount", mocap=True)
        mount.add_frame().attach_body(mujoco.MjSpec.from_file(str(mjcf_path(G))).body("base"), prefix, "")
    return spec.compile()


def test_gripper_gripper_agrees_with_mujoco_on_the_whole_gripper():
    """Random close pairs: our verdict equals MuJoCo's over the four collision geoms of each gripper."""
    m = _two_gripper_model()
    d = mujoco.MjData(m)
    names = ("finger_1_pad", "finger_2_pad", "palm", "wrist")
    rng = np.random.default_rng(11)
    n = 300
    rows = [grasp_row(rng.uniform(-0.08, 0.08, 3), *Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()[:, :2].T,
                      width=rng.uniform(0.01, 0.095), depth=rng.uniform(0, 0.04)) for _ in range(2 * n)]
    grasps = Grasps(np.stack(rows))
    parts = gripper_parts(grasps, G, MARGIN)
    index = np.arange(2 * n).reshape(n, 2)
    ours = grippers_collide(parts, index)
    assert np.array_equal(ours, colliding_parts(parts, index).any(axis=(1, 2)))
    poses = object_T_base(grasps, G)
    q = finger_joint_positions(grasps, G, MARGIN)
    geoms = {p: [m.geom(p + name).id for name in names] for p in ("a/", "b/")}
    undecided = 0
    for k, (i, j) in enumerate(index):
        for slot, g in ((0, i), (1, j)):
            d.mocap_pos[slot] = poses[g, :3, 3]
            d.mocap_quat[slot] = Rotation.from_matrix(poses[g, :3, :3]).as_quat(scalar_first=True)
            prefix = "ab"[slot] + "/"
            for finger in ("finger_1", "finger_2"):
                d.qpos[m.joint(prefix + finger).qposadr[0]] = q[g]
        mujoco.mj_kinematics(m, d)
        dist = min(mujoco.mj_geomDistance(m, d, ga, gb, 1.0, None) for ga in geoms["a/"] for gb in geoms["b/"])
        if abs(dist) <= 1e-3:
            undecided += 1
            continue
        assert ours[k] == (dist < 0), (k, dist)
    assert 0.2 < ours.mean() < 0.9 and undecided < 0.05 * n


def test_part_names_follow_the_part_order():
    assert PART_NAMES[FINGER_1] == "finger_1" and PART_NAMES[FINGER_2] == "finger_2" and PART_NAMES[WRIST] == "wrist"


# --- per-grasp rules on the 6 x 6 x 20 cm box -------------------------------------------------------

@pytest.fixture(scope="module")
def box_sdf():
    return build_sdf(trimesh.creation.box(extents=(0.06, 0.06, 0.2)), spacing=0.002, padding=0.02)


@pytest.fixture(scope="module")
def cube_obstacle():
    return build_sdf(trimesh.creation.box(extents=(0.04, 0.04, 0.04)), spacing=0.002, padding=0.02)


def _pose(t, rot_deg=0.0):
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("z", rot_deg, degrees=True).as_matrix()
    out[:3, 3] = t
    return out


def rule_cases():
    """Grasps on the box with their expected rule, each derived by hand."""
    side = dict(x=[0, 1, 0], y=[1, 0, 0], width=0.07)  # approach +y, closing x: fingers at x = ±(0.04 .. 0.05)
    return [
        (grasp_row([0, 0, 0.05], **side), Rule.FREE),  # fingers 1 cm off the faces, palm 1 cm behind y = -0.03
        (grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07), Rule.FREE),
        (grasp_row([0, 0, 0.02], **side, depth=0.04), Rule.OBJECT),  # palm front face at y = -0.02: 1 cm inside
        (grasp_row([0.2, 0, 0], **side), Rule.EMPTY),  # 17 cm beside the box: nothing between the fingers
        (grasp_row([0, 0, -0.095], **side), Rule.TABLE),  # fingers reach z = -0.105, 5 mm under the table
        (grasp_row([0, 0, 0.08], **side), Rule.SCENE),  # finger 2 (x 0.04..0.05, z 0.07..0.09) 5 mm into the cube
        (grasp_row([0, 0, -0.04], **side), Rule.APPROACH),  # free where it stands; backing off hits the 2nd cube
    ]


def test_each_rule_rejects_its_case(box_sdf, cube_obstacle):
    rows, expected = zip(*rule_cases())
    grasps = Grasps(np.stack(rows))
    table = Plane(np.array([0, 0, -0.1]), np.array([0, 0, 1.0]))
    obstacles = (
        # a 4 cm cube beside the box, x in [0.045, 0.085], z in [0.065, 0.105], turned 90° about z
        Obstacle(cube_obstacle, _pose([0.065, 0, 0.085], 90.0), "cube beside"),
        # a cube 4 cm behind the final wrist of the z = -0.04 grasp (wrist ends at y = -0.23)
        Obstacle(cube_obstacle, _pose([0, -0.29, -0.04]), "cube behind"),
    )
    n = len(grasps)
    index = np.stack(np.triu_indices(n, 1), axis=1)
    result = prune_collisions(grasps, index, box_sdf, G, CFG, table, obstacles, opening_margin=MARGIN)
    assert result.grasp_status.tolist() == [int(r) for r in expected]
    # pairs take the earlier rule of their two grasps; the two free grasps are the perpendicular pair
    stats = result.stats()
    assert stats["collision_failed_grasps"] == 5
    for rule in (Rule.OBJECT, Rule.EMPTY, Rule.TABLE, Rule.SCENE, Rule.APPROACH):
        assert stats[f"collision_grasps_{rule.name.lower()}"] == 1
    # pairs: OBJECT grasp (row 2) with rows 0, 1, 3..6 -> 6; EMPTY (row 3) with 0, 1, 4, 5, 6 -> 5; ...
    assert stats["pruned_collision_object"] == 6 and stats["pruned_collision_empty"] == 5
    assert stats["pruned_collision_table"] == 4 and stats["pruned_collision_scene"] == 3
    assert stats["pruned_collision_approach"] == 2
    assert stats["pruned_collision_gripper_gripper"] == 0 and stats["pairs_after_collision"] == 1
    assert result.keep.tolist() == [tuple(p) == (0, 1) for p in index]
    # without the scene and the table, only the object rules remain
    alone = prune_collisions(grasps, index, box_sdf, G, CFG, opening_margin=MARGIN)
    assert alone.grasp_status.tolist() == [0, 0, Rule.OBJECT, Rule.EMPTY, 0, 0, 0]


def test_no_approach_check_when_the_distance_is_zero(box_sdf, cube_obstacle):
    row = rule_cases()[-1][0]
    obstacles = (Obstacle(cube_obstacle, _pose([0, -0.29, -0.04])),)
    grasps = Grasps(row[None])
    cfg = dataclasses.replace(CFG, approach_distance=0.0)
    assert prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, None, obstacles,
                            opening_margin=MARGIN).grasp_status[0] == 0
    cfg = dataclasses.replace(CFG, approach_distance=0.03)  # backing off 3 cm stops 1 cm short of the cube
    assert prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, None, obstacles,
                            opening_margin=MARGIN).grasp_status[0] == 0
    cfg = dataclasses.replace(CFG, approach_distance=0.05)  # 5 cm goes 1 cm into it
    assert prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, None, obstacles,
                            opening_margin=MARGIN).grasp_status[0] == Rule.APPROACH
    # 3.95 cm stops 0.5 mm short of the cube: within approach_clearance of a neighbour, unless that is 0
    cfg = dataclasses.replace(CFG, approach_distance=0.0395)
    assert prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, None, obstacles,
                            opening_margin=MARGIN).grasp_status[0] == Rule.APPROACH
    cfg = dataclasses.replace(cfg, approach_clearance=0.0)
    assert prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, None, obstacles,
                            opening_margin=MARGIN).grasp_status[0] == 0


def test_an_approach_that_grazes_the_object_on_its_way_is_rejected(box_sdf):
    # approach +y, closing x, on the 6 cm wide box: the open fingers' inner faces at x = ±(width + margin) / 2
    # slide along its faces x = ±0.03 all the way in. 0.5 mm off them (width 5.1 cm): no part touches the box,
    # but the path passes within approach_clearance (1 mm) of it; 3 mm off (5.6 cm): clear
    def status(width, depth=0.02, cfg=CFG):
        grasps = Grasps(grasp_row([0, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=width, depth=depth)[None])
        return prune_collisions(grasps, np.empty((0, 2), int), box_sdf, G, cfg, opening_margin=MARGIN).grasp_status[0]

    assert status(0.051) == Rule.APPROACH
    assert status(0.056) == Rule.FREE
    assert status(0.051, cfg=dataclasses.replace(CFG, approach_clearance=0.0)) == Rule.FREE  # penetration alone
    # depth 2.95 cm: the palm's front face (y = depth - 6 cm) arrives 0.5 mm before the face y = -0.03 and
    # was 3.5 mm or more from it before the last approach_arrival (3 mm), held to penetration_tolerance
    # alone: free; the whole path held to the clearance, the arrival too, it is not
    assert status(0.07, depth=0.0295) == Rule.FREE
    assert status(0.07, depth=0.0295, cfg=dataclasses.replace(CFG, approach_arrival=0.0)) == Rule.APPROACH


def test_the_support_plane_is_under_the_object_along_gravity():
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.2))
    plane = support_plane(box.vertices, np.array([0, 0, -9.81]))
    assert np.allclose(plane.normal, [0, 0, 1]) and plane.point[2] == pytest.approx(-0.1)
    side = support_plane(box.vertices, np.array([1.0, 0, 0]))
    assert np.allclose(side.normal, [-1, 0, 0]) and side.point[0] == pytest.approx(0.03)


def box_face_grasps_mixed(n: int, rng: np.random.Generator) -> Grasps:
    """Grasps on the box: closing across x or y, approaching a face, tilted up to 40°, placed from
    4 cm outside the face (nothing between the fingers) to 6 cm inside it (the palm in the box)."""
    half = np.array([0.03, 0.03, 0.1])
    rows = []
    for _ in range(n):
        a = int(rng.integers(0, 2))
        b = int(rng.choice([i for i in range(3) if i != a]))
        sign = rng.choice([-1.0, 1.0])
        x = np.zeros(3)
        x[b] = -sign
        y = np.zeros(3)
        y[a] = 1.0
        y = Rotation.from_rotvec(np.deg2rad(rng.uniform(-40, 40)) * x).as_matrix() @ y
        t = rng.uniform(-1, 1, 3) * (half - 0.015)
        t[a] = 0.0
        t[b] = sign * (half[b] - rng.uniform(-0.04, 0.06))
        rows.append(grasp_row(t, x, y, width=0.075))
    return Grasps(np.stack(rows))


def test_collision_decisions_do_not_depend_on_the_object_frame(box_sdf):
    """Moving and turning the object together with its grasps changes no decision.

    The turned box's SDF interpolates its edges differently (by up to about a millimetre), so a grasp
    whose penetration lies within that of the tolerance may flip; with a 2 mm tolerance none of these
    60 random grasps is that close to it."""
    grasps = box_face_grasps_mixed(60, np.random.default_rng(5))
    index = np.stack(np.triu_indices(len(grasps), 1), axis=1)
    cfg = dataclasses.replace(CFG, penetration_tolerance=0.002)
    base = prune_collisions(grasps, index, box_sdf, G, cfg, opening_margin=MARGIN)
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix()
    transform[:3, 3] = [0.3, -0.1, 0.05]
    mesh = trimesh.creation.box(extents=(0.06, 0.06, 0.2)).apply_transform(transform)
    moved = prune_collisions(grasps.transformed(transform), index, build_sdf(mesh, 0.002, 0.02), G, cfg,
                             opening_margin=MARGIN)
    counts = np.bincount(base.grasp_status, minlength=3)
    assert counts[Rule.FREE] >= 10 and counts[Rule.OBJECT] >= 5 and counts[Rule.EMPTY] >= 5
    assert np.count_nonzero(base.pair_status == Rule.GRIPPER_GRIPPER) >= 50
    assert np.array_equal(base.grasp_status, moved.grasp_status)
    assert np.array_equal(base.pair_status, moved.pair_status)
