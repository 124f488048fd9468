"""NMS and pairing against brute-force references."""

from __future__ import annotations

import tracemalloc

import numpy as np
from scipy.spatial.transform import Rotation

from simgrasp.config import PairingConfig
from simgrasp.grasps.array import Grasps
from simgrasp.grasps.nms import grasp_nms, nms_indices
from simgrasp.grasps.pairing import form_pairs


def random_grasps(n: int, rng: np.random.Generator, spread: float = 0.06) -> Grasps:
    rot = Rotation.random(n, random_state=int(rng.integers(1 << 30))).as_matrix()
    return Grasps.from_rows(rng.uniform(0, 1, n), rng.uniform(0.02, 0.09, n), np.full(n, 0.02), rot,
                            rng.uniform(-spread, spread, (n, 3)))


def brute_nms(grasps: Grasps, dist: float, angle: float) -> list[int]:
    order = sorted(range(len(grasps)), key=lambda i: -grasps.scores[i])
    kept: list[int] = []
    for i in order:
        suppressed = False
        for j in kept:
            dt = np.linalg.norm(grasps.translations[i] - grasps.translations[j])
            r = grasps.rotations[i].T @ grasps.rotations[j]
            da = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
            if dt < dist and da < angle:
                suppressed = True
                break
        if not suppressed:
            kept.append(i)
    return kept


def test_nms_equals_brute_force():
    rng = np.random.default_rng(0)
    for trial in range(5):
        grasps = random_grasps(300, rng, spread=0.04)
        if trial % 2:  # share orientations so that many pairs fall inside the rotation threshold
            arr = grasps.array.copy()
            arr[150:, 4:13] = arr[:150, 4:13]
            grasps = Grasps(arr)
        fast = nms_indices(grasps, 0.03, np.deg2rad(30))
        assert list(fast) == brute_nms(grasps, 0.03, np.deg2rad(30))
        assert 0 < len(fast) < len(grasps)


def test_nms_keeps_higher_score_of_duplicates_and_separate_orientations():
    rng = np.random.default_rng(1)
    base = random_grasps(1, rng).array[0]
    dup = base.copy()
    dup[0] = base[0] + 0.1
    dup[13:16] += 0.01  # 1 cm away, same orientation → suppressed
    turned = base.copy()
    rz = Rotation.from_euler("x", 40, degrees=True).as_matrix()
    turned[4:13] = (base[4:13].reshape(3, 3) @ rz).reshape(9)  # 40° apart → kept
    kept = grasp_nms(Grasps(np.stack([base, dup, turned])))
    assert len(kept) == 2 and kept.scores[0] == dup[0]


def brute_pairs(grasps: Grasps, cfg: PairingConfig) -> tuple[list[tuple[int, int]], bool]:
    t, y, w = grasps.translations, grasps.closing, grasps.wrist_points(cfg.d_approach)
    rows = []
    n = len(grasps)
    for i in range(n):
        for j in range(i + 1, n):
            d_axis = 2 / np.pi * np.arccos(min(1.0, abs(float(y[i] @ y[j]))))
            d_c2c = np.linalg.norm(t[i] - t[j]) + cfg.alpha * d_axis
            rows.append((i, j, d_c2c, np.linalg.norm(w[i] - w[j])))
    main = [(i, j) for i, j, c, ww in rows if c > cfg.d_c2c_min and ww > cfg.d_w2w_min]
    if main:
        return main, False
    return [(i, j) for i, j, c, ww in rows if c > cfg.d_c2c_fallback and ww > cfg.d_w2w_min], True


def test_pairing_equals_brute_force_double_loop():
    rng = np.random.default_rng(2)
    grasps = random_grasps(120, rng, spread=0.08)
    cfg = PairingConfig(chunk_rows=7)
    pairs = form_pairs(grasps, cfg)
    expected, fallback = brute_pairs(grasps, cfg)
    assert not fallback
    assert [tuple(p) for p in pairs.index.tolist()] == expected
    assert pairs.candidates == 120 * 119 // 2
    assert pairs.candidates - pairs.pruned_d_c2c - pairs.pruned_d_w2w == len(expected)


def test_pairing_falls_back_to_0045_when_nothing_passes():
    rng = np.random.default_rng(3)
    # grasp centres on a circle of radius 2.5 cm: pair distances are at most 5 cm
    grasps = random_grasps(40, rng)
    angle = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    arr = grasps.array.copy()
    arr[:, 13:16] = 0.025 * np.stack([np.cos(angle), np.sin(angle), np.zeros(40)], axis=1)
    grasps = Grasps(arr)
    cfg = PairingConfig(alpha=0.0, d_w2w_min=0.0)
    pairs = form_pairs(grasps, cfg)
    expected, fallback = brute_pairs(grasps, cfg)
    assert fallback and pairs.used_fallback
    assert len(expected) > 0
    assert [tuple(p) for p in pairs.index.tolist()] == expected


def test_5000_grasps_pair_within_2_gb():
    rng = np.random.default_rng(4)
    grasps = random_grasps(5000, rng, spread=0.15)
    tracemalloc.start()
    pairs = form_pairs(grasps, PairingConfig())
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert pairs.candidates == 5000 * 4999 // 2
    assert len(pairs) > 1_000_000
    assert peak < 2 * 1024**3
