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
"""

from __future__ import annotations

import numba as nb
import numpy as np

from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL, _cholesky6, _cholesky_solve6
from simgrasp.forceclosure.kernels import NORM, force_sets, set_cap

STEP_FRACTION = 0.99  # of the step to the cones' boundary
MIN_STEP = 1e-10  # a shorter step is a stall: the pair goes to the primal method
CLOSE_FACTOR = 10.0  # σ_K(−Gᵀλ) is evaluated once the method's own gap is within this many tolerances
MAX_SETS = 4  # the force sets a pair has at most (four jaws)
NY = 6 + MAX_SETS  # unknowns at most: λ and one bound per set
W_ROW, WI_ROW, Q_ROW, LAM_ROW = 0, 6, 12, 18  # the rows of W, W⁻¹, W⁻² and Λ in the scaling array (21, 4V)


@nb.njit(cache=True)
def dual_work(nv):  # type: ignore[no-untyped-def]
    """The scratch arrays `dual_one` needs for V = nv points per jaw. Per-point arrays are
    point-last, (rows, 4V), so the loops over a pair's points are contiguous: rows
    (3, 6, 4V), the slacks S and forces Z (3, 4V), the scaling's scratch V (6, 4V), the scalings
    W, W⁻¹, W⁻² and the scaled points Λ (21, 4V, `_scaling`), W⁻² rows (3, 6, 4V), the right-hand
    sides E and the directions ΔS, ΔZ (3, 4V); per set (MAX_SETS,) or y-sized (NY,) vectors, 6 × 6
    matrices for the Schur complement, and a last (4V,) scratch for the steps."""
    npts = 4 * nv
    return (np.empty(NY), np.empty(MAX_SETS), np.empty((3, 6, npts)), np.empty((3, npts)), np.empty((3, npts)),
            np.empty((6, npts)), np.empty((21, npts)), np.empty((3, 6, npts)), np.empty((6, 6)), np.empty((6, 6)),
            np.empty(6), np.empty((6, MAX_SETS)), np.empty(MAX_SETS), np.empty((4, MAX_SETS)), np.empty(NY),
            np.empty((3, npts)), np.empty(MAX_SETS), np.empty((3, npts)), np.empty((3, npts)), np.empty(NY),
            np.empty(MAX_SETS), np.empty(NY), np.empty(6), np.empty(6), np.empty(12 * nv), np.empty(6), np.empty(6),
            np.empty(npts))


@nb.njit(cache=True)
def _rows(G, mu, npts, rows):  # type: ignore[no-untyped-def]
    """The λ-parts of each point's slack rows, rows (3, 6, 4V): rows[:, :, v] = (G_n, −μ G_t1, −μ G_t2)
    of point v, so that s_v = rows_vᵀλ + m_j e₀."""
    for k in range(npts):
        o = 3 * k
        for a in range(6):
            rows[0, a, k] = G[a, o + 2]
            rows[1, a, k] = -mu * G[a, o]
            rows[2, a, k] = -mu * G[a, o + 1]


@nb.njit(cache=True)
def _slacks(rows, y, sets, ps, S, with_m):  # type: ignore[no-untyped-def]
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
    _slacks(rows, lam, sets, ps, S, False)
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


@nb.njit(cache=True, inline="always")
def _add_transpose(rows, X, Xm, sets, ps, out):  # type: ignore[no-untyped-def]
    """out (NY,) += Mᵀ(X, Xm) for per-point 3-vectors X (3, 4V) and per-set scalars Xm (sets,): the
    λ rows Σ_v rows_vᵀ X_v, the m rows Σ_{v ∈ j} X_v0 + Xm_j."""
    npts = sets * ps
    for a in range(6):
        acc = out[a]
        for k in range(npts):
            acc += rows[0, a, k] * X[0, k] + rows[1, a, k] * X[1, k] + rows[2, a, k] * X[2, k]
        out[a] = acc
    for j in range(sets):
        acc = out[6 + j] + Xm[j]
        for k in range(j * ps, (j + 1) * ps):
            acc += X[0, k]
        out[6 + j] = acc


@nb.njit(cache=True, inline="always")
def _residual(rows, S, Z, y, zm, nu, w_unit, cap, sets, ps, rd):  # type: ignore[no-untyped-def]
    """rd (NY,) = Mᵀz − c − ν(ŵ, 0): the forces' balance G f − νŵ (6) and each set's
    Σ f_n + z_j − cap; returns the duality measure sᵀz / (points + sets)."""
    npts = sets * ps
    for a in range(6):
        rd[a] = -w_unit[a] * nu
    gap = 0.0
    for j in range(sets):
        rd[6 + j] = -cap
        gap += y[6 + j] * zm[j]
    _add_transpose(rows, Z, zm, sets, ps, rd)
    for k in range(npts):
        gap += S[0, k] * Z[0, k] + S[1, k] * Z[1, k] + S[2, k] * Z[2, k]
    return gap / (npts + sets)


@nb.njit(cache=True, inline="always")
def _scaling(S, Z, y, zm, sets, npts, V, T, lin):  # type: ignore[no-untyped-def]
    """The Nesterov-Todd scaling of every cone pair, into T (21, 4V): for points, W = η(2 v vᵀ − J)
    (rows W_ROW:W_ROW + 6, the entries 00, 11, 22, 01, 02, 12) with v = w̄^½, w̄ = (s̄ + J z̄)/(2γ)
    the normalised scaling point, η = (sᵀJs / zᵀJz)^¼, so that W z = W⁻¹ s = Λ (rows LAM_ROW:+3);
    W⁻¹ = (2 Jv vᵀJ − J)/η (WI_ROW:+6), Q = W⁻² (Q_ROW:+6); for the sets' bounds (lin (4, sets):
    W, W⁻¹, W⁻² and Λ) the scalar √(m/z_j). V (6, 4V) holds v, η, 1/√(sᵀJs) and 1/√(zᵀJz)
    between the two loops. A NaN here can only spoil a step, which `dual_one` treats as a stall."""
    for k in range(npts):
        s0 = S[0, k]
        s1 = S[1, k]
        s2 = S[2, k]
        z0 = Z[0, k]
        z1 = Z[1, k]
        z2 = Z[2, k]
        ns = np.sqrt(s0 * s0 - s1 * s1 - s2 * s2)
        nz = np.sqrt(z0 * z0 - z1 * z1 - z2 * z2)
        g2 = 2.0 * np.sqrt(0.5 * (1.0 + (s0 * z0 + s1 * z1 + s2 * z2) / (ns * nz)))
        b0 = (s0 / ns + z0 / nz) / g2
        b1 = (s1 / ns - z1 / nz) / g2
        b2 = (s2 / ns - z2 / nz) / g2
        vn = 1.0 / np.sqrt(2.0 * (b0 + 1.0))  # v = (w̄ + e)/√(2(w̄₀ + 1)) = w̄^½
        V[0, k] = (b0 + 1.0) * vn
        V[1, k] = b1 * vn
        V[2, k] = b2 * vn
        V[3, k] = np.sqrt(ns / nz)
        V[4, k] = 1.0 / ns
        V[5, k] = 1.0 / nz
    for k in range(npts):
        v0 = V[0, k]
        v1 = V[1, k]
        v2 = V[2, k]
        eta = V[3, k]
        w00 = eta * (2.0 * v0 * v0 - 1.0)
        w11 = eta * (2.0 * v1 * v1 + 1.0)
        w22 = eta * (2.0 * v2 * v2 + 1.0)
        w01 = eta * 2.0 * v0 * v1
        w02 = eta * 2.0 * v0 * v2
        w12 = eta * 2.0 * v1 * v2
        T[W_ROW + 0, k] = w00
        T[W_ROW + 1, k] = w11
        T[W_ROW + 2, k] = w22
        T[W_ROW + 3, k] = w01
        T[W_ROW + 4, k] = w02
        T[W_ROW + 5, k] = w12
        ie = 1.0 / eta
        i00 = (2.0 * v0 * v0 - 1.0) * ie
        i11 = (2.0 * v1 * v1 + 1.0) * ie
        i22 = (2.0 * v2 * v2 + 1.0) * ie
        i01 = -2.0 * v0 * v1 * ie
        i02 = -2.0 * v0 * v2 * ie
        i12 = 2.0 * v1 * v2 * ie
        T[WI_ROW + 0, k] = i00
        T[WI_ROW + 1, k] = i11
        T[WI_ROW + 2, k] = i22
        T[WI_ROW + 3, k] = i01
        T[WI_ROW + 4, k] = i02
        T[WI_ROW + 5, k] = i12
        T[Q_ROW + 0, k] = i00 * i00 + i01 * i01 + i02 * i02
        T[Q_ROW + 1, k] = i01 * i01 + i11 * i11 + i12 * i12
        T[Q_ROW + 2, k] = i02 * i02 + i12 * i12 + i22 * i22
        T[Q_ROW + 3, k] = i00 * i01 + i01 * i11 + i02 * i12
        T[Q_ROW + 4, k] = i00 * i02 + i01 * i12 + i02 * i22
        T[Q_ROW + 5, k] = i01 * i02 + i11 * i12 + i12 * i22
        z0 = Z[0, k]
        z1 = Z[1, k]
        z2 = Z[2, k]
        T[LAM_ROW + 0, k] = w00 * z0 + w01 * z1 + w02 * z2
        T[LAM_ROW + 1, k] = w01 * z0 + w11 * z1 + w12 * z2
        T[LAM_ROW + 2, k] = w02 * z0 + w12 * z1 + w22 * z2
    for j in range(sets):
        m = y[6 + j]
        lin[0, j] = np.sqrt(m / zm[j])
        lin[1, j] = 1.0 / lin[0, j]
        lin[2, j] = zm[j] / m
        lin[3, j] = np.sqrt(m * zm[j])


@nb.njit(cache=True, inline="always")
def _factor(rows, T, lin, sets, ps, QR, H, L, dinv, B, D, scale, wsol, w_unit):  # type: ignore[no-untyped-def]
    """Sum Mᵀ W⁻² M: its λλ block into H (6, 6), the λ-m columns into B (6, sets) and the diagonal
    m block into D (sets,); factor the equilibrated Schur complement H − B D⁻¹ Bᵀ (L, dinv, with
    the equilibration in `scale`) and leave its solve with ŵ in wsol; returns ŵᵀ wsol, or −1 when
    the complement is singular."""
    npts = sets * ps
    for a in range(6):
        for k in range(npts):
            r0 = rows[0, a, k]
            r1 = rows[1, a, k]
            r2 = rows[2, a, k]
            QR[0, a, k] = T[Q_ROW + 0, k] * r0 + T[Q_ROW + 3, k] * r1 + T[Q_ROW + 4, k] * r2
            QR[1, a, k] = T[Q_ROW + 3, k] * r0 + T[Q_ROW + 1, k] * r1 + T[Q_ROW + 5, k] * r2
            QR[2, a, k] = T[Q_ROW + 4, k] * r0 + T[Q_ROW + 5, k] * r1 + T[Q_ROW + 2, k] * r2
    for a in range(6):
        for b in range(a + 1):
            acc = 0.0
            for k in range(npts):
                acc += rows[0, a, k] * QR[0, b, k] + rows[1, a, k] * QR[1, b, k] + rows[2, a, k] * QR[2, b, k]
            H[a, b] = acc
    for j in range(sets):
        dd = lin[2, j]
        for k in range(j * ps, (j + 1) * ps):
            dd += T[Q_ROW + 0, k]
        D[j] = dd
        for b in range(6):
            acc = 0.0
            for k in range(j * ps, (j + 1) * ps):
                acc += QR[0, b, k]
            B[b, j] = acc
    for a in range(6):
        for b in range(a + 1):
            acc = H[a, b]
            for j in range(sets):
                acc -= B[a, j] * B[b, j] / D[j]
            H[a, b] = acc
    for a in range(6):  # equilibrate: the scales of the load-carrying points span many decades
        scale[a] = 1.0 / np.sqrt(H[a, a]) if H[a, a] > 0.0 else 1.0
    for a in range(6):
        for b in range(a + 1):
            H[a, b] *= scale[a] * scale[b]
    if not _cholesky6(H, L, dinv):  # rank(G) < 6: λ has a direction no point sees, a tiny ridge fixes it
        for a in range(6):
            H[a, a] += 1e-12
        if not _cholesky6(H, L, dinv):
            return -1.0
    for a in range(6):
        wsol[a] = w_unit[a] * scale[a]
    _cholesky_solve6(L, dinv, wsol, wsol)
    wx = 0.0
    for a in range(6):
        wsol[a] *= scale[a]
        wx += w_unit[a] * wsol[a]
    return wx


@nb.njit(cache=True, inline="always")
def _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm,  # type: ignore[no-untyped-def]
               g_given):
    """The step for the scaled complementarity right-hand side, given as E = W⁻¹ d̃ (3, 4V) and
    Em (sets,): solves Mᵀ W⁻² M Δy + (ŵ, 0) Δν = g = rd + Mᵀ E, ŵᵀΔλ = 0 (g (NY,) is formed here
    unless g_given), and fills Δy = (Δλ, Δm) (NY,), ΔS = M Δy and ΔZ = E − W⁻² ΔS (3, 4V),
    ΔZm (sets,); returns Δν."""
    npts = sets * ps
    if not g_given:  # g = rd + Mᵀ E
        for a in range(6 + sets):
            g[a] = rd[a]
        _add_transpose(rows, E, Em, sets, ps, g)
    for a in range(6):
        acc = g[a]
        for j in range(sets):
            acc -= B[a, j] * g[6 + j] / D[j]
        dy[a] = acc * scale[a]
    _cholesky_solve6(L, dinv, dy, dy)
    wd = 0.0
    for a in range(6):
        dy[a] *= scale[a]
        wd += w_unit[a] * dy[a]
    dnu = wd / wx
    for a in range(6):
        dy[a] -= dnu * wsol[a]
    for j in range(sets):
        acc = g[6 + j]
        for b in range(6):
            acc -= B[b, j] * dy[b]
        dy[6 + j] = acc / D[j]
        dZm[j] = Em[j] - lin[2, j] * dy[6 + j]
    _slacks(rows, dy, sets, ps, dS, True)  # ΔS = M Δy
    for k in range(npts):
        d0 = dS[0, k]
        d1 = dS[1, k]
        d2 = dS[2, k]
        dZ[0, k] = E[0, k] - (T[Q_ROW + 0, k] * d0 + T[Q_ROW + 3, k] * d1 + T[Q_ROW + 4, k] * d2)
        dZ[1, k] = E[1, k] - (T[Q_ROW + 3, k] * d0 + T[Q_ROW + 1, k] * d1 + T[Q_ROW + 5, k] * d2)
        dZ[2, k] = E[2, k] - (T[Q_ROW + 4, k] * d0 + T[Q_ROW + 5, k] * d1 + T[Q_ROW + 2, k] * d2)
    return dnu


@nb.njit(cache=True, inline="always")
def _cone_inverse_step(X, rnorm, dX, npts, out):  # type: ignore[no-untyped-def]
    """max(0, max_k 1/α_k) over the points' cones: α_k the step from X[:, k] along dX[:, k] to its
    cone's boundary (`_max_step`), with rnorm (4V,) = 1/√(xᵀJx) (`_scaling`); out (4V,) is
    scratch. A NaN here can only spoil a step, which `dual_one` treats as a stall."""
    for k in range(npts):
        x0 = X[0, k]
        x1 = X[1, k]
        x2 = X[2, k]
        d0 = dX[0, k]
        d1 = dX[1, k]
        d2 = dX[2, k]
        rn = rnorm[k]
        b0 = x0 * rn
        b1 = x1 * rn
        b2 = x2 * rn
        xd = b0 * d0 - b1 * d1 - b2 * d2
        fct = (xd + d0) / (b0 + 1.0)
        r1 = (d1 - fct * b1) * rn
        r2 = (d2 - fct * b2) * rn
        out[k] = np.sqrt(r1 * r1 + r2 * r2) - xd * rn
    inv = 0.0
    for k in range(npts):
        if out[k] > inv:
            inv = out[k]
    return inv


@nb.njit(cache=True, inline="always")
def _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out):  # type: ignore[no-untyped-def]
    """The largest α with s + αΔs and z + αΔz in their cones (both strictly inside; about 1e300
    when unbounded): for x ∈ int Q³ the boundary is at 1/max(0, ‖ρ₁‖ − ρ₀), ρ = P(x^(−½)) d (P the
    quadratic representation) in the normalised frame of x (ECOS's formula); V from `_scaling`, out (4V,) is scratch."""
    inv = max(_cone_inverse_step(S, V[4], dS, npts, out), _cone_inverse_step(Z, V[5], dZ, npts, out))
    for j in range(sets):
        inv = max(inv, -dy[6 + j] / y[6 + j])
        inv = max(inv, -dZm[j] / zm[j])
    return 1.0 / max(inv, 1e-300)


@nb.njit(cache=True, inline="always")
def _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, smu, sets, npts, E, Em):  # type: ignore[no-untyped-def]
    """Mehrotra's combined right-hand side from the affine step (ΔS, ΔZ): d̃ = −Λ + Λ⧹(σμe −
    (W⁻¹ΔS)∘(WΔZ)) (∘ the Jordan product of Q³, ⧹ its inverse), returned as E = W⁻¹ d̃ =
    −z + W⁻¹(Λ⧹…) (3, 4V) and Em (sets,)."""
    for k in range(npts):
        d0 = dS[0, k]
        d1 = dS[1, k]
        d2 = dS[2, k]
        a0 = T[WI_ROW + 0, k] * d0 + T[WI_ROW + 3, k] * d1 + T[WI_ROW + 4, k] * d2
        a1 = T[WI_ROW + 3, k] * d0 + T[WI_ROW + 1, k] * d1 + T[WI_ROW + 5, k] * d2
        a2 = T[WI_ROW + 4, k] * d0 + T[WI_ROW + 5, k] * d1 + T[WI_ROW + 2, k] * d2
        e0 = dZ[0, k]
        e1 = dZ[1, k]
        e2 = dZ[2, k]
        b0 = T[W_ROW + 0, k] * e0 + T[W_ROW + 3, k] * e1 + T[W_ROW + 4, k] * e2
        b1 = T[W_ROW + 3, k] * e0 + T[W_ROW + 1, k] * e1 + T[W_ROW + 5, k] * e2
        b2 = T[W_ROW + 4, k] * e0 + T[W_ROW + 5, k] * e1 + T[W_ROW + 2, k] * e2
        t0 = smu - (a0 * b0 + a1 * b1 + a2 * b2)
        t1 = -(a0 * b1 + b0 * a1)
        t2 = -(a0 * b2 + b0 * a2)
        l0 = T[LAM_ROW + 0, k]
        l1 = T[LAM_ROW + 1, k]
        l2 = T[LAM_ROW + 2, k]
        u0 = (l0 * t0 - l1 * t1 - l2 * t2) / (l0 * l0 - l1 * l1 - l2 * l2)
        u1 = (t1 - u0 * l1) / l0
        u2 = (t2 - u0 * l2) / l0
        E[0, k] = -Z[0, k] + T[WI_ROW + 0, k] * u0 + T[WI_ROW + 3, k] * u1 + T[WI_ROW + 4, k] * u2
        E[1, k] = -Z[1, k] + T[WI_ROW + 3, k] * u0 + T[WI_ROW + 1, k] * u1 + T[WI_ROW + 5, k] * u2
        E[2, k] = -Z[2, k] + T[WI_ROW + 4, k] * u0 + T[WI_ROW + 5, k] * u1 + T[WI_ROW + 2, k] * u2
    for j in range(sets):
        ab = (dy[6 + j] * lin[1, j]) * (lin[0, j] * dZm[j])
        Em[j] = -zm[j] + lin[1, j] * (smu - ab) / lin[3, j]


