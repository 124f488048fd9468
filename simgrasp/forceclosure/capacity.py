"""k*, the largest multiple of the object's weight a pair holds: a compiled barrier method per pair.

    k* = max s   s.t.   G f + s·ŵ = 0,   f ∈ K = Π_j K_j

with K_j force set j (`kernels.force_sets`): by default (force limit "normal") every patch point in
its friction cone ‖(f_x, f_y)‖ ≤ μ f_z and each jaw's normal force Σ_v f_z,v ≤ F; with "gripper"
the cap is on each gripper's two jaws together, ≤ 2F; or ("norm", point contacts) the cone ∩
{‖f‖ ≤ F}. Each pair is solved by an infeasible-start Newton barrier method on the 12V + 1
variables (f, s) with the standard log barriers (−log(μ²z² − x² − y²) per point, and
−log(cap − Σ z) per force set or −log(F² − ‖f‖²) per point), in numba, all pairs in parallel. The
barrier's Hessian is block-diagonal per force set, each block a diagonal of 3 × 3 point blocks plus
a rank-one term from the set's cap, inverted by Sherman–Morrison. The answer is a certified bracket:

- lower: an iterate with f strictly inside K whose wrench G f balances s·ŵ to 1e-6 of the load
  (exactly, up to rounding, once the pair has a strictly feasible point), so s is held;
- upper: the equality multiplier λ (λᵀŵ = 1) gives k* ≤ σ_K(−Gᵀλ) (closed-form, `kernels.support`)
  by weak duality.

Pairs whose bracket is not within tolerance (no strictly feasible point, e.g. k* = 0
without an internal force) are reported unsettled and go to the reference solver.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from simgrasp.fileio.jit import njit
from simgrasp.forceclosure.kernels import NORM, force_sets, set_cap, support

FEASIBILITY_RTOL = 1e-6  # a lower bound s must balance s·ŵ to this fraction of the load
T_GROWTH = 50.0  # the barrier parameter's factor per outer step
RIDGE = 1e-10  # relative to S's largest diagonal entry, when S fails its Cholesky factorisation
CENTRING_TOL = 1.0  # centring stops after a full Newton step from a KKT residual under CENTRING_TOL·(1 + t)
CHUNK = 256  # pairs per parallel work item; scratch arrays are allocated once per chunk


@njit(cache=True, inline="always")
def _inside(f: NDArray[np.float64], nv: int, mu: float, fmax: float, mode: int) -> bool:
    sets, ps = force_sets(mode, 4 * nv)
    cap = set_cap(fmax, mode)
    for i in range(sets):
        zsum = 0.0
        for v in range(ps):
            o = 3 * (i * ps + v)
            a = f[o]
            b = f[o + 1]
            c = f[o + 2]
            if not (mu * c > np.sqrt(a * a + b * b)):
                return False
            zsum += c
            if mode == NORM and not (a * a + b * b + c * c < fmax * fmax):
                return False
        if mode != NORM and not (zsum < cap):
            return False
    return True


@njit(cache=True, inline="always")
def _set_normal_sum(f, i, ps):  # type: ignore[no-untyped-def]
    """Σ z over force set i's ps points: the normal force its cap bounds."""
    zsum = 0.0
    for v in range(ps):
        zsum += f[3 * (i * ps + v) + 2]
    return zsum


@njit(cache=True)
def _barrier_grad(f, nv, mu, fmax, mode, g):  # type: ignore[no-untyped-def]
    """Gradient (12V,) of the barrier at f (strictly inside)."""
    mu2 = mu * mu
    F2 = fmax * fmax
    sets, ps = force_sets(mode, 4 * nv)
    cap = set_cap(fmax, mode)
    for i in range(sets):
        zsum = _set_normal_sum(f, i, ps)
        for v in range(ps):
            o = 3 * (i * ps + v)
            a = f[o]
            b = f[o + 1]
            c = f[o + 2]
            q = mu2 * c * c - a * a - b * b
            g[o] = 2.0 * a / q
            g[o + 1] = 2.0 * b / q
            g[o + 2] = -2.0 * mu2 * c / q
            if mode != NORM:  # −log(cap − Σ_v z_v) over the force set
                g[o + 2] += 1.0 / (cap - zsum)
            else:  # −log(F² − ‖f‖²)
                p = F2 - a * a - b * b - c * c
                g[o] += 2.0 * a / p
                g[o + 1] += 2.0 * b / p
                g[o + 2] += 2.0 * c / p


