"""The fast certified force-closure path against the Clarabel reference, on three regimes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.dual import jaws_of
from simgrasp.forceclosure.fast import (FastSettings, _gram_rank, _metric, certified_result, first_order_decisions,
                                        solve_fast)
from simgrasp.forceclosure.kernels import add_wrench, patch_add_wrench, patch_gram, patch_grasp_map, patch_sub_transpose
from simgrasp.forceclosure.problem import FCProblem, FCResult, FCStatus, make_problem
from simgrasp.forceclosure.reference import solve_reference
from simgrasp.forceclosure.solve import solve_force_closure

MU = 0.35
FMAX = 60.0
RADIUS = 0.04


def tilt(normals: np.ndarray, max_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Each unit normal turned by a uniform angle in [0, max_deg] about a random perpendicular axis."""
    axis = rng.normal(size=normals.shape)
    axis -= np.sum(axis * normals, axis=-1, keepdims=True) * normals
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.deg2rad(rng.uniform(0, max_deg, size=normals.shape[:-1]))[..., None]
    out = normals * np.cos(angle) + axis * np.sin(angle)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def antipodal_pairs(m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two antipodal grasps on a sphere of radius 4 cm: contacts (M, 4, 3), inward normals."""
    d = rng.normal(size=(m, 2, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    points = RADIUS * np.stack([d[:, 0], -d[:, 0], d[:, 1], -d[:, 1]], axis=1)
    return points, -points / RADIUS


def random_surface_pairs(m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    d = rng.normal(size=(m, 4, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return RADIUS * d, -d


def problem(contacts, normals, mass, gravity=(0.0, 0.0, -1.0), com=(0.0, 0.0, 0.0), limit="normal") -> FCProblem:
    return make_problem(contacts, normals, np.asarray(com), mass, np.asarray(gravity), MU,
                        ForceClosureConfig(force_limit=limit), fmax=FMAX)


@pytest.fixture(scope="module")
def regimes() -> dict[str, FCProblem]:
    rng = np.random.default_rng(7)
    m = 7000
    anti_c, anti_n = antipodal_pairs(m, rng)
    noisy_c, noisy_n = antipodal_pairs(m, rng)
    rand_c, rand_n = random_surface_pairs(m, rng)
    # masses chosen so that every regime has both outcomes in quantity
    return {
        "antipodal": problem(anti_c, anti_n, 0.85),
        "noise30": problem(noisy_c, tilt(noisy_n, 30.0, rng), 0.45, gravity=(0.3, -0.2, -1.0), com=(0.004, 0, 0.003)),
        "random": problem(rand_c, rand_n, 0.15),
    }


@pytest.fixture(scope="module")
def reference_decisions(regimes) -> dict[str, object]:
    return {name: solve_reference(prob, quality=False) for name, prob in regimes.items()}


def first_order_only(prob: FCProblem) -> FCResult:
    """Every pair decided by the first-order method (`first_order_decisions`), which solve_fast runs
    only on the pairs the k* bracket leaves open; the ones it leaves open go to Clarabel, as there."""
    forces, loss, lower, code, rank = first_order_decisions(prob)
    m = len(prob)
    return certified_result(prob, False, forces, loss, lower, code, rank, np.zeros(m),
                            np.full(m, FCStatus.OPTIMAL, dtype=np.uint8), np.empty(0, dtype=np.int64), m)


# the three ways the fast path decides: the k* bracket's certificates, with k* closed (the default)
# or stopped once the load is excluded, and the first-order method alone on every pair
PATHS = {"k* bracket": lambda prob: solve_fast(prob, quality=True),
         "bracket, decision only": lambda prob: solve_fast(prob, quality=False),
         "first-order only": first_order_only}


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", ["antipodal", "noise30", "random"])
def test_fast_decisions_equal_the_reference_on_every_pair(regimes, reference_decisions, name, path):
    prob = regimes[name]
    fast = PATHS[path](prob)
    ref = reference_decisions[name]
    assert len(prob) == 7000
    assert 0.05 < ref.passed.mean() < 0.95, "the regime must exercise both outcomes"
    assert np.array_equal(fast.rank, ref.rank)
    mismatch = np.flatnonzero(fast.passed != ref.passed)
    assert mismatch.size == 0, f"{mismatch.size} decisions differ, e.g. pair {mismatch[:5]}"
    assert fast.undecided < 0.01 * len(prob)
    if path != "first-order only":  # the bracket's certificates decide almost every pair themselves
        assert fast.first_order < 0.05 * len(prob), f"{fast.first_order} pairs left to the first-order method"


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("name", ["antipodal", "noise30", "random"])
def test_accepted_forces_satisfy_cones_caps_and_balance(regimes, name, path):
    prob = regimes[name]
    fast = PATHS[path](prob)
    acc = np.flatnonzero(fast.status == FCStatus.CERT_ACCEPT)
    assert acc.size > 100
    f = fast.forces[acc]  # (A, 4, 3) object frame
    n = prob.normals[acc]
    fn = np.sum(f * n, axis=-1)
    ft = np.linalg.norm(f - fn[..., None] * n, axis=-1)
    assert np.all(ft <= MU * fn + 1e-9)
    assert np.all(fn <= FMAX + 1e-9)  # the force limit "normal": each jaw presses with at most F
    # balance, computed here from scratch: Σ f_i + F_ext = 0 and Σ (p_i − c) × f_i = 0
    arms = prob.contacts[acc] - prob.com
    residual = np.concatenate([f.sum(axis=1) + prob.wrench[:3], np.cross(arms, f).sum(axis=1)], axis=1)
    assert np.all(np.linalg.norm(residual, axis=1) < prob.eps)


@pytest.mark.parametrize("path", PATHS)
def test_every_rejection_carries_a_valid_dual_certificate(regimes, path):
    # the reference's loss on rejected pairs is never below eps: the certificates never lie
    prob = regimes["noise30"]
    fast = PATHS[path](prob)
    rej = np.flatnonzero(fast.status == FCStatus.CERT_REJECT)[:400]
    sub = dataclasses.replace(prob, contacts=prob.contacts[rej], normals=prob.normals[rej])
    ref = solve_reference(sub, quality=False)
    assert np.all(ref.loss >= prob.eps)


@pytest.mark.parametrize("path", PATHS)
def test_the_stored_loss_is_a_certified_bracket_of_the_true_minimum(regimes, path):
    """A rejected pair's loss is the residual of its feasible forces, an upper bound; loss_lower is
    its dual bound: the reference's optimum lies between them, and the lower end proves the rejection."""
    prob = regimes["noise30"]
    fast = PATHS[path](prob)
    lower, upper = fast.loss_bounds()
    rej = np.flatnonzero(fast.status == FCStatus.CERT_REJECT)[:400]
    sub = dataclasses.replace(prob, contacts=prob.contacts[rej], normals=prob.normals[rej])
    true_min = solve_reference(sub, quality=False).loss
    assert np.all(lower[rej] >= prob.eps)
    assert np.all(lower[rej] <= true_min * (1 + 1e-6) + 1e-9)
    assert np.all(true_min <= upper[rej] * (1 + 1e-6) + 1e-9)
    assert np.median(upper[rej] / true_min) > 1.0  # the upper end alone is not the minimum
    assert np.all(lower <= upper)
    ref_lower, ref_upper = solve_reference(sub, quality=False).loss_bounds()
    assert np.array_equal(ref_lower, ref_upper)  # the reference returns the optimum itself


@pytest.mark.parametrize("name", ["antipodal", "noise30", "random"])
def test_fast_quality_matches_the_reference_capacity(regimes, name):
    prob = regimes[name]
    idx = np.arange(0, len(prob), 35)[:200]
    sub = dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx])
    fast = solve_fast(sub, quality=True)
    ref = solve_reference(sub, quality=True)
    ok = ref.quality_status == FCStatus.OPTIMAL
    assert ok.mean() > 0.95
    # the documented bracket: |k* − quality| ≤ (quality_rtol·k* + quality_atol) / 2, with margin
    assert np.allclose(fast.quality[ok], ref.quality[ok], rtol=2e-3, atol=1e-3)
    # the graded label agrees with the pass/fail label: k* ≥ k ⇔ passed, away from the boundary
    clear = ok & (np.abs(ref.quality - 10.0) > 0.05)
    assert np.array_equal(fast.quality[clear] >= 10.0, ref.passed[clear])


