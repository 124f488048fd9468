"""Fast force-closure path: batched, compiled solvers whose decisions carry certificates.

Each pair is decided in up to three stages.

1. **The k* bracket** (`dual.dual_batch`, a primal-dual interior-point method on the dual in 6 + sets variables; the
   primal barrier `capacity.capacity_one` where that does not settle, where its certificate does
   not carry at the load, for the "norm" limit and below DUAL_MIN_RTOL): k* ∈ [k_lo, k_hi], with a
   primal point of K holding k_lo·ŵ and a dual λ bounding k_hi. When the load multiple k lies
   outside the bracket, its certificates decide: k_lo > k gives feasible forces for k·ŵ (the k_lo
   point scaled by k/k_lo, balance restored and re-projected, residual < eps checked); k_hi < k
   gives the weak-duality bound (k − k_hi)/‖λ‖ ≥ eps. With `quality` the bracket is closed to
   `quality_rtol` (k* is stored); without it, it stops as soon as it excludes k.
2. **The first-order decision**, for the pairs the bracket leaves open (k* ≈ k, rank(G) < 6):
   the residual r = G f + w is minimised in the (G Gᵀ)⁻¹ metric over K = Π_i K_i, the force sets
   (`kernels.force_sets`: every point in its friction cone, the normal forces of each gripper's two
   jaws capped at 2F by default, or of each jaw at F), by accelerated
   projected gradient (FISTA with adaptive restart). In that metric the gradient step of length 1
   is the Euclidean projection onto the affine set {G f = −w}, so the method is accelerated
   alternating projections between that set and K. Its certificates:

   - **accept**: the iterate f lies in K by construction (it is a projection onto K) and ‖G f + w‖ < eps;
   - **reject**: for a unit u, weak duality gives
     min_{f∈K} ‖G f + w‖ ≥ uᵀw − σ_K(−Gᵀu) (the support function of K at −Gᵀu, closed-form),
     and a bound ≥ eps proves that no feasible f reaches eps. u is taken from the residual
     (its Euclidean and its metric direction; the better bound is kept).

3. **The tight re-bracket** (`_rebracket`), for the full-rank pairs both stages left open (k*
   within the bracket's width of k, where the first-order method converges slowly): the bracket
   again, to a relative width of 1e-9, stopping as soon as it excludes k, deciding from the same
   certificates.

Pairs undecided after that go to the Clarabel reference path; their count is returned, and so is
the count of k* brackets left open (also solved there).

The k* path (`_quality_batch`) forms no grasp map where it need not: the dual and the accept
certificate work from the patch points and the jaws' frames (`kernels.patch_frames`,
`patch_add_wrench`, `patch_sub_transpose`; G's own products in G's order, so bit for bit the same
as with G), rank(G) comes from G Gᵀ summed from the points (`kernels.patch_gram`), and G (6, 12V)
is made, in one scratch array, only for the primal barrier and a rejection's support function.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numba as nb
import numpy as np
from numpy.typing import NDArray

from simgrasp.config import ForceClosureConfig
from simgrasp.fileio.jit import njit, run_chunks
from simgrasp.fileio.noalias import NoAliasCompiler
from simgrasp.forceclosure.capacity import CHUNK, _cholesky6, _cholesky_solve6, capacity_one, capacity_work
from simgrasp.forceclosure.dual import dual_batch, dual_work
from simgrasp.forceclosure.kernels import (
    LIMIT_CODES,
    NORM,
    add_wrench,
    force_sets,
    patch_add_wrench,
    patch_frames,
    patch_gram,
    patch_grasp_map,
    patch_sub_transpose,
    project_jaw,
    set_cap,
    support,
)
from simgrasp.forceclosure.problem import FCProblem, FCResult, FCStatus, decide

UNDECIDED = 255


class Decision(IntEnum):
    """A certified decision of the fast path's kernels at the load (their `code` arrays)."""

    OPEN = 0  # no certificate yet: the next stage (first-order method, re-bracket, Clarabel) decides
    ACCEPT = 1  # feasible forces with ‖G f + w‖ < eps: held
    REJECT = 2  # a dual direction whose weak-duality bound is ≥ eps: not held


OPEN, ACCEPT, REJECT = int(Decision.OPEN), int(Decision.ACCEPT), int(Decision.REJECT)  # the kernels' constants
DUAL_MIN_RTOL = 1e-5  # below this k* tolerance (the tight re-bracket) the primal barrier brackets, not `dual`
BATCH = 1024  # pairs per parallel work item of the k* brackets at most: `dual.dual_batch` keeps its lanes busy on them
MIN_BATCH = 128  # and at least; between the two, an eighth of the pairs, so that small problems keep both threads busy


_CONFIG = ForceClosureConfig  # the fields FastSettings shares with the run config take their defaults from it