@njit(cache=True)
def _barrier_hess_parts(f, nv, mu, fmax, mode, Dinv, u, beta):  # type: ignore[no-untyped-def]
    """The barrier Hessian's inverse, H_j⁻¹ = D_j⁻¹ − β_j u_j u_jᵀ per force set j; False when a
    point block is singular in floating point (its point on the cone's boundary), True otherwise.

    Dinv (4V, 3, 3): inverses of the 3 × 3 point blocks D (cone barrier, and for "norm" the ball);
    u (12V,): D⁻¹ e with e the force set's normal components (a jaw, or a gripper's two: `force_sets`),
    β (sets,) = α/(1 + α eᵀD⁻¹e) with
    α = 1/(cap − Σ z)² over the set (Sherman–Morrison for D + α e eᵀ); β = 0 for "norm".
    """
    mu2 = mu * mu
    F2 = fmax * fmax
    h = np.empty((3, 3))
    sets, ps = force_sets(mode, 4 * nv)
    cap = set_cap(fmax, mode)
    for i in range(sets):
        zsum = _set_normal_sum(f, i, ps)
        eDe = 0.0
        for v in range(ps):
            o = 3 * (i * ps + v)
            fv = (f[o], f[o + 1], f[o + 2])
            q = mu2 * fv[2] * fv[2] - fv[0] * fv[0] - fv[1] * fv[1]
            dq = (-2.0 * fv[0], -2.0 * fv[1], 2.0 * mu2 * fv[2])
            d2q = (-2.0, -2.0, 2.0 * mu2)
            p = F2 - fv[0] * fv[0] - fv[1] * fv[1] - fv[2] * fv[2]
            for r in range(3):
                for c in range(3):
                    val = dq[r] * dq[c] / (q * q)
                    if r == c:
                        val += -d2q[r] / q
                    if mode == NORM:
                        val += 4.0 * fv[r] * fv[c] / (p * p)
                        if r == c:
                            val += 2.0 / p
                    h[r, c] = val
            det = (h[0, 0] * (h[1, 1] * h[2, 2] - h[1, 2] * h[2, 1])
                   - h[0, 1] * (h[1, 0] * h[2, 2] - h[1, 2] * h[2, 0])
                   + h[0, 2] * (h[1, 0] * h[2, 1] - h[1, 1] * h[2, 0]))
            if not (det > 0.0 and det < np.inf):  # a point on its cone's boundary in floating point
                return False
            k = i * ps + v
            Dinv[k, 0, 0] = (h[1, 1] * h[2, 2] - h[1, 2] * h[2, 1]) / det
            Dinv[k, 0, 1] = (h[0, 2] * h[2, 1] - h[0, 1] * h[2, 2]) / det
            Dinv[k, 0, 2] = (h[0, 1] * h[1, 2] - h[0, 2] * h[1, 1]) / det
            Dinv[k, 1, 0] = (h[1, 2] * h[2, 0] - h[1, 0] * h[2, 2]) / det
            Dinv[k, 1, 1] = (h[0, 0] * h[2, 2] - h[0, 2] * h[2, 0]) / det
            Dinv[k, 1, 2] = (h[0, 2] * h[1, 0] - h[0, 0] * h[1, 2]) / det
            Dinv[k, 2, 0] = (h[1, 0] * h[2, 1] - h[1, 1] * h[2, 0]) / det
            Dinv[k, 2, 1] = (h[0, 1] * h[2, 0] - h[0, 0] * h[2, 1]) / det
            Dinv[k, 2, 2] = (h[0, 0] * h[1, 1] - h[0, 1] * h[1, 0]) / det
            for r in range(3):
                u[o + r] = Dinv[k, r, 2]  # D⁻¹ e_z
            eDe += Dinv[k, 2, 2]
        if mode != NORM:
            alpha = 1.0 / ((cap - zsum) * (cap - zsum))
            beta[i] = alpha / (1.0 + alpha * eDe)
        else:
            beta[i] = 0.0
    return True


