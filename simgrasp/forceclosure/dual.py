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
two sides step apart, as LP interior-point codes do: y = (λ, m) goes STEP_FRACTION of the way to
the boundary of the slacks' cones (s, m ≥ 0), and (z, ν) that share of the way to the boundary of
z's, each at most 1. Mehrotra's σ and the stall test use the shorter of the two. The start is
strictly feasible in (λ, m) (λ = ŵ/‖ŵ‖², each bound above its set's largest point value) and keeps
ŵᵀλ = 1 and s = M y (up to rounding) whatever y's step; z starts at pure normal forces that fill
each cap, so only the force balance starts unequal, and each step reduces its residual by the
factor 1 − α_z (z's step). On the drill's pairs the separate steps take 5.10 iterations a pair
where one common step took 5.48 (the forces' side, which the lower certificate waits for, is
seldom the one that blocks); about five iterations settle a pair to 1e-3.

**The jaws' form.** Every point of a jaw has its jaw's contact frame R_i (`kernels.patch_grasp_map`),
so G_v = [R_i; [a_v]× R_i] and G_vᵀλ = u + t × ã_v with u = R_iᵀλ_f and t = R_iᵀλ_τ once a jaw
and ã_v = R_iᵀ a_v the point's lever arm in its jaw's frame. The lanes hold each jaw's frame (9
numbers) and each point's arm (3) instead of the 18 entries of its rows of M: a point's slacks
cost six products, Mᵀ's sums run in the jaw's frame and are turned once, and the Schur sums are
summed per jaw in its frame ([A, Cᵀ; C, C [ã]×ᵀ] with A = Pᵀ W⁻² P, C = [ã]× A) and turned once
(`_factor`). G itself is never formed: `dual_batch` takes each pair's patch points, centre of mass
and jaw frames, and `_start` and `_held_one` make G's entries on the way with the products
`kernels.patch_grasp_map` would, so a pair's arithmetic is what it would be from G. `dual_one`
takes a G and reads it in this form (`jaws_of`); a G without that structure (a point whose force
rows are not its jaw's frame, a NaN there) is refused, for the primal method.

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
arrays, indexed with constants only (a loop over a tuple's rows indexes it at run time, element by
element, through a jump table, and does not vectorise: such loops are written out row by row), and the kernel's array arguments are declared non-aliasing (`fileio.noalias.NoAliasCompiler`), so
LLVM needs no run-time overlap checks; square roots use the `llvm.sqrt` intrinsic (`_sqrt`,
correctly rounded like the C library's but without errno), so loops holding one vectorise.
`dual_one` is the same method for one pair.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir as llvm_ir
from numba.core import types
from numba.extending import intrinsic

from simgrasp.fileio.jit import njit
from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL, _cholesky6, _cholesky_solve6
from simgrasp.forceclosure.kernels import NORM, force_sets, lever_arm, patch_add_wrench, set_cap, torque_column
from simgrasp.fileio.noalias import NoAliasCompiler

STEP_FRACTION = 0.98  # of each side's step to its cones' boundary (0.99: 5.12 iterations on the drill, 0.97: 5.14)
MIN_STEP = 1e-10  # a shorter step is a stall: the pair goes to the primal method
CLOSE_FACTOR = 10.0  # σ_K(−Gᵀλ) is evaluated once the method's own gap is within this many tolerances
MAX_SETS = 4  # the force sets a pair has at most (four jaws)
NY = 6 + MAX_SETS  # unknowns at most: λ and one bound per set
W_ROW, WI_ROW, Q_ROW, LAM_ROW = 0, 6, 12, 18  # the rows of W, W⁻¹, W⁻² and Λ in the scaling tuple T (21 rows)
LANES = 32  # pairs in lockstep: each lane loop is then eight 4-wide vector steps


@intrinsic
def _sqrt(typingctx, x):  # type: ignore[no-untyped-def]
    """√x (float64), IEEE-rounded like np.sqrt; NaN for x < 0, without the C library's errno."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fn = builder.module.declare_intrinsic("llvm.sqrt", [llvm_ir.DoubleType()])
        return builder.call(fn, args)

    return types.float64(types.float64), codegen


class DualWork(NamedTuple):
    """`dual_batch`'s scratch, one field per quantity of the method (nl lanes, npts = 4V + 1 rows per
    point array, one of them unused; NY = 6 + MAX_SETS). `dual_work` makes it; nothing outside the
    kernels reads it."""

    y: Any  # (NY, nl) y = (λ, m): the dual λ (6) and one bound m_j per force set
    zm: Any  # (MAX_SETS, nl) the bounds' multipliers z_m
    jaws: Any  # (frames (9, 4, nl): R_i row-major, arms: 3 rows of (npts, nl): the lever arms ã_v in each jaw's
    #            frame, cf: 8 rows of (4, nl): the jaws' terms of `_slacks`, Kp: 21 rows of (nl,): `_factor`'s sums)
    S: Any  # (3, npts, nl) the slacks s_v (`_slacks`)
    Z: Any  # (3, npts, nl) the cone variables z_v
    V: Any  # 6 rows of (npts, nl): `_scaling`'s v, η, 1/√(sᵀJs), 1/√(zᵀJz) between its two loops
    T: Any  # 21 rows of (npts, nl): the points' Nesterov-Todd scalings W, W⁻¹, W⁻² and Λ (`_scaling`)
    hessian: Any  # (Hp: 21 rows of (nl,), Mᵀ W⁻² M's λλ block, then the Schur complement; Bt: 6 rows of
    #               (MAX_SETS, nl), its λ-m columns) (`_factor`)
    Lt: Any  # 21 rows of (nl,): the complement's factor (off-diagonal entries, inverse diagonal)
    sc: Any  # 6 rows of (nl,): the factor's equilibration
    ws: Any  # 6 rows of (nl,): the factor's solve with ŵ
    dl: Any  # NY rows of (nl,): Δy as `_direction` solves it, lane by lane
    diag: Any  # (D, Di): 2 × (MAX_SETS, nl), the m block's diagonal and its inverse
    lin: Any  # (4, MAX_SETS, nl) the bounds' scalings: W, W⁻¹, W⁻² and Λ
    rd: Any  # (NY, nl) the dual residual
    E: Any  # 3 rows of (npts, nl): the right-hand side W⁻¹ d̃ of a step (`_direction`, `_corrector`)
    Em: Any  # (MAX_SETS, nl) its bounds' part
    dS: Any  # (3, npts, nl) Δs
    dZ: Any  # 3 rows of (npts, nl): Δz
    dy: Any  # (NY, nl) Δy = (Δλ, Δm)
    dZm: Any  # (MAX_SETS, nl) Δz_m
    g: Any  # (NY, nl) the step's right-hand side g = rd + Mᵀ E
    out: Any  # (npts, nl) `_max_step`'s scratch
    lane: Any  # 16 rows of (nl,): the per-lane scalars ν, the bracket, the duality measure, ... (`dual_batch`)
    it: Any  # (nl,) int64: the iterations of each lane's pair
    bad: Any  # (nl,) int64: `_factor`'s per-lane flags
    f: Any  # (12V,) one pair's forces (`_held_one`)
    wr: Any  # (6,) one pair's wrench (`_held_one`)
    y1: Any  # (NY,) `_start`'s scratch
    lamv: Any  # (6, nl) λ per lane (`_bound`)


@njit(cache=True)
def dual_work(nv, nl=LANES):  # type: ignore[no-untyped-def]
    """Scratch for `dual_batch` (and `dual_one`), a `DualWork`, with V = nv points per jaw and nl lanes: the jaws'
    frames (9, 4, nl) (R_i row-major), the points' arms (3 rows of (4V + 1, nl)), their scratch (8
    rows of (4, nl) and 21 of (nl,)), per-point arrays (rows, 4V + 1, nl) (one unused point, see
    below), the scalings V, T and the directions E, ΔZ as tuples of (4V + 1, nl) rows, the factor
    and Δy as tuples of (nl,) rows (`_factor`, `_direction`), per-pair vectors (size, nl), per-lane
    scalars, and the one-pair scratch of a pair's start. Every array the non-aliasing kernels take is its own
    allocation (rows of one array would share its reference count), zeroed: a lane that never gets
    a pair computes on zeros, never on uninitialised memory."""
    npts = 4 * nv + 1  # one unused point: rows 4V × nl × 8 bytes apart (4 KB for V = 4, nl = 32) share cache sets
    return DualWork(np.zeros((NY, nl)), np.zeros((MAX_SETS, nl)),
            (np.zeros((9, 4, nl)), (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl))),
             (np.zeros((4, nl)), np.zeros((4, nl)), np.zeros((4, nl)), np.zeros((4, nl)), np.zeros((4, nl)),
              np.zeros((4, nl)), np.zeros((4, nl)), np.zeros((4, nl))),
             (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
              np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
              np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl))),
            np.zeros((3, npts, nl)),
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
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)),
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)),
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)),
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl)),
            (np.zeros((MAX_SETS, nl)), np.zeros((MAX_SETS, nl))), np.zeros((4, MAX_SETS, nl)), np.zeros((NY, nl)),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl))),
            np.zeros((MAX_SETS, nl)), np.zeros((3, npts, nl)),
            (np.zeros((npts, nl)), np.zeros((npts, nl)), np.zeros((npts, nl))),
            np.zeros((NY, nl)), np.zeros((MAX_SETS, nl)), np.zeros((NY, nl)),
            np.zeros((npts, nl)),
            (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
             np.zeros(nl), np.zeros(nl)),
            np.zeros(nl, dtype=np.int64), np.zeros(nl, dtype=np.int64), np.zeros(12 * nv), np.zeros(6),
            np.zeros(NY), np.zeros((6, nl)))


@njit(cache=True, inline="always")
def _sym3(a00, a11, a22, a01, a02, a12, x0, x1, x2):  # type: ignore[no-untyped-def]
    """A x for the symmetric 3 × 3 A given by its entries 00, 11, 22, 01, 02, 12 (the packed rows
    of the scalings), summed in that order per row."""
    return (a00 * x0 + a01 * x1 + a02 * x2, a01 * x0 + a11 * x1 + a12 * x2, a02 * x0 + a12 * x1 + a22 * x2)


@njit(cache=True, inline="always")
def _turn_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22, s00, s11, s22, s01, s02, s12):  # type: ignore[no-untyped-def]
    """R S Rᵀ for the rotation R (entries r_rc) and the symmetric S (packed 00, 11, 22, 01, 02, 12):
    its lower triangle 00, 10, 11, 20, 21, 22, then the third column of M = R S (rows of M by
    `_sym3`, each entry of R S Rᵀ summed over c = 0, 1, 2 in that order)."""
    m00, m01, m02 = _sym3(s00, s11, s22, s01, s02, s12, r00, r01, r02)
    m10, m11, m12 = _sym3(s00, s11, s22, s01, s02, s12, r10, r11, r12)
    m20, m21, m22 = _sym3(s00, s11, s22, s01, s02, s12, r20, r21, r22)
    return (m00 * r00 + m01 * r01 + m02 * r02, m10 * r00 + m11 * r01 + m12 * r02, m10 * r10 + m11 * r11 + m12 * r12,
            m20 * r00 + m21 * r01 + m22 * r02, m20 * r10 + m21 * r11 + m22 * r12, m20 * r20 + m21 * r21 + m22 * r22,
            m02, m12, m22)


# --- the lockstep arithmetic: every function works on all lanes -------------------------------------------------

@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _jaw_terms(frames, y, mu, cf, nl):  # type: ignore[no-untyped-def]
    """cf (8 rows of (4, nl)): each jaw's share of its points' slacks at λ = y[:6] (`_slacks`): with
    u = R_iᵀλ_f and t = R_iᵀλ_τ, the rows u_n, −μ u_t1, −μ u_t2, t_0, t_1, μ t_0, μ t_1, μ t_2."""
    for i in range(4):
        for ln in range(nl):
            l0 = y[0, ln]
            l1 = y[1, ln]
            l2 = y[2, ln]
            l3 = y[3, ln]
            l4 = y[4, ln]
            l5 = y[5, ln]
            r00 = frames[0, i, ln]
            r01 = frames[1, i, ln]
            r02 = frames[2, i, ln]
            r10 = frames[3, i, ln]
            r11 = frames[4, i, ln]
            r12 = frames[5, i, ln]
            r20 = frames[6, i, ln]
            r21 = frames[7, i, ln]
            r22 = frames[8, i, ln]
            u0 = r00 * l0 + r10 * l1 + r20 * l2
            u1 = r01 * l0 + r11 * l1 + r21 * l2
            u2 = r02 * l0 + r12 * l1 + r22 * l2
            t0 = r00 * l3 + r10 * l4 + r20 * l5
            t1 = r01 * l3 + r11 * l4 + r21 * l5
            t2 = r02 * l3 + r12 * l4 + r22 * l5
            cf[0][i, ln] = u2
            cf[1][i, ln] = -mu * u0
            cf[2][i, ln] = -mu * u1
            cf[3][i, ln] = t0
            cf[4][i, ln] = t1
            cf[5][i, ln] = mu * t0
            cf[6][i, ln] = mu * t1
            cf[7][i, ln] = mu * t2


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _slacks(frames, arms, cf, y, mu, sets, ps, S, with_m, nl):  # type: ignore[no-untyped-def]
    """S (3, 4V, nl): every point's slack s_v = P G_vᵀλ + m_j e₀ at y = (λ, m) (NY, nl) (P c = (c_n,
    −μ c_t1, −μ c_t2)); without with_m, the λ part only (m = 0). In jaw i's frame R_i, G_vᵀλ =
    u + t × ã_v with u = R_iᵀλ_f, t = R_iᵀλ_τ and the lever arm ã_v (arms, in the jaw's frame):
    the jaw's terms once (`_jaw_terms`, into cf), then six products a point."""
    npts = sets * ps
    nv = npts // 4
    _jaw_terms(frames, y, mu, cf, nl)
    for i in range(4):
        for k in range(i * nv, (i + 1) * nv):
            for ln in range(nl):
                S[0][k, ln] = cf[0][i, ln] + (cf[3][i, ln] * arms[1][k, ln] - cf[4][i, ln] * arms[0][k, ln])
    for i in range(4):
        for k in range(i * nv, (i + 1) * nv):
            for ln in range(nl):
                S[1][k, ln] = cf[1][i, ln] + (cf[7][i, ln] * arms[1][k, ln] - cf[6][i, ln] * arms[2][k, ln])
    for i in range(4):
        for k in range(i * nv, (i + 1) * nv):
            for ln in range(nl):
                S[2][k, ln] = cf[2][i, ln] + (cf[5][i, ln] * arms[2][k, ln] - cf[7][i, ln] * arms[0][k, ln])
    if with_m:
        for j in range(sets):
            for v in range(ps):
                for ln in range(nl):
                    S[0][j * ps + v, ln] += y[6 + j, ln]


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _add_transpose(frames, arms, X, Xm, mu, sets, ps, acc, out, nl):  # type: ignore[no-untyped-def]
    """out (NY, nl) += Mᵀ(X, Xm) for per-point 3-vectors X (3, 4V, nl) and per-set scalars Xm (sets,
    nl): the λ rows Σ_v G_v f̂_v with f̂_v = (−μ X_v1, −μ X_v2, X_v0), summed per jaw in its frame
    (the force Σ f̂ and the torque Σ ã × f̂, acc's first six rows), then turned by R_i; the m rows
    Σ_{v ∈ j} X_v0 + Xm_j."""
    npts = sets * ps
    nv = npts // 4
    for i in range(4):
        for ln in range(nl):
            acc[0][ln] = 0.0
            acc[1][ln] = 0.0
            acc[2][ln] = 0.0
            acc[3][ln] = 0.0
            acc[4][ln] = 0.0
            acc[5][ln] = 0.0
        for k in range(i * nv, (i + 1) * nv):
            for ln in range(nl):
                f0 = -mu * X[1][k, ln]
                f1 = -mu * X[2][k, ln]
                f2 = X[0][k, ln]
                a0 = arms[0][k, ln]
                a1 = arms[1][k, ln]
                a2 = arms[2][k, ln]
                acc[0][ln] += f0
                acc[1][ln] += f1
                acc[2][ln] += f2
                acc[3][ln] += a1 * f2 - a2 * f1
                acc[4][ln] += a2 * f0 - a0 * f2
                acc[5][ln] += a0 * f1 - a1 * f0
        for r in range(3):
            for ln in range(nl):
                out[r, ln] += (frames[3 * r, i, ln] * acc[0][ln] + frames[3 * r + 1, i, ln] * acc[1][ln]
                               + frames[3 * r + 2, i, ln] * acc[2][ln])
        for r in range(3):
            for ln in range(nl):
                out[3 + r, ln] += (frames[3 * r, i, ln] * acc[3][ln] + frames[3 * r + 1, i, ln] * acc[4][ln]
                                   + frames[3 * r + 2, i, ln] * acc[5][ln])
    for j in range(sets):
        for ln in range(nl):
            out[6 + j, ln] += Xm[j, ln]
        for k in range(j * ps, (j + 1) * ps):
            for ln in range(nl):
                out[6 + j, ln] += X[0][k, ln]


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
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


@njit(cache=True)
def _ridge_factor(Hp, sc, w_unit, Lt, ws, wx, bad, ln):  # type: ignore[no-untyped-def]
    """Lane ln's factor once more, with a ridge of 1e-12 on the equilibrated complement's diagonal
    (rank(G) < 6: λ has a direction no point sees): Lt, ws, wx and bad[ln] as `_factor` leaves
    them, wx[ln] = −1 if even that is not positive definite."""
    E6 = np.zeros((6, 6))
    L6 = np.zeros((6, 6))
    d6 = np.zeros(6)
    x = np.zeros(6)
    for a in range(6):
        for b in range(a + 1):
            E6[a, b] = Hp[a * (a + 1) // 2 + b][ln] * (sc[a][ln] * sc[b][ln])
        E6[a, a] += 1e-12
    if not _cholesky6(E6, L6, d6):
        wx[ln] = -1.0
        return
    bad[ln] = 0
    for a in range(6):
        for b in range(a):
            Lt[a * (a + 1) // 2 + b][ln] = L6[a, b]
        Lt[a * (a + 1) // 2 + a][ln] = d6[a]
        x[a] = w_unit[a] * sc[a][ln]
    _cholesky_solve6(L6, d6, x, x)
    acc = 0.0
    for a in range(6):
        x[a] *= sc[a][ln]
        ws[a][ln] = x[a]
        acc += w_unit[a] * x[a]
    wx[ln] = acc


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _factor(frames, arms, T, lin, mu, sets, ps, Hp, Kp, Bt, Lt, sc, ws, D, Di, w_unit, wx, bad, nl):  # type: ignore[no-untyped-def]
    """Sum Mᵀ W⁻² M: its λλ block H into Hp (21 rows of (nl,), the lower triangle row by row), the
    λ-m columns B into Bt (6 rows of (MAX_SETS, nl)) and the diagonal m block into D (sets, nl),
    with Di = D⁻¹ (MAX_SETS, nl); the unused sets' rows of Bt and Di, zero, are not touched. Factor
    the Schur complement H − B D⁻¹ Bᵀ (left in Hp), equilibrated by sc (6 rows): Lt (21 rows, packed as Hp) holds the factor's
    off-diagonal entries and the inverse of its diagonal; leave its solve with ŵ in ws (6 rows) and
    wx (nl) = ŵᵀ ws, or −1 where the complement is singular. Kp (21 rows) is the sums' scratch,
    bad (nl) the factor's. The equilibration, factor and solve run in registers, lane by lane
    (`capacity._cholesky6`'s arithmetic, written out; every store goes to a tuple's row, so the
    loop vectorises); a lane whose pivot is not positive takes `_ridge_factor`.

    Point v's rows are P G_vᵀ = P [I, −[ã_v]×] R̂ᵀ (R̂ = diag(R_i, R_i), P as in `_slacks`), so its
    term is R̂ K_v R̂ᵀ with A = Pᵀ W⁻² P, C = [ã]× A and K_v = [[A, Cᵀ], [C, C [ã]×ᵀ]]: each jaw sums
    its points' A, C and C [ã]×ᵀ (21 entries, Kp) in its own frame and turns the sum once; the
    λ-m column of a point is the third column of [A; C]."""
    mu2 = mu * mu
    for ln in range(nl):
        Hp[0][ln] = 0.0
        Hp[1][ln] = 0.0
        Hp[2][ln] = 0.0
        Hp[3][ln] = 0.0
        Hp[4][ln] = 0.0
        Hp[5][ln] = 0.0
        Hp[6][ln] = 0.0
        Hp[7][ln] = 0.0
        Hp[8][ln] = 0.0
        Hp[9][ln] = 0.0
        Hp[10][ln] = 0.0
        Hp[11][ln] = 0.0
        Hp[12][ln] = 0.0
        Hp[13][ln] = 0.0
        Hp[14][ln] = 0.0
        Hp[15][ln] = 0.0
        Hp[16][ln] = 0.0
        Hp[17][ln] = 0.0
        Hp[18][ln] = 0.0
        Hp[19][ln] = 0.0
        Hp[20][ln] = 0.0
    for j in range(sets):
        for ln in range(nl):
            D[j, ln] = lin[2, j, ln]
        for ln in range(nl):
            Bt[0][j, ln] = 0.0
            Bt[1][j, ln] = 0.0
            Bt[2][j, ln] = 0.0
            Bt[3][j, ln] = 0.0
            Bt[4][j, ln] = 0.0
            Bt[5][j, ln] = 0.0
    nv = sets * ps // 4
    for i in range(4):
        j = (i * nv) // ps  # the jaw's force set
        for ln in range(nl):  # constant indices: a loop over t would index the tuple at run time, element by element
            Kp[0][ln] = 0.0
            Kp[1][ln] = 0.0
            Kp[2][ln] = 0.0
            Kp[3][ln] = 0.0
            Kp[4][ln] = 0.0
            Kp[5][ln] = 0.0
            Kp[6][ln] = 0.0
            Kp[7][ln] = 0.0
            Kp[8][ln] = 0.0
            Kp[9][ln] = 0.0
            Kp[10][ln] = 0.0
            Kp[11][ln] = 0.0
            Kp[12][ln] = 0.0
            Kp[13][ln] = 0.0
            Kp[14][ln] = 0.0
            Kp[15][ln] = 0.0
            Kp[16][ln] = 0.0
            Kp[17][ln] = 0.0
            Kp[18][ln] = 0.0
            Kp[19][ln] = 0.0
            Kp[20][ln] = 0.0
        for k in range(i * nv, (i + 1) * nv):
            for ln in range(nl):
                q00 = T[Q_ROW + 0][k, ln]
                a00 = mu2 * T[Q_ROW + 1][k, ln]
                a11 = mu2 * T[Q_ROW + 2][k, ln]
                a01 = mu2 * T[Q_ROW + 5][k, ln]
                a02 = -mu * T[Q_ROW + 3][k, ln]
                a12 = -mu * T[Q_ROW + 4][k, ln]
                x0 = arms[0][k, ln]
                x1 = arms[1][k, ln]
                x2 = arms[2][k, ln]
                c00 = x1 * a02 - x2 * a01
                c10 = x2 * a00 - x0 * a02
                c20 = x0 * a01 - x1 * a00
                c01 = x1 * a12 - x2 * a11
                c11 = x2 * a01 - x0 * a12
                c21 = x0 * a11 - x1 * a01
                c02 = x1 * q00 - x2 * a12
                c12 = x2 * a02 - x0 * q00
                c22 = x0 * a12 - x1 * a02
                Kp[0][ln] += a00
                Kp[1][ln] += a11
                Kp[2][ln] += q00
                Kp[3][ln] += a01
                Kp[4][ln] += a02
                Kp[5][ln] += a12
                Kp[6][ln] += c00
                Kp[7][ln] += c10
                Kp[8][ln] += c20
                Kp[9][ln] += c01
                Kp[10][ln] += c11
                Kp[11][ln] += c21
                Kp[12][ln] += c02
                Kp[13][ln] += c12
                Kp[14][ln] += c22
                Kp[15][ln] += c02 * x1 - c01 * x2
                Kp[16][ln] += c10 * x2 - c12 * x0
                Kp[17][ln] += c21 * x0 - c20 * x1
                Kp[18][ln] += c00 * x2 - c02 * x0
                Kp[19][ln] += c01 * x0 - c00 * x1
                Kp[20][ln] += c11 * x0 - c10 * x1
                D[j, ln] += q00
        for ln in range(nl):
            r00 = frames[0, i, ln]
            r01 = frames[1, i, ln]
            r02 = frames[2, i, ln]
            r10 = frames[3, i, ln]
            r11 = frames[4, i, ln]
            r12 = frames[5, i, ln]
            r20 = frames[6, i, ln]
            r21 = frames[7, i, ln]
            r22 = frames[8, i, ln]
            # the force block R A Rᵀ, and the λ-m column R A e₂
            h00, h10, h11, h20, h21, h22, m02, m12, m22 = _turn_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22,
                                                                    Kp[0][ln], Kp[1][ln], Kp[2][ln], Kp[3][ln],
                                                                    Kp[4][ln], Kp[5][ln])
            Hp[0][ln] += h00
            Hp[1][ln] += h10
            Hp[2][ln] += h11
            Hp[3][ln] += h20
            Hp[4][ln] += h21
            Hp[5][ln] += h22
            Bt[0][j, ln] += m02
            Bt[1][j, ln] += m12
            Bt[2][j, ln] += m22
            # the torque-force block R C Rᵀ (rows torque, columns force)
            c00 = Kp[6][ln]
            c10 = Kp[7][ln]
            c20 = Kp[8][ln]
            c01 = Kp[9][ln]
            c11 = Kp[10][ln]
            c21 = Kp[11][ln]
            c02 = Kp[12][ln]
            c12 = Kp[13][ln]
            c22 = Kp[14][ln]
            n00 = r00 * c00 + r01 * c10 + r02 * c20
            n01 = r00 * c01 + r01 * c11 + r02 * c21
            n02 = r00 * c02 + r01 * c12 + r02 * c22
            n10 = r10 * c00 + r11 * c10 + r12 * c20
            n11 = r10 * c01 + r11 * c11 + r12 * c21
            n12 = r10 * c02 + r11 * c12 + r12 * c22
            n20 = r20 * c00 + r21 * c10 + r22 * c20
            n21 = r20 * c01 + r21 * c11 + r22 * c21
            n22 = r20 * c02 + r21 * c12 + r22 * c22
            Hp[6][ln] += n00 * r00 + n01 * r01 + n02 * r02
            Hp[7][ln] += n00 * r10 + n01 * r11 + n02 * r12
            Hp[8][ln] += n00 * r20 + n01 * r21 + n02 * r22
            Hp[10][ln] += n10 * r00 + n11 * r01 + n12 * r02
            Hp[11][ln] += n10 * r10 + n11 * r11 + n12 * r12
            Hp[12][ln] += n10 * r20 + n11 * r21 + n12 * r22
            Hp[15][ln] += n20 * r00 + n21 * r01 + n22 * r02
            Hp[16][ln] += n20 * r10 + n21 * r11 + n22 * r12
            Hp[17][ln] += n20 * r20 + n21 * r21 + n22 * r22
            Bt[3][j, ln] += n02
            Bt[4][j, ln] += n12
            Bt[5][j, ln] += n22
            # the torque block R E Rᵀ
            t00, t10, t11, t20, t21, t22, _, _, _ = _turn_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22, Kp[15][ln],
                                                              Kp[16][ln], Kp[17][ln], Kp[18][ln], Kp[19][ln],
                                                              Kp[20][ln])
            Hp[9][ln] += t00
            Hp[13][ln] += t10
            Hp[14][ln] += t11
            Hp[18][ln] += t20
            Hp[19][ln] += t21
            Hp[20][ln] += t22
    w0 = w_unit[0]
    w1 = w_unit[1]
    w2 = w_unit[2]
    w3 = w_unit[3]
    w4 = w_unit[4]
    w5 = w_unit[5]
    for j in range(sets):  # the Schur complement H − B D⁻¹ Bᵀ, set by set, in the packed sums
        for ln in range(nl):
            dj = 1.0 / D[j, ln]
            Di[j, ln] = dj
            b0 = Bt[0][j, ln]
            b1 = Bt[1][j, ln]
            b2 = Bt[2][j, ln]
            b3 = Bt[3][j, ln]
            b4 = Bt[4][j, ln]
            b5 = Bt[5][j, ln]
            Hp[0][ln] -= b0 * b0 * dj
            Hp[1][ln] -= b1 * b0 * dj
            Hp[2][ln] -= b1 * b1 * dj
            Hp[3][ln] -= b2 * b0 * dj
            Hp[4][ln] -= b2 * b1 * dj
            Hp[5][ln] -= b2 * b2 * dj
            Hp[6][ln] -= b3 * b0 * dj
            Hp[7][ln] -= b3 * b1 * dj
            Hp[8][ln] -= b3 * b2 * dj
            Hp[9][ln] -= b3 * b3 * dj
            Hp[10][ln] -= b4 * b0 * dj
            Hp[11][ln] -= b4 * b1 * dj
            Hp[12][ln] -= b4 * b2 * dj
            Hp[13][ln] -= b4 * b3 * dj
            Hp[14][ln] -= b4 * b4 * dj
            Hp[15][ln] -= b5 * b0 * dj
            Hp[16][ln] -= b5 * b1 * dj
            Hp[17][ln] -= b5 * b2 * dj
            Hp[18][ln] -= b5 * b3 * dj
            Hp[19][ln] -= b5 * b4 * dj
            Hp[20][ln] -= b5 * b5 * dj
    # lane by lane, in registers: the equilibration, the factor (L's off-diagonal entries and 1/L_rr, packed
    # into Lt) and its solve with ŵ
    for ln in range(nl):
        h00 = Hp[0][ln]
        h10 = Hp[1][ln]
        h11 = Hp[2][ln]
        h20 = Hp[3][ln]
        h21 = Hp[4][ln]
        h22 = Hp[5][ln]
        h30 = Hp[6][ln]
        h31 = Hp[7][ln]
        h32 = Hp[8][ln]
        h33 = Hp[9][ln]
        h40 = Hp[10][ln]
        h41 = Hp[11][ln]
        h42 = Hp[12][ln]
        h43 = Hp[13][ln]
        h44 = Hp[14][ln]
        h50 = Hp[15][ln]
        h51 = Hp[16][ln]
        h52 = Hp[17][ln]
        h53 = Hp[18][ln]
        h54 = Hp[19][ln]
        h55 = Hp[20][ln]
        s0 = 1.0 / _sqrt(h00) if h00 > 0.0 else 1.0
        sc[0][ln] = s0
        s1 = 1.0 / _sqrt(h11) if h11 > 0.0 else 1.0
        sc[1][ln] = s1
        s2 = 1.0 / _sqrt(h22) if h22 > 0.0 else 1.0
        sc[2][ln] = s2
        s3 = 1.0 / _sqrt(h33) if h33 > 0.0 else 1.0
        sc[3][ln] = s3
        s4 = 1.0 / _sqrt(h44) if h44 > 0.0 else 1.0
        sc[4][ln] = s4
        s5 = 1.0 / _sqrt(h55) if h55 > 0.0 else 1.0
        sc[5][ln] = s5
        e00 = h00 * (s0 * s0)
        e10 = h10 * (s1 * s0)
        e11 = h11 * (s1 * s1)
        e20 = h20 * (s2 * s0)
        e21 = h21 * (s2 * s1)
        e22 = h22 * (s2 * s2)
        e30 = h30 * (s3 * s0)
        e31 = h31 * (s3 * s1)
        e32 = h32 * (s3 * s2)
        e33 = h33 * (s3 * s3)
        e40 = h40 * (s4 * s0)
        e41 = h41 * (s4 * s1)
        e42 = h42 * (s4 * s2)
        e43 = h43 * (s4 * s3)
        e44 = h44 * (s4 * s4)
        e50 = h50 * (s5 * s0)
        e51 = h51 * (s5 * s1)
        e52 = h52 * (s5 * s2)
        e53 = h53 * (s5 * s3)
        e54 = h54 * (s5 * s4)
        e55 = h55 * (s5 * s5)
        p0 = e00
        d0 = 1.0 / _sqrt(p0)
        Lt[0][ln] = d0
        l10 = e10 * d0
        Lt[1][ln] = l10
        p1 = e11 - l10 * l10
        d1 = 1.0 / _sqrt(p1)
        Lt[2][ln] = d1
        l20 = e20 * d0
        Lt[3][ln] = l20
        l21 = (e21 - l20 * l10) * d1
        Lt[4][ln] = l21
        p2 = (e22 - l20 * l20) - l21 * l21
        d2 = 1.0 / _sqrt(p2)
        Lt[5][ln] = d2
        l30 = e30 * d0
        Lt[6][ln] = l30
        l31 = (e31 - l30 * l10) * d1
        Lt[7][ln] = l31
        l32 = ((e32 - l30 * l20) - l31 * l21) * d2
        Lt[8][ln] = l32
        p3 = ((e33 - l30 * l30) - l31 * l31) - l32 * l32
        d3 = 1.0 / _sqrt(p3)
        Lt[9][ln] = d3
        l40 = e40 * d0
        Lt[10][ln] = l40
        l41 = (e41 - l40 * l10) * d1
        Lt[11][ln] = l41
        l42 = ((e42 - l40 * l20) - l41 * l21) * d2
        Lt[12][ln] = l42
        l43 = (((e43 - l40 * l30) - l41 * l31) - l42 * l32) * d3
        Lt[13][ln] = l43
        p4 = (((e44 - l40 * l40) - l41 * l41) - l42 * l42) - l43 * l43
        d4 = 1.0 / _sqrt(p4)
        Lt[14][ln] = d4
        l50 = e50 * d0
        Lt[15][ln] = l50
        l51 = (e51 - l50 * l10) * d1
        Lt[16][ln] = l51
        l52 = ((e52 - l50 * l20) - l51 * l21) * d2
        Lt[17][ln] = l52
        l53 = (((e53 - l50 * l30) - l51 * l31) - l52 * l32) * d3
        Lt[18][ln] = l53
        l54 = ((((e54 - l50 * l40) - l51 * l41) - l52 * l42) - l53 * l43) * d4
        Lt[19][ln] = l54
        p5 = ((((e55 - l50 * l50) - l51 * l51) - l52 * l52) - l53 * l53) - l54 * l54
        d5 = 1.0 / _sqrt(p5)
        Lt[20][ln] = d5
        bad[ln] = 1 if (p0 <= 0.0) | (p1 <= 0.0) | (p2 <= 0.0) | (p3 <= 0.0) | (p4 <= 0.0) | (p5 <= 0.0) else 0
        x0 = w0 * s0
        x1 = w1 * s1
        x2 = w2 * s2
        x3 = w3 * s3
        x4 = w4 * s4
        x5 = w5 * s5
        x0 = x0 * d0
        x1 = (x1 - l10 * x0) * d1
        x2 = ((x2 - l20 * x0) - l21 * x1) * d2
        x3 = (((x3 - l30 * x0) - l31 * x1) - l32 * x2) * d3
        x4 = ((((x4 - l40 * x0) - l41 * x1) - l42 * x2) - l43 * x3) * d4
        x5 = (((((x5 - l50 * x0) - l51 * x1) - l52 * x2) - l53 * x3) - l54 * x4) * d5
        x5 = x5 * d5
        x4 = (x4 - l54 * x5) * d4
        x3 = ((x3 - l43 * x4) - l53 * x5) * d3
        x2 = (((x2 - l32 * x3) - l42 * x4) - l52 * x5) * d2
        x1 = ((((x1 - l21 * x2) - l31 * x3) - l41 * x4) - l51 * x5) * d1
        x0 = (((((x0 - l10 * x1) - l20 * x2) - l30 * x3) - l40 * x4) - l50 * x5) * d0
        acc = 0.0
        v0 = x0 * s0
        ws[0][ln] = v0
        acc += w0 * v0
        v1 = x1 * s1
        ws[1][ln] = v1
        acc += w1 * v1
        v2 = x2 * s2
        ws[2][ln] = v2
        acc += w2 * v2
        v3 = x3 * s3
        ws[3][ln] = v3
        acc += w3 * v3
        v4 = x4 * s4
        ws[4][ln] = v4
        acc += w4 * v4
        v5 = x5 * s5
        ws[5][ln] = v5
        acc += w5 * v5
        wx[ln] = acc
    for ln in range(nl):
        if bad[ln]:
            _ridge_factor(Hp, sc, w_unit, Lt, ws, wx, bad, ln)


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _direction(frames, arms, cf, acc, mu, rd, E, Em, T, lin, sets, ps, Lt, sc, ws, Bt, Di, wx, w_unit, g, dl, dy,  # type: ignore[no-untyped-def]
               dS, dZ, dZm, dnu, g_given, nl):
    """The step for the scaled complementarity right-hand side, given as E = W⁻¹ d̃ (3 rows of
    (4V, nl)) and Em (sets, nl): solves Mᵀ W⁻² M Δy + (ŵ, 0) Δν = g = rd + Mᵀ E, ŵᵀΔλ = 0 (g
    (NY, nl) is formed here unless g_given), and fills Δy = (Δλ, Δm) (NY, nl), ΔS = M Δy and ΔZ =
    E − W⁻² ΔS (3 rows of (4V, nl)), ΔZm (sets, nl) and Δν (nl). The factor is `_factor`'s (Lt,
    sc, ws, wx, Bt, Di); Δy is solved lane by lane in registers over MAX_SETS sets (the unused ones'
    rows of g, Bt and Di are zero: `dual_batch` clears them), into dl (NY rows of (nl,)), then copied into dy."""
    npts = sets * ps
    if not g_given:
        for a in range(6 + sets):
            for ln in range(nl):
                g[a, ln] = rd[a, ln]
        _add_transpose(frames, arms, E, Em, mu, sets, ps, acc, g, nl)
    w0 = w_unit[0]
    w1 = w_unit[1]
    w2 = w_unit[2]
    w3 = w_unit[3]
    w4 = w_unit[4]
    w5 = w_unit[5]
    for ln in range(nl):
        d0 = Lt[0][ln]
        l10 = Lt[1][ln]
        d1 = Lt[2][ln]
        l20 = Lt[3][ln]
        l21 = Lt[4][ln]
        d2 = Lt[5][ln]
        l30 = Lt[6][ln]
        l31 = Lt[7][ln]
        l32 = Lt[8][ln]
        d3 = Lt[9][ln]
        l40 = Lt[10][ln]
        l41 = Lt[11][ln]
        l42 = Lt[12][ln]
        l43 = Lt[13][ln]
        d4 = Lt[14][ln]
        l50 = Lt[15][ln]
        l51 = Lt[16][ln]
        l52 = Lt[17][ln]
        l53 = Lt[18][ln]
        l54 = Lt[19][ln]
        d5 = Lt[20][ln]
        gm0 = g[6, ln]
        t0 = gm0 * Di[0, ln]
        gm1 = g[7, ln]
        t1 = gm1 * Di[1, ln]
        gm2 = g[8, ln]
        t2 = gm2 * Di[2, ln]
        gm3 = g[9, ln]
        t3 = gm3 * Di[3, ln]
        s0 = sc[0][ln]
        x0 = ((((g[0, ln] - Bt[0][0, ln] * t0) - Bt[0][1, ln] * t1) - Bt[0][2, ln] * t2) - Bt[0][3, ln] * t3) * s0
        s1 = sc[1][ln]
        x1 = ((((g[1, ln] - Bt[1][0, ln] * t0) - Bt[1][1, ln] * t1) - Bt[1][2, ln] * t2) - Bt[1][3, ln] * t3) * s1
        s2 = sc[2][ln]
        x2 = ((((g[2, ln] - Bt[2][0, ln] * t0) - Bt[2][1, ln] * t1) - Bt[2][2, ln] * t2) - Bt[2][3, ln] * t3) * s2
        s3 = sc[3][ln]
        x3 = ((((g[3, ln] - Bt[3][0, ln] * t0) - Bt[3][1, ln] * t1) - Bt[3][2, ln] * t2) - Bt[3][3, ln] * t3) * s3
        s4 = sc[4][ln]
        x4 = ((((g[4, ln] - Bt[4][0, ln] * t0) - Bt[4][1, ln] * t1) - Bt[4][2, ln] * t2) - Bt[4][3, ln] * t3) * s4
        s5 = sc[5][ln]
        x5 = ((((g[5, ln] - Bt[5][0, ln] * t0) - Bt[5][1, ln] * t1) - Bt[5][2, ln] * t2) - Bt[5][3, ln] * t3) * s5
        x0 = x0 * d0
        x1 = (x1 - l10 * x0) * d1
        x2 = ((x2 - l20 * x0) - l21 * x1) * d2
        x3 = (((x3 - l30 * x0) - l31 * x1) - l32 * x2) * d3
        x4 = ((((x4 - l40 * x0) - l41 * x1) - l42 * x2) - l43 * x3) * d4
        x5 = (((((x5 - l50 * x0) - l51 * x1) - l52 * x2) - l53 * x3) - l54 * x4) * d5
        x5 = x5 * d5
        x4 = (x4 - l54 * x5) * d4
        x3 = ((x3 - l43 * x4) - l53 * x5) * d3
        x2 = (((x2 - l32 * x3) - l42 * x4) - l52 * x5) * d2
        x1 = ((((x1 - l21 * x2) - l31 * x3) - l41 * x4) - l51 * x5) * d1
        x0 = (((((x0 - l10 * x1) - l20 * x2) - l30 * x3) - l40 * x4) - l50 * x5) * d0
        acc = 0.0
        x0 = x0 * s0
        acc += w0 * x0
        x1 = x1 * s1
        acc += w1 * x1
        x2 = x2 * s2
        acc += w2 * x2
        x3 = x3 * s3
        acc += w3 * x3
        x4 = x4 * s4
        acc += w4 * x4
        x5 = x5 * s5
        acc += w5 * x5
        nu = acc / wx[ln]
        dnu[ln] = nu
        x0 = x0 - nu * ws[0][ln]
        dl[0][ln] = x0
        x1 = x1 - nu * ws[1][ln]
        dl[1][ln] = x1
        x2 = x2 - nu * ws[2][ln]
        dl[2][ln] = x2
        x3 = x3 - nu * ws[3][ln]
        dl[3][ln] = x3
        x4 = x4 - nu * ws[4][ln]
        dl[4][ln] = x4
        x5 = x5 - nu * ws[5][ln]
        dl[5][ln] = x5
        dl[6][ln] = ((((((gm0 - Bt[0][0, ln] * x0) - Bt[1][0, ln] * x1) - Bt[2][0, ln] * x2) - Bt[3][0, ln] * x3) - Bt[4][0, ln] * x4) - Bt[5][0, ln] * x5) * Di[0, ln]
        dl[7][ln] = ((((((gm1 - Bt[0][1, ln] * x0) - Bt[1][1, ln] * x1) - Bt[2][1, ln] * x2) - Bt[3][1, ln] * x3) - Bt[4][1, ln] * x4) - Bt[5][1, ln] * x5) * Di[1, ln]
        dl[8][ln] = ((((((gm2 - Bt[0][2, ln] * x0) - Bt[1][2, ln] * x1) - Bt[2][2, ln] * x2) - Bt[3][2, ln] * x3) - Bt[4][2, ln] * x4) - Bt[5][2, ln] * x5) * Di[2, ln]
        dl[9][ln] = ((((((gm3 - Bt[0][3, ln] * x0) - Bt[1][3, ln] * x1) - Bt[2][3, ln] * x2) - Bt[3][3, ln] * x3) - Bt[4][3, ln] * x4) - Bt[5][3, ln] * x5) * Di[3, ln]
    for ln in range(nl):
        dy[0, ln] = dl[0][ln]
    for ln in range(nl):
        dy[1, ln] = dl[1][ln]
    for ln in range(nl):
        dy[2, ln] = dl[2][ln]
    for ln in range(nl):
        dy[3, ln] = dl[3][ln]
    for ln in range(nl):
        dy[4, ln] = dl[4][ln]
    for ln in range(nl):
        dy[5, ln] = dl[5][ln]
    for ln in range(nl):  # sets is 2 or 4 (`kernels.force_sets`)
        dy[6, ln] = dl[6][ln]
    for ln in range(nl):
        dy[7, ln] = dl[7][ln]
    if sets > 2:
        for ln in range(nl):
            dy[8, ln] = dl[8][ln]
        for ln in range(nl):
            dy[9, ln] = dl[9][ln]
    for j in range(sets):
        for ln in range(nl):
            dZm[j, ln] = Em[j, ln] - lin[2, j, ln] * dy[6 + j, ln]
    _slacks(frames, arms, cf, dy, mu, sets, ps, dS, np.bool_(True), nl)
    for k in range(npts):
        for ln in range(nl):
            q0, q1, q2 = _sym3(T[Q_ROW + 0][k, ln], T[Q_ROW + 1][k, ln], T[Q_ROW + 2][k, ln], T[Q_ROW + 3][k, ln],
                               T[Q_ROW + 4][k, ln], T[Q_ROW + 5][k, ln], dS[0][k, ln], dS[1][k, ln], dS[2][k, ln])
            dZ[0][k, ln] = E[0][k, ln] - q0
            dZ[1][k, ln] = E[1][k, ln] - q1
            dZ[2][k, ln] = E[2][k, ln] - q2


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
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


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl):  # type: ignore[no-untyped-def]
    """step (nl) = the largest α with s + αΔs and z + αΔz in their cones (both strictly inside;
    about 1e300 when unbounded): for x ∈ int Q³ the boundary is at 1/max(0, ‖ρ₁‖ − ρ₀), ρ =
    P(x^(−½)) d (P the quadratic representation) in the normalised frame of x (ECOS's formula);
    V from `_scaling`. inv and inv2 (nl) are left as the two sides' 1/α apart: the slacks' (s and
    the bounds m) and z's (z and z_m); out is scratch."""
    for ln in range(nl):
        inv[ln] = 0.0
        inv2[ln] = 0.0
    _cone_inverse_step(S, V[4], dS, npts, out, inv, nl)
    _cone_inverse_step(Z, V[5], dZ, npts, out, inv2, nl)
    for j in range(sets):
        for ln in range(nl):
            inv[ln] = max(inv[ln], -dy[6 + j, ln] / y[6 + j, ln])
            inv2[ln] = max(inv2[ln], -dZm[j, ln] / zm[j, ln])
    for ln in range(nl):
        step[ln] = 1.0 / max(max(inv[ln], inv2[ln]), 1e-300)


@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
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

@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def _bound(frames, arms, cf, y, wl, mu, cap, sets, ps, lam, S, best, bound, nl):  # type: ignore[no-untyped-def]
    """bound (nl) = σ_K(−Gᵀλ) = Σ_j cap·max(0, max_{v ∈ j} ‖(s_v1, s_v2)‖ − s_v0) (s the slacks' λ
    part, `_slacks`) at λ = y[:6]/wl, into lam (6, nl), on every lane; S (3, 4V, nl) and best (nl)
    are scratch."""
    for a in range(6):
        for ln in range(nl):
            lam[a, ln] = y[a, ln] / wl[ln]
    _slacks(frames, arms, cf, lam, mu, sets, ps, S, np.bool_(False), nl)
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


@njit(cache=True, inline="always")
def _closed(lower, upper, rtol, atol):  # type: ignore[no-untyped-def]
    """Whether the bracket [lower, upper] is within rtol·upper + atol; never for an infinite upper end
    (inf − lower ≤ rtol·inf would say so)."""
    return np.isfinite(upper) and upper - lower <= rtol * upper + atol


@njit(cache=True, inline="always")
def _held_one(points, com, R, Z, mu, cap, sets, ps, w_unit, lam_best, f, wr, ln):  # type: ignore[no-untyped-def]
    """The load lane ln's forces hold, or −1 when it is not certified: f_v = (−μ z_v1, −μ z_v2, z_v0)
    in f (12V,), projected into K (a point outside its cone put onto it, a set over its cap scaled
    into it; the balance check below is what certifies), s = −ŵᵀG f/‖ŵ‖², kept when
    ‖λ_best‖·‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s; wr (6,) ends as G f (G of the patch points (4, V, 3),
    com (3,) and the jaws' frames R (4, 3, 3), `kernels.patch_add_wrench`)."""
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
    patch_add_wrench(points, com, R, f, wr)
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


@njit(cache=True, inline="always")  # into dual_batch's loop: called once a pair
def _start(points, com, R, w_unit, wn2, mu, cap, sets, ps, atol, y1, frames, arms, y, zm, Z, nu, ln, lam_best):  # type: ignore[no-untyped-def]
    """Put a pair on lane ln: its jaws' frames R_i (R (4, 3, 3), columns t, b, n) and lever arms ã_v
    (`_slacks`) of its patch points (4, V, 3) about com (3,), and the start. The start is strictly
    feasible in (λ, m): λ = ŵ/‖ŵ‖², each bound above its set's largest point value by half the
    largest of them; z is pure normal forces that fill each cap with its bound's multiplier.
    Returns σ_K(−Gᵀλ) at that λ (lam_best (6,) gets it); the caller retires the pair at once when
    that is ≤ atol (or when max_iter ≤ 0). Returns NaN for a NaN in the points or frames: such a
    pair is not this method's. G's entries are the products `kernels.patch_grasp_map` makes, so a
    pair's arithmetic is the same as from G. y1 (NY,) is scratch."""
    npts = sets * ps
    nv = npts // 4
    for a in range(6):
        y1[a] = w_unit[a] / wn2
        lam_best[a] = y1[a]
    for j in range(sets):
        y1[6 + j] = 0.0
    fill = cap / (ps + 1)
    n0 = 0.0  # the normal columns' sums Σ_k G[a, 3k + 2]·fill, each in point order, side by side
    n1 = 0.0
    n2 = 0.0
    n3 = 0.0
    n4 = 0.0
    n5 = 0.0
    for i in range(4):
        for r in range(3):
            for c in range(3):
                frames[3 * r + c, i, ln] = R[i, r, c]
        u0 = R[i, 0, 0] * y1[0] + R[i, 1, 0] * y1[1] + R[i, 2, 0] * y1[2]  # as `_jaw_terms`
        u1 = R[i, 0, 1] * y1[0] + R[i, 1, 1] * y1[1] + R[i, 2, 1] * y1[2]
        u2 = R[i, 0, 2] * y1[0] + R[i, 1, 2] * y1[1] + R[i, 2, 2] * y1[2]
        t0 = R[i, 0, 0] * y1[3] + R[i, 1, 0] * y1[4] + R[i, 2, 0] * y1[5]
        t1 = R[i, 0, 1] * y1[3] + R[i, 1, 1] * y1[4] + R[i, 2, 1] * y1[5]
        t2 = R[i, 0, 2] * y1[3] + R[i, 1, 2] * y1[4] + R[i, 2, 2] * y1[5]
        b1 = -mu * u0
        b2 = -mu * u1
        mt0 = mu * t0
        mt1 = mu * t1
        mt2 = mu * t2
        j = (i * nv) // ps
        for v in range(nv):
            r0, r1, r2 = lever_arm(points, com, i, v)
            g30, g40, g50 = torque_column(r0, r1, r2, R, i, 0)  # G_v's torque rows [a_v]× R_i
            g31, g41, g51 = torque_column(r0, r1, r2, R, i, 1)
            g32, g42, g52 = torque_column(r0, r1, r2, R, i, 2)
            # R_iᵀ [a_v]× R_i = [ã_v]×: ã = (r₂·T₁, r₀·T₂, r₁·T₀)
            a0 = R[i, 0, 2] * g31 + R[i, 1, 2] * g41 + R[i, 2, 2] * g51
            a1 = R[i, 0, 0] * g32 + R[i, 1, 0] * g42 + R[i, 2, 0] * g52
            a2 = R[i, 0, 1] * g30 + R[i, 1, 1] * g40 + R[i, 2, 1] * g50
            k = i * nv + v
            arms[0][k, ln] = a0
            arms[1][k, ln] = a1
            arms[2][k, ln] = a2
            s0 = u2 + (t0 * a1 - t1 * a0)  # the slack's λ part, as `_slacks`
            s1 = b1 + (mt2 * a1 - mt1 * a2)
            s2 = b2 + (mt0 * a2 - mt2 * a0)
            x = np.sqrt(s1 * s1 + s2 * s2) - s0
            if not x <= y1[6 + j]:  # a NaN propagates (and the pair is refused), it is not skipped
                y1[6 + j] = x
            n0 += R[i, 0, 2] * fill
            n1 += R[i, 1, 2] * fill
            n2 += R[i, 2, 2] * fill
            n3 += g32 * fill
            n4 += g42 * fill
            n5 += g52 * fill
    upper = 0.0
    top = 0.0
    for j in range(sets):
        upper += cap * y1[6 + j]
        top = max(top, y1[6 + j])
    if not upper == upper:
        return np.nan
    if upper <= atol:
        return upper
    for j in range(sets):
        y1[6 + j] += 0.5 * top + 1e-9
    acc_nu = 0.0
    acc_nu += w_unit[0] * n0
    acc_nu += w_unit[1] * n1
    acc_nu += w_unit[2] * n2
    acc_nu += w_unit[3] * n3
    acc_nu += w_unit[4] * n4
    acc_nu += w_unit[5] * n5
    nu[ln] = acc_nu / wn2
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
@njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def dual_batch(points, com, Rs, count, w_unit, mu, fmax, mode, rtol, atol, max_iter, stop_at, work, x_best, lam_best,  # type: ignore[no-untyped-def]
               lower_out, upper_out, settled_out, iterations_out):
    """The k* bracket of pairs q < count with patch points (≥count, 4, V, 3), centre of mass com
    (3,) and jaw frames Rs (≥count, 4, 3, 3) (their grasp maps are `kernels.patch_grasp_map`'s,
    which the kernel never forms), force limit "normal" or "gripper", their lane count at a time
    (`work` from `dual_work`): (lower, upper, settled, iterations) into lower_out, upper_out,
    settled_out, iterations_out (≥count,), the certified
    primal point (f, s) into x_best (≥count, 12V + 1) (lower = min(s, upper)) and the dual λ into
    lam_best (≥count, 6), as `dual_one` describes. The arrays must not overlap (the kernel is
    compiled with its arguments declared non-aliasing)."""
    y, zm, S, Z, V, T, Lt, sc, ws, dl = work.y, work.zm, work.S, work.Z, work.V, work.T, work.Lt, work.sc, work.ws, work.dl
    frames, arms, cf, Kp = work.jaws
    Hp, Bt = work.hessian
    D, Di = work.diag
    lin, rd, E, Em, dS, dZ, dy, dZm, g = work.lin, work.rd, work.E, work.Em, work.dS, work.dZ, work.dy, work.dZm, work.g
    out, lane, it, bad, f, wr, y1, lamv = work.out, work.lane, work.it, work.bad, work.f, work.wr, work.y1, work.lamv
    nl = y.shape[1]
    n = 12 * points.shape[2]
    npts = n // 3
    if npts >= arms[0].shape[0] or f.shape[0] != n:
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
    for j in range(sets, MAX_SETS):  # the unused sets' rows of g, Bt and Di are zero (`_direction` solves over MAX_SETS
        for ln in range(nl):  # sets); nothing writes them, but `work` may come from a call with more sets
            g[6 + j, ln] = 0.0
            Di[j, ln] = 0.0
            Bt[0][j, ln] = 0.0
            Bt[1][j, ln] = 0.0
            Bt[2][j, ln] = 0.0
            Bt[3][j, ln] = 0.0
            Bt[4][j, ln] = 0.0
            Bt[5][j, ln] = 0.0
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    # per-lane scalars (the arrays of `lane`): ν, the bracket, the duality measure, ŵᵀ(Schur⁻¹ ŵ), Δν, the step and the
    # inverse steps of the two cone sets, σμ and the step's probe (sᵀz after the predictor, then a finiteness sum)
    nu, upper, lower, gap, wx, dnu, step, inv, inv2, smu, probe, wl, bound, near, step_y, step_z = lane
    # (wl, bound, near: ŵᵀλ, σ_K(−Gᵀλ/ŵᵀλ), and whether that is wanted, 1.0; step_y, step_z: the two sides' steps)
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
                hi = _start(points[q], com, Rs[q], w_unit, wn2, mu, cap, sets, ps, atol, y1, frames, arms, y, zm, Z,
                            nu, ln, lam_best[q])
                if not hi == hi:  # a NaN in the points or frames: not this method's
                    lower_out[q] = 0.0
                    upper_out[q] = np.inf
                    settled_out[q] = False
                    iterations_out[q] = 0
                    continue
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
        _slacks(frames, arms, cf, y, mu, sets, ps, S, np.bool_(True), nl)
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
        _add_transpose(frames, arms, Z, zm, mu, sets, ps, Kp, rd, nl)
        for k in range(npts):
            for ln in range(nl):
                gap[ln] += S[0][k, ln] * Z[0][k, ln] + S[1][k, ln] * Z[1][k, ln] + S[2][k, ln] * Z[2][k, ln]
        for ln in range(nl):
            gap[ln] /= npts + sets
        _scaling(S, Z, y, zm, sets, npts, V, T, lin, nl)
        _factor(frames, arms, T, lin, mu, sets, ps, Hp, Kp, Bt, Lt, sc, ws, D, Di, w_unit, wx, bad, nl)
        # predictor: E = −z, g = −c − (ŵ, 0) ν
        for k in range(npts):
            for ln in range(nl):
                E[0][k, ln] = -Z[0][k, ln]
                E[1][k, ln] = -Z[1][k, ln]
                E[2][k, ln] = -Z[2][k, ln]
        for a in range(6):
            for ln in range(nl):
                g[a, ln] = -w_unit[a] * nu[ln]
        for j in range(sets):
            for ln in range(nl):
                Em[j, ln] = -zm[j, ln]
                g[6 + j, ln] = -cap
        _direction(frames, arms, cf, Kp, mu, rd, E, Em, T, lin, sets, ps, Lt, sc, ws, Bt, Di, wx, w_unit, g, dl, dy, dS, dZ, dZm, dnu,
                   np.bool_(True), nl)
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl)
        for ln in range(nl):
            step[ln] = min(1.0, step[ln])
        for ln in range(nl):
            probe[ln] = 0.0  # here: sᵀz after that step
        for k in range(npts):  # the rows one after another, each with constant tuple indices (a loop over the rows
            for ln in range(nl):  # would index the tuple at run time, element by element)
                probe[ln] += (S[0][k, ln] + step[ln] * dS[0][k, ln]) * (Z[0][k, ln] + step[ln] * dZ[0][k, ln])
        for k in range(npts):
            for ln in range(nl):
                probe[ln] += (S[1][k, ln] + step[ln] * dS[1][k, ln]) * (Z[1][k, ln] + step[ln] * dZ[1][k, ln])
        for k in range(npts):
            for ln in range(nl):
                probe[ln] += (S[2][k, ln] + step[ln] * dS[2][k, ln]) * (Z[2][k, ln] + step[ln] * dZ[2][k, ln])
        for j in range(sets):
            for ln in range(nl):
                probe[ln] += (y[6 + j, ln] + step[ln] * dy[6 + j, ln]) * (zm[j, ln] + step[ln] * dZm[j, ln])
        for ln in range(nl):
            rho = max(0.0, min(1.0, probe[ln] / (gap[ln] * (npts + sets))))
            smu[ln] = rho * rho * rho * gap[ln]
        _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, smu, sets, npts, E, Em, nl)
        _direction(frames, arms, cf, Kp, mu, rd, E, Em, T, lin, sets, ps, Lt, sc, ws, Bt, Di, wx, w_unit, g, dl, dy, dS, dZ, dZm, dnu,
                   np.bool_(False), nl)
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, nl)
        for ln in range(nl):
            step_y[ln] = min(1.0, STEP_FRACTION / max(inv[ln], 1e-300))
            step_z[ln] = min(1.0, STEP_FRACTION / max(inv2[ln], 1e-300))
            step[ln] = min(step_y[ln], step_z[ln])  # the shorter, for the stall test
        for ln in range(nl):
            probe[ln] = (dnu[ln] + step_y[ln]) + step_z[ln]
        for a in range(6 + sets):
            for ln in range(nl):
                probe[ln] += dy[a, ln]
        for k in range(npts):
            for ln in range(nl):
                probe[ln] += dZ[0][k, ln]
        for k in range(npts):
            for ln in range(nl):
                probe[ln] += dZ[1][k, ln]
        for k in range(npts):
            for ln in range(nl):
                probe[ln] += dZ[2][k, ln]
        # the steps, y's and z's apart, on every lane (one that stalled is retired below, before its state is read again)
        for a in range(6 + sets):
            for ln in range(nl):
                y[a, ln] += step_y[ln] * dy[a, ln]
        for j in range(sets):
            for ln in range(nl):
                zm[j, ln] += step_z[ln] * dZm[j, ln]
        for k in range(npts):
            for ln in range(nl):
                Z[0][k, ln] += step_z[ln] * dZ[0][k, ln]
                Z[1][k, ln] += step_z[ln] * dZ[1][k, ln]
                Z[2][k, ln] += step_z[ln] * dZ[2][k, ln]
        for ln in range(nl):
            nu[ln] += step_z[ln] * dnu[ln]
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
            _bound(frames, arms, cf, y, wl, mu, cap, sets, ps, lamv, S, inv, bound, nl)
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
                    s = _held_one(points[q], com, Rs[q], Z, mu, cap, sets, ps, w_unit, lam_best[q], f, wr, ln)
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