@dataclass(frozen=True)
class FastSettings:
    max_iter: int = _CONFIG.max_iter  # iteration budget per pair before the reference path takes over
    check_every: int = 4  # certificate checks every this many iterations
    quality_rtol: float = _CONFIG.quality_rtol  # k* is bracketed to within quality_rtol·k* + quality_atol
    quality_atol: float = 1e-3  # in multiples of the object's weight
    quality_newton: int = 400  # iteration budget per pair for k* (interior-point or Newton steps)
    threads: int = _CONFIG.threads  # compiled threads; 0 uses every core numba sees

    @classmethod
    def from_config(cls, cfg: ForceClosureConfig) -> FastSettings:
        """The settings a run config's force_closure section sets; the rest at their defaults."""
        return cls(max_iter=cfg.max_iter, quality_rtol=cfg.quality_rtol, threads=cfg.threads)


@njit(cache=True)
def _dual_bound(G: NDArray[np.float64], w: NDArray[np.float64], u: NDArray[np.float64], mu: float, fmax: float,
                mode: int) -> float:
    """uᵀw − σ_K(−Gᵀu) for unit u (6,): a lower bound on min_{f∈K} ‖G f + w‖ (weak duality)."""
    bound = 0.0
    for a in range(6):
        bound += u[a] * w[a]
    return bound - support(G, u, mu, fmax, mode)


@njit(cache=True, inline="always")
def _power_rayleigh(A, v, z, iterations):  # type: ignore[no-untyped-def]
    """Rayleigh quotient of a symmetric positive semi-definite A (6, 6) after `iterations` power
    steps from v (6,); v ends as the last unit iterate, z (6,) is scratch."""
    rho = 0.0
    for _ in range(iterations):
        nrm = 0.0
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += A[a, b] * v[b]
            z[a] = acc
            nrm += acc * acc
        rho = 0.0
        vv = 0.0
        for a in range(6):
            rho += v[a] * z[a]
            vv += v[a] * v[a]
        rho /= vv
        nrm = np.sqrt(nrm)
        if nrm == 0.0:
            break
        for a in range(6):
            v[a] = z[a] / nrm
    return rho


@njit(cache=True, inline="always")
def _factor_solve(L, b, out):  # type: ignore[no-untyped-def]
    """out (6,) = (L Lᵀ)⁻¹ b for a lower Cholesky factor L (6, 6); out may be b."""
    for a in range(6):
        acc = b[a]
        for k in range(a):
            acc -= L[a, k] * out[k]
        out[a] = acc / L[a, a]
    for a in range(5, -1, -1):
        acc = out[a]
        for k in range(a + 1, 6):
            acc -= L[k, a] * out[k]
        out[a] = acc / L[a, a]


@njit(cache=True)
def _gram(G, GG):  # type: ignore[no-untyped-def]
    """GG (6, 6) = G Gᵀ. Each entry is summed over the columns in order, the 21 sums side by side in
    three groups of rows (one after another they are 21 long chains of additions, each waiting on
    the last)."""
    ncols = G.shape[1]
    g00 = 0.0
    g10 = 0.0
    g11 = 0.0
    g20 = 0.0
    g21 = 0.0
    g22 = 0.0
    for j in range(ncols):
        x0 = G[0, j]
        x1 = G[1, j]
        x2 = G[2, j]
        g00 += x0 * x0
        g10 += x1 * x0
        g11 += x1 * x1
        g20 += x2 * x0
        g21 += x2 * x1
        g22 += x2 * x2
    g30 = 0.0
    g31 = 0.0
    g32 = 0.0
    g33 = 0.0
    g40 = 0.0
    g41 = 0.0
    g42 = 0.0
    g43 = 0.0
    g44 = 0.0
    for j in range(ncols):
        x0 = G[0, j]
        x1 = G[1, j]
        x2 = G[2, j]
        x3 = G[3, j]
        x4 = G[4, j]
        g30 += x3 * x0
        g31 += x3 * x1
        g32 += x3 * x2
        g33 += x3 * x3
        g40 += x4 * x0
        g41 += x4 * x1
        g42 += x4 * x2
        g43 += x4 * x3
        g44 += x4 * x4
    g50 = 0.0
    g51 = 0.0
    g52 = 0.0
    g53 = 0.0
    g54 = 0.0
    g55 = 0.0
    for j in range(ncols):
        x5 = G[5, j]
        g50 += x5 * G[0, j]
        g51 += x5 * G[1, j]
        g52 += x5 * G[2, j]
        g53 += x5 * G[3, j]
        g54 += x5 * G[4, j]
        g55 += x5 * x5
    GG[0, 0] = g00
    GG[1, 0] = g10
    GG[1, 1] = g11
    GG[2, 0] = g20
    GG[2, 1] = g21
    GG[2, 2] = g22
    GG[3, 0] = g30
    GG[3, 1] = g31
    GG[3, 2] = g32
    GG[3, 3] = g33
    GG[4, 0] = g40
    GG[4, 1] = g41
    GG[4, 2] = g42
    GG[4, 3] = g43
    GG[4, 4] = g44
    GG[5, 0] = g50
    GG[5, 1] = g51
    GG[5, 2] = g52
    GG[5, 3] = g53
    GG[5, 4] = g54
    GG[5, 5] = g55
    for a in range(6):
        for b in range(a):
            GG[b, a] = GG[a, b]