@njit(cache=True)
def _hinv_apply(x, sets, ps, Dinv, u, beta, out):  # type: ignore[no-untyped-def]
    """out = H⁻¹ x for x (12V,), over `sets` force sets of `ps` points each (`force_sets`)."""
    for i in range(sets):
        dot = 0.0
        for v in range(ps):
            o = 3 * (i * ps + v)
            k = i * ps + v
            for r in range(3):
                acc = 0.0
                for c in range(3):
                    acc += Dinv[k, r, c] * x[o + c]
                out[o + r] = acc
                dot += u[o + r] * x[o + r]
        for v in range(ps):
            o = 3 * (i * ps + v)
            for r in range(3):
                out[o + r] -= beta[i] * u[o + r] * dot


@njit(cache=True)
def _cholesky6(S, L, dinv):  # type: ignore[no-untyped-def]
    """The Cholesky factor L (6, 6, lower) of the lower triangle of a symmetric S and the inverse of
    its diagonal, dinv (6,); False if S is not positive definite. Fixed size, so the loops unroll."""
    for r in range(6):
        for c in range(r + 1):
            acc = S[r, c]
            for k in range(c):
                acc -= L[r, k] * L[c, k]
            if r == c:
                if acc <= 0.0:
                    return False
                L[r, r] = np.sqrt(acc)
                dinv[r] = 1.0 / L[r, r]
            else:
                L[r, c] = acc * dinv[c]
    return True


@njit(cache=True, inline="always")
def _cholesky_solve6(L, dinv, b, out):  # type: ignore[no-untyped-def]
    """Solve L Lᵀ out = b (6,) with the factor and inverse diagonal from `_cholesky6`; out may be b."""
    for r in range(6):
        acc = b[r]
        for k in range(r):
            acc -= L[r, k] * out[k]
        out[r] = acc * dinv[r]
    for r in range(5, -1, -1):
        acc = out[r]
        for k in range(r + 1, 6):
            acc -= L[k, r] * out[k]
        out[r] = acc * dinv[r]


@njit(cache=True)
def _kkt_residual(G, w_unit, x, nu, t, nv, mu, fmax, mode, g):  # type: ignore[no-untyped-def]
    """‖(∇(−t s + ψ) + Aᵀν, A x)‖ with A = [G ŵ]; leaves ∇ψ in g."""
    n = G.shape[1]
    _barrier_grad(x, nv, mu, fmax, mode, g)
    total = 0.0
    for j in range(n):
        acc = g[j]
        for a in range(6):
            acc += G[a, j] * nu[a]
        total += acc * acc
    acc = -t
    for a in range(6):
        acc += w_unit[a] * nu[a]
    total += acc * acc
    for a in range(6):
        acc = x[n] * w_unit[a]
        for j in range(n):
            acc += G[a, j] * x[j]
        total += acc * acc
    return np.sqrt(total)


