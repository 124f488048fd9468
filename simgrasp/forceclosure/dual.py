"""k*, the largest multiple of the object's weight a pair holds, from its dual: a primal-dual
interior-point method (Mehrotra's predictor-corrector, Nesterov-Todd scaling) in the six multipliers
and one bound per force set, with the primal barrier's certificates (`capacity`).

By weak duality, for every λ (6,) with ŵᵀλ = 1 and every (f, s) with G f + s ŵ = 0, f ∈ K:
s = −λᵀG f ≤ σ_K(−Gᵀλ), so

    k* = min_{ŵᵀλ = 1} σ_K(−Gᵀλ) = min Σ_j cap·m_j   s.t.  m_j ≥ 0,  m_j ≥ μ‖c_t,v‖ + c_n,v  (v ∈ j),

with c_v = −G_vᵀλ (3,) in point v's contact frame, over the force sets j (`kernels.force_sets`;
cap = `kernels.set_cap`; the "normal" and "gripper" limits). In conic form the variables are
y = (λ, m) (6 + sets,), the slacks s = M y: per point s_v = (m_j − c_n,v, μ c_t,v) ∈ Q³ and per
set s_j = m_j ≥ 0, with ŵᵀλ = 1. Its conic dual has one z_v ∈ Q³ per point and z_j ≥ 0 per set,
Mᵀz = c + ν (ŵ, 0): the λ rows say G f = ν ŵ for the forces f_v = (−μ z_v1, −μ z_v2, z_v0), each
in its friction cone, and the m rows Σ_v f_n,v + z_j = cap, so the dual is the primal k* problem,
held load −ν.

Each iteration scales every cone pair (s, z) by its Nesterov-Todd point, sums M_vᵀ W_v⁻² M_v into
the 6 × 6 λ block, eliminates the bounds m (their block is diagonal: the sets do not couple),
factors the equilibrated 6 × 6 Schur complement once, and solves it twice: the affine (predictor)
direction, then the combined one with Mehrotra's centring σ = ρ³ and second-order correction
(CVXOPT's `coneqp` equations, here with 6 + sets unknowns instead of the primal's 12V + 1). The
step goes STEP_FRACTION of the way to the cones' boundary, at most 1. The start is strictly
feasible in (λ, m) (λ = ŵ/‖ŵ‖², each bound above its set's largest point value) and keeps ŵᵀλ = 1
and s = M y (up to rounding); z starts at pure normal forces that fill each cap, so only the force
balance starts unequal, and each step reduces its residual by the factor 1 − α. About five
iterations settle a pair to 1e-3.

Certified bounds, as in `capacity`:

- upper: σ_K(−Gᵀλ) at λ/ŵᵀλ (exact, closed-form) — weak duality; evaluated once the method's
  own gap Σ cap·m_j + ν is within CLOSE_FACTOR tolerances, and at every iteration when deciding a
  load (Σ cap·m_j itself bounds it from above);
- lower: s = −ŵᵀG f/‖ŵ‖² for the forces of z, projected into K (a point outside its cone put onto
  it, a set over its cap scaled into it: both only from rounding or an unfinished residual), kept
  only when ‖λ‖·‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s for the best λ so far: for
  any λ on ŵᵀλ = 1, s ≤ σ_K(−Gᵀλ) + ‖λ‖·‖G f + s ŵ‖ (weak duality with the residual), so s
  cannot pass the upper end by more than that share. The returned lower end is clamped to the
  upper one.

A pair this does not settle (a singular Schur complement, a stalled step, the iteration budget) is
left to the primal barrier (`capacity.capacity_one`); the certificates do not depend on the path,
only the work does.

**Lanes.** `dual_batch` runs the method on LANES pairs at once, in lockstep: per-point arrays are
(rows, points, lanes) and per-pair vectors (size, lanes), the lane index last and contiguous, so
each arithmetic step is one loop over the lanes, which LLVM turns into SIMD instructions without
fast-math (no reordering: a pair's result does not depend on its lane or its neighbours, which a
test checks bit for bit). A lane whose pair settles, stalls or runs out of iterations takes the
batch's next pair. The bookkeeping that branches (the certificates, the stopping tests, a pair's
start) is scalar, lane by lane. Arrays written at several rows in one loop are tuples of 2-D
arrays, and the kernel's array arguments are declared non-aliasing (`noalias.NoAliasCompiler`), so
LLVM needs no run-time overlap checks; square roots use the `llvm.sqrt` intrinsic (`_sqrt`,
correctly rounded like the C library's but without errno), so loops holding one vectorise.
`dual_one` is the same method for one pair.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir as llvm_ir
from numba.core import types
from numba.extending import intrinsic

from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL, _cholesky6
from simgrasp.forceclosure.kernels import NORM, add_wrench, force_sets, set_cap
from simgrasp.forceclosure.noalias import NoAliasCompiler

STEP_FRACTION = 0.99  # of the step to the cones' boundary
MIN_STEP = 1e-10  # a shorter step is a stall: the pair goes to the primal method
CLOSE_FACTOR = 10.0  # σ_K(−Gᵀλ) is evaluated once the method's own gap is within this many tolerances
MAX_SETS = 4  # the force sets a pair has at most (four jaws)
NY = 6 + MAX_SETS  # unknowns at most: λ and one bound per set
W_ROW, WI_ROW, Q_ROW, LAM_ROW = 0, 6, 12, 18  # the rows of W, W⁻¹, W⁻² and Λ in the scaling tuple T (21 rows)
LANES = 32  # pairs in lockstep: each lane loop is then eight 4-wide vector steps


# --- one pair, contiguous: a pair's start and the tests' checks -------------------------------------------------

@nb.njit(cache=True)
def _rows(G, mu, npts, rows):  # type: ignore[no-untyped-def]
    """The λ-parts of each point's slack rows, rows (3, 6, 4V): rows[:, :, v] = (G_n, −μ G_t1, −μ G_t2)
    of point v, so that s_v = rows_vᵀλ + m_j e₀."""
    for a in range(6):  # contiguous writes along the points
        for k in range(npts):
            rows[0, a, k] = G[a, 3 * k + 2]
        for k in range(npts):
            rows[1, a, k] = -mu * G[a, 3 * k]
        for k in range(npts):
            rows[2, a, k] = -mu * G[a, 3 * k + 1]


@nb.njit(cache=True)
def _slacks_one(rows, y, sets, ps, S, with_m):  # type: ignore[no-untyped-def]
    """S (3, 4V): every point's slack s_v at y = (λ, m); without with_m, the λ part only (m = 0)."""
    npts = sets * ps
    for c in range(3):
        for k in range(npts):
            S[c, k] = 0.0
    for a in range(6):
        ya = y[a]
        for c in range(3):
            for k in range(npts):
                S[c, k] += rows[c, a, k] * ya
    if with_m:
        for j in range(sets):
            for v in range(ps):
                S[0, j * ps + v] += y[6 + j]