@njit(cache=True, inline="always")
def _trace6(A):  # type: ignore[no-untyped-def]
    trace = 0.0
    for a in range(6):
        trace += A[a, a]
    return trace


@njit(cache=True, inline="always")
def _add_diagonal(A, delta):  # type: ignore[no-untyped-def]
    for a in range(6):
        A[a, a] += delta


@njit(cache=True)
def _estimated_rank(GG, trace, rank_tol, Minv, L, v, z):  # type: ignore[no-untyped-def]
    """(rank(G), δ) from GG (6, 6) = G Gᵀ of trace `trace`, by the rule of `_metric`; fills L (6, 6,
    lower), the Cholesky factor of G Gᵀ + δI, and Minv = (G Gᵀ + δI)⁻¹ (6, 6). λmax comes from power
    iteration, λmin from inverse iteration with the factor; δ = 1e-12·λmax keeps the factor
    defined when G is rank-deficient. v, z (6,) are scratch."""
    # λmax by power iteration from a generic start
    for a in range(6):
        v[a] = 1.0 + 0.37 * a
    lmax = _power_rayleigh(GG, v, z, 12)
    lmax = max(lmax, trace / 6.0)
    delta = 1e-12 * lmax
    # Cholesky of G Gᵀ + δ I
    for a in range(6):
        for b in range(a + 1):
            acc = GG[a, b] + (delta if a == b else 0.0)
            for k in range(b):
                acc -= L[a, k] * L[b, k]
            if a == b:
                L[a, a] = np.sqrt(max(acc, 1e-300))
            else:
                L[a, b] = acc / L[b, b]
    for col in range(6):
        for a in range(6):
            z[a] = 1.0 if a == col else 0.0
        _factor_solve(L, z, z)
        for a in range(6):
            Minv[a, col] = z[a]
    # λmin by inverse iteration: the largest eigenvalue of Minv is 1 / (λmin + δ)
    for a in range(6):
        v[a] = 1.0 - 0.29 * a
    rho = _power_rayleigh(Minv, v, z, 12)
    lmin = 1.0 / rho - delta if rho > 0 else 0.0
    return (6 if lmin > rank_tol * rank_tol * lmax else 5), delta


@njit(cache=True)
def _metric(G, rank_tol, P, Minv, GG, L, v, z):  # type: ignore[no-untyped-def]
    """Fill L (6, 6, lower), the Cholesky factor of G Gᵀ + δI, P = Gᵀ (G Gᵀ + δI)⁻¹ (12V, 6) and
    Minv = (G Gᵀ + δI)⁻¹ (6, 6); return rank(G).

    rank(G) = 6 iff λmin(G Gᵀ) > rank_tol²·λmax(G Gᵀ), the same rule as singular values of G
    above rank_tol × the largest (`_estimated_rank`). GG (6, 6), v, z (6,) are scratch.
    """
    ncols = G.shape[1]
    _gram(G, GG)
    rank, _ = _estimated_rank(GG, _trace6(GG), rank_tol, Minv, L, v, z)
    for j in range(ncols):
        for b in range(6):
            acc = 0.0
            for a in range(6):
                acc += G[a, j] * Minv[a, b]
            P[j, b] = acc
    return rank


@njit(cache=True)
def _gram_rank(GG, rank_tol, Minv, L, v, z):  # type: ignore[no-untyped-def]
    """rank(G) by `_metric`'s rule from GG (6, 6) = G Gᵀ, which it leaves as G Gᵀ + δI for the
    least-norm correction of `_bracket_decision`. A Cholesky factor of G Gᵀ − rank_tol²·tr(G Gᵀ)·I
    certifies λmin > rank_tol²·tr ≥ rank_tol²·λmax first (rank 6, δ = 1e-12·tr/6 ≤ 1e-12·λmax),
    which the estimates would confirm (the power iteration's λmax is at most the true one, the
    inverse iteration's λmin at least the true one), so they run only where it fails. Minv, L (6,
    6), v, z (6,) are scratch."""
    trace = _trace6(GG)
    shift = rank_tol * rank_tol * trace
    _add_diagonal(GG, -shift)
    certified = _cholesky6(GG, L, z)
    _add_diagonal(GG, shift)
    if certified:
        _add_diagonal(GG, 1e-12 * trace / 6.0)
        return 6
    rank, delta = _estimated_rank(GG, trace, rank_tol, Minv, L, v, z)
    _add_diagonal(GG, delta)
    return rank