def test_rank_deficient_pairs_are_rejected_with_zero_quality():
    a = 0.05
    contacts = np.array([[[-a, 0, 0], [a, 0, 0], [-a / 2, 0, 0], [a / 2, 0, 0]]])
    normals = np.array([[[1, 0, 0], [-1, 0, 0], [1, 0, 0], [-1, 0, 0]]], dtype=float)
    fast = solve_fast(problem(contacts, normals, 0.2))
    assert fast.rank[0] == 5 and not fast.passed[0] and fast.quality[0] == 0.0


@pytest.mark.parametrize("quality", [False, True])
def test_single_and_multi_thread_give_identical_results(regimes, quality):
    prob = regimes["noise30"]
    one = solve_fast(prob, quality=quality, settings=FastSettings(threads=1))
    two = solve_fast(prob, quality=quality, settings=FastSettings(threads=2))
    assert np.array_equal(one.passed, two.passed) and np.array_equal(one.forces, two.forces)
    assert np.array_equal(one.quality, two.quality)


def test_undecided_pairs_go_to_the_reference_and_are_counted(regimes):
    prob = regimes["noise30"]
    idx = np.arange(300)
    sub = dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx])
    starved = solve_fast(sub, quality=False, settings=FastSettings(max_iter=1, check_every=1, quality_newton=1))
    ref = solve_reference(sub, quality=False)
    assert starved.undecided > 0
    assert np.array_equal(starved.passed, ref.passed)
    handed = np.isin(starved.status, [FCStatus.OPTIMAL, FCStatus.INACCURATE, FCStatus.SOLVER_ERROR])
    assert handed.sum() == starved.undecided