@njit(cache=True)
def _newton_direction(G, w_unit, x, t, nv, mu, fmax, mode, g, dx, nu_new, Dinv, u, beta, HG, Hg, col, out, S, L, b, Sb,
                      Sw, dinv):  # type: ignore[no-untyped-def]
    """Infeasible-start Newton step for min −t s + ψ(f) s.t. G f + s ŵ = 0, by block elimination.

    KKT: H Δf + Gᵀν = −g,  ŵᵀν = t,  G Δf + ŵ Δs = −r. With S = G H⁻¹ Gᵀ and
    b = r − G H⁻¹ g: ν = S⁻¹(b + ŵ Δs), Δs = (t − ŵᵀS⁻¹b) / (ŵᵀS⁻¹ŵ), Δf = −H⁻¹(g + Gᵀν).
    S is formed point block by point block (H⁻¹ is block-diagonal plus a rank-one term per jaw), and
    Δf takes one more H⁻¹ product. Dinv, u, beta, HG (12V, 6), Hg, col, out (12V,), S, L (6, 6),
    b, Sb, Sw, dinv (6,) are scratch.
    """
    n = G.shape[1]
    sets, ps = force_sets(mode, 4 * nv)
    if not _barrier_hess_parts(x, nv, mu, fmax, mode, Dinv, u, beta):
        return False
    _hinv_apply(g, sets, ps, Dinv, u, beta, Hg)
    # S = Σ_points G_k D_k⁻¹ G_kᵀ − Σ_sets β_j (G u_j)(G u_j)ᵀ, lower triangle, point block by point block
    for a in range(6):
        for c in range(a + 1):
            S[a, c] = 0.0
    for i in range(sets):
        for a in range(6):
            b[a] = 0.0  # G u_j
        for v in range(ps):
            k = i * ps + v
            o = 3 * k
            for a in range(6):
                HG[o, a] = G[a, o] * Dinv[k, 0, 0] + G[a, o + 1] * Dinv[k, 1, 0] + G[a, o + 2] * Dinv[k, 2, 0]
                HG[o + 1, a] = G[a, o] * Dinv[k, 0, 1] + G[a, o + 1] * Dinv[k, 1, 1] + G[a, o + 2] * Dinv[k, 2, 1]
                HG[o + 2, a] = G[a, o] * Dinv[k, 0, 2] + G[a, o + 1] * Dinv[k, 1, 2] + G[a, o + 2] * Dinv[k, 2, 2]
                b[a] += G[a, o] * u[o] + G[a, o + 1] * u[o + 1] + G[a, o + 2] * u[o + 2]
            for a in range(6):
                for c in range(a + 1):
                    S[a, c] += HG[o, a] * G[c, o] + HG[o + 1, a] * G[c, o + 1] + HG[o + 2, a] * G[c, o + 2]
        for a in range(6):
            for c in range(a + 1):
                S[a, c] -= beta[i] * b[a] * b[c]
    for a in range(6):
        for c in range(a):
            S[c, a] = S[a, c]
        acc = x[n] * w_unit[a]
        for j in range(n):
            acc += G[a, j] * (x[j] - Hg[j])
        b[a] = acc
    if not _cholesky6(S, L, dinv):
        # near the optimum a set's points can all but let go (one coupled jaw carries the load), and
        # their cone barriers make S singular in floating point: a ridge keeps the step defined (the
        # certificates do not depend on the step)
        ridge = 0.0
        for a in range(6):
            ridge = max(ridge, S[a, a])
        for a in range(6):
            S[a, a] += RIDGE * ridge
        if not _cholesky6(S, L, dinv):
            return False
    _cholesky_solve6(L, dinv, b, Sb)
    _cholesky_solve6(L, dinv, w_unit, Sw)
    wSb = 0.0
    wSw = 0.0
    for a in range(6):
        wSb += w_unit[a] * Sb[a]
        wSw += w_unit[a] * Sw[a]
    ds = (t - wSb) / wSw
    for a in range(6):
        nu_new[a] = Sb[a] + ds * Sw[a]
    for j in range(n):
        acc = g[j]
        for a in range(6):
            acc += G[a, j] * nu_new[a]
        col[j] = acc
    _hinv_apply(col, sets, ps, Dinv, u, beta, out)
    for j in range(n):
        dx[j] = -out[j]
    dx[n] = ds
    return True


@njit(cache=True)
def capacity_work(nv):  # type: ignore[no-untyped-def]
    """The scratch arrays `capacity_one` needs for V = nv points per jaw, allocated once per thread."""
    n = 12 * nv
    return (np.empty(n + 1), np.empty(6), np.empty(6), np.empty(n), np.empty(n + 1), np.empty(n + 1), np.empty(6),
            np.empty((4 * nv, 3, 3)), np.empty(n), np.empty(4), np.empty((n, 6)), np.empty(n), np.empty(n),
            np.empty(n), np.empty((6, 6)), np.zeros((6, 6)), np.empty(6), np.empty(6), np.empty(6), np.empty(n + 1),
            np.empty(6), np.empty(6))


