"""The dual interior-point method for k* (`forceclosure.dual`): hand-derived capacities, its certificates, the
Clarabel reference, and invariance under a rigid transform."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.dual import (
    LAM_ROW,
    Q_ROW,
    W_ROW,
    WI_ROW,
    _add_transpose,
    _bound,
    _factor,
    _max_step,
    _scaling,
    _slacks,
    _start,
    dual_batch,
    dual_one,
    dual_work,
    jaws_of,
)
from simgrasp.forceclosure.fast import solve_fast
from simgrasp.forceclosure.kernels import GRIPPER, NORM, NORMAL, patch_grasp_map, support
from simgrasp.forceclosure.problem import FCStatus, make_problem
from simgrasp.forceclosure.reference import solve_reference

MU = 0.5
FMAX = 60.0
MASS = 0.5
G0 = 9.81
R = 0.03


def grasp_map(points: np.ndarray, normals: np.ndarray, com: np.ndarray) -> np.ndarray:
    """G (6, 12V) for jaw patch points (4, V, 3) and inward jaw normals (4, 3)."""
    G = np.empty((6, 12 * points.shape[1]))
    patch_grasp_map(np.ascontiguousarray(points), np.ascontiguousarray(normals), com, G, np.empty((4, 3, 3)))
    return G


def read_jaws(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G's patch points (4, V, 3) (about a centre of mass at the origin) and jaw frames (4, 3, 3), as
    dual_one reads them (`jaws_of`)."""
    points, frames = np.zeros((4, G.shape[1] // 12, 3)), np.empty((4, 3, 3))
    assert jaws_of(G, points, frames)
    return points, frames


def bracket(G: np.ndarray, w_unit: np.ndarray, mode: int, rtol: float = 1e-3, atol: float = 1e-3,
            stop_at: float = -1.0):
    nv = G.shape[1] // 12
    x_best, lam_best = np.empty(12 * nv + 1), np.empty(6)
    lo, hi, ok, steps = dual_one(G, w_unit, MU, FMAX, mode, rtol, atol, 400, dual_work(nv), x_best, lam_best, stop_at)
    return lo, hi, ok, steps, x_best, lam_best


def pad(centres: np.ndarray, normals: np.ndarray, half: float) -> np.ndarray:
    """(4, 4, 3): the corners of a square pad of half-width `half` on each jaw's contact plane."""
    out = np.empty((4, 4, 3))
    for j in range(4):
        n = normals[j]
        a = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        for v, (sa, sb) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
            out[j, v] = centres[j] + half * (sa * a + sb * b)
    return out


def two_pinches() -> tuple[np.ndarray, np.ndarray]:
    """Two grippers pinching a sphere's equator along x and along y: contacts (4, 3), inward normals."""
    points = R * np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
    return points, -points / R


WEIGHT_DOWN = np.array([0.0, 0.0, -MASS * G0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("mode", [NORMAL, GRIPPER])
@pytest.mark.parametrize("patch", [False, True])
def test_four_jaws_holding_by_friction_alone_hold_four_mu_f(mode, patch):
    """Gravity along the jaw faces: only friction holds. Opposed jaws press equally (F each, also under
    the gripper's 2F cap), so each carries μF and the four 4μF: k* = 4μF / (m g) = 24.46."""
    points, normals = two_pinches()
    pts = pad(points, normals, 0.005) if patch else points[:, None, :]
    lo, hi, ok, _, _, _ = bracket(grasp_map(pts, normals, np.zeros(3)), WEIGHT_DOWN, mode)
    k_star = 4 * MU * FMAX / (MASS * G0)
    assert ok
    assert lo <= k_star * (1 + 1e-9) and hi >= k_star * (1 - 1e-9)
    assert hi - lo <= 1e-3 * hi + 1e-3


def test_collinear_jaws_hold_the_weight_but_no_torque_about_their_common_axis():
    """All four contacts on the x axis (rank(G) = 5): friction still lifts 4μF / (m g), but a torque
    about x meets no force at all, so k* = 0 there."""
    points = np.array([[R, 0, 0], [-R, 0, 0], [2 * R, 0, 0], [-2 * R, 0, 0]])
    normals = -np.sign(points[:, :1]) * np.array([1.0, 0, 0])
    G = grasp_map(points[:, None, :], normals, np.zeros(3))
    assert np.linalg.matrix_rank(G) == 5
    lo, hi, ok, _, _, _ = bracket(G, WEIGHT_DOWN, GRIPPER)
    k_star = 4 * MU * FMAX / (MASS * G0)
    assert ok and lo <= k_star * (1 + 1e-9) <= hi * (1 + 2e-9) and hi - lo <= 1e-3 * hi + 1e-3
    twist = np.array([0.0, 0.0, 0.0, -MASS * G0 * 0.01, 0.0, 0.0])
    lo, hi, ok, _, _, _ = bracket(G, twist, GRIPPER)
    assert ok and lo == 0.0 and hi <= 1e-3
    # turned off the coordinate axes, the unseen torque is no longer exactly zero in the jaws' form (rounding):
    # the same k*, and still none against the twist
    for seed in range(3):
        turn = Rotation.random(random_state=seed).as_matrix()
        G = grasp_map((points @ turn.T)[:, None, :], normals @ turn.T, np.zeros(3))
        lo, hi, ok, _, _, _ = bracket(G, np.concatenate([turn @ WEIGHT_DOWN[:3], np.zeros(3)]), GRIPPER)
        assert ok and lo <= k_star * (1 + 1e-9) <= hi * (1 + 2e-9) and hi - lo <= 1e-3 * hi + 1e-3
        lo, hi, ok, _, _, _ = bracket(G, np.concatenate([np.zeros(3), turn @ twist[3:]]), GRIPPER)
        assert ok and lo == 0.0 and hi <= 1e-3


def test_the_load_above_the_bracket_stops_early():
    """stop_at: the bracket stops as soon as it excludes the load, in fewer steps than k* to 1e-3."""
    points, normals = two_pinches()
    G = grasp_map(points[:, None, :], normals, np.zeros(3))
    k_star = 4 * MU * FMAX / (MASS * G0)
    full = bracket(G, WEIGHT_DOWN, GRIPPER)
    above = bracket(G, WEIGHT_DOWN, GRIPPER, stop_at=1.5 * k_star)
    below = bracket(G, WEIGHT_DOWN, GRIPPER, stop_at=0.5 * k_star)
    assert above[1] < 1.5 * k_star and below[0] > 0.5 * k_star
    assert above[3] < full[3] and below[3] < full[3]


def random_pairs(m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two noisy antipodal grasps on a sphere per pair: contacts (M, 4, 3), inward normals."""
    d = rng.normal(size=(m, 2, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    points = R * np.stack([d[:, 0], -d[:, 0], d[:, 1], -d[:, 1]], axis=1)
    normals = -points / R + rng.normal(scale=0.15, size=points.shape)
    return points, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def random_case():
    rng = np.random.default_rng(3)
    points, normals = random_pairs(40, rng)
    patches = np.stack([pad(points[i], normals[i], 0.004) for i in range(len(points))])
    com = np.array([0.003, -0.002, 0.001])
    gravity = np.array([0.2, -0.1, -1.0])
    problem = make_problem(points, normals, com, MASS, gravity, MU, ForceClosureConfig(force_limit="gripper"),
                           fmax=FMAX, patches=patches)
    return problem, solve_reference(problem, quality=True).quality


def test_the_brackets_hold_their_certificates_and_the_reference_k_star(random_case):
    problem, k_ref = random_case
    cap = 2 * FMAX
    w_unit = problem.unit_wrench
    for i in range(len(problem)):
        G = grasp_map(problem.patches[i], problem.normals[i], problem.com)
        lo, hi, ok, _, x_best, lam = bracket(G, w_unit, GRIPPER)
        assert ok, f"pair {i} not settled"
        assert lo - 1e-6 * max(lo, 1) <= k_ref[i] <= hi + 1e-6 * max(hi, 1), (i, lo, hi, k_ref[i])
        assert hi - lo <= 1e-3 * hi + 1e-3
        # upper: λ on ŵᵀλ = 1 whose support is the bound
        assert w_unit @ lam == pytest.approx(1.0, abs=1e-9)
        assert support(G, lam, MU, FMAX, GRIPPER) == pytest.approx(hi, rel=1e-12)
        # lower: forces in their cones and caps that balance lo·ŵ
        f = x_best[:-1].reshape(-1, 3)
        assert x_best[-1] == lo
        if lo > 0:
            assert np.all(np.hypot(f[:, 0], f[:, 1]) <= MU * f[:, 2] * (1 + 1e-12))
            assert np.all(f[:, 2].reshape(2, -1).sum(axis=1) <= cap)
            assert np.linalg.norm(G @ x_best[:-1] + lo * w_unit) <= 1e-6 * lo * np.linalg.norm(w_unit)


def test_a_rigid_transform_leaves_k_star_alone(random_case):
    problem, _ = random_case
    rng = np.random.default_rng(11)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = q * np.sign(np.linalg.det(q))
    shift = np.array([0.4, -0.2, 0.9])
    moved_unit = np.concatenate([rot @ problem.unit_wrench[:3], rot @ problem.unit_wrench[3:]])
    for i in range(10):
        G = grasp_map(problem.patches[i], problem.normals[i], problem.com)
        G_moved = grasp_map(problem.patches[i] @ rot.T + shift, problem.normals[i] @ rot.T, rot @ problem.com + shift)
        lo, hi, _, _, _, _ = bracket(G, problem.unit_wrench, GRIPPER)
        lo2, hi2, _, _, _, _ = bracket(G_moved, moved_unit, GRIPPER)
        assert max(lo, lo2) <= min(hi, hi2) * (1 + 1e-9)  # the two brackets hold the same k*
        assert 0.5 * (lo + hi) == pytest.approx(0.5 * (lo2 + hi2), rel=2e-3, abs=2e-3)


@pytest.fixture(scope="module")
def point_case():
    """Point contacts under the per-jaw cap ("normal"), with the reference k*."""
    rng = np.random.default_rng(5)
    points, normals = random_pairs(40, rng)
    problem = make_problem(points, normals, np.array([0.002, 0.0, -0.003]), MASS, np.array([-0.3, 0.1, -1.0]), MU,
                           ForceClosureConfig(force_limit="normal"), fmax=FMAX)
    return problem, solve_reference(problem, quality=True).quality


def test_point_contacts_under_the_per_jaw_cap_bracket_the_reference_k_star(point_case):
    problem, k_ref = point_case
    for i in range(len(problem)):
        G = grasp_map(problem.contacts[i][:, None, :], problem.normals[i], problem.com)
        lo, hi, ok, _, _, lam = bracket(G, problem.unit_wrench, NORMAL)
        assert ok and lo <= hi and hi - lo <= 1e-3 * hi + 1e-3
        assert lo - 1e-6 * max(lo, 1) <= k_ref[i] <= hi + 1e-6 * max(hi, 1), (i, lo, hi, k_ref[i])
        assert support(G, lam, MU, FMAX, NORMAL) == pytest.approx(hi, rel=1e-12)


def test_a_bracket_stopped_at_a_load_still_holds_k_star(random_case):
    """stop_at ends the bracket early, but its ends are certificates all the same."""
    problem, k_ref = random_case
    for i in range(len(problem)):
        G = grasp_map(problem.patches[i], problem.normals[i], problem.com)
        for load in (0.5 * k_ref[i], 0.99 * k_ref[i], 1.01 * k_ref[i], 2.0 * k_ref[i]):
            lo, hi, _, _, _, _ = bracket(G, problem.unit_wrench, GRIPPER, stop_at=load)
            assert lo - 1e-6 * max(lo, 1) <= k_ref[i] <= hi + 1e-6 * max(hi, 1)
            assert lo > load or hi < load, "stopped before the bracket excluded the load"


def test_tight_tolerances_keep_the_lower_end_below_the_upper_one(random_case):
    """The recovered forces' balance error grows with t: at tolerances the dual cannot reach, the
    bracket must stay ordered and honest, settled or not."""
    problem, k_ref = random_case
    for i in range(len(problem)):
        G = grasp_map(problem.patches[i], problem.normals[i], problem.com)
        lo, hi, _, _, _, _ = bracket(G, problem.unit_wrench, GRIPPER, rtol=1e-5, atol=1e-5)
        assert lo <= hi
        assert lo <= k_ref[i] * (1 + 1e-6) + 1e-6 and hi >= k_ref[i] * (1 - 1e-6) - 1e-6


def test_jaws_that_all_push_one_way_hold_nothing():
    """Every inward normal along +x: no force set can push along −x, so a load along +x meets no
    resistance (k* = 0, the dual's minimum at infinity). The bracket says so, and the fast path
    rejects the pair with a certificate (through the primal bracket, whose multiplier stays bounded)."""
    points = np.array([[-R, 0, 0], [-R, 0.01, 0], [-R, 0, 0.01], [-R, -0.01, 0]])
    normals = np.tile([1.0, 0.0, 0.0], (4, 1))
    load = np.array([MASS * G0 * 0.8, 0.0, -MASS * G0 * 0.6, 0.0, 0.0, 0.0])
    lo, hi, ok, _, _, _ = bracket(grasp_map(points[:, None, :], normals, np.zeros(3)), load, GRIPPER)
    assert ok and lo == 0.0 and hi <= 1e-3
    problem = make_problem(points[None], normals[None], np.zeros(3), MASS, np.array([0.8, 0.0, -0.6]), MU,
                           ForceClosureConfig(force_limit="gripper"), fmax=FMAX)
    result = solve_fast(problem)
    assert not result.passed[0] and result.status[0] == FCStatus.CERT_REJECT and result.undecided == 0
    assert result.loss_bounds()[0][0] >= problem.eps


def test_a_load_a_hair_from_k_star_is_decided_without_crashing():
    """The tight re-bracket (rtol 1e-9, the primal barrier) drives a patch point onto its cone's
    boundary in floating point: its 3 × 3 barrier block turns singular, and the method must retreat,
    not divide by zero (this pair raised ZeroDivisionError before)."""
    rng = np.random.default_rng(12)
    points, normals = random_pairs(60, rng)
    patches = pad(points[1], normals[1], 0.004)[None]
    com, gravity = np.array([0.003, -0.002, 0.001]), np.array([0.2, -0.1, -1.0])

    def one(k: float):
        cfg = ForceClosureConfig(force_limit="gripper", k=k)
        return make_problem(points[1:2], normals[1:2], com, MASS, gravity, MU, cfg, fmax=FMAX, patches=patches)

    k_ref = float(solve_reference(one(10.0), quality=True).quality[0])
    for k in (k_ref * (1 - 1e-6), k_ref * (1 - 3e-7), k_ref * (1 + 1e-6)):
        for quality in (False, True):
            result = solve_fast(one(k), quality=quality)
            assert result.undecided == 1 or result.passed[0] == (k < k_ref)


def interior_points(count: int, rng: np.random.Generator) -> np.ndarray:
    """(3, count) random points strictly inside Q³ = {x₀ ≥ ‖(x₁, x₂)‖}, some near its boundary."""
    tail = rng.normal(size=(2, count)) * rng.uniform(0.01, 10.0, count)
    return np.vstack([np.linalg.norm(tail, axis=0) * (1.0 + rng.uniform(1e-4, 2.0, count)), tail])


def symmetric(packed: np.ndarray, k: int) -> np.ndarray:
    """The 3 × 3 symmetric matrix of point k from its packed entries 00, 11, 22, 01, 02, 12 (6, K)."""
    e = packed[:, k]
    return np.array([[e[0], e[3], e[4]], [e[3], e[1], e[5]], [e[4], e[5], e[2]]])


def lanes(rows: int, npts: int) -> tuple[np.ndarray, ...]:
    """A tuple of `rows` (npts, 1) arrays: one lane's per-point rows, as `dual_work` lays them out."""
    return tuple(np.zeros((npts, 1)) for _ in range(rows))


def test_the_nesterov_todd_scaling_maps_s_and_z_to_one_point():
    """W z = W⁻¹ s = Λ for every cone pair (the defining property of the NT scaling), W⁻¹ is W's
    inverse, Q = W⁻², W is symmetric positive definite, and the sets' bounds scale by √(m/z)."""
    rng = np.random.default_rng(3)
    npts, sets = 16, 2
    S, Z = interior_points(npts, rng), interior_points(npts, rng)
    y = np.concatenate([np.zeros(6), [0.7, 3.0], np.zeros(2)])
    zm = np.array([2.0, 0.01, 0.0, 0.0])
    V, T, lin = lanes(6, npts), lanes(21, npts), np.empty((4, 4, 1))
    _scaling(S[:, :, None].copy(), Z[:, :, None].copy(), y[:, None].copy(), zm[:, None].copy(), sets, npts, V, T, lin, 1)
    T = np.array([row[:, 0] for row in T])
    J = np.array([1.0, -1.0, -1.0])
    np.testing.assert_allclose(V[4][:, 0], 1 / np.sqrt((J[:, None] * S * S).sum(0)), rtol=1e-12)
    np.testing.assert_allclose(V[5][:, 0], 1 / np.sqrt((J[:, None] * Z * Z).sum(0)), rtol=1e-12)
    W, Wi, Q, Lam = T[W_ROW:W_ROW + 6], T[WI_ROW:WI_ROW + 6], T[Q_ROW:Q_ROW + 6], T[LAM_ROW:LAM_ROW + 3]
    for k in range(npts):
        Wk, Wik = symmetric(W, k), symmetric(Wi, k)
        np.testing.assert_allclose(Wk @ Z[:, k], Lam[:, k], rtol=1e-9, atol=1e-12 * np.abs(Lam[:, k]).max())
        np.testing.assert_allclose(Wik @ S[:, k], Lam[:, k], rtol=1e-9, atol=1e-12 * np.abs(Lam[:, k]).max())
        np.testing.assert_allclose(Wk @ Wik, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(symmetric(Q, k), Wik @ Wik, rtol=1e-9, atol=1e-12 * np.abs(Wik).max() ** 2)
        assert np.linalg.eigvalsh(Wk).min() > 0
    np.testing.assert_allclose(lin[0, :sets, 0], np.sqrt(y[6:8] / zm[:sets]))
    np.testing.assert_allclose(lin[3, :sets, 0], np.sqrt(y[6:8] * zm[:sets]))


def step(s: np.ndarray, ds: np.ndarray, z: np.ndarray, dz: np.ndarray, y: np.ndarray, dy: np.ndarray,
         zm: np.ndarray, dzm: np.ndarray, sets: int) -> float:
    """`_max_step` for one point's cone pair (3, 1) on one lane, with the norms `_scaling` leaves in
    V's rows 4, 5."""
    V = lanes(6, 1)
    V[4][0, 0], V[5][0, 0] = 1 / np.sqrt(s[0, 0] ** 2 - s[1, 0] ** 2 - s[2, 0] ** 2), 1 / np.sqrt(
        z[0, 0] ** 2 - z[1, 0] ** 2 - z[2, 0] ** 2)
    alpha = np.empty(1)
    _max_step(s[:, :, None].copy(), ds[:, :, None].copy(), z[:, :, None].copy(), dz[:, :, None].copy(),
              y[:, None].copy(), dy[:, None].copy(), zm[:, None].copy(), dzm[:, None].copy(), sets, 1, V,
              np.empty((1, 1)), np.empty(1), np.empty(1), alpha, 1)
    return float(alpha[0])


def test_the_step_to_the_cone_boundary_lands_on_it():
    """_max_step: from x inside Q³ along d, x + α d lies on the boundary (x₀ = ‖(x₁, x₂)‖) and
    x + 0.999 α d inside; a direction inside the cone never leaves it (α ≈ 1e300); the sets'
    bounds stop at zero."""
    rng = np.random.default_rng(4)
    npts = 200
    X = interior_points(npts, rng)
    D = rng.normal(size=(3, npts)) * rng.uniform(0.01, 10.0, npts)
    inside = interior_points(npts, rng)  # a direction in Q never reaches the boundary
    zero_y, zero_z = np.concatenate([np.zeros(6), np.ones(4)]), np.ones(4)
    no_set = np.zeros(10)
    for k in range(npts):
        x, d, e = X[:, k:k + 1].copy(), D[:, k:k + 1].copy(), inside[:, k:k + 1].copy()
        alpha = step(x, d, e, e, zero_y, no_set, zero_z, np.zeros(4), 0)
        if alpha < 1e299:
            edge = x[:, 0] + alpha * d[:, 0]
            assert edge[0] >= 0 and abs(edge[0] - np.linalg.norm(edge[1:])) <= 1e-8 * np.linalg.norm(edge)
            near = x[:, 0] + 0.999 * alpha * d[:, 0]
            assert near[0] > np.linalg.norm(near[1:])
        else:
            assert d[0, 0] >= np.linalg.norm(d[1:, 0]) - 1e-12
        assert step(x, e, x, e, zero_y, no_set, zero_z, np.zeros(4), 0) > 1e299
    dy = np.concatenate([np.zeros(6), [-0.5, 0.0, 0.0, 0.0]])
    x = X[:, :1].copy()
    assert step(x, x, x, x, zero_y, dy, zero_z, np.zeros(4), 1) == pytest.approx(2.0)


def slack_rows(G: np.ndarray) -> np.ndarray:
    """(V', 3, 6): every point's rows of M's λ part, straight from G's columns: s_v = r_v λ + m_j e₀
    with r_v = (G_n, −μ G_t1, −μ G_t2) (the general form the jaws' form must reproduce)."""
    cols = G.T.reshape(-1, 3, 6)  # (points, t1 t2 n, 6)
    return np.stack([cols[:, 2], -MU * cols[:, 0], -MU * cols[:, 1]], axis=1)


def upper_reference(G: np.ndarray, lam: np.ndarray, sets: int) -> float:
    """σ_K(−Gᵀλ) = Σ_j cap·max(0, max_{v ∈ j} ‖(s_v1, s_v2)‖ − s_v0) for the gripper limit (cap 2F)."""
    s = slack_rows(G) @ lam  # (points, 3)
    need = np.hypot(s[:, 1], s[:, 2]) - s[:, 0]
    return float(sum(2 * FMAX * max(0.0, need[block].max()) for block in np.split(np.arange(len(s)), sets)))


def on_lanes(Gs: list[np.ndarray], w_unit: np.ndarray):
    """dual_work for the pairs Gs, one a lane, each put there by `_start` (the gripper limit)."""
    nv = Gs[0].shape[1] // 12
    work = dual_work(nv, len(Gs))
    for ln, G in enumerate(Gs):
        points, frames = read_jaws(G)
        _start(points, np.zeros(3), frames, w_unit, w_unit @ w_unit, MU, 2 * FMAX, 2, 8 * nv // 4, 0.0, work.y1,
               work.jaws[0], work.jaws[1], work.y, work.zm, work.Z, work.lane[0], ln, np.empty(6))
    return work


def test_the_jaws_form_gives_the_grasp_maps_slacks_sums_and_schur_complement(random_case):
    """The lanes hold each jaw's frame and its points' lever arms instead of M's rows: the slacks
    M y, the sums Mᵀ(X, Xm), and the Schur complement of Mᵀ W⁻² M with its solve against ŵ must
    equal the general form built from G's columns (to rounding), for random points in the cones."""
    problem, _ = random_case
    rng = np.random.default_rng(8)
    Gs = [grasp_map(problem.patches[i], problem.normals[i], problem.com) for i in (0, 5, 17)]
    w_unit = problem.unit_wrench
    work = on_lanes(Gs, w_unit)
    y, S, T, Lt, sc, ws, lin, lane, bad = work.y, work.S, work.T, work.Lt, work.sc, work.ws, work.lin, work.lane, work.bad
    frames, arms, cf, Kp = work.jaws
    Hp, Bt = work.hessian
    D, Di = work.diag
    nl, npts, sets = len(Gs), 16, 2
    y[:] = rng.normal(size=y.shape)
    X = rng.normal(size=(3, npts + 1, nl))
    Xm = rng.normal(size=(4, nl))
    packed = np.zeros((6, npts + 1, nl))  # W⁻² of every point: positive definite, packed 00, 11, 22, 01, 02, 12
    for k in range(npts):
        for ln in range(nl):
            A = rng.normal(size=(3, 3))
            Q = A @ A.T + 0.1 * np.eye(3)
            packed[:, k, ln] = Q[0, 0], Q[1, 1], Q[2, 2], Q[0, 1], Q[0, 2], Q[1, 2]
    for r in range(6):
        T[Q_ROW + r][:] = packed[r]
    lin[2, :sets] = rng.uniform(0.1, 2.0, size=(sets, nl))
    _slacks(frames, arms, cf, y, MU, sets, 8, S, True, nl)
    total = y[:6 + sets].copy()
    _add_transpose(frames, arms, tuple(X[c].copy() for c in range(3)), Xm, MU, sets, 8, Kp, total, nl)
    _factor(frames, arms, T, lin, MU, sets, 8, Hp, Kp, Bt, Lt, sc, ws, D, Di, w_unit, lane[4], bad, nl)
    for ln, G in enumerate(Gs):
        rows = slack_rows(G)  # (16, 3, 6)
        block = np.repeat(np.arange(sets), 8)
        s_ref = rows @ y[:6, ln]
        s_ref[:, 0] += y[6 + block, ln]
        np.testing.assert_allclose(S[:, :npts, ln].T, s_ref, rtol=1e-12, atol=1e-14)
        t_ref = y[:6 + sets, ln].copy()
        t_ref[:6] += np.einsum("kca,ck->a", rows, X[:, :npts, ln])
        t_ref[6:] += Xm[:sets, ln] + np.array([X[0, :npts, ln][block == j].sum() for j in range(sets)])
        np.testing.assert_allclose(total[:, ln], t_ref, rtol=1e-12, atol=1e-14)
        Qs = np.array([symmetric(packed[:, :, ln], k) for k in range(npts)])
        Hr = np.einsum("kca,kcd,kdb->ab", rows, Qs, rows)
        Br = np.stack([np.einsum("kca,kc->a", rows[block == j], Qs[block == j, :, 0]) for j in range(sets)], axis=1)
        Dr = lin[2, :sets, ln] + np.array([Qs[block == j, 0, 0].sum() for j in range(sets)])
        schur = Hr - Br @ np.diag(1 / Dr) @ Br.T
        np.testing.assert_allclose(np.array([Bt[b][:sets, ln] for b in range(6)]), Br, rtol=1e-11,
                                   atol=1e-13 * np.abs(Br).max())
        np.testing.assert_allclose(D[:sets, ln], Dr, rtol=1e-12)
        assert not bad[ln]
        np.testing.assert_allclose([ws[a][ln] for a in range(6)], np.linalg.solve(schur, w_unit), rtol=1e-8)
        np.testing.assert_allclose(lane[4][ln], w_unit @ np.linalg.solve(schur, w_unit), rtol=1e-8)


def test_a_nan_multiplier_gives_no_upper_bound():
    """σ_K(−Gᵀλ) at a λ with a NaN is NaN, not 0: a NaN slack must not be skipped as "no point
    pushes", or a broken iterate would certify k* ≤ 0. At ŵ/‖ŵ‖² the lanes' bound is the general
    form's."""
    points, normals = two_pinches()
    G = grasp_map(pad(points, normals, 0.004), normals, np.zeros(3))
    work = on_lanes([G, G], WEIGHT_DOWN)
    y, jaws, S = work.y, work.jaws, work.S
    lam = np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    y[:] = 0.0  # the lanes' bound: lane 0 at that λ, lane 1 at ŵ/‖ŵ‖²
    y[:6, 0], y[:6, 1] = lam, WEIGHT_DOWN / (WEIGHT_DOWN @ WEIGHT_DOWN)
    bound = np.empty(2)
    _bound(jaws[0], jaws[1], jaws[2], y, np.ones(2), MU, 2 * FMAX, 2, 8, np.empty((6, 2)), S, np.empty(2), bound, 2)
    assert np.isnan(bound[0])
    assert bound[1] == pytest.approx(upper_reference(G, y[:6, 1], 2), rel=1e-12) and bound[1] > 0


def test_a_pair_gets_the_same_bracket_in_any_lane_and_any_batch(random_case):
    """dual_batch runs pairs in lockstep lanes: a pair's bracket, iterations and certificates must not
    depend on its lane, on its neighbours, on the lane count or on what its scratch held, bit for bit
    (a seed gives identical results), and dual_one (one pair on one lane) gives the same."""
    problem, _ = random_case
    m = len(problem)
    Gs = np.stack([grasp_map(problem.patches[i], problem.normals[i], problem.com) for i in range(m)])
    points, frames = (np.stack(a) for a in zip(*map(read_jaws, Gs)))  # as dual_one reads them

    def run(order: np.ndarray, nl: int, stop_at: float = -1.0, work=None, mode: int = GRIPPER):
        n = Gs.shape[2]
        out = (np.zeros((m, n + 1)), np.zeros((m, 6)), np.zeros(m), np.zeros(m), np.zeros(m, dtype=bool),
               np.zeros(m, dtype=np.int64))
        dual_batch(np.ascontiguousarray(points[order]), np.zeros(3), np.ascontiguousarray(frames[order]), m,
                   problem.unit_wrench, MU, FMAX, mode, 1e-3, 1e-3, 400,
                   stop_at, dual_work(n // 12, nl) if work is None else work, *out)
        back = np.argsort(order)
        return [a[back] for a in out]

    ident = np.arange(m)
    reference = run(ident, 32)
    assert reference[5].min() >= 3 and len(set(reference[5])) > 2  # pairs finish at different iterations
    for order, nl in ((ident, 8), (ident[::-1], 32), (np.random.default_rng(1).permutation(m), 16), (ident, 64)):
        for a, b in zip(run(order, nl), reference):
            assert np.array_equal(a, b)
    for i in (0, 7, m - 1):
        lo, hi, ok, steps, x_best, lam = bracket(Gs[i], problem.unit_wrench, GRIPPER)
        assert (lo, hi, ok, steps) == (reference[2][i], reference[3][i], reference[4][i], reference[5][i])
        assert np.array_equal(x_best, reference[0][i]) and np.array_equal(lam, reference[1][i])
    # the stage's own input: the patch points about the real centre of mass and the frames as made, not read off G
    direct_frames = np.empty((m, 4, 3, 3))
    for i in range(m):
        patch_grasp_map(np.ascontiguousarray(problem.patches[i]), np.ascontiguousarray(problem.normals[i]),
                        problem.com, np.empty_like(Gs[i]), direct_frames[i])
    direct = (np.zeros((m, Gs.shape[2] + 1)), np.zeros((m, 6)), np.zeros(m), np.zeros(m), np.zeros(m, dtype=bool),
              np.zeros(m, dtype=np.int64))
    dual_batch(np.ascontiguousarray(problem.patches), problem.com, direct_frames, m, problem.unit_wrench, MU, FMAX,
               GRIPPER, 1e-3, 1e-3, 400, -1.0, dual_work(Gs.shape[2] // 12, 32), *direct)
    assert np.array_equal(direct_frames, frames) and direct[4].all() and reference[4].all()
    tol = 1e-3 * reference[3] + 1e-3
    assert np.all(np.abs(0.5 * (direct[2] + direct[3]) - 0.5 * (reference[2] + reference[3])) <= tol)
    assert np.mean(direct[5] == reference[5]) > 0.9  # the arms differ from G's reading by rounding only
    stopped = run(ident[::-1], 8, stop_at=20.0)
    assert all(np.array_equal(a, b) for a, b in zip(stopped, run(ident, 32, stop_at=20.0)))
    used = dual_work(Gs.shape[2] // 12, 32)  # scratch left by a run with four force sets (a cap per jaw)
    run(ident, 32, work=used, mode=NORMAL)
    assert all(np.array_equal(a, b) for a, b in zip(run(ident, 32, work=used), reference))


def test_the_two_sides_step_apart_and_settle_in_fewer_iterations(random_case):
    """y = (λ, m) and the forces' side (z, ν) each step to their own cones' boundary: the forces,
    which the lower certificate waits for, are seldom the side that blocks. These 40 pairs take
    247 iterations (6.2 a pair) so; with one common step, the shorter of the two (the method
    before), they took 273 (6.8 a pair). Every bracket still closes and holds the reference k*."""
    problem, k_ref = random_case
    m = len(problem)
    n = 12 * problem.patches.shape[2]
    frames = np.empty((m, 4, 3, 3))
    for i in range(m):
        patch_grasp_map(np.ascontiguousarray(problem.patches[i]), np.ascontiguousarray(problem.normals[i]),
                        problem.com, np.empty((6, n)), frames[i])
    x_best, lam, lo, hi = np.zeros((m, n + 1)), np.zeros((m, 6)), np.zeros(m), np.zeros(m)
    ok, iterations = np.zeros(m, dtype=bool), np.zeros(m, dtype=np.int64)
    dual_batch(np.ascontiguousarray(problem.patches), problem.com, frames, m, problem.unit_wrench, MU, FMAX, GRIPPER,
               1e-3, 1e-3, 400, -1.0, dual_work(n // 12, 32), x_best, lam, lo, hi, ok, iterations)
    assert ok.all()
    assert np.all(lo - 1e-6 * np.maximum(lo, 1) <= k_ref) and np.all(k_ref <= hi + 1e-6 * np.maximum(hi, 1))
    assert iterations.mean() <= 6.5, np.bincount(iterations)


def test_the_norm_limit_a_broken_map_and_a_wrong_work_are_refused():
    """The per-point ball limit is not this method's (an empty, unsettled bracket for the primal
    method to close); an infinite entry in G leaves the bracket open rather than "settled" on
    [0, inf], and so does a G whose points do not share their jaw's frame; scratch for another
    patch size is an error, not a silent overrun."""
    points, normals = two_pinches()
    G = grasp_map(pad(points, normals, 0.004), normals, np.zeros(3))
    lo, hi, ok, steps, x_best, lam = bracket(G, WEIGHT_DOWN, NORM)
    assert (lo, hi, ok, steps) == (0.0, np.inf, False, 0) and not x_best.any() and not lam.any()
    assert bracket(G, WEIGHT_DOWN, GRIPPER)[2]
    broken = G.copy()
    broken[2, 5] = np.inf
    assert not bracket(broken, WEIGHT_DOWN, GRIPPER)[2]
    turned = G.copy()  # point 1's force rows no longer its jaw's frame: the jaws' form does not hold, refused
    turned[0, 3] += 1e-3
    assert bracket(turned, WEIGHT_DOWN, GRIPPER)[:4] == (0.0, np.inf, False, 0)
    with pytest.raises(ValueError, match="another number of patch points"):
        dual_one(G, WEIGHT_DOWN, MU, FMAX, GRIPPER, 1e-3, 1e-3, 400, dual_work(1), np.empty(49), np.empty(6))