def test_solver_selection_from_config():
    contacts, normals = antipodal_pairs(20, np.random.default_rng(0))
    prob = problem(contacts, normals, 0.3)
    fast = solve_force_closure(prob, "fast", quality=False, cfg=ForceClosureConfig(solver="fast"))
    ref = solve_force_closure(prob, "reference", quality=False)
    assert set(np.unique(fast.status)) <= {FCStatus.CERT_ACCEPT, FCStatus.CERT_REJECT}
    assert set(np.unique(ref.status)) == {FCStatus.OPTIMAL}
    assert np.array_equal(fast.passed, ref.passed)


def test_the_norm_limit_fast_equals_the_reference(regimes):
    # force_limit "norm" (‖f_i‖ ≤ F) keeps its own projection and support: decisions and k* exact
    prob = dataclasses.replace(regimes["noise30"], force_limit="norm")
    idx = np.arange(1500)
    sub = dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx])
    fast = solve_fast(sub, quality=False)
    ref = solve_reference(sub, quality=False)
    assert 0.05 < ref.passed.mean() < 0.95
    assert np.array_equal(fast.passed, ref.passed)
    q = np.arange(0, 1500, 15)
    qs = dataclasses.replace(sub, contacts=sub.contacts[q], normals=sub.normals[q])
    fq, rq = solve_fast(qs, quality=True), solve_reference(qs, quality=True)
    ok = rq.quality_status == FCStatus.OPTIMAL
    assert np.allclose(fq.quality[ok], rq.quality[ok], rtol=2e-3, atol=1e-3)
    # the truncated cone contains the cone ∩ ball, so "normal" holds at least what "norm" holds
    normal = solve_fast(dataclasses.replace(qs, force_limit="normal"), quality=True)
    assert np.all(normal.quality >= fq.quality - 2e-3 * fq.quality - 1e-3)