@njit(cache=True)
def jaws_of(G, points, R):  # type: ignore[no-untyped-def]
    """Read a grasp map G (6, 12V) in the jaws' form: each jaw's frame R (4, 3, 3) off its first
    point's force rows, and each point's lever arm into points (4, V, 3) (about a centre of mass at
    the origin) from its torque rows [a]× R_i: ã = (n·T_b, t·T_n, b·T_t) in the jaw's frame, a =
    R_i ã. False when G is not of that form: a point whose force rows are not its jaw's frame, or a
    NaN there (a NaN in the torque rows reaches the arms, and `_start` refuses the pair)."""
    nv = G.shape[1] // 12
    for i in range(4):
        c0 = 3 * i * nv
        for r in range(3):
            for c in range(3):
                R[i, r, c] = G[r, c0 + c]
        for v in range(nv):
            col = c0 + 3 * v
            for r in range(3):
                for c in range(3):
                    if not G[r, col + c] == R[i, r, c]:
                        return False
            a0 = R[i, 0, 2] * G[3, col + 1] + R[i, 1, 2] * G[4, col + 1] + R[i, 2, 2] * G[5, col + 1]
            a1 = R[i, 0, 0] * G[3, col + 2] + R[i, 1, 0] * G[4, col + 2] + R[i, 2, 0] * G[5, col + 2]
            a2 = R[i, 0, 1] * G[3, col] + R[i, 1, 1] * G[4, col] + R[i, 2, 1] * G[5, col]
            for r in range(3):
                points[i, v, r] = R[i, r, 0] * a0 + R[i, r, 1] * a1 + R[i, r, 2] * a2
    return True