@njit(cache=True)
def capacity_one(G, w_unit, mu, fmax, mode, rtol, atol, max_newton, work, x_best, lam_best, stop_at=-1.0):  # type: ignore[no-untyped-def]
    """(lower, upper, settled) for one pair, G (6, 12V); `work` from `capacity_work`.

    x_best (12V + 1,) ends as the certified primal point (f, s = lower): f strictly inside K with
    G f + s ŵ ≈ 0 (to FEASIBILITY_RTOL of the load); lam_best (6,) as the dual λ (λᵀŵ = 1) with
    σ_K(−Gᵀλ) = upper (zero when no bound was found, upper = inf). With stop_at ≥ 0 the method
    stops as soon as the bracket excludes stop_at (a decision at that load, not k*).

    The barrier parameter t grows by T_GROWTH after each loose centring (stopped once a full
    Newton step brings the KKT residual under CENTRING_TOL·(1 + t)); where a Newton system turns
    singular (a set's points all but letting go: its cone barriers blow up) the method returns to
    the last centred point and grows t by the square root of the last factor. Every t yields both
    bounds, so the path-following settings change the work, never the certificates.
    """
    (x, nu, nu_new, g, dx, xn, nun, Dinv, u, beta, HG, Hg, col, out, S, L, b, Sb, Sw, x_c, nu_c, dinv) = work
    n = G.shape[1]
    nv = n // 12
    for j in range(n + 1):
        x[j] = 0.0
    sets, ps = force_sets(mode, 4 * nv)
    for i in range(sets):
        for v in range(ps):
            x[3 * (i * ps + v) + 2] = 0.5 * set_cap(fmax, mode) / ps  # strictly inside every cone and cap
    for a in range(6):
        nu[a] = 0.0
        lam_best[a] = 0.0
    for j in range(n + 1):
        x_best[j] = 0.0
    wn = 0.0
    for a in range(6):
        wn += w_unit[a] * w_unit[a]
    wn = np.sqrt(wn)
    t = wn / fmax  # the objective s is of order fmax/‖ŵ‖
    lower = 0.0
    upper = np.inf
    steps = 0
    growth = T_GROWTH
    t_c = -1.0  # the last t whose centring succeeded (x_c, nu_c its point); none yet
    while steps < max_newton:
        stalled = False
        for _ in range(50):  # centring for this t
            steps += 1
            res = _kkt_residual(G, w_unit, x, nu, t, nv, mu, fmax, mode, g)
            if not _newton_direction(G, w_unit, x, t, nv, mu, fmax, mode, g, dx, nu_new, Dinv, u, beta, HG, Hg,
                                     col, out, S, L, b, Sb, Sw, dinv):
                stalled = True
                break
            alpha = 1.0
            accepted = False
            for _ls in range(40):
                for j in range(n + 1):
                    xn[j] = x[j] + alpha * dx[j]
                if _inside(xn, nv, mu, fmax, mode):
                    for a in range(6):
                        nun[a] = nu[a] + alpha * (nu_new[a] - nu[a])
                    if _kkt_residual(G, w_unit, xn, nun, t, nv, mu, fmax, mode, g) <= (1.0 - 0.01 * alpha) * res:
                        accepted = True
                        break
                alpha *= 0.5
            if not accepted:
                break
            for j in range(n + 1):
                x[j] = xn[j]
            for a in range(6):
                nu[a] = nun[a]
            if alpha == 1.0 and res < CENTRING_TOL * (1.0 + t):
                break
            if steps >= max_newton:
                break
        # certified bounds at this t
        feas = 0.0
        for a in range(6):
            acc = x[n] * w_unit[a]
            for j in range(n):
                acc += G[a, j] * x[j]
            feas += acc * acc
        if (x[n] > lower and np.sqrt(feas) <= FEASIBILITY_RTOL * x[n] * wn + 1e-9 * fmax
                and _inside(x, nv, mu, fmax, mode)):
            lower = x[n]
            for j in range(n + 1):
                x_best[j] = x[j]
        nw = 0.0
        for a in range(6):
            nw += nu[a] * w_unit[a]
        if nw > 0.0:
            for a in range(6):
                Sb[a] = nu[a] / nw
            bound = support(G, Sb, mu, fmax, mode)
            if bound < upper:
                upper = bound
                for a in range(6):
                    lam_best[a] = Sb[a]
        if upper - lower <= rtol * upper + atol or upper <= 0.0:
            return lower, upper, True
        if stop_at >= 0.0 and (lower > stop_at or upper < stop_at):
            return lower, upper, False
        if stalled:  # back to the last centred point, with a smaller step in t
            growth = np.sqrt(growth)
            if t_c < 0.0 or growth < 1.2:
                return lower, upper, upper - lower <= rtol * upper + atol
            for j in range(n + 1):
                x[j] = x_c[j]
            for a in range(6):
                nu[a] = nu_c[a]
            t = t_c * growth
            continue
        for j in range(n + 1):
            x_c[j] = x[j]
        for a in range(6):
            nu_c[a] = nu[a]
        t_c = t
        t *= growth
    return lower, upper, upper - lower <= rtol * upper + atol