@pytest.mark.parametrize("patches", [False, True])
def test_the_gripper_limit_fast_equals_the_reference(regimes, patches):
    """force_limit "gripper" (each gripper's two jaws' normal forces sum to at most 2F): the force
    sets are the two grippers, the decisions equal the reference on every pair, k* within its
    bracket, and it holds at least what the per-jaw cap holds (that set is contained in it)."""
    prob = dataclasses.replace(regimes["noise30"], force_limit="gripper")
    idx = np.arange(2000)
    sub = dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx])
    if patches:
        rng = np.random.default_rng(5)
        t1 = np.cross(sub.normals, [0.3, 0.5, 0.8])
        t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
        t2 = np.cross(sub.normals, t1)
        off = rng.uniform(-0.006, 0.006, size=(len(idx), 4, 4, 2))
        points = sub.contacts[:, :, None, :] + off[..., :1] * t1[:, :, None, :] + off[..., 1:] * t2[:, :, None, :]
        sub = dataclasses.replace(sub, patches=np.ascontiguousarray(points))
    ref = solve_reference(sub, quality=False)
    assert 0.05 < ref.passed.mean() < 0.95
    for path in PATHS.values():
        assert np.array_equal(path(sub).passed, ref.passed)
    q = np.arange(0, len(idx), 20)
    qs = dataclasses.replace(sub, contacts=sub.contacts[q], normals=sub.normals[q],
                             patches=None if sub.patches is None else sub.patches[q])
    fq, rq = solve_fast(qs, quality=True), solve_reference(qs, quality=True)
    ok = rq.quality_status == FCStatus.OPTIMAL
    assert ok.mean() > 0.95
    assert np.allclose(fq.quality[ok], rq.quality[ok], rtol=2e-3, atol=1e-3)
    per_jaw = solve_fast(dataclasses.replace(qs, force_limit="normal"), quality=True)
    assert np.all(fq.quality >= per_jaw.quality - 2e-3 * per_jaw.quality - 1e-3)
    assert np.mean(fq.quality > per_jaw.quality * 1.01) > 0.2  # and often more: the coupled jaws share 2F
    acc = np.flatnonzero(solve_fast(sub, quality=True).status == FCStatus.CERT_ACCEPT)
    forces = solve_fast(sub, quality=True).forces[acc]
    fn = np.sum(forces * sub.normals[acc], axis=-1)  # (A, 4) each jaw's normal force
    assert np.all(fn[:, :2].sum(axis=1) <= 2 * FMAX + 1e-9) and np.all(fn[:, 2:].sum(axis=1) <= 2 * FMAX + 1e-9)
    assert np.any(fn > FMAX + 1e-3)  # a jaw above F: only the coupled cap allows it


def test_patch_contacts_fast_equals_the_reference():
    # each jaw a patch of 4 points within 8 mm in its tangent plane, sharing the jaw's cap Σ f_n ≤ F
    rng = np.random.default_rng(3)
    m = 1500
    c, n = antipodal_pairs(m, rng)
    n = tilt(n, 20.0, rng)
    t1 = np.cross(n, [0.3, 0.5, 0.8])
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.cross(n, t1)
    off = rng.uniform(-0.008, 0.008, size=(m, 4, 4, 2))
    patches = c[:, :, None, :] + off[..., :1] * t1[:, :, None, :] + off[..., 1:] * t2[:, :, None, :]
    prob = dataclasses.replace(problem(c, n, 0.9), patches=np.ascontiguousarray(patches))
    fast = solve_fast(prob, quality=False)
    ref = solve_reference(prob, quality=False)
    assert 0.05 < ref.passed.mean() < 0.95
    assert np.array_equal(fast.passed, ref.passed)
    point = solve_fast(problem(c, n, 0.9), quality=False)
    assert fast.passed.sum() > point.passed.sum()  # a patch holds every wrench its centre point holds, and more
    acc = fast.status == FCStatus.CERT_ACCEPT
    fn = np.sum(fast.forces * prob.normals, axis=-1)  # each jaw's total normal force
    assert np.all(fn[acc] <= FMAX + 1e-9)
    idx = np.arange(0, m, 15)
    sub = dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx], patches=prob.patches[idx])
    fq, rq = solve_fast(sub, quality=True), solve_reference(sub, quality=True)
    ok = rq.quality_status == FCStatus.OPTIMAL
    assert ok.mean() > 0.95
    assert np.allclose(fq.quality[ok], rq.quality[ok], rtol=2e-3, atol=1e-3)