def dual_one(G, w_unit, mu, fmax, mode, rtol, atol, max_iter, work, x_best, lam_best, stop_at=-1.0):  # type: ignore[no-untyped-def]
    """(lower, upper, settled, iterations) for one pair, G (6, 12V), force limit "normal" or
    "gripper"; `work` from `dual_work`. x_best (12V + 1,) ends as the certified primal point
    (f, s), the returned lower = min(s, upper), and lam_best (6,) as the dual λ (λᵀŵ = 1 up to
    rounding) with σ_K(−Gᵀλ) = upper, as in `capacity.capacity_one`; a pair that holds nothing may
    leave ‖λ‖ large (its dual's minimum at infinity). With stop_at ≥ 0 the method stops as soon as
    the bracket excludes stop_at. G is read in the jaws' form (`jaws_of`; one not of that form is
    refused: (0, inf, unsettled, 0 iterations)), then `dual_batch` runs it on one lane.

    A Python function over the two kernels, not a kernel itself: compiled, it would link in a
    second copy of `dual_batch` (half a minute of numba's first compile, for tests and probes
    only); called from here, `dual_batch` runs the machine code `forceclosure.fast` compiled."""
    n = G.shape[1]
    points = np.zeros((1, 4, n // 12, 3))
    Rs = np.empty((1, 4, 3, 3))
    xb = np.zeros((1, n + 1))
    lb = np.zeros((1, 6))
    lower = np.zeros(1)
    upper = np.full(1, np.inf)
    settled = np.zeros(1, dtype=np.bool_)
    iterations = np.zeros(1, dtype=np.int64)
    if jaws_of(G, points[0], Rs[0]):
        dual_batch(points, np.zeros(3), Rs, 1, w_unit, mu, fmax, mode, rtol, atol, max_iter, stop_at, work, xb, lb,
                   lower, upper, settled, iterations)
    x_best[:] = xb[0]
    lam_best[:] = lb[0]
    return lower[0], upper[0], settled[0], iterations[0]
