"""The exact box/capsule tests against MuJoCo's own collision detection (mj_geomDistance).

On 1,000 random poses per shape pair, simgrasp's answer (intersecting or not) must equal MuJoCo's
wherever MuJoCo's signed distance is more than 1 mm from zero.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simgrasp.collision.primitives import boxes_overlap, segment_box_distance, segment_segment_distance

BAND = 1e-3  # m: only poses whose true distance is within this of zero may disagree
SIZE_SETS = 25
POSES_PER_SET = 40  # 25 x 40 = 1,000 poses per shape pair


def _model(kind1: str, size1: np.ndarray, kind2: str, size2: np.ndarray) -> mujoco.MjModel:
    def geom(kind: str, size: np.ndarray) -> str:
        return f'<geom type="{kind}" size="{" ".join(f"{v:.9g}" for v in size)}"/>'
    xml = f"""<mujoco><worldbody>
      <body name="a" mocap="true">{geom(kind1, size1)}</body>
      <body name="b" mocap="true">{geom(kind2, size2)}</body>
    </worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _sizes(kind: str, rng: np.random.Generator) -> np.ndarray:
    if kind == "box":
        return rng.uniform(0.003, 0.05, 3)  # half extents
    return np.array([rng.uniform(0.003, 0.04), rng.uniform(0.0, 0.06)])  # radius, half length


def _segment(pos: np.ndarray, mat: np.ndarray, half_length: float) -> tuple[np.ndarray, np.ndarray]:
    """A MuJoCo capsule's segment: along its local z."""
    axis = mat[:, 2] * half_length
    return pos + axis, pos - axis