@nb.njit(cache=True)
def _held(G, Z, mu, cap, sets, ps, w_unit, lam_best, f, wr):  # type: ignore[no-untyped-def]
    """The load the forces of z hold, or −1 when it is not certified: f_v = (−μ z_v1, −μ z_v2, z_v0)
    in f (12V,), projected into K (a point outside its cone put onto it, a set over its cap scaled
    into it; the balance check below is what certifies),
    s = −ŵᵀG f/‖ŵ‖², kept when ‖λ_best‖·‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s; wr (6,) ends as G f."""
    for j in range(sets):
        zsum = 0.0
        for v in range(ps):
            zsum += Z[0, j * ps + v]
        scale = (1.0 - 1e-15) * cap / zsum if zsum > cap else 1.0
        for v in range(ps):
            k = j * ps + v
            z0 = Z[0, k]
            z1 = Z[1, k]
            z2 = Z[2, k]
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
    wn2 = 0.0
    s = 0.0
    for a in range(6):
        acc = 0.0
        for jj in range(G.shape[1]):
            acc += G[a, jj] * f[jj]
        wr[a] = acc
        s -= w_unit[a] * acc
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


# No fast-math anywhere here: with it, a process that compiles these kernels and one that loads
# them from numba's cache got k* apart by up to 6e-10, and a seed must give identical results.
@nb.njit(cache=True, error_model="numpy")
def dual_one(G, w_unit, mu, fmax, mode, rtol, atol, max_iter, work, x_best, lam_best, stop_at=-1.0):  # type: ignore[no-untyped-def]
    """(lower, upper, settled, iterations) for one pair, G (6, 12V), force limit "normal" or
    "gripper"; `work` from `dual_work`. x_best (12V + 1,) ends as the certified primal point
    (f, s), the returned lower = min(s, upper), and lam_best (6,) as the dual λ (λᵀŵ = 1 up to
    rounding) with σ_K(−Gᵀλ) = upper, as in `capacity.capacity_one`; a pair that holds nothing may
    leave ‖λ‖ large (its dual's minimum at infinity). With stop_at ≥ 0 the method stops as soon as
    the bracket excludes stop_at."""
    (y, zm, rows, S, Z, V, T, QR, H, L, dinv, B, D, lin, rd, E, Em, dS, dZ, dy, dZm, g, scale, wsol, f, wr,
     lam, out) = work
    n = G.shape[1]
    for j in range(n + 1):
        x_best[j] = 0.0
    if mode == NORM:  # the per-point ball limit has another support function: not this method's
        for a in range(6):
            lam_best[a] = 0.0
        return 0.0, np.inf, False, 0
    npts = n // 3
    sets, ps = force_sets(mode, npts)
    cap = set_cap(fmax, mode)
    _rows(G, mu, npts, rows)
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    for a in range(6):
        y[a] = w_unit[a] / wn2
        lam_best[a] = y[a]
    lower = 0.0
    upper = _upper(rows, y, cap, sets, ps, S)
    if upper <= atol:  # no set pushes against ŵ enough to matter: k* ≤ atol
        return 0.0, upper, True, 0
    # strictly feasible bounds: each set's largest point value, plus half the largest of them
    _slacks(rows, y, sets, ps, S, False)
    top = 0.0
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            k = j * ps + v
            best = max(best, np.sqrt(S[1, k] * S[1, k] + S[2, k] * S[2, k]) - S[0, k])  # μ‖c_t‖ + c_n
        y[6 + j] = best
        top = max(top, best)
    for j in range(sets):
        y[6 + j] += 0.5 * top + 1e-9
    # forces: pure normal forces that fill each set's cap with its bound's multiplier
    fill = cap / (ps + 1)
    for k in range(npts):
        Z[0, k] = fill
        Z[1, k] = 0.0
        Z[2, k] = 0.0
    for j in range(sets):
        zm[j] = fill
    nu = 0.0
    for a in range(6):
        acc = 0.0
        for k in range(npts):
            acc += rows[0, a, k] * fill
        nu += w_unit[a] * acc
    nu /= wn2
    it = 0
    while it < max_iter:
        it += 1
        _slacks(rows, y, sets, ps, S, True)
        gap = _residual(rows, S, Z, y, zm, nu, w_unit, cap, sets, ps, rd)
        _scaling(S, Z, y, zm, sets, npts, V, T, lin)
        wx = _factor(rows, T, lin, sets, ps, QR, H, L, dinv, B, D, scale, wsol, w_unit)
        if not wx > 0.0:
            break
        # predictor: d̃ = −Λ, i.e. E = −z, for which rd + Mᵀ E = −c − (ŵ, 0) ν
        for c in range(3):
            for k in range(npts):
                E[c, k] = -Z[c, k]
        for a in range(6):
            g[a] = -w_unit[a] * nu
        for j in range(sets):
            Em[j] = -zm[j]
            g[6 + j] = -cap
        _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm, True)
        step = min(1.0, _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out))
        after = 0.0  # sᵀz after that step
        for c in range(3):
            for k in range(npts):
                after += (S[c, k] + step * dS[c, k]) * (Z[c, k] + step * dZ[c, k])
        for j in range(sets):
            after += (y[6 + j] + step * dy[6 + j]) * (zm[j] + step * dZm[j])
        rho = max(0.0, min(1.0, after / (gap * (npts + sets))))
        # corrector: centring σ = ρ³ and the second-order term
        _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, rho * rho * rho * gap, sets, npts, E, Em)
        dnu = _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ,
                         dZm, False)
        step = min(1.0, STEP_FRACTION * _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out))
        probe = dnu + step  # a NaN or inf anywhere in the direction is a stall, not a step
        for a in range(6 + sets):
            probe += dy[a]
        for c in range(3):
            for k in range(npts):
                probe += dZ[c, k]
        if not (step > MIN_STEP and np.isfinite(probe)):
            break
        for a in range(6 + sets):
            y[a] += step * dy[a]
        for j in range(sets):
            zm[j] += step * dZm[j]
        for c in range(3):
            for k in range(npts):
                Z[c, k] += step * dZ[c, k]
        nu += step * dnu
        # certificates: upper from λ once the bounds' own objective Σ cap·m_j (≥ σ_K(−Gᵀλ)) comes
        # within CLOSE_FACTOR tolerances of the forces' estimate −ν (always when deciding a load),
        # lower from the forces once the estimated gap allows
        objective = 0.0
        for j in range(sets):
            objective += cap * y[6 + j]
        wl = 0.0
        for a in range(6):
            wl += w_unit[a] * y[a]
        near = stop_at >= 0.0 or objective + nu <= CLOSE_FACTOR * (rtol * objective + atol)
        if near and wl > 0.0 and np.isfinite(wl):
            for a in range(6):
                lam[a] = y[a] / wl
            bound = _upper(rows, lam, cap, sets, ps, S)
            if bound < upper:
                upper = bound
                for a in range(6):
                    lam_best[a] = lam[a]
        tol = rtol * upper + atol
        if upper + nu <= tol or (stop_at >= 0.0 and -nu > stop_at):
            s = _held(G, Z, mu, cap, sets, ps, w_unit, lam_best, f, wr)
            if s > lower:
                lower = s
                for jj in range(n):
                    x_best[jj] = f[jj]
                x_best[n] = s
        if upper - lower <= tol or upper <= 0.0:
            return min(lower, upper), upper, True, it
        if stop_at >= 0.0 and (lower > stop_at or upper < stop_at):
            return min(lower, upper), upper, False, it
    return min(lower, upper), upper, upper - lower <= rtol * upper + atol, it