@njit(cache=True)
def _residual(G: NDArray[np.float64], f: NDArray[np.float64], w: NDArray[np.float64], r: NDArray[np.float64]) -> float:
    for a in range(6):  # r = w + G f
        r[a] = w[a]
    add_wrench(G, f, r)
    norm2 = 0.0
    for a in range(6):
        norm2 += r[a] * r[a]
    return np.sqrt(norm2)


@njit(cache=True, inline="always")
def _patch_residual(points, com, R, f, w, r):  # type: ignore[no-untyped-def]
    """`_residual` for `patch_grasp_map`'s G without G (`kernels.patch_add_wrench`): r = w + G f, ‖r‖."""
    for a in range(6):
        r[a] = w[a]
    patch_add_wrench(points, com, R, f, r)
    norm2 = 0.0
    for a in range(6):
        norm2 += r[a] * r[a]
    return np.sqrt(norm2)


@njit(cache=True)
def _certify(G, Minv, w, f, r, u, v, mu, fmax, mode, eps):  # type: ignore[no-untyped-def]
    """Returns (Decision code, residual, best dual bound); dual u in `u`, v scratch."""
    res = _residual(G, f, w, r)
    if res < eps:
        return ACCEPT, res, 0.0
    # Euclidean direction
    for a in range(6):
        u[a] = r[a] / res
    best = _dual_bound(G, w, u, mu, fmax, mode)
    # metric direction (G Gᵀ)⁻¹ r
    vn = 0.0
    for a in range(6):
        acc = 0.0
        for b in range(6):
            acc += Minv[a, b] * r[b]
        v[a] = acc
        vn += acc * acc
    vn = np.sqrt(vn)
    if vn > 0:
        for a in range(6):
            v[a] /= vn
        alt = _dual_bound(G, w, v, mu, fmax, mode)
        if alt > best:
            best = alt
            for a in range(6):
                u[a] = v[a]
    if best >= eps:
        return REJECT, res, best
    return OPEN, res, best