def test_the_jaw_projection_is_the_euclidean_one():
    from simgrasp.forceclosure.kernels import NORMAL, project_jaw

    rng = np.random.default_rng(1)
    import cvxpy as cp

    for trial in range(40):
        nv = int(rng.integers(1, 5))
        v = rng.normal(scale=40.0, size=3 * nv)
        v[2::3] += 30.0
        got = v.copy()
        project_jaw(got, 0, nv, MU, FMAX, NORMAL, np.empty(2 * nv))
        x = cp.Variable(3 * nv)
        cons = [cp.SOC(MU * x[3 * i + 2], x[3 * i : 3 * i + 2]) for i in range(nv)]
        cons.append(sum(x[3 * i + 2] for i in range(nv)) <= FMAX)
        cp.Problem(cp.Minimize(cp.sum_squares(x - v)), cons).solve(solver=cp.CLARABEL)
        assert np.allclose(got, x.value, atol=1e-5), trial


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_a_load_within_the_k_star_bracket_of_k_star_is_decided_without_the_reference(regimes, side):
    """k* within quality_rtol (1e-3) of the load: the first bracket cannot tell, and with the
    first-order method starved (max_iter 1) neither can it; the tighter re-bracket decides it, as
    k* says: held at load = k*(1 − 2e-4), not at k*(1 + 2e-4)."""
    prob = regimes["noise30"]  # 0.45 kg
    idx = np.arange(8)
    k_star = solve_reference(dataclasses.replace(prob, contacts=prob.contacts[idx], normals=prob.normals[idx]),
                             quality=True).quality  # in weights of 0.45 kg; k* scales as 1 / mass
    idx, k_star = idx[k_star > 1.0], k_star[k_star > 1.0]  # pairs that hold something
    assert len(idx) >= 5
    for i, k0 in zip(idx, k_star):
        mass = 0.45 * k0 / (10.0 * (1.0 - side * 2e-4))  # this mass's k* is 10·(1 − side·2e-4), the load 10
        one = problem(prob.contacts[i : i + 1], prob.normals[i : i + 1], mass, gravity=(0.3, -0.2, -1.0),
                      com=(0.004, 0, 0.003))
        fast = solve_fast(one, quality=True, settings=FastSettings(max_iter=1, check_every=1))
        assert fast.undecided == 0
        assert bool(fast.passed[0]) == (side < 0)


def test_the_certified_rank_agrees_with_the_power_iterations_and_the_singular_values():
    """`_gram_rank` certifies rank 6 by a Cholesky factor of G Gᵀ − τ²·tr·I and skips the power
    iterations; on grasp maps from well-conditioned to rank-deficient (a column space shrunk
    towards 5 dimensions) it gives the same rank as `_metric` (which always runs them) and as the
    singular values of G (σ_min > τ·σ_max), away from the threshold, and leaves G Gᵀ + δI, δ ≥ 0
    below 1e-11·tr, a factor of which solves G Gᵀ + δI for the accept path's correction."""
    rng = np.random.default_rng(5)
    tol = 1e-6
    ranks = []
    for scale in np.concatenate([np.ones(20), 10.0 ** -rng.uniform(2, 12, 40), np.zeros(5)]):
        U, _, Vt = np.linalg.svd(rng.normal(size=(6, 48)), full_matrices=False)
        s = rng.uniform(0.5, 2.0, 6)
        s[5] *= scale
        G = (U * s) @ Vt
        sv = np.linalg.svd(G, compute_uv=False)
        if abs(np.log10(max(sv[-1], 1e-300) / sv[0] / tol)) < 0.5:
            continue  # within a factor 3 of the threshold: the estimates may round either way
        expected = 6 if sv[-1] > tol * sv[0] else 5
        A = G @ G.T
        M = A.copy()
        fast_rank = _gram_rank(M, tol, np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6))
        full = [np.empty((48, 6)), np.empty((6, 6)), np.empty((6, 6)), np.zeros((6, 6)), np.empty(6), np.empty(6)]
        assert fast_rank == _metric(G, tol, *full) == expected
        delta = np.diag(M - A)
        np.testing.assert_allclose(delta, delta[0], rtol=1e-3)  # δ, less the rounding of ∓ the certifying shift
        assert 0 < delta[0] < 1e-11 * np.trace(A)
        np.testing.assert_array_equal(M - np.diag(np.diag(M)), A - np.diag(np.diag(A)))
        if fast_rank == 6:
            L = np.linalg.cholesky(M)
            np.testing.assert_allclose(L @ L.T, A, rtol=0, atol=1e-9 * np.trace(A))
        ranks.append(fast_rank)
    assert 5 in ranks and 6 in ranks


