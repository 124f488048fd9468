"""k*, the largest multiple of the object's weight a pair holds, from its dual: a barrier method in
the six multipliers and one bound per force set, with the primal barrier's certificates (`capacity`).

By weak duality, for every λ (6,) with ŵᵀλ = 1 and every (f, s) with G f + s ŵ = 0, f ∈ K:
s = −λᵀG f ≤ σ_K(−Gᵀλ), so

    k* = min_{ŵᵀλ = 1} σ_K(−Gᵀλ) = min Σ_j cap·m_j   s.t.  m_j ≥ 0,  m_j ≥ μ‖c_t,v‖ + c_n,v  (v ∈ j),

with c_v = −G_vᵀλ (3,) in point v's contact frame, over the force sets j (`kernels.force_sets`;
cap = `kernels.set_cap`; the "normal" and "gripper" limits). In second-order-cone form each point's
constraint is s_v = (m_j − c_n,v, μ c_t,v) ∈ Q³, linear in y = (λ, m) (6 + sets,). The barrier
method minimises t·Σ_j cap·m_j − Σ_v log(s_vᵀJ s_v) − Σ_j log m_j (J = diag(1, −1, −1)) on
ŵᵀλ = 1 from the strictly feasible start λ = ŵ/‖ŵ‖², by Newton steps with backtracking; after
each centring t grows by up to T_GROWTH, less when the bracket is within that of its tolerance. A
Newton step solves a (6 + sets)² system (equilibrated, refined once) built point by point from
fixed 6-vectors, against the primal method's 12V + 1 variables and its 6 × 6 Schur complement.

The primal point is that of the centred point's Newton step (the barrier's linearised gradient):
z_v = −(∇ψ_v(s_v) + ∇²ψ_v(s_v)·Δs_v)/t ∈ Q³ and the force f_v = (−μ z_v1, −μ z_v2, z_v0) in its
friction cone; the Newton system's λ rows make G f + s ŵ = 0 up to rounding, its m rows each set's
normal forces Σ_v f_n,v = cap − (1 − Δm_j/m_j)/(t m_j) < cap. Certified bounds, as in `capacity`:

- upper: σ_K(−Gᵀλ) at λ/ŵᵀλ (exact, closed-form) — weak duality;
- lower: s = −ŵᵀG f/‖ŵ‖² for that f (a point over its cone, or a set over its cap, by at most
  SNAP, from rounding, is put back onto it), kept only when ‖G f + s ŵ‖ ≤ FEASIBILITY_RTOL·s·‖ŵ‖
  — the primal method's acceptance rule.

A pair this does not settle (a singular Newton system, the step budget, a tolerance below what
double precision resolves) is left to the primal barrier (`capacity.capacity_one`); the
certificates do not depend on the path, only the work does.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL
from simgrasp.forceclosure.kernels import force_sets, set_cap

T_GROWTH = 20.0  # the barrier parameter's largest factor per centring
T_START = 30.0  # the first t, in units of (points + sets)/φ(λ₀): a gap of 1/30 of the start's bound
CENTRED = 0.25  # centring ends once the Newton decrement² / 2 is under this (a full step is then near-exact)
MAX_SETS = 4  # the force sets a pair has at most (four jaws)
NY = 6 + MAX_SETS
DAMPED = 0.14  # a full Newton step once the decrement² is under this (δ < 0.38: quadratic convergence)
SNAP = 1e-9  # a force over its cone or cap by at most this fraction (rounding) is put back onto it  # Newton variables: λ and one bound per set (unused ones stay out of the system)


@nb.njit(cache=True)
def dual_work(nv):  # type: ignore[no-untyped-def]
    """The scratch arrays `dual_one` needs for V = nv points per jaw."""
    npts = 4 * nv
    return (np.empty(NY), np.empty(NY), np.empty(NY), np.empty(NY), np.empty((NY, NY)), np.zeros((NY, NY)),
            np.empty(NY), np.empty(NY), np.empty((npts, 3, 6)), np.empty((npts, 21)), np.empty(NY),
            np.empty(NY), np.empty(6), np.empty(12 * nv))


@nb.njit(cache=True)
def _rows(G, mu, npts, rows, P):  # type: ignore[no-untyped-def]
    """Per point v: the λ-parts of s_v's rows, rows[v] (3, 6) = (G_n, −μ G_t1, −μ G_t2), and
    P[v] (21,) = the lower triangle of r0 r0ᵀ − r1 r1ᵀ − r2 r2ᵀ (the λλ block of −J's pull-back)."""
    for k in range(npts):
        o = 3 * k
        for a in range(6):
            rows[k, 0, a] = G[a, o + 2]
            rows[k, 1, a] = -mu * G[a, o]
            rows[k, 2, a] = -mu * G[a, o + 1]
        q = 0
        for a in range(6):
            for b in range(a + 1):
                P[k, q] = (rows[k, 0, a] * rows[k, 0, b] - rows[k, 1, a] * rows[k, 1, b]
                           - rows[k, 2, a] * rows[k, 2, b])
                q += 1


@nb.njit(cache=True, inline="always")
def _slacks(rows, y, k, j):  # type: ignore[no-untyped-def]
    """s_v (3 floats) for point k of set j at y = (λ, m)."""
    s0 = y[6 + j]
    s1 = 0.0
    s2 = 0.0
    for a in range(6):
        s0 += rows[k, 0, a] * y[a]
        s1 += rows[k, 1, a] * y[a]
        s2 += rows[k, 2, a] * y[a]
    return s0, s1, s2


@nb.njit(cache=True)
def _barrier(rows, y, t, cap, sets, ps):  # type: ignore[no-untyped-def]
    """t·Σ cap·m_j − Σ log(sᵀJs) − Σ log m_j at y, or inf outside the cones (one log per set)."""
    val = 0.0
    for j in range(sets):
        m = y[6 + j]
        if m <= 0.0:
            return np.inf
        prod = m
        for v in range(ps):
            s0, s1, s2 = _slacks(rows, y, j * ps + v, j)
            q = s0 * s0 - s1 * s1 - s2 * s2
            if s0 <= 0.0 or q <= 0.0:
                return np.inf
            prod *= q
        if prod < 1e-290:  # the product could underflow: the logs one by one
            val += t * cap * m - np.log(m)
            for v in range(ps):
                s0, s1, s2 = _slacks(rows, y, j * ps + v, j)
                val -= np.log(s0 * s0 - s1 * s1 - s2 * s2)
        else:
            val += t * cap * m - np.log(prod)
    return val


@nb.njit(cache=True)
def _upper(rows, lam, mu, cap, sets, ps):  # type: ignore[no-untyped-def]
    """σ_K(−Gᵀλ) = Σ_j cap·max(0, max_v μ‖c_t,v‖ + c_n,v) with c_n = −r0·λ, μ c_t = (r1, r2)·λ."""
    total = 0.0
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            k = j * ps + v
            cn = 0.0
            u1 = 0.0
            u2 = 0.0
            for a in range(6):
                cn -= rows[k, 0, a] * lam[a]
                u1 += rows[k, 1, a] * lam[a]
                u2 += rows[k, 2, a] * lam[a]
            x = np.sqrt(u1 * u1 + u2 * u2) + cn
            if x > best:
                best = x
        total += cap * best
    return total


@nb.njit(cache=True)
def _solve(L, b, out, n):  # type: ignore[no-untyped-def]
    """Solve L Lᵀ out = b for the leading n × n factor L."""
    for r in range(n):
        acc = b[r]
        for k in range(r):
            acc -= L[r, k] * out[k]
        out[r] = acc / L[r, r]
    for r in range(n - 1, -1, -1):
        acc = out[r]
        for k in range(r + 1, n):
            acc -= L[k, r] * out[k]
        out[r] = acc / L[r, r]


@nb.njit(cache=True)
def _refined_solve(S, L, b, out, corr, n):  # type: ignore[no-untyped-def]
    """Solve S out = b (S symmetric, L its Cholesky factor) with one step of iterative refinement."""
    _solve(L, b, out, n)
    for r in range(n):
        acc = b[r]
        for c in range(n):
            acc -= S[r, c] * out[c]
        corr[r] = acc
    _solve(L, corr, corr, n)
    for r in range(n):
        out[r] += corr[r]


@nb.njit(cache=True)
def _cholesky(S, L, n):  # type: ignore[no-untyped-def]
    """The Cholesky factor of the leading n × n block of S; False if it is not positive definite."""
    for r in range(n):
        for c in range(r + 1):
            acc = S[r, c]
            for k in range(c):
                acc -= L[r, k] * L[c, k]
            if r == c:
                if acc <= 0.0:
                    return False
                L[r, r] = np.sqrt(acc)
            else:
                L[r, c] = acc / L[c, c]
    return True


@nb.njit(cache=True)
def _newton(rows, P, y, t, cap, sets, ps, w_unit, grad, H, L, d, y1, y2, rhs, wr, sc, corr):  # type: ignore[no-untyped-def]
    """The Newton direction d (6 + sets,) of t·Σ cap m_j − Σ log(sᵀJs) − Σ log m_j at y on
    ŵᵀλ = 1; returns the decrement² −∇ᵀd, or −1 when the Hessian is singular. grad, H, L, y1, y2,
    rhs, wr are scratch (grad and H are left at y)."""
    ny = 6 + sets
    for a in range(ny):
        grad[a] = 0.0
        for b in range(a + 1):
            H[a, b] = 0.0
    for j in range(sets):
        mj = y[6 + j]
        grad[6 + j] += t * cap - 1.0 / mj
        H[6 + j, 6 + j] += 1.0 / (mj * mj)
        for v in range(ps):
            k = j * ps + v
            s0, s1, s2 = _slacks(rows, y, k, j)
            q = s0 * s0 - s1 * s1 - s2 * s2
            # −log(sᵀJs): ∇_s = −2Js/q, ∇²_s = 4 Js sᵀJ/q² − 2J/q; Js = (s0, −s1, −s2)
            g = -2.0 / q
            al = 4.0 / (q * q)
            for a in range(6):
                wr[a] = s0 * rows[k, 0, a] - s1 * rows[k, 1, a] - s2 * rows[k, 2, a]
                grad[a] += g * wr[a]
            grad[6 + j] += g * s0
            qq = 0
            for a in range(6):
                wa = al * wr[a]
                for b in range(a + 1):
                    H[a, b] += wa * wr[b] + g * P[k, qq]
                    qq += 1
            for b in range(6):  # the m_j row: ∂s/∂m_j = e_0
                H[6 + j, b] += al * s0 * wr[b] + g * rows[k, 0, b]
            H[6 + j, 6 + j] += al * s0 * s0 + g
    # equilibrate (the slacks of the points that carry the load shrink like 1/t, so H's scale spans
    # many decades), factor, and refine each solve once
    for a in range(ny):
        sc[a] = 1.0 / np.sqrt(H[a, a]) if H[a, a] > 0.0 else 1.0
    for a in range(ny):
        for b in range(a + 1):
            H[a, b] *= sc[a] * sc[b]
            H[b, a] = H[a, b]
    if not _cholesky(H, L, ny):
        for a in range(ny):
            H[a, a] += 1e-12
        if not _cholesky(H, L, ny):
            return -1.0
    for a in range(ny):
        rhs[a] = -grad[a] * sc[a]
    _refined_solve(H, L, rhs, y1, corr, ny)
    for a in range(ny):
        rhs[a] = w_unit[a] * sc[a] if a < 6 else 0.0
    _refined_solve(H, L, rhs, y2, corr, ny)
    for a in range(ny):
        y1[a] *= sc[a]
        y2[a] *= sc[a]
    wy1 = 0.0
    wy2 = 0.0
    for a in range(6):
        wy1 += w_unit[a] * y1[a]
        wy2 += w_unit[a] * y2[a]
    dec2 = 0.0
    for a in range(ny):
        d[a] = y1[a] - y2[a] * wy1 / wy2
        dec2 -= grad[a] * d[a]
    return max(dec2, 0.0)


@nb.njit(cache=True)
def _newton_forces(G, rows, y, d, t, mu, cap, sets, ps, w_unit, f, wr):  # type: ignore[no-untyped-def]
    """The primal point of the Newton step d at y: z_v = −(∇_sψ_v + ∇²_sψ_v Δs_v)/t with Δs_v the
    step's change of s_v, f_v = (−μ z_v1, −μ z_v2, z_v0). Its wrench balances s·ŵ up to rounding
    (the Newton system's λ rows); returns s = −ŵᵀG f/‖ŵ‖², or −1 when a point leaves its cone or a
    set its cap (a decrement too large). wr (6,) ends as G f."""
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    for j in range(sets):
        zsum = 0.0
        dm = d[6 + j]
        for v in range(ps):
            k = j * ps + v
            s0, s1, s2 = _slacks(rows, y, k, j)
            q = s0 * s0 - s1 * s1 - s2 * s2
            e0 = dm
            e1 = 0.0
            e2 = 0.0
            for a in range(6):
                e0 += rows[k, 0, a] * d[a]
                e1 += rows[k, 1, a] * d[a]
                e2 += rows[k, 2, a] * d[a]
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
            sc = cap / zsum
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
    `work` from `dual_work`. x_best (12V + 1,) ends as the certified primal point (f, s = lower) and
    lam_best (6,) as the dual λ (λᵀŵ = 1) with σ_K(−Gᵀλ) = upper, as in `capacity.capacity_one`.
    With stop_at ≥ 0 the method stops as soon as the bracket excludes stop_at."""
    y, grad, d, yn, H, L, y1, y2, rows, P, sc, corr, wr, f = work
    n = G.shape[1]
    npts = n // 3
    sets, ps = force_sets(mode, npts)
    cap = set_cap(fmax, mode)
    ny = 6 + sets
    _rows(G, mu, npts, rows, P)
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    wn = np.sqrt(wn2)
    for a in range(6):
        y[a] = w_unit[a] / wn2
        lam_best[a] = 0.0
    for j in range(n + 1):
        x_best[j] = 0.0
    lower = 0.0
    upper = _upper(rows, y, mu, cap, sets, ps)
    for a in range(6):
        lam_best[a] = y[a]
    if upper <= atol:  # no set pushes against ŵ enough to matter: k* ≤ atol
        return 0.0, upper, True, 0
    # strictly feasible bounds: each set's max, plus a margin of the largest one
    for j in range(sets):
        best = 0.0
        y[6 + j] = 0.0
        for v in range(ps):
            k = j * ps + v
            s0, s1, s2 = _slacks(rows, y, k, j)
            x = np.sqrt(s1 * s1 + s2 * s2) - s0  # μ‖c_t‖ + c_n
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
            dec2 = _newton(rows, P, y, t, cap, sets, ps, w_unit, grad, H, L, d, y1, y2, yn, wr, sc, corr)
            if dec2 < 0.0:
                return lower, upper, upper - lower <= rtol * upper + atol, steps
            if 0.5 * dec2 < CENTRED:
                centred = True
                break
            if here == np.inf:
                here = _barrier(rows, y, t, cap, sets, ps)
            alpha = 1.0
            accepted = False
            for _ls in range(40):
                for a in range(ny):
                    yn[a] = y[a] + alpha * d[a]
                trial = _barrier(rows, yn, t, cap, sets, ps)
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
            bound = _upper(rows, yn, mu, cap, sets, ps)
            if bound < upper:
                upper = bound
                for a in range(6):
                    lam_best[a] = yn[a]
        s = lower
        if centred:
            s = _newton_forces(G, rows, y, d, t, mu, cap, sets, ps, w_unit, f, wr)
            if s > lower:
                res2 = 0.0
                for a in range(6):
                    r = wr[a] + s * w_unit[a]
                    res2 += r * r
                if np.sqrt(res2) <= FEASIBILITY_RTOL * s * wn:
                    lower = s
                    for jj in range(n):
                        x_best[jj] = f[jj]
                    x_best[n] = s
            # the centred point's own Newton step is a full one inside the cones (decrement < 1)
            for a in range(ny):
                yn[a] = y[a] + d[a]
            if _barrier(rows, yn, t, cap, sets, ps) < np.inf:
                for a in range(ny):
                    y[a] = yn[a]
        if upper - lower <= rtol * upper + atol or upper <= 0.0:
            return lower, upper, True, steps
        if stop_at >= 0.0 and (lower > stop_at or upper < stop_at):
            return lower, upper, False, steps
        if not centred:
            return lower, upper, False, steps
        # the gap (upper − s) shrinks like 1/t: grow t to about where it halves the tolerance, by at
        # most T_GROWTH (a larger t only costs conditioning)
        tol = rtol * upper + atol
        gap = upper - max(s, lower)
        t *= min(T_GROWTH, max(2.0, gap / (0.5 * tol)))
    return lower, upper, upper - lower <= rtol * upper + atol, steps
