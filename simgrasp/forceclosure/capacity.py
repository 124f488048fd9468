"""k*, the largest multiple of the object's weight a pair holds: a compiled barrier method per pair.

    k* = max s   s.t.   G f + s·ŵ = 0,   f_i ∈ K_i = {‖(f_ix, f_iy)‖ ≤ μ f_iz} ∩ {‖f_i‖ ≤ fmax}

Each pair is solved by an infeasible-start Newton barrier method on the 13 variables (f, s) with
the standard second-order-cone log barriers (−log(μ²z² − x² − y²), −log(fmax² − ‖f‖²)), in
numba, all pairs in parallel. The answer is a certified bracket:

- lower: an iterate with f strictly inside K whose wrench G f balances s·ŵ to 1e-6 of the load
  (exactly, up to rounding, once the pair has a strictly feasible point), so s is held;
- upper: the equality multiplier λ (λᵀŵ = 1) gives k* ≤ σ_K(−Gᵀλ) = fmax·Σ_i ‖Π_Ci(−G_iᵀλ)‖
  by weak duality.

Pairs whose bracket is not within tolerance (no strictly feasible point, e.g. k* = 0
without an internal force) are reported unsettled and go to the reference solver.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from simgrasp.forceclosure.kernels import pair_grasp_map, support

FEASIBILITY_RTOL = 1e-6  # a lower bound s must balance s·ŵ to this fraction of the load


@nb.njit(cache=True, inline="always")
def _inside(f: NDArray[np.float64], mu: float, fmax: float) -> bool:
    for i in range(4):
        a = f[3 * i]
        b = f[3 * i + 1]
        c = f[3 * i + 2]
        if not (mu * c > np.sqrt(a * a + b * b)):
            return False
        if not (a * a + b * b + c * c < fmax * fmax):
            return False
    return True


@nb.njit(cache=True)
def _barrier_grad(f, mu, fmax, g):  # type: ignore[no-untyped-def]
    """Gradient (12,) of the barrier Σ ψ_i at f (strictly inside)."""
    mu2 = mu * mu
    F2 = fmax * fmax
    for i in range(4):
        o = 3 * i
        a = f[o]
        b = f[o + 1]
        c = f[o + 2]
        q = mu2 * c * c - a * a - b * b
        p = F2 - a * a - b * b - c * c
        g[o] = 2.0 * a / q + 2.0 * a / p
        g[o + 1] = 2.0 * b / q + 2.0 * b / p
        g[o + 2] = -2.0 * mu2 * c / q + 2.0 * c / p


@nb.njit(cache=True)
def _barrier_hess_inv(f, mu, fmax, Hinv):  # type: ignore[no-untyped-def]
    """Inverses of the four 3x3 Hessian blocks of the barrier, Hinv (4, 3, 3)."""
    mu2 = mu * mu
    F2 = fmax * fmax
    h = np.empty((3, 3))
    for i in range(4):
        o = 3 * i
        fv = (f[o], f[o + 1], f[o + 2])
        q = mu2 * fv[2] * fv[2] - fv[0] * fv[0] - fv[1] * fv[1]
        p = F2 - fv[0] * fv[0] - fv[1] * fv[1] - fv[2] * fv[2]
        dq = (-2.0 * fv[0], -2.0 * fv[1], 2.0 * mu2 * fv[2])
        d2q = (-2.0, -2.0, 2.0 * mu2)
        for r in range(3):
            for c in range(3):
                v = dq[r] * dq[c] / (q * q) + 4.0 * fv[r] * fv[c] / (p * p)
                if r == c:
                    v += -d2q[r] / q + 2.0 / p
                h[r, c] = v
        det = (h[0, 0] * (h[1, 1] * h[2, 2] - h[1, 2] * h[2, 1])
               - h[0, 1] * (h[1, 0] * h[2, 2] - h[1, 2] * h[2, 0])
               + h[0, 2] * (h[1, 0] * h[2, 1] - h[1, 1] * h[2, 0]))
        Hinv[i, 0, 0] = (h[1, 1] * h[2, 2] - h[1, 2] * h[2, 1]) / det
        Hinv[i, 0, 1] = (h[0, 2] * h[2, 1] - h[0, 1] * h[2, 2]) / det
        Hinv[i, 0, 2] = (h[0, 1] * h[1, 2] - h[0, 2] * h[1, 1]) / det
        Hinv[i, 1, 0] = (h[1, 2] * h[2, 0] - h[1, 0] * h[2, 2]) / det
        Hinv[i, 1, 1] = (h[0, 0] * h[2, 2] - h[0, 2] * h[2, 0]) / det
        Hinv[i, 1, 2] = (h[0, 2] * h[1, 0] - h[0, 0] * h[1, 2]) / det
        Hinv[i, 2, 0] = (h[1, 0] * h[2, 1] - h[1, 1] * h[2, 0]) / det
        Hinv[i, 2, 1] = (h[0, 1] * h[2, 0] - h[0, 0] * h[2, 1]) / det
        Hinv[i, 2, 2] = (h[0, 0] * h[1, 1] - h[0, 1] * h[1, 0]) / det


@nb.njit(cache=True)
def _cholesky_solve6(S, b, out):  # type: ignore[no-untyped-def]
    """Solve S out = b for symmetric positive definite S (6, 6); returns False if S is not."""
    L = np.zeros((6, 6))
    for r in range(6):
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
    y = np.empty(6)
    for r in range(6):
        acc = b[r]
        for k in range(r):
            acc -= L[r, k] * y[k]
        y[r] = acc / L[r, r]
    for r in range(5, -1, -1):
        acc = y[r]
        for k in range(r + 1, 6):
            acc -= L[k, r] * out[k]
        out[r] = acc / L[r, r]
    return True


@nb.njit(cache=True)
def _kkt_residual(G, w_unit, x, nu, t, mu, fmax, g):  # type: ignore[no-untyped-def]
    """‖(∇(−t s + ψ) + Aᵀν, A x)‖ with A = [G ŵ]; leaves ∇ψ in g."""
    _barrier_grad(x, mu, fmax, g)
    total = 0.0
    for j in range(12):
        acc = g[j]
        for a in range(6):
            acc += G[a, j] * nu[a]
        total += acc * acc
    acc = -t
    for a in range(6):
        acc += w_unit[a] * nu[a]
    total += acc * acc
    for a in range(6):
        acc = x[12] * w_unit[a]
        for j in range(12):
            acc += G[a, j] * x[j]
        total += acc * acc
    return np.sqrt(total)


@nb.njit(cache=True)
def _newton_direction(G, w_unit, x, t, mu, fmax, g, dx, nu_new):  # type: ignore[no-untyped-def]
    """Infeasible-start Newton step for min −t s + ψ(f) s.t. G f + s ŵ = 0, by block elimination.

    KKT: H Δf + Gᵀν = −g,  ŵᵀν = t,  G Δf + ŵ Δs = −r. With S = G H⁻¹ Gᵀ and
    b = r − G H⁻¹ g: ν = S⁻¹(b + ŵ Δs), Δs = (t − ŵᵀS⁻¹b) / (ŵᵀS⁻¹ŵ), Δf = −H⁻¹(g + Gᵀν).
    """
    Hinv = np.empty((4, 3, 3))
    _barrier_hess_inv(x, mu, fmax, Hinv)
    HG = np.empty((12, 6))  # H⁻¹ Gᵀ
    Hg = np.empty(12)  # H⁻¹ g
    for i in range(4):
        o = 3 * i
        for r in range(3):
            acc = 0.0
            for c in range(3):
                acc += Hinv[i, r, c] * g[o + c]
            Hg[o + r] = acc
            for a in range(6):
                acc = 0.0
                for c in range(3):
                    acc += Hinv[i, r, c] * G[a, o + c]
                HG[o + r, a] = acc
    S = np.empty((6, 6))
    b = np.empty(6)
    for a in range(6):
        for c in range(6):
            acc = 0.0
            for j in range(12):
                acc += G[a, j] * HG[j, c]
            S[a, c] = acc
        acc = x[12] * w_unit[a]
        ghg = 0.0
        for j in range(12):
            acc += G[a, j] * x[j]
            ghg += G[a, j] * Hg[j]
        b[a] = acc - ghg
    Sb = np.empty(6)
    Sw = np.empty(6)
    if not _cholesky_solve6(S, b, Sb) or not _cholesky_solve6(S, w_unit, Sw):
        return False
    wSb = 0.0
    wSw = 0.0
    for a in range(6):
        wSb += w_unit[a] * Sb[a]
        wSw += w_unit[a] * Sw[a]
    ds = (t - wSb) / wSw
    for a in range(6):
        nu_new[a] = Sb[a] + ds * Sw[a]
    for j in range(12):
        acc = Hg[j]
        for a in range(6):
            acc += HG[j, a] * nu_new[a]
        dx[j] = -acc
    dx[12] = ds
    return True


@nb.njit(cache=True)
def _capacity_one(G, w_unit, mu, fmax, rtol, atol, max_newton):  # type: ignore[no-untyped-def]
    """(lower, upper, settled) for one pair."""
    x = np.zeros(13)
    for i in range(4):
        x[3 * i + 2] = 0.5 * fmax  # strictly inside every cone and cap
    nu = np.zeros(6)
    nu_new = np.empty(6)
    g = np.empty(12)
    dx = np.empty(13)
    xn = np.empty(13)
    nun = np.empty(6)
    lam = np.empty(6)
    wn = np.sqrt(np.sum(w_unit * w_unit))
    t = wn / fmax  # the objective s is of order fmax/‖ŵ‖
    lower = 0.0
    upper = np.inf
    steps = 0
    while steps < max_newton:
        for _ in range(50):  # centring for this t
            steps += 1
            res = _kkt_residual(G, w_unit, x, nu, t, mu, fmax, g)
            if not _newton_direction(G, w_unit, x, t, mu, fmax, g, dx, nu_new):
                return lower, upper, upper - lower <= rtol * upper + atol
            alpha = 1.0
            accepted = False
            for _ls in range(40):
                for j in range(13):
                    xn[j] = x[j] + alpha * dx[j]
                if _inside(xn, mu, fmax):
                    for a in range(6):
                        nun[a] = nu[a] + alpha * (nu_new[a] - nu[a])
                    if _kkt_residual(G, w_unit, xn, nun, t, mu, fmax, g) <= (1.0 - 0.01 * alpha) * res:
                        accepted = True
                        break
                alpha *= 0.5
            if not accepted:
                break
            for j in range(13):
                x[j] = xn[j]
            for a in range(6):
                nu[a] = nun[a]
            if alpha == 1.0 and res < 1e-2 * (1.0 + t):
                break
            if steps >= max_newton:
                break
        # certified bounds at this t
        feas = 0.0
        for a in range(6):
            acc = x[12] * w_unit[a]
            for j in range(12):
                acc += G[a, j] * x[j]
            feas += acc * acc
        if np.sqrt(feas) <= FEASIBILITY_RTOL * max(x[12], 0.0) * wn + 1e-9 * fmax and _inside(x, mu, fmax):
            lower = max(lower, x[12])
        nw = 0.0
        for a in range(6):
            nw += nu[a] * w_unit[a]
        if nw > 0.0:
            for a in range(6):
                lam[a] = nu[a] / nw
            upper = min(upper, support(G, lam, mu, fmax))
        if upper - lower <= rtol * upper + atol or upper <= 0.0:
            return lower, upper, True
        t *= 20.0
    return lower, upper, upper - lower <= rtol * upper + atol


@nb.njit(cache=True, parallel=True)
def capacity_batch(contacts, normals, com, w_unit, mu, fmax, rtol, atol, max_newton, lower, upper, settled):  # type: ignore[no-untyped-def]
    """Fill lower, upper and settled (M,) for pairs with contacts, normals (M, 4, 3) and one load ŵ (6,)."""
    for p in nb.prange(contacts.shape[0]):
        G = np.empty((6, 12))
        R = np.empty((4, 3, 3))
        pair_grasp_map(contacts[p], normals[p], com, G, R)
        lo, hi, ok = _capacity_one(G, w_unit, mu, fmax, rtol, atol, max_newton)
        lower[p] = lo
        upper[p] = hi
        settled[p] = ok


def capacity(contacts: NDArray[np.float64], normals: NDArray[np.float64], com: NDArray[np.float64],
             unit_wrench: NDArray[np.float64], mu: float, fmax: float, rtol: float = 1e-3, atol: float = 1e-3,
             max_newton: int = 400
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Certified k* brackets (lower, upper, settled), each (M,), for contacts and inward normals (M, 4, 3).

    A bracket is settled when upper − lower ≤ rtol·upper + atol (atol in multiples of the weight).
    """
    m = contacts.shape[0]
    lower = np.zeros(m)
    upper = np.full(m, np.inf)
    settled = np.zeros(m, dtype=np.bool_)
    if m:
        capacity_batch(np.ascontiguousarray(contacts, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
                       np.ascontiguousarray(com, dtype=np.float64), np.asarray(unit_wrench, dtype=np.float64),
                       mu, fmax, rtol, atol, max_newton, lower, upper, settled)
    return lower, upper, settled