def _reference_and_ours(kind1: str, kind2: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    dist, ours = [], []
    for _ in range(SIZE_SETS):
        s1, s2 = _sizes(kind1, rng), _sizes(kind2, rng)
        m = _model(kind1, s1, kind2, s2)
        d = mujoco.MjData(m)
        for _ in range(POSES_PER_SET):
            pos = rng.uniform(-0.07, 0.07, (2, 3))
            quat = Rotation.random(2, random_state=int(rng.integers(1 << 31))).as_quat(scalar_first=True)
            d.mocap_pos[:] = pos
            d.mocap_quat[:] = quat
            mujoco.mj_kinematics(m, d)
            dist.append(mujoco.mj_geomDistance(m, d, 0, 1, 1.0, None))
            p1, p2 = d.geom_xpos[0].copy(), d.geom_xpos[1].copy()
            r1, r2 = d.geom_xmat[0].reshape(3, 3).copy(), d.geom_xmat[1].reshape(3, 3).copy()
            if kind1 == "box" and kind2 == "box":
                hit = boxes_overlap(p1[None], r1[None], s1[None], p2[None], r2[None], s2[None])[0]
            elif kind1 == "box":
                a, b = _segment(p2, r2, s2[1])
                hit = segment_box_distance(a[None], b[None], p1[None], r1[None], s1[None])[0] < s2[0]
            else:
                a1, b1 = _segment(p1, r1, s1[1])
                a2, b2 = _segment(p2, r2, s2[1])
                hit = segment_segment_distance(a1[None], b1[None], a2[None], b2[None])[0] < s1[0] + s2[0]
            ours.append(hit)
    return np.array(dist), np.array(ours)


@pytest.mark.parametrize("kind1, kind2, seed", [("box", "box", 1), ("box", "capsule", 2), ("capsule", "capsule", 3)])
def test_agrees_with_mujoco_outside_a_1mm_band(kind1, kind2, seed):
    dist, ours = _reference_and_ours(kind1, kind2, seed)
    assert len(dist) == 1000
    reference = dist < 0
    decided = np.abs(dist) > BAND
    disagree = decided & (ours != reference)
    assert not disagree.any(), f"{disagree.sum()} disagreements, MuJoCo distances {dist[disagree][:5]}"
    # the sample holds both outcomes in numbers, so the agreement means something
    assert 0.15 < reference.mean() < 0.85


def test_capsule_distances_equal_mujoco():
    """Beyond the yes/no answer, the segment distances give MuJoCo's separation exactly."""
    for kind1, kind2, seed in (("box", "capsule", 4), ("capsule", "capsule", 5)):
        rng = np.random.default_rng(seed)
        s1, s2 = _sizes(kind1, rng), _sizes(kind2, rng)
        m = _model(kind1, s1, kind2, s2)
        d = mujoco.MjData(m)
        for _ in range(100):
            d.mocap_pos[:] = rng.uniform(-0.1, 0.1, (2, 3))
            d.mocap_quat[:] = Rotation.random(2, random_state=int(rng.integers(1 << 31))).as_quat(scalar_first=True)
            mujoco.mj_kinematics(m, d)
            ref = mujoco.mj_geomDistance(m, d, 0, 1, 1.0, None)
            if ref <= 0:
                continue
            p1, p2 = d.geom_xpos[0], d.geom_xpos[1]
            r1, r2 = d.geom_xmat[0].reshape(3, 3), d.geom_xmat[1].reshape(3, 3)
            a2, b2 = _segment(p2, r2, s2[1])
            if kind1 == "box":
                ours = segment_box_distance(a2[None], b2[None], p1[None], r1[None], s1[None])[0] - s2[0]
            else:
                a1, b1 = _segment(p1, r1, s1[1])
                ours = segment_segment_distance(a1[None], b1[None], a2[None], b2[None])[0] - s1[0] - s2[0]
            assert ours == pytest.approx(ref, abs=1e-6)


def test_box_box_by_hand():
    eye = np.eye(3)[None]
    half = np.array([[0.01, 0.01, 0.01]])
    centre = np.zeros((1, 3))
    apart = np.array([[0.0201, 0.0, 0.0]])  # faces 0.1 mm apart
    touching = np.array([[0.0199, 0.0, 0.0]])
    assert not boxes_overlap(centre, eye, half, apart, eye, half)[0]
    assert boxes_overlap(centre, eye, half, touching, eye, half)[0]
    # a cube turned 45° about z reaches √2·0.01 along x: at 0.0241 apart it just misses, at 0.0239 it hits
    turned = Rotation.from_euler("z", 45, degrees=True).as_matrix()[None]
    assert not boxes_overlap(centre, eye, half, np.array([[0.0242, 0, 0]]), turned, half)[0]
    assert boxes_overlap(centre, eye, half, np.array([[0.0240, 0, 0]]), turned, half)[0]
    # edge against edge: both turned so that only an edge-cross-product axis separates them
    e1 = Rotation.from_euler("xz", [45, 0], degrees=True).as_matrix()[None]
    e2 = Rotation.from_euler("yz", [45, 0], degrees=True).as_matrix()[None]
    # edge of box 1 along x at z = √2·0.01, edge of box 2 along y at z = −√2·0.01 relative to its centre
    gap = 2 * np.sqrt(2) * 0.01
    assert not boxes_overlap(centre, e1, half, np.array([[0, 0, gap + 1e-4]]), e2, half)[0]
    assert boxes_overlap(centre, e1, half, np.array([[0, 0, gap - 1e-4]]), e2, half)[0]


def test_segment_box_distance_by_hand():
    eye = np.eye(3)[None]
    half = np.array([[0.01, 0.02, 0.03]])
    c = np.zeros((1, 3))
    # parallel to the +x face, 5 mm beyond it
    assert segment_box_distance(np.array([[0.015, -1, 0]]), np.array([[0.015, 1, 0]]), c, eye, half)[0] == pytest.approx(0.005)
    # through the box
    assert segment_box_distance(np.array([[-1.0, 0, 0]]), np.array([[1.0, 0, 0]]), c, eye, half)[0] == pytest.approx(0.0, abs=1e-12)
    # past a corner, diagonally: closest to the corner (0.01, 0.02, 0.03) along (1, 1, 0) offset
    p0 = np.array([[0.01 + 0.003, 0.02 + 0.004, -1.0]])
    p1 = np.array([[0.01 + 0.003, 0.02 + 0.004, 1.0]])
    assert segment_box_distance(p0, p1, c, eye, half)[0] == pytest.approx(0.005)