@nb.njit(cache=True)
def _upper(rows, lam, cap, sets, ps, S):  # type: ignore[no-untyped-def]
    """σ_K(−Gᵀλ) = Σ_j cap·max(0, max_v μ‖c_t,v‖ + c_n,v), with c_n = −r0·λ and μ c_t = (r1·λ, r2·λ);
    S (3, 4V) is scratch."""
    _slacks_one(rows, lam, sets, ps, S, False)
    total = 0.0
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            k = j * ps + v
            x = np.sqrt(S[1, k] * S[1, k] + S[2, k] * S[2, k]) - S[0, k]
            if not x <= best:  # a NaN propagates (and is then rejected), it is not skipped
                best = x
        total += cap * best
    return total


@intrinsic
def _sqrt(typingctx, x):  # type: ignore[no-untyped-def]
    """√x (float64), IEEE-rounded like np.sqrt; NaN for x < 0, without the C library's errno."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fn = builder.module.declare_intrinsic("llvm.sqrt", [llvm_ir.DoubleType()])
        return builder.call(fn, args)

    return types.float64(types.float64), codegen


@nb.njit(cache=True)
def dual_work(nv, nl=LANES):  # type: ignore[no-untyped-def]
    """Scratch for `dual_batch` (and `dual_one`) with V = nv points per jaw and nl lanes: per-point
    arrays (rows, 4V + 1, nl) (one unused point, see below), the scalings V, T and the directions
    E, ΔZ as tuples of (4V + 1, nl) rows, per-pair vectors (size, nl), per-lane scalars, and the
    one-pair scratch of a pair's start. Every array the non-aliasing kernels take is its own
    allocation (rows of one array would share its reference count), zeroed: a lane that never gets
    a pair computes on zeros, never on uninitialised memory."""
    npts = 4 * nv + 1  # one unused point: rows 4V × nl × 8 bytes apart (4 KB for V = 4, nl = 32) share cache sets
    return (np.zeros((NY, nl)), np.zeros((MAX_SETS, nl)), np.zeros((3, 6, npts, nl)), np.zeros((3, npts, nl)),
            np.zeros((3, npts, nl)),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl)), np.zeros((npts, nl))),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl)),
             np.zeros((npts, nl))),
            ((np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)),
             (np.zeros((MAX_SETS, nl)), np.zeros((MAX_SETS, nl)), np.zeros((MAX_SETS, nl)), np.zeros((MAX_SETS, nl)),
             np.zeros((MAX_SETS, nl)), np.zeros((MAX_SETS, nl)))),
            np.zeros((6, 6, nl)), np.zeros((6, 6, nl)), np.zeros((6, nl)), np.zeros((6, MAX_SETS, nl)),
            np.zeros((MAX_SETS, nl)), np.zeros((4, MAX_SETS, nl)), np.zeros((NY, nl)),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl))),
            np.zeros((MAX_SETS, nl)), np.zeros((3, npts, nl)),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl))),
            np.zeros((NY, nl)), np.zeros((MAX_SETS, nl)), np.zeros((NY, nl)), np.zeros((6, nl)), np.zeros((6, nl)),
            np.zeros((npts, nl)),
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)),
            np.zeros(nl, dtype=np.int64), np.zeros(nl, dtype=np.int64), np.zeros(12 * nv), np.zeros(6), np.zeros(6),
            np.zeros((3, 6, 4 * nv)), np.zeros((3, 4 * nv)), np.zeros(NY), np.zeros((6, nl)))


@nb.njit(cache=True, inline="always")
def _sym3(a00, a11, a22, a01, a02, a12, x0, x1, x2):  # type: ignore[no-untyped-def]
    """A x for the symmetric 3 × 3 A given by its entries 00, 11, 22, 01, 02, 12 (the packed rows
    of the scalings), summed in that order per row."""
    return (a00 * x0 + a01 * x1 + a02 * x2, a01 * x0 + a11 * x1 + a12 * x2, a02 * x0 + a12 * x1 + a22 * x2)


# --- the lockstep arithmetic: every function works on all lanes -------------------------------------------------

@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _slacks(rows, y, sets, ps, S, with_m, nl):  # type: ignore[no-untyped-def]
    """S (3, 4V, nl): every point's slack s_v = rows_vᵀλ + m_j e₀ at y = (λ, m) (NY, nl); without
    with_m, the λ part only (m = 0)."""
    npts = sets * ps
    for c in range(3):  # one pass: each entry summed in registers over a = 0..5, in that order, from 0
        for k in range(npts):
            for ln in range(nl):
                acc = 0.0
                acc += rows[c, 0, k, ln] * y[0, ln]
                acc += rows[c, 1, k, ln] * y[1, ln]
                acc += rows[c, 2, k, ln] * y[2, ln]
                acc += rows[c, 3, k, ln] * y[3, ln]
                acc += rows[c, 4, k, ln] * y[4, ln]
                acc += rows[c, 5, k, ln] * y[5, ln]
                S[c][k, ln] = acc
    if with_m:
        for j in range(sets):
            for v in range(ps):
                for ln in range(nl):
                    S[0][j * ps + v, ln] += y[6 + j, ln]


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _add_transpose(rows, X, Xm, sets, ps, out, nl):  # type: ignore[no-untyped-def]
    """out (NY, nl) += Mᵀ(X, Xm) for per-point 3-vectors X (3, 4V, nl) and per-set scalars Xm (sets,
    nl): the λ rows Σ_v rows_vᵀ X_v, the m rows Σ_{v ∈ j} X_v0 + Xm_j."""
    npts = sets * ps
    for a in range(6):
        for k in range(npts):
            for ln in range(nl):
                out[a, ln] += rows[0, a, k, ln] * X[0][k, ln] + rows[1, a, k, ln] * X[1][k, ln] + rows[2, a, k, ln] * X[2][k, ln]
    for j in range(sets):
        for ln in range(nl):
            out[6 + j, ln] += Xm[j, ln]
        for k in range(j * ps, (j + 1) * ps):
            for ln in range(nl):
                out[6 + j, ln] += X[0][k, ln]


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _scaling(S, Z, y, zm, sets, npts, V, T, lin, nl):  # type: ignore[no-untyped-def]
    """The Nesterov-Todd scaling of every cone pair, into the tuple T of 21 rows (4V, nl): for points,
    W = η(2 v vᵀ − J) (rows W_ROW:W_ROW + 6, the entries 00, 11, 22, 01, 02, 12) with v = w̄^½,
    w̄ = (s̄ + J z̄)/(2γ) the normalised scaling point, η = (sᵀJs / zᵀJz)^¼, so that W z = W⁻¹ s =
    Λ (rows LAM_ROW:+3); W⁻¹ = (2 Jv vᵀJ − J)/η (WI_ROW:+6), Q = W⁻² (Q_ROW:+6); for the sets'
    bounds (lin (4, sets, nl): W, W⁻¹, W⁻² and Λ) the scalar √(m/z_j). The tuple V (6 rows) holds
    v, η, 1/√(sᵀJs) and 1/√(zᵀJz) between the two loops. A NaN here can only spoil a step, which
    `dual_batch` treats as a stall."""
    for k in range(npts):
        for ln in range(nl):
            s0 = S[0][k, ln]
            s1 = S[1][k, ln]
            s2 = S[2][k, ln]
            z0 = Z[0][k, ln]
            z1 = Z[1][k, ln]
            z2 = Z[2][k, ln]
            ns = _sqrt(s0 * s0 - s1 * s1 - s2 * s2)
            nz = _sqrt(z0 * z0 - z1 * z1 - z2 * z2)
            ins = 1.0 / ns  # divisions are the slow vector operation: five a point, the rest multiply
            inz = 1.0 / nz
            ig = 1.0 / (2.0 * _sqrt(0.5 * (1.0 + (s0 * z0 + s1 * z1 + s2 * z2) * (ins * inz))))
            b0 = (s0 * ins + z0 * inz) * ig
            b1 = (s1 * ins - z1 * inz) * ig
            b2 = (s2 * ins - z2 * inz) * ig
            vn = 1.0 / _sqrt(2.0 * (b0 + 1.0))
            V[0][k, ln] = (b0 + 1.0) * vn
            V[1][k, ln] = b1 * vn
            V[2][k, ln] = b2 * vn
            V[3][k, ln] = _sqrt(ns * inz)
            V[4][k, ln] = ins
            V[5][k, ln] = inz
    for k in range(npts):
        for ln in range(nl):
            v0 = V[0][k, ln]
            v1 = V[1][k, ln]
            v2 = V[2][k, ln]
            eta = V[3][k, ln]
            w00 = eta * (2.0 * v0 * v0 - 1.0)
            w11 = eta * (2.0 * v1 * v1 + 1.0)
            w22 = eta * (2.0 * v2 * v2 + 1.0)
            w01 = eta * 2.0 * v0 * v1
            w02 = eta * 2.0 * v0 * v2
            w12 = eta * 2.0 * v1 * v2
            T[W_ROW + 0][k, ln] = w00
            T[W_ROW + 1][k, ln] = w11
            T[W_ROW + 2][k, ln] = w22
            T[W_ROW + 3][k, ln] = w01
            T[W_ROW + 4][k, ln] = w02
            T[W_ROW + 5][k, ln] = w12
            ie = 1.0 / eta
            i00 = (2.0 * v0 * v0 - 1.0) * ie
            i11 = (2.0 * v1 * v1 + 1.0) * ie
            i22 = (2.0 * v2 * v2 + 1.0) * ie
            i01 = -2.0 * v0 * v1 * ie
            i02 = -2.0 * v0 * v2 * ie
            i12 = 2.0 * v1 * v2 * ie
            T[WI_ROW + 0][k, ln] = i00
            T[WI_ROW + 1][k, ln] = i11
            T[WI_ROW + 2][k, ln] = i22
            T[WI_ROW + 3][k, ln] = i01
            T[WI_ROW + 4][k, ln] = i02
            T[WI_ROW + 5][k, ln] = i12
            T[Q_ROW + 0][k, ln] = i00 * i00 + i01 * i01 + i02 * i02
            T[Q_ROW + 1][k, ln] = i01 * i01 + i11 * i11 + i12 * i12
            T[Q_ROW + 2][k, ln] = i02 * i02 + i12 * i12 + i22 * i22
            T[Q_ROW + 3][k, ln] = i00 * i01 + i01 * i11 + i02 * i12
            T[Q_ROW + 4][k, ln] = i00 * i02 + i01 * i12 + i02 * i22
            T[Q_ROW + 5][k, ln] = i01 * i02 + i11 * i12 + i12 * i22
            lam0, lam1, lam2 = _sym3(w00, w11, w22, w01, w02, w12, Z[0][k, ln], Z[1][k, ln], Z[2][k, ln])
            T[LAM_ROW + 0][k, ln] = lam0
            T[LAM_ROW + 1][k, ln] = lam1
            T[LAM_ROW + 2][k, ln] = lam2
    for j in range(sets):
        for ln in range(nl):
            m = y[6 + j, ln]
            lin[0, j, ln] = _sqrt(m / zm[j, ln])
            lin[1, j, ln] = 1.0 / lin[0, j, ln]
            lin[2, j, ln] = zm[j, ln] / m
            lin[3, j, ln] = _sqrt(m * zm[j, ln])


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _cholesky(H, L, dinv, bad, nl):  # type: ignore[no-untyped-def]
    """`capacity._cholesky6` on every lane; bad[ln] = 1 where a pivot is not positive (that lane's
    L is then not a factor)."""
    for ln in range(nl):
        bad[ln] = 0
    for r in range(6):
        for c in range(r + 1):
            for ln in range(nl):
                L[r, c, ln] = H[r, c, ln]
            for k in range(c):
                for ln in range(nl):
                    L[r, c, ln] -= L[r, k, ln] * L[c, k, ln]
            if r == c:
                for ln in range(nl):
                    acc = L[r, r, ln]
                    if acc <= 0.0:
                        bad[ln] = 1
                    L[r, r, ln] = _sqrt(acc)
                    dinv[r, ln] = 1.0 / L[r, r, ln]
            else:
                for ln in range(nl):
                    L[r, c, ln] *= dinv[c, ln]


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _cholesky_solve(L, dinv, x, nl):  # type: ignore[no-untyped-def]
    """x (≥6, nl) ← (L Lᵀ)⁻¹ x on every lane, as `capacity._cholesky_solve6` in place."""
    for r in range(6):
        for k in range(r):
            for ln in range(nl):
                x[r, ln] -= L[r, k, ln] * x[k, ln]
        for ln in range(nl):
            x[r, ln] *= dinv[r, ln]
    for r in range(5, -1, -1):
        for k in range(r + 1, 6):
            for ln in range(nl):
                x[r, ln] -= L[k, r, ln] * x[k, ln]
        for ln in range(nl):
            x[r, ln] *= dinv[r, ln]


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _factor(rows, T, lin, sets, ps, Hp, Bt, H, L, dinv, B, D, scale, wsol, w_unit, wx, bad, nl):  # type: ignore[no-untyped-def]
    """Sum Mᵀ W⁻² M: its λλ block into H (6, 6, nl), the λ-m columns into B (6, sets, nl) and the
    diagonal m block into D (sets, nl); factor the equilibrated Schur complement H − B D⁻¹ Bᵀ (L,
    dinv, with the equilibration in `scale`) and leave its solve with ŵ in wsol; wx (nl) = ŵᵀ wsol,
    or −1 where the complement is singular. Hp (21 rows of nl) and Bt (6 rows of (sets, nl)) are
    the sums' scratch, bad (nl) the factor's."""
    # one pass over the points: W⁻² r (3 × 6) of each point in registers, summed into the 21 entries of the λλ
    # block (Hp), the λ-m columns (Bt) and the m diagonal (D), point by point
    for t in range(21):
        for ln in range(nl):
            Hp[t][ln] = 0.0
    for j in range(sets):
        for ln in range(nl):
            D[j, ln] = lin[2, j, ln]
        for b in range(6):
            for ln in range(nl):
                Bt[b][j, ln] = 0.0
        for k in range(j * ps, (j + 1) * ps):
            for ln in range(nl):
                q00 = T[Q_ROW + 0][k, ln]
                q11 = T[Q_ROW + 1][k, ln]
                q22 = T[Q_ROW + 2][k, ln]
                q01 = T[Q_ROW + 3][k, ln]
                q02 = T[Q_ROW + 4][k, ln]
                q12 = T[Q_ROW + 5][k, ln]
                r00 = rows[0, 0, k, ln]
                r10 = rows[1, 0, k, ln]
                r20 = rows[2, 0, k, ln]
                p00, p10, p20 = _sym3(q00, q11, q22, q01, q02, q12, r00, r10, r20)
                r01 = rows[0, 1, k, ln]
                r11 = rows[1, 1, k, ln]
                r21 = rows[2, 1, k, ln]
                p01, p11, p21 = _sym3(q00, q11, q22, q01, q02, q12, r01, r11, r21)
                r02 = rows[0, 2, k, ln]
                r12 = rows[1, 2, k, ln]
                r22 = rows[2, 2, k, ln]
                p02, p12, p22 = _sym3(q00, q11, q22, q01, q02, q12, r02, r12, r22)
                r03 = rows[0, 3, k, ln]
                r13 = rows[1, 3, k, ln]
                r23 = rows[2, 3, k, ln]
                p03, p13, p23 = _sym3(q00, q11, q22, q01, q02, q12, r03, r13, r23)
                r04 = rows[0, 4, k, ln]
                r14 = rows[1, 4, k, ln]
                r24 = rows[2, 4, k, ln]
                p04, p14, p24 = _sym3(q00, q11, q22, q01, q02, q12, r04, r14, r24)
                r05 = rows[0, 5, k, ln]
                r15 = rows[1, 5, k, ln]
                r25 = rows[2, 5, k, ln]
                p05, p15, p25 = _sym3(q00, q11, q22, q01, q02, q12, r05, r15, r25)
                Hp[0][ln] += r00 * p00 + r10 * p10 + r20 * p20
                Hp[1][ln] += r01 * p00 + r11 * p10 + r21 * p20
                Hp[2][ln] += r01 * p01 + r11 * p11 + r21 * p21
                Hp[3][ln] += r02 * p00 + r12 * p10 + r22 * p20
                Hp[4][ln] += r02 * p01 + r12 * p11 + r22 * p21
                Hp[5][ln] += r02 * p02 + r12 * p12 + r22 * p22
                Hp[6][ln] += r03 * p00 + r13 * p10 + r23 * p20
                Hp[7][ln] += r03 * p01 + r13 * p11 + r23 * p21
                Hp[8][ln] += r03 * p02 + r13 * p12 + r23 * p22
                Hp[9][ln] += r03 * p03 + r13 * p13 + r23 * p23
                Hp[10][ln] += r04 * p00 + r14 * p10 + r24 * p20
                Hp[11][ln] += r04 * p01 + r14 * p11 + r24 * p21
                Hp[12][ln] += r04 * p02 + r14 * p12 + r24 * p22
                Hp[13][ln] += r04 * p03 + r14 * p13 + r24 * p23
                Hp[14][ln] += r04 * p04 + r14 * p14 + r24 * p24
                Hp[15][ln] += r05 * p00 + r15 * p10 + r25 * p20
                Hp[16][ln] += r05 * p01 + r15 * p11 + r25 * p21
                Hp[17][ln] += r05 * p02 + r15 * p12 + r25 * p22
                Hp[18][ln] += r05 * p03 + r15 * p13 + r25 * p23
                Hp[19][ln] += r05 * p04 + r15 * p14 + r25 * p24
                Hp[20][ln] += r05 * p05 + r15 * p15 + r25 * p25
                Bt[0][j, ln] += p00
                Bt[1][j, ln] += p01
                Bt[2][j, ln] += p02
                Bt[3][j, ln] += p03
                Bt[4][j, ln] += p04
                Bt[5][j, ln] += p05
                D[j, ln] += q00
    for a in range(6):
        for b in range(a + 1):
            t = a * (a + 1) // 2 + b
            for ln in range(nl):
                H[a, b, ln] = Hp[t][ln]
    for b in range(6):
        for j in range(sets):
            for ln in range(nl):
                B[b, j, ln] = Bt[b][j, ln]
    for a in range(6):
        for b in range(a + 1):
            for j in range(sets):
                for ln in range(nl):
                    H[a, b, ln] -= B[a, j, ln] * B[b, j, ln] / D[j, ln]
    for a in range(6):
        for ln in range(nl):
            h = H[a, a, ln]
            scale[a, ln] = 1.0 / _sqrt(h) if h > 0.0 else 1.0
    for a in range(6):
        for b in range(a + 1):
            for ln in range(nl):
                H[a, b, ln] *= scale[a, ln] * scale[b, ln]
    _cholesky(H, L, dinv, bad, nl)
    for ln in range(nl):
        if bad[ln]:  # rank(G) < 6: λ has a direction no point sees, a tiny ridge fixes it
            for a in range(6):
                H[a, a, ln] += 1e-12
            bad[ln] = 0 if _cholesky6(H[:, :, ln], L[:, :, ln], dinv[:, ln]) else 1
    for a in range(6):
        for ln in range(nl):
            wsol[a, ln] = w_unit[a] * scale[a, ln]
    _cholesky_solve(L, dinv, wsol, nl)
    for ln in range(nl):
        wx[ln] = 0.0
    for a in range(6):
        for ln in range(nl):
            wsol[a, ln] *= scale[a, ln]
            wx[ln] += w_unit[a] * wsol[a, ln]
    for ln in range(nl):
        if bad[ln]:
            wx[ln] = -1.0


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm, dnu,  # type: ignore[no-untyped-def]
               g_given, nl):
    """The step for the scaled complementarity right-hand side, given as E = W⁻¹ d̃ (3 rows of
    (4V, nl)) and Em (sets, nl): solves Mᵀ W⁻² M Δy + (ŵ, 0) Δν = g = rd + Mᵀ E, ŵᵀΔλ = 0 (g
    (NY, nl) is formed here unless g_given), and fills Δy = (Δλ, Δm) (NY, nl), ΔS = M Δy and ΔZ =
    E − W⁻² ΔS (3 rows of (4V, nl)), ΔZm (sets, nl) and Δν (nl)."""
    npts = sets * ps
    if not g_given:
        for a in range(6 + sets):
            for ln in range(nl):
                g[a, ln] = rd[a, ln]
        _add_transpose(rows, E, Em, sets, ps, g, nl)
    for a in range(6):
        for ln in range(nl):
            dy[a, ln] = g[a, ln]
        for j in range(sets):
            for ln in range(nl):
                dy[a, ln] -= B[a, j, ln] * g[6 + j, ln] / D[j, ln]
        for ln in range(nl):
            dy[a, ln] *= scale[a, ln]
    _cholesky_solve(L, dinv, dy, nl)
    for ln in range(nl):
        dnu[ln] = 0.0
    for a in range(6):
        for ln in range(nl):
            dy[a, ln] *= scale[a, ln]
            dnu[ln] += w_unit[a] * dy[a, ln]
    for ln in range(nl):
        dnu[ln] /= wx[ln]
    for a in range(6):
        for ln in range(nl):
            dy[a, ln] -= dnu[ln] * wsol[a, ln]
    for j in range(sets):
        for ln in range(nl):
            dy[6 + j, ln] = g[6 + j, ln]
        for b in range(6):
            for ln in range(nl):
                dy[6 + j, ln] -= B[b, j, ln] * dy[b, ln]
        for ln in range(nl):
            dy[6 + j, ln] /= D[j, ln]
            dZm[j, ln] = Em[j, ln] - lin[2, j, ln] * dy[6 + j, ln]
    _slacks(rows, dy, sets, ps, dS, True, nl)
    for k in range(npts):
        for ln in range(nl):
            q0, q1, q2 = _sym3(T[Q_ROW + 0][k, ln], T[Q_ROW + 1][k, ln], T[Q_ROW + 2][k, ln], T[Q_ROW + 3][k, ln],
                               T[Q_ROW + 4][k, ln], T[Q_ROW + 5][k, ln], dS[0][k, ln], dS[1][k, ln], dS[2][k, ln])
            dZ[0][k, ln] = E[0][k, ln] - q0
            dZ[1][k, ln] = E[1][k, ln] - q1
            dZ[2][k, ln] = E[2][k, ln] - q2


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _cone_inverse_step(X, rnorm, dX, npts, out, inv, nl):  # type: ignore[no-untyped-def]
    """inv (nl) = max(inv, max_k 1/α_k) over the points' cones, inv starting at 0: α_k the step
    from X[:, k] along dX[:, k] to its cone's boundary (`_max_step`), with rnorm (4V, nl) =
    1/√(xᵀJx) (`_scaling`); out (4V, nl) is scratch."""
    for k in range(npts):
        for ln in range(nl):
            x0 = X[0][k, ln]
            x1 = X[1][k, ln]
            x2 = X[2][k, ln]
            d0 = dX[0][k, ln]
            d1 = dX[1][k, ln]
            d2 = dX[2][k, ln]
            rn = rnorm[k, ln]
            b0 = x0 * rn
            b1 = x1 * rn
            b2 = x2 * rn
            xd = b0 * d0 - b1 * d1 - b2 * d2
            fct = (xd + d0) / (b0 + 1.0)
            r1 = (d1 - fct * b1) * rn
            r2 = (d2 - fct * b2) * rn
            out[k, ln] = _sqrt(r1 * r1 + r2 * r2) - xd * rn
    for k in range(npts):
        for ln in range(nl):
            if out[k, ln] > inv[ln]:
                inv[ln] = out[k, ln]


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl):  # type: ignore[no-untyped-def]
    """step (nl) = the largest α with s + αΔs and z + αΔz in their cones (both strictly inside;
    about 1e300 when unbounded): for x ∈ int Q³ the boundary is at 1/max(0, ‖ρ₁‖ − ρ₀), ρ =
    P(x^(−½)) d (P the quadratic representation) in the normalised frame of x (ECOS's formula);
    V from `_scaling`; out, inv, inv2 are scratch."""
    for ln in range(nl):
        inv[ln] = 0.0
        inv2[ln] = 0.0
    _cone_inverse_step(S, V[4], dS, npts, out, inv, nl)
    _cone_inverse_step(Z, V[5], dZ, npts, out, inv2, nl)
    for ln in range(nl):
        inv[ln] = max(inv[ln], inv2[ln])
    for j in range(sets):
        for ln in range(nl):
            inv[ln] = max(inv[ln], -dy[6 + j, ln] / y[6 + j, ln])
            inv[ln] = max(inv[ln], -dZm[j, ln] / zm[j, ln])
    for ln in range(nl):
        step[ln] = 1.0 / max(inv[ln], 1e-300)


@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, smu, sets, npts, E, Em, nl):  # type: ignore[no-untyped-def]
    """Mehrotra's combined right-hand side from the affine step (ΔS, ΔZ) and σμ (smu (nl)): d̃ = −Λ +
    Λ⧹(σμe − (W⁻¹ΔS)∘(WΔZ)) (∘ the Jordan product of Q³, ⧹ its inverse), returned as E = W⁻¹ d̃ =
    −z + W⁻¹(Λ⧹…) (3 rows of (4V, nl)) and Em (sets, nl)."""
    for k in range(npts):
        for ln in range(nl):
            a0, a1, a2 = _sym3(T[WI_ROW + 0][k, ln], T[WI_ROW + 1][k, ln], T[WI_ROW + 2][k, ln], T[WI_ROW + 3][k, ln],
                               T[WI_ROW + 4][k, ln], T[WI_ROW + 5][k, ln], dS[0][k, ln], dS[1][k, ln], dS[2][k, ln])
            b0, b1, b2 = _sym3(T[W_ROW + 0][k, ln], T[W_ROW + 1][k, ln], T[W_ROW + 2][k, ln], T[W_ROW + 3][k, ln],
                               T[W_ROW + 4][k, ln], T[W_ROW + 5][k, ln], dZ[0][k, ln], dZ[1][k, ln], dZ[2][k, ln])
            t0 = smu[ln] - (a0 * b0 + a1 * b1 + a2 * b2)
            t1 = -(a0 * b1 + b0 * a1)
            t2 = -(a0 * b2 + b0 * a2)
            l0 = T[LAM_ROW + 0][k, ln]
            l1 = T[LAM_ROW + 1][k, ln]
            l2 = T[LAM_ROW + 2][k, ln]
            u0 = (l0 * t0 - l1 * t1 - l2 * t2) / (l0 * l0 - l1 * l1 - l2 * l2)
            il0 = 1.0 / l0
            u1 = (t1 - u0 * l1) * il0
            u2 = (t2 - u0 * l2) * il0
            E[0][k, ln] = -Z[0][k, ln] + T[WI_ROW + 0][k, ln] * u0 + T[WI_ROW + 3][k, ln] * u1 + T[WI_ROW + 4][k, ln] * u2
            E[1][k, ln] = -Z[1][k, ln] + T[WI_ROW + 3][k, ln] * u0 + T[WI_ROW + 1][k, ln] * u1 + T[WI_ROW + 5][k, ln] * u2
            E[2][k, ln] = -Z[2][k, ln] + T[WI_ROW + 4][k, ln] * u0 + T[WI_ROW + 5][k, ln] * u1 + T[WI_ROW + 2][k, ln] * u2
    for j in range(sets):
        for ln in range(nl):
            ab = (dy[6 + j, ln] * lin[1, j, ln]) * (lin[0, j, ln] * dZm[j, ln])
            Em[j, ln] = -zm[j, ln] + lin[1, j, ln] * (smu[ln] - ab) / lin[3, j, ln]


# --- one lane's bookkeeping: scalar, strided along the lane axis ------------------------------------------------

@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _bound(rows, y, wl, cap, sets, ps, lam, S, best, bound, nl):  # type: ignore[no-untyped-def]
    """bound (nl) = σ_K(−Gᵀλ) (as `_upper`, in the same order) at λ = y[:6]/wl, into lam (6, nl), on
    every lane; S (3, 4V, nl) and best (nl) are scratch."""
    for a in range(6):
        for ln in range(nl):
            lam[a, ln] = y[a, ln] / wl[ln]
    _slacks(rows, lam, sets, ps, S, False, nl)
    for ln in range(nl):
        bound[ln] = 0.0
    for j in range(sets):
        for ln in range(nl):
            best[ln] = 0.0
        for v in range(ps):
            k = j * ps + v
            for ln in range(nl):
                x = _sqrt(S[1][k, ln] * S[1][k, ln] + S[2][k, ln] * S[2][k, ln]) - S[0][k, ln]
                if not x <= best[ln]:  # a NaN propagates (and is then rejected), it is not skipped
                    best[ln] = x
        for ln in range(nl):
            bound[ln] += cap * best[ln]


@nb.njit(cache=True, inline="always")
def _closed(lower, upper, rtol, atol):  # type: ignore[no-untyped-def]
    """Whether the bracket [lower, upper] is within rtol·upper + atol; never for an infinite upper end
    (inf − lower ≤ rtol·inf would say so)."""
    return np.isfinite(upper) and upper - lower <= rtol * upper + atol


@nb.njit(cache=True, inline="always")
def _held_one(G, Z, mu, cap, sets, ps, w_unit, lam_best, f, wr, ln):  # type: ignore[no-untyped-def]
    """The load lane ln's forces hold, or −1 when it is not certified: f_v = (−μ z_v1, −μ z_v2, z_v0)
    in f (12V,), projected into K (a point outside its cone put onto it, a set over its cap scaled
    into it; the balance check below is what certifies), s = −ŵᵀG f/‖ŵ‖², kept when
    ‖λ_best‖·‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s; wr (6,) ends as G f."""
    for j in range(sets):
        zsum = 0.0
        for v in range(ps):
            zsum += Z[0][j * ps + v, ln]
        scale = (1.0 - 1e-15) * cap / zsum if zsum > cap else 1.0
        for v in range(ps):
            k = j * ps + v
            z0 = Z[0][k, ln]
            z1 = Z[1][k, ln]
            z2 = Z[2][k, ln]
            if not z0 > 0.0:
                return -1.0
            zt = np.sqrt(z1 * z1 + z2 * z2)
            if zt >= z0:
                z1 *= (1.0 - 1e-15) * z0 / zt
                z2 *= (1.0 - 1e-15) * z0 / zt
            o = 3 * k
            f[o] = -mu * z1 * scale
            f[o + 1] = -mu * z2 * scale
            f[o + 2] = z0 * scale
    for a in range(6):  # wr = G f
        wr[a] = 0.0
    add_wrench(G, f, wr)
    wn2 = 0.0
    s = 0.0
    for a in range(6):
        s -= w_unit[a] * wr[a]
        wn2 += w_unit[a] * w_unit[a]
    s /= wn2
    res2 = 0.0
    lam2 = 0.0
    for a in range(6):
        r = wr[a] + s * w_unit[a]
        res2 += r * r
        lam2 += lam_best[a] * lam_best[a]
    if s > 0.0 and np.sqrt(res2 * lam2) <= FEASIBILITY_RTOL * s:
        return s
    return -1.0


@nb.njit(cache=True, inline="always")  # into dual_batch's loop: called once a pair
def _start(G, w_unit, wn2, mu, cap, sets, ps, atol, rows1, S1, y1, rows, y, zm, Z, nu, ln, lam_best):  # type: ignore[no-untyped-def]
    """Put a pair on lane ln: its rows and the start, computed on the one-pair scratch rows1 (3, 6,
    4V), S1 (3, 4V), y1 (NY,), then copied onto the lane. The start is strictly feasible in (λ, m):
    λ = ŵ/‖ŵ‖², each bound above its set's largest point value by half the largest of them; z is
    pure normal forces that fill each cap with its bound's multiplier. Returns σ_K(−Gᵀλ) at that λ
    (lam_best (6,) gets it); the caller retires the pair at once when that is ≤ atol (or when
    max_iter ≤ 0)."""
    npts = sets * ps
    _rows(G, mu, npts, rows1)
    for a in range(6):
        y1[a] = w_unit[a] / wn2
        lam_best[a] = y1[a]
    upper = _upper(rows1, y1, cap, sets, ps, S1)
    if upper <= atol:
        return upper
    top = 0.0  # S1 holds the slacks' λ part at y1 (from `_upper`)
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            k = j * ps + v
            best = max(best, np.sqrt(S1[1, k] * S1[1, k] + S1[2, k] * S1[2, k]) - S1[0, k])
        y1[6 + j] = best
        top = max(top, best)
    for j in range(sets):
        y1[6 + j] += 0.5 * top + 1e-9
    fill = cap / (ps + 1)
    n0 = 0.0  # the normal rows' sums Σ_k rows1[0, a, k]·fill, each in point order, side by side
    n1 = 0.0
    n2 = 0.0
    n3 = 0.0
    n4 = 0.0
    n5 = 0.0
    for k in range(npts):
        n0 += rows1[0, 0, k] * fill
        n1 += rows1[0, 1, k] * fill
        n2 += rows1[0, 2, k] * fill
        n3 += rows1[0, 3, k] * fill
        n4 += rows1[0, 4, k] * fill
        n5 += rows1[0, 5, k] * fill
    acc_nu = 0.0
    acc_nu += w_unit[0] * n0
    acc_nu += w_unit[1] * n1
    acc_nu += w_unit[2] * n2
    acc_nu += w_unit[3] * n3
    acc_nu += w_unit[4] * n4
    acc_nu += w_unit[5] * n5
    nu[ln] = acc_nu / wn2
    for c in range(3):
        for a in range(6):
            for k in range(npts):
                rows[c, a, k, ln] = rows1[c, a, k]
    for a in range(6 + sets):
        y[a, ln] = y1[a]
    for k in range(npts):
        Z[0][k, ln] = fill
        Z[1][k, ln] = 0.0
        Z[2][k, ln] = 0.0
    for j in range(sets):
        zm[j, ln] = fill
    return upper


# No fast-math anywhere here: with it, a process that compiles these kernels and one that loads them from
# numba's cache got k* apart by up to 6e-10, and a seed must give identical results.
@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def dual_batch(Gs, count, w_unit, mu, fmax, mode, rtol, atol, max_iter, stop_at, work, x_best, lam_best, lower_out,  # type: ignore[no-untyped-def]
               upper_out, settled_out, iterations_out):
    """The k* bracket of pairs q < count with grasp maps Gs (≥count, 6, 12V), force limit "normal"
    or "gripper", their lane count at a time (`work` from `dual_work`): (lower, upper, settled,
    iterations) into lower_out, upper_out, settled_out, iterations_out (≥count,), the certified
    primal point (f, s) into x_best (≥count, 12V + 1) (lower = min(s, upper)) and the dual λ into
    lam_best (≥count, 6), as `dual_one` describes. The arrays must not overlap (the kernel is
    compiled with its arguments declared non-aliasing)."""
    (y, zm, rows, S, Z, V, T, (Hp, Bt), H, L, dinv, B, D, lin, rd, E, Em, dS, dZ, dy, dZm, g, scale, wsol, out,
     lane, it, bad, f, wr, lam, rows1, S1, y1, lamv) = work
    nl = y.shape[1]
    n = Gs.shape[2]
    npts = n // 3
    if npts >= rows.shape[2] or f.shape[0] != n:
        raise ValueError("dual_batch: the work arrays are for another number of patch points")
    if mode == NORM:  # the per-point ball limit has another support function: not this method's
        for q in range(count):
            for jj in range(n + 1):
                x_best[q, jj] = 0.0
            for a in range(6):
                lam_best[q, a] = 0.0
            lower_out[q] = 0.0
            upper_out[q] = np.inf
            settled_out[q] = False
            iterations_out[q] = 0
        return
    sets, ps = force_sets(mode, npts)
    cap = set_cap(fmax, mode)
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    # per-lane scalars (the arrays of `lane`): ν, the bracket, the duality measure, ŵᵀ(Schur⁻¹ ŵ), Δν, the step and the
    # inverse steps of the two cone sets, σμ and the step's probe (sᵀz after the predictor, then a finiteness sum)
    nu, upper, lower, gap, wx, dnu, step, inv, inv2, smu, probe, wl, bound, near = lane
    # (wl, bound, near: ŵᵀλ, σ_K(−Gᵀλ/ŵᵀλ), and whether that is wanted, 1.0)
    lane_pair = np.full(nl, -1, dtype=np.int64)  # −1: the lane is free
    next_q = 0
    while True:
        # the next pairs that need iterations onto the free lanes, in lane order (pairs settled at their start, and
        # every pair when max_iter ≤ 0, are retired on the way); here in the kernel's body, not a call: a call passes
        # every array field by field
        active = 0
        for ln in range(nl):
            while lane_pair[ln] < 0 and next_q < count:
                q = next_q
                next_q += 1
                for jj in range(n + 1):
                    x_best[q, jj] = 0.0
                hi = _start(Gs[q], w_unit, wn2, mu, cap, sets, ps, atol, rows1, S1, y1, rows, y, zm, Z, nu, ln,
                            lam_best[q])
                if hi <= atol or max_iter <= 0:  # no set pushes against ŵ enough to matter: k* ≤ atol
                    lower_out[q] = 0.0
                    upper_out[q] = hi
                    settled_out[q] = hi <= atol or _closed(0.0, hi, rtol, atol)
                    iterations_out[q] = 0
                    continue
                upper[ln] = hi
                lower[ln] = 0.0
                it[ln] = 0
                lane_pair[ln] = q
            if lane_pair[ln] >= 0:
                active += 1
        if active == 0:
            break
        _slacks(rows, y, sets, ps, S, True, nl)
        # the residual Mᵀz − c − ν(ŵ, 0) (the forces' balance G f − νŵ and each set's Σ f_n + z_j − cap) and the
        # duality measure sᵀz / (points + sets)
        for a in range(6):
            for ln in range(nl):
                rd[a, ln] = -w_unit[a] * nu[ln]
        for ln in range(nl):
            gap[ln] = 0.0
        for j in range(sets):
            for ln in range(nl):
                rd[6 + j, ln] = -cap
                gap[ln] += y[6 + j, ln] * zm[j, ln]
        _add_transpose(rows, Z, zm, sets, ps, rd, nl)
        for k in range(npts):
            for ln in range(nl):
                gap[ln] += S[0][k, ln] * Z[0][k, ln] + S[1][k, ln] * Z[1][k, ln] + S[2][k, ln] * Z[2][k, ln]
        for ln in range(nl):
            gap[ln] /= npts + sets
        _scaling(S, Z, y, zm, sets, npts, V, T, lin, nl)
        _factor(rows, T, lin, sets, ps, Hp, Bt, H, L, dinv, B, D, scale, wsol, w_unit, wx, bad, nl)
        # predictor: E = −z, g = −c − (ŵ, 0) ν
        for c in range(3):
            for k in range(npts):
                for ln in range(nl):
                    E[c][k, ln] = -Z[c][k, ln]
        for a in range(6):
            for ln in range(nl):
                g[a, ln] = -w_unit[a] * nu[ln]
        for j in range(sets):
            for ln in range(nl):
                Em[j, ln] = -zm[j, ln]
                g[6 + j, ln] = -cap
        _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm, dnu,
                   True, nl)
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl)
        for ln in range(nl):
            step[ln] = min(1.0, step[ln])
        for ln in range(nl):
            probe[ln] = 0.0  # here: sᵀz after that step
        for c in range(3):
            for k in range(npts):
                for ln in range(nl):
                    probe[ln] += (S[c][k, ln] + step[ln] * dS[c][k, ln]) * (Z[c][k, ln] + step[ln] * dZ[c][k, ln])
        for j in range(sets):
            for ln in range(nl):
                probe[ln] += (y[6 + j, ln] + step[ln] * dy[6 + j, ln]) * (zm[j, ln] + step[ln] * dZm[j, ln])
        for ln in range(nl):
            rho = max(0.0, min(1.0, probe[ln] / (gap[ln] * (npts + sets))))
            smu[ln] = rho * rho * rho * gap[ln]
        _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, smu, sets, npts, E, Em, nl)
        _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm, dnu,
                   False, nl)
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl)
        for ln in range(nl):
            step[ln] = min(1.0, STEP_FRACTION * step[ln])
        for ln in range(nl):
            probe[ln] = dnu[ln] + step[ln]
        for a in range(6 + sets):
            for ln in range(nl):
                probe[ln] += dy[a, ln]
        for c in range(3):
            for k in range(npts):
                for ln in range(nl):
                    probe[ln] += dZ[c][k, ln]
        # the step, on every lane (one that stalled is retired below, before its state is read again)
        for a in range(6 + sets):
            for ln in range(nl):
                y[a, ln] += step[ln] * dy[a, ln]
        for j in range(sets):
            for ln in range(nl):
                zm[j, ln] += step[ln] * dZm[j, ln]
        for c in range(3):
            for k in range(npts):
                for ln in range(nl):
                    Z[c][k, ln] += step[ln] * dZ[c][k, ln]
        for ln in range(nl):
            nu[ln] += step[ln] * dnu[ln]
        # the certificates' upper end σ_K(−Gᵀλ) at λ = y/ŵᵀy on the lanes that want it: once the bounds' own objective
        # Σ cap·m_j comes within CLOSE_FACTOR tolerances of the forces' estimate −ν, always when deciding a load
        wanted = False
        for ln in range(nl):
            objective = 0.0
            for j in range(sets):
                objective += cap * y[6 + j, ln]
            w_l = 0.0
            for a in range(6):
                w_l += w_unit[a] * y[a, ln]
            wl[ln] = w_l
            close = stop_at >= 0.0 or objective + nu[ln] <= CLOSE_FACTOR * (rtol * objective + atol)
            near[ln] = 1.0 if lane_pair[ln] >= 0 and close and w_l > 0.0 and np.isfinite(w_l) else 0.0
            wanted = wanted or near[ln] > 0.0
        if wanted:
            _bound(rows, y, wl, cap, sets, ps, lamv, S, inv, bound, nl)
        # each lane's bookkeeping
        for ln in range(nl):
            q = lane_pair[ln]
            if q < 0:
                continue
            it[ln] += 1
            done = False
            if not (wx[ln] > 0.0 and step[ln] > MIN_STEP and np.isfinite(probe[ln])):
                done = True  # a singular complement or a stalled step (a NaN or inf anywhere in the direction)
                # its bracket is the one before this iteration's step
                lower_out[q] = min(lower[ln], upper[ln])
                upper_out[q] = upper[ln]
                settled_out[q] = _closed(lower[ln], upper[ln], rtol, atol)
            else:
                if near[ln] > 0.0 and bound[ln] < upper[ln]:
                    upper[ln] = bound[ln]
                    for a in range(6):
                        lam_best[q, a] = lamv[a, ln]
                tol = rtol * upper[ln] + atol
                if upper[ln] + nu[ln] <= tol or (stop_at >= 0.0 and -nu[ln] > stop_at):
                    s = _held_one(Gs[q], Z, mu, cap, sets, ps, w_unit, lam_best[q], f, wr, ln)
                    if s > lower[ln]:
                        lower[ln] = s
                        for jj in range(n):
                            x_best[q, jj] = f[jj]
                        x_best[q, n] = s
                if np.isfinite(upper[ln]) and (upper[ln] - lower[ln] <= tol or upper[ln] <= 0.0):
                    done = True
                    settled_out[q] = True
                elif stop_at >= 0.0 and (lower[ln] > stop_at or upper[ln] < stop_at):
                    done = True
                    settled_out[q] = False
                elif it[ln] >= max_iter:
                    done = True
                    settled_out[q] = _closed(lower[ln], upper[ln], rtol, atol)
                if done:
                    lower_out[q] = min(lower[ln], upper[ln])
                    upper_out[q] = upper[ln]
            if done:
                iterations_out[q] = it[ln]
                lane_pair[ln] = -1  # the next pair comes at the top of the loop


@nb.njit(cache=True)
def dual_one(G, w_unit, mu, fmax, mode, rtol, atol, max_iter, work, x_best, lam_best, stop_at=-1.0):  # type: ignore[no-untyped-def]
    """(lower, upper, settled, iterations) for one pair, G (6, 12V), force limit "normal" or
    "gripper"; `work` from `dual_work`. x_best (12V + 1,) ends as the certified primal point
    (f, s), the returned lower = min(s, upper), and lam_best (6,) as the dual λ (λᵀŵ = 1 up to
    rounding) with σ_K(−Gᵀλ) = upper, as in `capacity.capacity_one`; a pair that holds nothing may
    leave ‖λ‖ large (its dual's minimum at infinity). With stop_at ≥ 0 the method stops as soon as
    the bracket excludes stop_at. The same arithmetic as `dual_batch`, which it runs on one lane."""
    n = G.shape[1]
    Gs = np.empty((1, 6, n))
    Gs[0] = G
    xb = np.empty((1, n + 1))
    lb = np.empty((1, 6))
    lower = np.empty(1)
    upper = np.empty(1)
    settled = np.zeros(1, dtype=np.bool_)
    iterations = np.zeros(1, dtype=np.int64)
    dual_batch(Gs, 1, w_unit, mu, fmax, mode, rtol, atol, max_iter, stop_at, work, xb, lb, lower, upper, settled,
               iterations)
    x_best[:] = xb[0]
    lam_best[:] = lb[0]
    return lower[0], upper[0], settled[0], iterations[0]