def test_the_gram_from_the_points_is_g_gt_of_the_patch_grasp_map():
    """`patch_gram` builds G Gᵀ from the patch points alone (the frames are orthonormal, so they
    drop out); it equals G Gᵀ of `patch_grasp_map`'s G, whatever the normals, to rounding, also for
    a patch that lies on one line (rank 5)."""
    rng = np.random.default_rng(9)
    for trial in range(20):
        points = rng.normal(scale=0.05, size=(4, 4, 3)) + rng.normal(size=3)
        if trial == 0:
            points = np.linspace(-1.0, 1.0, 16)[:, None] * np.array([0.3, -0.2, 0.5]) + 0.1
            points = points.reshape(4, 4, 3)
        normals = rng.normal(size=(4, 3))
        com = rng.normal(scale=0.1, size=3)
        G, R, gram = np.empty((6, 48)), np.empty((4, 3, 3)), np.empty((6, 6))
        patch_grasp_map(points, normals, com, G, R)
        patch_gram(points, com, gram)
        np.testing.assert_allclose(gram, G @ G.T, rtol=0, atol=1e-14 * np.abs(G @ G.T).max())
        assert np.array_equal(gram, gram.T)
        scratch = (np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6))
        assert _gram_rank(gram.copy(), 1e-6, *scratch) == (5 if trial == 0 else 6)


def test_the_jaws_products_without_g_are_gs_to_the_bit():
    """The k* path never forms G: G f and f − Gᵀu from the points and frames (`patch_add_wrench`,
    `patch_sub_transpose`) are G's own products, bit for bit; `jaws_of` reads the frames back off G
    exactly and the lever arms to rounding, and refuses a G whose point leaves its jaw's frame."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        points = rng.normal(scale=0.05, size=(4, 4, 3))
        normals = rng.normal(size=(4, 3))
        com = rng.normal(scale=0.02, size=3)
        G, R = np.empty((6, 48)), np.empty((4, 3, 3))
        patch_grasp_map(points, normals, com, G, R)
        f, u, start = rng.normal(size=48), rng.normal(size=6), rng.normal(size=6)
        from_g, without_g = start.copy(), start.copy()
        add_wrench(G, f, from_g)
        patch_add_wrench(points, com, R, f, without_g)
        assert np.array_equal(from_g, without_g)
        expected = f.copy()
        for j in range(48):
            acc = 0.0
            for a in range(6):
                acc += G[a, j] * u[a]
            expected[j] -= acc
        patch_sub_transpose(points, com, R, u, f)
        assert np.array_equal(f, expected)
        arms, frames = np.empty((4, 4, 3)), np.empty((4, 3, 3))
        assert jaws_of(G, arms, frames)
        assert np.array_equal(frames, R)
        np.testing.assert_allclose(arms, points - com, rtol=0, atol=1e-15)
    G[0, 3] += 1e-9
    assert not jaws_of(G, arms, frames)