@njit(cache=True)
def _fista(G, P, Minv, w, f, mu, fmax, mode, eps, max_iter, check_every, u, y, x_prev, r, v, lam_buf):  # type: ignore[no-untyped-def]
    """Run from the warm start f (in K) to the first certificate; returns (code, residual, bound, iterations).

    On return f holds the last iterate (in K) and u the dual direction of a rejection;
    y, x_prev (12V,), r, v (6,), lam_buf (4V,) are scratch.
    """
    ncols = G.shape[1]
    sets, ps = force_sets(mode, ncols // 3)
    cap = set_cap(fmax, mode)
    for j in range(ncols):
        y[j] = f[j]
        x_prev[j] = f[j]
    t = 1.0
    code, res, bound = _certify(G, Minv, w, f, r, u, v, mu, fmax, mode, eps)
    if code != OPEN:
        return code, res, bound, 0
    it = 0
    while it < max_iter:
        it += 1
        # gradient step in the metric = projection onto {G f = −w}, then projection onto K
        for a in range(6):
            acc = w[a]
            for j in range(ncols):
                acc += G[a, j] * y[j]
            r[a] = acc
        for j in range(ncols):
            acc = 0.0
            for a in range(6):
                acc += P[j, a] * r[a]
            f[j] = y[j] - acc
        for i in range(sets):
            project_jaw(f, 3 * ps * i, ps, mu, cap, mode, lam_buf)
        t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        beta = (t - 1.0) / t_next
        # adaptive restart (O'Donoghue & Candès): momentum pointing uphill is reset
        dot = 0.0
        for j in range(ncols):
            dot += (y[j] - f[j]) * (f[j] - x_prev[j])
        if dot > 0.0:
            t_next = 1.0
            beta = 0.0
        for j in range(ncols):
            y[j] = f[j] + beta * (f[j] - x_prev[j])
            x_prev[j] = f[j]
        t = t_next
        if it % check_every == 0:
            code, res, bound = _certify(G, Minv, w, f, r, u, v, mu, fmax, mode, eps)
            if code != OPEN:
                return code, res, bound, it
    code, res, bound = _certify(G, Minv, w, f, r, u, v, mu, fmax, mode, eps)
    return code, res, bound, it


@njit(cache=True)
def _jaw_forces(R, f, nv, out):  # type: ignore[no-untyped-def]
    """out (4, 3): each jaw's total force in the object frame from the patch forces f (12V,) in the jaw frames R."""
    for i in range(4):
        for a in range(3):
            acc = 0.0
            for q in range(nv):
                o = 3 * (i * nv + q)
                for b in range(3):
                    acc += R[i, a, b] * f[o + b]
            out[i, a] = acc


@njit(cache=True, nogil=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _decide_chunk(start, stop, points, normals, com, w, mu, fmax, mode, eps, rank_tol, max_iter,
                  check_every, forces, loss, lower, code, rank):  # type: ignore[no-untyped-def]
    """Per pair with patch points (M, 4, V, 3): rank(G), certified decision, each jaw's total force
    (M, 4, 3) in the object frame, and the bracket [lower, loss] of min ‖G f + w‖: loss is the
    residual of those (feasible) forces, lower the best weak-duality bound (0 when none is positive);
    the pairs start .. stop − 1 of the batch (`fileio.jit.run_chunks`: CHUNK pairs a call)."""
    nv = points.shape[2]
    ncols = 12 * nv
    G = np.empty((6, ncols))
    R = np.empty((4, 3, 3))
    P = np.empty((ncols, 6))
    Minv = np.empty((6, 6))
    GG = np.empty((6, 6))
    L = np.zeros((6, 6))
    f = np.empty(ncols)
    y = np.empty(ncols)
    x_prev = np.empty(ncols)
    u = np.empty(6)
    v = np.empty(6)
    r = np.empty(6)
    z = np.empty(6)
    lam_buf = np.empty(4 * nv)  # a force set's breakpoints: up to 2 per point, 2V points a gripper
    for p in range(start, stop):
        patch_grasp_map(points[p], normals[p], com, G, R)
        rank[p] = _metric(G, rank_tol, P, Minv, GG, L, v, z)
        for j in range(ncols):
            f[j] = 0.0
        k, res, bound, _ = _fista(G, P, Minv, w, f, mu, fmax, mode, eps, max_iter, check_every, u, y, x_prev, r,
                                  v, lam_buf)
        code[p] = k
        loss[p] = res
        lower[p] = min(max(bound, 0.0), res)
        _jaw_forces(R, f, nv, forces[p])


def _quality_batch(points: NDArray[np.float64], normals: NDArray[np.float64], com: NDArray[np.float64],
                   w: NDArray[np.float64], w_unit: NDArray[np.float64], load: float, mu: float, fmax: float,
                   mode: int, eps: float, rank_tol: float, rtol: float, atol: float, max_newton: int,
                   decision_only: bool, threads: int, forces: NDArray[np.float64], loss: NDArray[np.float64],
                   lower: NDArray[np.float64], code: NDArray[np.int64], rank: NDArray[np.int64],
                   k_lo: NDArray[np.float64], k_hi: NDArray[np.float64], settled: NDArray[np.bool_]) -> None:
    """k* brackets [k_lo, k_hi] and, from their certificates (`_bracket_decision`), the decision at
    the load w = load·ŵ, per pair with patch points (M, 4, V, 3). The bracket comes from the dual
    interior-point method (`dual.dual_batch`, the "normal" and "gripper" limits) and, where that leaves it open or
    its certificate does not carry at the load, from the primal one (`capacity.capacity_one`):

    - ACCEPT when k_lo > load: the primal point of k_lo scaled by load/k_lo stays in K
      (K is convex and holds 0); its balance is restored by the least-norm correction
      −Gᵀ(G Gᵀ)⁻¹(G f + w) and re-projected onto K, and the residual ‖G f + w‖ < eps is checked;
    - REJECT when k_hi < load: the dual λ of k_hi, normalised, gives the weak-duality
      bound uᵀw − σ_K(−Gᵀu) = (load − k_hi)/‖λ‖, kept when ≥ eps;
    - otherwise, and when rank(G) < 6, OPEN: the first-order decision (`_decide_chunk`) decides.

    decision_only: the bracket stops as soon as it excludes the load (k* itself is not wanted).
    threads: the pairs go in chunks of equal size, a multiple of `threads` of them, each a call of the
    compiled `_quality_chunk` on that many threads (`fileio.jit.run_chunks`).
    """
    m = points.shape[0]
    if m == 0:
        return
    batch = min(BATCH, max(MIN_BATCH, (m + 7) // 8))
    chunks = (m + batch - 1) // batch
    chunks = min(m, (chunks + threads - 1) // threads * threads)
    batch = (m + chunks - 1) // chunks

    def run(start: int, stop: int) -> None:
        _quality_chunk(start, stop, points, normals, com, w, w_unit, load, mu, fmax, mode, eps, rank_tol,
                       rtol, atol, max_newton, decision_only, forces, loss, lower, code, rank, k_lo, k_hi, settled)

    run_chunks(run, m, batch, threads)


@njit(cache=True, nogil=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _quality_chunk(start, stop, points, normals, com, w, w_unit, load, mu, fmax, mode, eps, rank_tol, rtol, atol,
                   max_newton, decision_only, forces, loss, lower, code, rank, k_lo, k_hi,
                   settled):  # type: ignore[no-untyped-def]
    """`_quality_batch` for the pairs start .. stop − 1 (the arrays are the whole batch's), as
    `_decide_chunk` takes its run (`fileio.jit.run_chunks`)."""
    first = start
    count = stop - start
    nv = points.shape[2]
    n = 12 * nv
    use_dual = mode != NORM and rtol >= DUAL_MIN_RTOL
    stop_at = load if decision_only else -1.0
    Rs = np.empty((count, 4, 3, 3))
    Ms = np.empty((count, 6, 6))  # G Gᵀ + δI (`_gram_rank`)
    G = np.empty((6, n))  # a pair's grasp map, made only where the primal barrier or a rejection needs it
    x_best = np.zeros((count, n + 1))
    lam_best = np.zeros((count, 6))
    lo = np.zeros(count)
    hi = np.full(count, np.inf)
    ok = np.zeros(count, dtype=np.bool_)
    iterations = np.zeros(count, dtype=np.int64)
    Minv = np.empty((6, 6))
    L = np.empty((6, 6))
    v = np.empty(6)
    z = np.empty(6)
    r = np.empty(6)
    u = np.empty(6)
    f = np.empty(n)
    lam_buf = np.empty(4 * nv)  # a force set's breakpoints: up to 2 per point, 2V points a gripper
    work = capacity_work(nv)
    for i in range(count):
        patch_frames(normals[first + i], Rs[i])
        patch_gram(points[first + i], com, Ms[i])
        rank[first + i] = _gram_rank(Ms[i], rank_tol, Minv, L, v, z)
    if use_dual:  # the batch's brackets, LANES pairs at a time
        dual_batch(points[first:first + count], com, Rs, count, w_unit, mu, fmax, mode, rtol, atol, max_newton,
                   stop_at, dual_work(nv), x_best, lam_best, lo, hi, ok, iterations)
    for i in range(count):
        p = first + i
        from_dual = use_dual and (ok[i] or (stop_at >= 0.0 and (lo[i] > stop_at or hi[i] < stop_at)))
        bracket_lo, bracket_hi, bracket_ok = lo[i], hi[i], ok[i]
        if not from_dual:
            patch_grasp_map(points[p], normals[p], com, G, Rs[i])
            bracket_lo, bracket_hi, bracket_ok = capacity_one(G, w_unit, mu, fmax, mode, rtol, atol, max_newton,
                                                              work, x_best[i], lam_best[i], stop_at)
        code[p] = OPEN
        if rank[p] == 6:
            code[p] = _bracket_decision(points[p], normals[p], com, G, Ms[i], w, load, bracket_lo, bracket_hi,
                                        x_best[i], lam_best[i], mu, fmax, mode, eps, Rs[i], f, r, u, L, z, lam_buf,
                                        forces[p], loss, lower, p)
            if code[p] == OPEN and from_dual and (bracket_lo > load or bracket_hi < load):
                # the dual's certificate did not carry at the load (its λ long on a flat dual, say):
                # the primal barrier's bracket, whose multiplier stays bounded, decides; its k*
                # bracket replaces the dual's only if it is settled too
                patch_grasp_map(points[p], normals[p], com, G, Rs[i])
                lo2, hi2, ok2 = capacity_one(G, w_unit, mu, fmax, mode, rtol, atol, max_newton, work, x_best[i],
                                             lam_best[i], stop_at)
                code[p] = _bracket_decision(points[p], normals[p], com, G, Ms[i], w, load, lo2, hi2, x_best[i],
                                            lam_best[i], mu, fmax, mode, eps, Rs[i], f, r, u, L, z, lam_buf,
                                            forces[p], loss, lower, p)
                if ok2 or not bracket_ok:
                    bracket_lo, bracket_hi, bracket_ok = lo2, hi2, ok2
        k_lo[p] = bracket_lo
        k_hi[p] = bracket_hi
        settled[p] = bracket_ok


@njit(cache=True)
def _bracket_decision(points, normals, com, G, M, w, load, lo, hi, x_best, lam_best, mu, fmax, mode, eps, R, f, r, u,
                      L, dinv, lam_buf, forces_p, loss, lower, p):  # type: ignore[no-untyped-def]
    """The decision at the load from a k* bracket [lo, hi] and its certificates (`_quality_batch`):
    1 accept, 2 reject (loss[p], lower[p] and forces_p (4, 3) filled), 0 neither carried, for the
    pair's patch points (4, V, 3), jaw normals (4, 3), com (3,) and jaw frames R (4, 3, 3). An
    acceptance works on G's products without G (`kernels.patch_add_wrench`, `patch_sub_transpose`,
    the same arithmetic); a rejection makes G (6, 12V) first, in the scratch G.
    M (6, 6) is G Gᵀ + δI (`_gram_rank`), factored into L (6, 6), dinv (6,) only where the balance
    needs restoring; u (6,) is scratch."""
    n = G.shape[1]
    nv = n // 12
    sets, ps = force_sets(mode, 4 * nv)
    cap = set_cap(fmax, mode)
    if lo > load:
        scale = load / lo
        for j in range(n):
            f[j] = scale * x_best[j]
        res = _patch_residual(points, com, R, f, w, r)
        for step in range(3):  # restore the balance, stay in K
            if res < eps or (step == 0 and not _cholesky6(M, L, dinv)):
                break
            _cholesky_solve6(L, dinv, r, u)  # the least-norm correction −Gᵀ(G Gᵀ)⁻¹ r: u = (L Lᵀ)⁻¹ r
            patch_sub_transpose(points, com, R, u, f)
            for i in range(sets):
                project_jaw(f, 3 * ps * i, ps, mu, cap, mode, lam_buf)
            res = _patch_residual(points, com, R, f, w, r)
        if res < eps:
            loss[p] = res
            lower[p] = 0.0
            _jaw_forces(R, f, nv, forces_p)
            return ACCEPT
    elif hi < load:
        nrm = 0.0
        for a in range(6):
            nrm += lam_best[a] * lam_best[a]
        nrm = np.sqrt(nrm)
        if nrm > 0.0:
            for a in range(6):
                u[a] = lam_best[a] / nrm
            patch_grasp_map(points, normals, com, G, R)
            bound = _dual_bound(G, w, u, mu, fmax, mode)
            if bound >= eps:
                for j in range(n):
                    f[j] = x_best[j]  # in K: the primal point of k_lo (0 when none was found)
                res = _residual(G, f, w, r)
                loss[p] = res
                lower[p] = min(bound, res)
                _jaw_forces(R, f, nv, forces_p)
                return REJECT
    return OPEN


def load_multiple(problem: FCProblem) -> float:
    """k, the load in weights: ‖w‖ / ‖ŵ‖ (the wrench is k times one weight's)."""
    return float(np.linalg.norm(problem.wrench) / np.linalg.norm(problem.unit_wrench))


REBRACKET_TOL = 1e-9  # the tighter bracket (relative and in weights) for the pairs both methods left open


def _rebracket(problem: FCProblem, contacts: NDArray[np.float64], normals: NDArray[np.float64],
               com: NDArray[np.float64], mode: int, settings: FastSettings, forces: NDArray[np.float64],
               loss: NDArray[np.float64], lower: NDArray[np.float64], code: NDArray[np.int64],
               rank: NDArray[np.int64]) -> None:
    """The pairs of full rank that neither the k* bracket nor the first-order method decided (k*
    within the bracket's width of the load): bracket k* again to REBRACKET_TOL, stopping once it
    excludes the load, and decide from its certificates as `_quality_batch` does. Only pairs whose
    k* lies within a hair of the load stay open for the reference. Updates the arrays in place."""
    open_ = np.flatnonzero((code == OPEN) & (rank == 6))
    if open_.size == 0:
        return
    n = open_.size
    f_forces, f_loss, f_lower = np.zeros((n, 4, 3)), np.zeros(n), np.zeros(n)
    f_code, f_rank = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    k_lo, k_hi, settled = np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.bool_)
    load = load_multiple(problem)
    _quality_batch(np.ascontiguousarray(contacts[open_]), np.ascontiguousarray(normals[open_]), com, problem.wrench,
                   problem.unit_wrench, load, problem.mu, problem.fmax, mode, problem.eps, problem.rank_tol,
                   REBRACKET_TOL, REBRACKET_TOL, 4 * settings.quality_newton, True, nb.get_num_threads(), f_forces,
                   f_loss, f_lower, f_code, f_rank, k_lo, k_hi, settled)
    done = f_code != OPEN
    forces[open_[done]], loss[open_[done]], lower[open_[done]] = f_forces[done], f_loss[done], f_lower[done]
    code[open_[done]] = f_code[done]


def first_order_decisions(problem: FCProblem, settings: FastSettings = FastSettings(),
                          which: NDArray[np.int64] | None = None, contacts: NDArray[np.float64] | None = None,
                          ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
                                     NDArray[np.int64]]:
    """The first-order decision (`_decide_chunk`) of the pairs `which` (all where None): (forces
    (W, 4, 3), loss (W,), lower (W,), code (W,) Decision, rank (W,)). contacts: the problem's patch
    points (M, 4, V, 3) where the caller has them already."""
    sub = slice(None) if which is None else which
    mode = LIMIT_CODES[problem.force_limit]
    c = np.ascontiguousarray((problem.points() if contacts is None else contacts)[sub], dtype=np.float64)
    normals = np.asarray(problem.normals, dtype=np.float64)
    count = c.shape[0]
    forces = np.zeros((count, 4, 3))
    loss, lower = np.zeros(count), np.zeros(count)
    code, rank = np.zeros(count, dtype=np.int64), np.zeros(count, dtype=np.int64)
    n = np.ascontiguousarray(normals[sub])
    com = np.ascontiguousarray(problem.com, dtype=np.float64)

    def run(start: int, stop: int) -> None:
        _decide_chunk(start, stop, c, n, com, problem.wrench, problem.mu, problem.fmax, mode, problem.eps,
                      problem.rank_tol, settings.max_iter, settings.check_every, forces, loss, lower, code, rank)

    run_chunks(run, count, CHUNK)
    return forces, loss, lower, code, rank


def solve_fast(problem: FCProblem, quality: bool = True, settings: FastSettings = FastSettings(),
               progress: bool = False) -> FCResult:
    """Batched force closure over all M pairs; undecided pairs fall back to Clarabel.

    The k* bracket's certificates decide most pairs first (`_quality_batch`): with quality the
    bracket is closed to `quality_rtol` and k* is returned, without it the bracket stops once it
    excludes the load. The first-order decision (`first_order_decisions`) runs only on the rest."""
    nb.set_num_threads(settings.threads or nb.config.NUMBA_NUM_THREADS)
    m = len(problem)
    mode = LIMIT_CODES[problem.force_limit]
    contacts = np.ascontiguousarray(problem.points(), dtype=np.float64)  # (M, 4, V, 3)
    normals = np.ascontiguousarray(problem.normals, dtype=np.float64)
    com = np.ascontiguousarray(problem.com, dtype=np.float64)
    forces = np.zeros((m, 4, 3))
    loss = np.zeros(m)
    lower = np.zeros(m)
    code = np.zeros(m, dtype=np.int64)
    rank = np.zeros(m, dtype=np.int64)
    quality_value = np.zeros(m)
    quality_status = np.full(m, FCStatus.OPTIMAL, dtype=np.uint8)
    unsettled = np.empty(0, dtype=np.int64)
    first_order = np.empty(0, dtype=np.int64)
    if m:
        k_lo, k_hi, settled = np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.bool_)
        load = load_multiple(problem)
        _quality_batch(contacts, normals, com, problem.wrench, problem.unit_wrench, load, problem.mu, problem.fmax,
                       mode, problem.eps, problem.rank_tol, settings.quality_rtol, settings.quality_atol,
                       settings.quality_newton, not quality, nb.get_num_threads(), forces, loss, lower, code, rank,
                       k_lo, k_hi, settled)
        if quality:
            full_rank = rank == 6
            quality_value = np.where(full_rank, 0.5 * (k_lo + k_hi), 0.0)  # k* = 0 when rank(G) < 6
            unsettled = np.flatnonzero(~settled & full_rank)
        first_order = np.flatnonzero(code == OPEN)
    if first_order.size:
        (forces[first_order], loss[first_order], lower[first_order], code[first_order],
         rank[first_order]) = first_order_decisions(problem, settings, first_order, contacts)
    _rebracket(problem, contacts, normals, com, mode, settings, forces, loss, lower, code, rank)
    return certified_result(problem, quality, forces, loss, lower, code, rank, quality_value, quality_status,
                            unsettled, int(first_order.size), progress)


def certified_result(problem: FCProblem, quality: bool, forces: NDArray[np.float64], loss: NDArray[np.float64],
                     lower: NDArray[np.float64], code: NDArray[np.int64], rank: NDArray[np.int64],
                     quality_value: NDArray[np.float64], quality_status: NDArray[np.uint8],
                     unsettled: NDArray[np.int64], first_order: int, progress: bool = False) -> FCResult:
    """The FCResult of the kernels' Decision codes (M,): the pairs left OPEN, and the k* left
    `unsettled`, go to Clarabel (`reference.solve_reference`); every array is filled in place."""
    status = np.where(code == ACCEPT, FCStatus.CERT_ACCEPT,
                      np.where(code == REJECT, FCStatus.CERT_REJECT, UNDECIDED)).astype(np.uint8)
    undecided = np.flatnonzero(status == UNDECIDED)
    if undecided.size or unsettled.size:
        from simgrasp.forceclosure.reference import solve_reference  # cvxpy: imported only when needed (~1 s)

        todo = np.union1d(undecided, unsettled)
        ref = solve_reference(problem, quality=quality, progress=progress, subset=todo)
        status[undecided] = ref.status[undecided]
        loss[undecided] = ref.loss[undecided]
        lower[undecided] = ref.loss_bounds()[0][undecided]
        forces[undecided] = ref.forces[undecided]
        if quality:
            quality_value[unsettled] = ref.quality[unsettled]
            quality_status[unsettled] = ref.quality_status[unsettled]
    passed = decide(problem, rank, status, loss)
    return FCResult(loss=loss, passed=passed, status=status, rank=rank, quality=quality_value, forces=forces,
                    quality_status=quality_status, undecided=int(undecided.size),
                    quality_undecided=int(unsettled.size), loss_lower=lower, first_order=first_order)
