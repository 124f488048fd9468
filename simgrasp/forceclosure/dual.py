"""k*, the largest multiple of the object's weight a pair holds, from its dual: a barrier method in
the six multipliers and one bound per force set, with the primal barrier's certificates (`capacity`).

By weak duality, for every λ (6,) with ŵᵀλ = 1 and every (f, s) with G f + s ŵ = 0, f ∈ K:
s = −λᵀG f ≤ σ_K(−Gᵀλ), so

    k* = min_{ŵᵀλ = 1} σ_K(−Gᵀλ) = min Σ_j cap·m_j   s.t.  m_j ≥ 0,  m_j ≥ μ‖c_t,v‖ + c_n,v  (v ∈ j),

with c_v = −G_vᵀλ (3,) in point v's contact frame, over the force sets j (`kernels.force_sets`;
cap = `kernels.set_cap`; the "normal" and "gripper" limits). In second-order-cone form each point's
constraint is s_v = (m_j − c_n,v, μ c_t,v) ∈ Q³, linear in y = (λ, m) (6 + sets,). The barrier
method minimises t·Σ_j cap·m_j − Σ_v log(s_vᵀJ s_v) − Σ_j log m_j (J = diag(1, −1, −1)) on
ŵᵀλ = 1 from the strictly feasible start λ = ŵ/‖ŵ‖², by Newton steps with backtracking. After
each centring t grows by up to T_GROWTH (less when the bracket is within that of its tolerance),
and the point moves by its full Newton step and then along the central path's tangent to the new
t (halved until inside). A Newton step sums each point's cone Hessian into the 6 × 6 λ block
(point-last arrays, so the sums over a pair's points vectorise), eliminates the bounds m (their
block is diagonal: the sets do not couple), and solves the equilibrated 6 × 6 Schur complement
for −∇, ŵ and the tangent with one Cholesky factor — against the primal method's 12V + 1
variables.

The primal point is that of the centred point's Newton step (the barrier's linearised gradient):
z_v = −(∇ψ_v(s_v) + ∇²ψ_v(s_v)·Δs_v)/t ∈ Q³ and the force f_v = (−μ z_v1, −μ z_v2, z_v0) in its
friction cone; the Newton system's λ rows make G f + s ŵ = 0 up to rounding, its m rows each set's
normal forces Σ_v f_n,v = cap − (1 − Δm_j/m_j)/(t m_j) < cap. Certified bounds, as in `capacity`:

- upper: σ_K(−Gᵀλ) at λ/ŵᵀλ (exact, closed-form) — weak duality;
- lower: s = −ŵᵀG f/‖ŵ‖² for that f (a point over its cone, or a set over its cap, by at most
  SNAP, from rounding, is put back onto it), kept only when ‖λ‖·‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s
  for the best λ so far: for any λ on ŵᵀλ = 1, s ≤ σ_K(−Gᵀλ) + ‖λ‖·‖G f + s ŵ‖ (weak duality with
  the residual), so s cannot pass the upper end by more than that share. (The residual grows like
  t², so the method does not settle tolerances below about 1e-5: the primal method takes those.)
  The returned lower end is clamped to the upper one.

A pair this does not settle (a singular Newton system, the step budget, a tolerance below what
double precision resolves) is left to the primal barrier (`capacity.capacity_one`); the
certificates do not depend on the path, only the work does.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL, _cholesky6, _cholesky_solve6
from simgrasp.forceclosure.kernels import NORM, force_sets, set_cap

T_GROWTH = 50.0  # the barrier parameter's largest factor per centring
T_START = 100.0  # the first t, in units of (points + sets)/φ(λ₀): a barrier gap of 1/100 of the start's bound
CENTRED = 0.5  # centring ends once the Newton decrement² / 2 is under this (δ < 1: the full step stays inside)
MAX_SETS = 4  # the force sets a pair has at most (four jaws)
NY = 6 + MAX_SETS  # Newton variables at most: λ and one bound per set
SNAP = 1e-9  # a force over its cone or cap by at most this fraction (rounding) is put back onto it


@nb.njit(cache=True)
def dual_work(nv):  # type: ignore[no-untyped-def]
    """The scratch arrays `dual_one` needs for V = nv points per jaw (per-point arrays point-last,
    so that the loops over a pair's points are contiguous and vectorise)."""
    npts = 4 * nv
    return (np.empty(NY), np.empty(NY), np.empty(NY), np.empty(NY), np.empty((NY, NY)), np.zeros((NY, NY)),
            np.empty(NY), np.empty(NY), np.empty((3, 6, npts)), np.empty((21, npts)), np.empty(NY), np.empty(NY),
            np.empty(6), np.empty(12 * nv), np.empty((3, npts)), np.empty((3, npts)), np.empty((6, npts)),
            np.empty((6, npts)), np.empty(npts), np.empty(npts), np.empty(NY))


@nb.njit(cache=True)
def _rows(G, mu, npts, rows, P):  # type: ignore[no-untyped-def]
    """The λ-parts of each point's slack rows, rows (3, 6, 4V): rows[:, :, v] = (G_n, −μ G_t1, −μ G_t2)
    of point v, and P (21, 4V): the lower triangle of r0 r0ᵀ − r1 r1ᵀ − r2 r2ᵀ per point (the λλ
    block of −J's pull-back)."""
    for k in range(npts):
        o = 3 * k
        for a in range(6):
            rows[0, a, k] = G[a, o + 2]
            rows[1, a, k] = -mu * G[a, o]
            rows[2, a, k] = -mu * G[a, o + 1]
    q = 0
    for a in range(6):
        for b in range(a + 1):
            for k in range(npts):
                P[q, k] = rows[0, a, k] * rows[0, b, k] - rows[1, a, k] * rows[1, b, k] - rows[2, a, k] * rows[2, b, k]
            q += 1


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
def _barrier(rows, y, t, cap, sets, ps, S):  # type: ignore[no-untyped-def]
    """t·Σ cap·m_j − Σ log(sᵀJs) − Σ log m_j at y, or inf outside the cones (one log per set);
    S (3, 4V) is scratch."""
    for j in range(sets):
        if y[6 + j] <= 0.0:
            return np.inf
    _slacks(rows, y, sets, ps, S, True)
    val = 0.0
    for j in range(sets):
        m = y[6 + j]
        prod = m
        for v in range(ps):
            k = j * ps + v
            q = S[0, k] * S[0, k] - S[1, k] * S[1, k] - S[2, k] * S[2, k]
            if S[0, k] <= 0.0 or q <= 0.0:
                return np.inf
            prod *= q
        if not (1e-290 < prod < 1e290):  # the product could under- or overflow: the logs one by one
            val += t * cap * m - np.log(m)
            for v in range(ps):
                k = j * ps + v
                val -= np.log(S[0, k] * S[0, k] - S[1, k] * S[1, k] - S[2, k] * S[2, k])
        else:
            val += t * cap * m - np.log(prod)
    return val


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
            if x > best:
                best = x
        total += cap * best
    return total


@nb.njit(cache=True, fastmath={"reassoc", "contract", "nsz"})
def _newton(rows, P, y, t, cap, sets, ps, w_unit, grad, H, L, d, y1, y2, rhs, sc, corr, S, W, AW, gk, ak, tan):  # type: ignore[no-untyped-def]
    """The Newton direction d (6 + sets,) of t·Σ cap m_j − Σ log(sᵀJs) − Σ log m_j at y on
    ŵᵀλ = 1, and in tan the central path's tangent dy/dt there; returns the decrement² −∇ᵀd, or −1
    when the Hessian is singular. grad is left at y; H, L, y1, y2, rhs, sc, corr, S (3, 4V),
    W, AW (6, 4V), gk, ak (4V,) are scratch. The sums over a pair's points are reassociated
    (vectorised); each is still the same for the same input."""
    npts = sets * ps
    _slacks(rows, y, sets, ps, S, True)
    # −log(sᵀJs): ∇_s = −2Js/q, ∇²_s = 4 Js sᵀJ/q² − 2J/q with Js = (s0, −s1, −s2)
    for k in range(npts):
        q = S[0, k] * S[0, k] - S[1, k] * S[1, k] - S[2, k] * S[2, k]
        gk[k] = -2.0 / q
        ak[k] = 4.0 / (q * q)
    for a in range(6):
        for k in range(npts):
            wk = S[0, k] * rows[0, a, k] - S[1, k] * rows[1, a, k] - S[2, k] * rows[2, a, k]
            W[a, k] = wk
            AW[a, k] = ak[k] * wk
    for a in range(6):
        acc = 0.0
        for k in range(npts):
            acc += gk[k] * W[a, k]
        grad[a] = acc
    q = 0
    for a in range(6):
        for b in range(a + 1):
            acc = 0.0
            for k in range(npts):
                acc += AW[a, k] * W[b, k] + gk[k] * P[q, k]
            H[a, b] = acc
            q += 1
    # the m_j rows (∂s_v/∂m_j = e_0 for the set's points; the sets do not couple, so H_mm is
    # diagonal): m is eliminated, leaving the 6 × 6 Schur complement A − B D⁻¹ Bᵀ for λ
    for a in range(6):
        rhs[a] = -grad[a]
    for j in range(sets):
        mj = y[6 + j]
        lo = j * ps
        gm = t * cap - 1.0 / mj
        hmm = 1.0 / (mj * mj)
        for k in range(lo, lo + ps):
            gm += gk[k] * S[0, k]
            hmm += ak[k] * S[0, k] * S[0, k] + gk[k]
        grad[6 + j] = gm
        sc[6 + j] = hmm
        for b in range(6):
            acc = 0.0
            for k in range(lo, lo + ps):
                acc += AW[b, k] * S[0, k] + gk[k] * rows[0, b, k]
            L[6 + j, b] = acc  # B's column j, kept in the spare rows of L
        for a in range(6):
            ba = L[6 + j, a] / hmm
            rhs[a] += ba * gm
            for b in range(a + 1):
                H[a, b] -= ba * L[6 + j, b]
    # equilibrate (the slacks of the points that carry the load shrink like 1/t, so the scale of
    # the system spans many decades), factor, and solve for the reduced −∇ and ŵ together
    for a in range(6):
        y2[a] = 1.0 / np.sqrt(H[a, a]) if H[a, a] > 0.0 else 1.0
    for a in range(6):
        for b in range(a + 1):
            H[a, b] *= y2[a] * y2[b]
    if not _cholesky6(H, L, corr):
        for a in range(6):
            H[a, a] += 1e-12
        if not _cholesky6(H, L, corr):
            return -1.0
    for a in range(6):  # the tangent's reduced right-hand side: B D⁻¹ c_m (c = ∇ Σ cap m_j)
        acc = 0.0
        for j in range(sets):
            acc += L[6 + j, a] * cap / sc[6 + j]
        tan[a] = acc * y2[a]
    for a in range(6):
        y1[a] = rhs[a] * y2[a]
        d[a] = w_unit[a] * y2[a]
    _cholesky_solve6(L, corr, y1, y1)  # y1 = S⁻¹r, d = S⁻¹ŵ, tan = S⁻¹ B D⁻¹ c_m in the scaled variables
    _cholesky_solve6(L, corr, d, d)
    _cholesky_solve6(L, corr, tan, tan)
    wy1 = 0.0
    wy2 = 0.0
    wt = 0.0
    for a in range(6):
        y1[a] *= y2[a]
        d[a] *= y2[a]
        tan[a] *= y2[a]
        wy1 += w_unit[a] * y1[a]
        wy2 += w_unit[a] * d[a]
        wt += w_unit[a] * tan[a]
    dec2 = 0.0
    for a in range(6):
        tan[a] -= d[a] * wt / wy2
        d[a] = y1[a] - d[a] * wy1 / wy2
        dec2 -= grad[a] * d[a]
    for j in range(sets):  # back-substitution: d_m = D⁻¹(−∇_m − Bᵀ d_λ), and the tangent's
        acc = -grad[6 + j]
        acc_t = -cap
        for b in range(6):
            acc -= L[6 + j, b] * d[b]
            acc_t -= L[6 + j, b] * tan[b]
        d[6 + j] = acc / sc[6 + j]
        tan[6 + j] = acc_t / sc[6 + j]
        dec2 -= grad[6 + j] * d[6 + j]
    return max(dec2, 0.0)


@nb.njit(cache=True)
def _newton_forces(G, rows, y, d, t, mu, cap, sets, ps, w_unit, f, wr, S, E):  # type: ignore[no-untyped-def]
    """The primal point of the Newton step d at y: z_v = −(∇_sψ_v + ∇²_sψ_v Δs_v)/t with Δs_v the
    step's change of s_v, f_v = (−μ z_v1, −μ z_v2, z_v0). Its wrench balances s·ŵ up to rounding
    (the Newton system's λ rows); returns s = −ŵᵀG f/‖ŵ‖², or −1 when a point leaves its cone or a
    set its cap (a decrement too large). wr (6,) ends as G f; S, E (3, 4V) are scratch."""
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    _slacks(rows, y, sets, ps, S, True)
    _slacks(rows, d, sets, ps, E, True)
    for j in range(sets):
        zsum = 0.0
        for v in range(ps):
            k = j * ps + v
            s0 = S[0, k]
            s1 = S[1, k]
            s2 = S[2, k]
            e0 = E[0, k]
            e1 = E[1, k]
            e2 = E[2, k]
            q = s0 * s0 - s1 * s1 - s2 * s2
            jsd = s0 * e0 - s1 * e1 - s2 * e2  # (Js)ᵀΔs
            # z = (2 Js/q − 4 (Js·Δs) Js/q² + 2 JΔs/q)/t
            z0 = (2.0 * s0 / q - 4.0 * jsd * s0 / (q * q) + 2.0 * e0 / q) / t
            z1 = (-2.0 * s1 / q + 4.0 * jsd * s1 / (q * q) - 2.0 * e1 / q) / t
            z2 = (-2.0 * s2 / q + 4.0 * jsd * s2 / (q * q) - 2.0 * e2 / q) / t
            zt = np.sqrt(z1 * z1 + z2 * z2)
            if not (z0 > 0.0 and zt <= (1.0 + SNAP) * z0):
                return -1.0
            if zt >= z0:  # over its cone by rounding: onto it
                z1 *= (1.0 - 1e-15) * z0 / zt
                z2 *= (1.0 - 1e-15) * z0 / zt
            o = 3 * k
            f[o] = -mu * z1
            f[o + 1] = -mu * z2
            f[o + 2] = z0
            zsum += z0
        if not (zsum <= (1.0 + SNAP) * cap):
            return -1.0
        if zsum > cap:  # over its cap by rounding: into it
            sc = (1.0 - 1e-15) * cap / zsum
            for v in range(ps):
                o = 3 * (j * ps + v)
                f[o] *= sc
                f[o + 1] *= sc
                f[o + 2] *= sc
    for a in range(6):
        acc = 0.0
        for jj in range(G.shape[1]):
            acc += G[a, jj] * f[jj]
        wr[a] = acc
    s = 0.0
    for a in range(6):
        s -= w_unit[a] * wr[a]
    return s / wn2


@nb.njit(cache=True)
def dual_one(G, w_unit, mu, fmax, mode, rtol, atol, max_newton, work, x_best, lam_best, stop_at=-1.0):  # type: ignore[no-untyped-def]
    """(lower, upper, settled, steps) for one pair, G (6, 12V), force limit "normal" or "gripper";
    `work` from `dual_work`. x_best (12V + 1,) ends as the certified primal point (f, s), the
    returned lower = min(s, upper), and lam_best (6,) as the dual λ (λᵀŵ = 1 up to rounding) with
    σ_K(−Gᵀλ) = upper, as in `capacity.capacity_one`; a pair that holds nothing may leave ‖λ‖ large
    (its dual's minimum at infinity). With stop_at ≥ 0 the method stops as soon as the bracket
    excludes stop_at."""
    y, grad, d, yn, H, L, y1, y2, rows, P, sc, corr, wr, f, S, E, W, AW, gk, ak, tan = work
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
    ny = 6 + sets
    _rows(G, mu, npts, rows, P)
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    for a in range(6):
        y[a] = w_unit[a] / wn2
        lam_best[a] = 0.0
    lower = 0.0
    upper = _upper(rows, y, cap, sets, ps, S)
    for a in range(6):
        lam_best[a] = y[a]
    if upper <= atol:  # no set pushes against ŵ enough to matter: k* ≤ atol
        return 0.0, upper, True, 0
    # strictly feasible bounds: each set's max, plus a margin of the largest one
    _slacks(rows, y, sets, ps, S, False)
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            k = j * ps + v
            x = np.sqrt(S[1, k] * S[1, k] + S[2, k] * S[2, k]) - S[0, k]  # μ‖c_t‖ + c_n
            if x > best:
                best = x
        y[6 + j] = best
    margin = 0.0
    for j in range(sets):
        margin = max(margin, y[6 + j])
    margin = 0.5 * margin + 1e-9
    for j in range(sets):
        y[6 + j] += margin
    t = T_START * (sets + npts) / upper  # the barrier's duality gap is about (sets + points)/t
    steps = 0
    while steps < max_newton:
        centred = False
        here = np.inf  # the barrier's value at y for this t, once known
        for _ in range(50):  # centring at t
            steps += 1
            dec2 = _newton(rows, P, y, t, cap, sets, ps, w_unit, grad, H, L, d, y1, y2, yn, sc, corr, S, W, AW, gk,
                           ak, tan)
            if dec2 < 0.0:
                return min(lower, upper), upper, upper - lower <= rtol * upper + atol, steps
            if 0.5 * dec2 < CENTRED:
                centred = True
                break
            if here == np.inf:
                here = _barrier(rows, y, t, cap, sets, ps, S)
            alpha = 1.0
            accepted = False
            for _ls in range(40):
                for a in range(ny):
                    yn[a] = y[a] + alpha * d[a]
                trial = _barrier(rows, yn, t, cap, sets, ps, S)
                if trial <= here - 0.25 * alpha * dec2:
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted or steps >= max_newton:
                break
            here = trial
            for a in range(ny):
                y[a] = yn[a]
        # upper: σ_K(−Gᵀλ) at λ/ŵᵀλ
        wl = 0.0
        for a in range(6):
            wl += w_unit[a] * y[a]
        if wl > 0.0:
            for a in range(6):
                yn[a] = y[a] / wl
            bound = _upper(rows, yn, cap, sets, ps, S)
            if bound < upper:
                upper = bound
                for a in range(6):
                    lam_best[a] = yn[a]
        s = lower
        if centred:
            s = _newton_forces(G, rows, y, d, t, mu, cap, sets, ps, w_unit, f, wr, S, E)
            if s > lower:
                res2 = 0.0
                for a in range(6):
                    r = wr[a] + s * w_unit[a]
                    res2 += r * r
                # s − k* ≤ ‖λ‖‖G f + s ŵ‖ for any λ on ŵᵀλ = 1 (weak duality with the residual),
                # so the rule is the primal method's, in units of ‖λ‖ instead of 1/‖ŵ‖
                lam_norm = 0.0
                for a in range(6):
                    lam_norm += lam_best[a] * lam_best[a]
                if np.sqrt(res2 * lam_norm) <= FEASIBILITY_RTOL * s:
                    lower = s
                    for jj in range(n):
                        x_best[jj] = f[jj]
                    x_best[n] = s
        if upper - lower <= rtol * upper + atol or upper <= 0.0:
            return min(lower, upper), upper, True, steps
        if stop_at >= 0.0 and (lower > stop_at or upper < stop_at):
            return min(lower, upper), upper, False, steps
        if not centred:
            return min(lower, upper), upper, False, steps
        # the gap (upper − s) shrinks like 1/t: grow t to about where it halves the tolerance, by at
        # most T_GROWTH (a larger t only costs conditioning)
        tol = rtol * upper + atol
        gap = upper - max(s, lower)
        t_next = t * min(T_GROWTH, max(2.0, gap / (0.5 * tol)))
        # predictor: the centred point's full Newton step (δ < 1: inside), then along the central
        # path's tangent dy/dt = −H⁻¹∇(Σ cap m) (on ŵᵀλ = 1) to t_next, halved until inside
        step = t_next - t
        for _ in range(30):
            for a in range(ny):
                yn[a] = y[a] + d[a] + step * tan[a]
            if _barrier(rows, yn, t_next, cap, sets, ps, S) < np.inf:
                for a in range(ny):
                    y[a] = yn[a]
                break
            step *= 0.5
        t = t_next
    return min(lower, upper), upper, upper - lower <= rtol * upper + atol, steps
