"""`dual.dual_one` for many pairs at once: the same interior-point method, step for step, run in
lockstep on `nl` pairs ("lanes"), so that each arithmetic step is one loop over the lanes, which
the compiler turns into SIMD instructions without fast-math (no reordering: every lane computes
exactly what `dual_one` computes for its pair, bit for bit).

Per-point arrays are (rows, points, nl) and per-pair vectors (size, nl): the lane index is last
and contiguous. A lane whose pair settles (or stalls, or runs out of iterations) takes the next
pair of the batch, so the lanes stay busy until the batch runs out. The per-pair bookkeeping that
branches (the certificates, the stopping tests, a lane's start) is a scalar loop over the lanes;
the arithmetic in between is the same for every lane.

Square roots use LLVM's `llvm.sqrt` intrinsic (`_sqrt`): correctly rounded like the C library's,
but without `errno`, so that loops holding one vectorise.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir as llvm_ir
from numba.core import types
from numba.extending import intrinsic

from simgrasp.forceclosure.capacity import FEASIBILITY_RTOL
from simgrasp.forceclosure.dual import (CLOSE_FACTOR, LAM_ROW, MAX_SETS, MIN_STEP, NY, Q_ROW, STEP_FRACTION, W_ROW,
                                        WI_ROW, _rows, _upper)
from simgrasp.forceclosure.dual import _slacks as _slacks1
from simgrasp.forceclosure.kernels import force_sets, set_cap
from simgrasp.forceclosure.noalias import NoAliasCompiler

LANES = 32  # pairs in lockstep: each lane loop is then eight 4-wide vector steps


@intrinsic
def _sqrt(typingctx, x):  # type: ignore[no-untyped-def]
    """√x (float64), IEEE-rounded like np.sqrt; NaN for x < 0, without the C library's errno."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fn = builder.module.declare_intrinsic("llvm.sqrt", [llvm_ir.DoubleType()])
        return builder.call(fn, args)

    return types.float64(types.float64), codegen


@nb.njit(cache=True)
def lanes_work(nv, nl):  # type: ignore[no-untyped-def]
    """Scratch for `dual_lanes` with V = nv points per jaw and nl lanes (see the module docstring for
    the layout): the same arrays as `dual.dual_work`, with a lane axis last, plus per-lane scalars."""
    npts = 4 * nv + 1  # one unused point: rows 4V × nl × 8 bytes apart (4 KB for V = 4, nl = 32) share cache sets
    V = np.empty((6, npts, nl))
    T = np.empty((21, npts, nl))
    QR = np.empty((3, 6, npts, nl))
    E = np.empty((3, npts, nl))
    dZ = np.empty((3, npts, nl))
    return (np.empty((NY, nl)), np.empty((MAX_SETS, nl)), np.empty((3, 6, npts, nl)), np.empty((3, npts, nl)),
            np.empty((3, npts, nl)), (V[0], V[1], V[2], V[3], V[4], V[5]),
            (T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8], T[9], T[10], T[11], T[12], T[13], T[14], T[15], T[16],
             T[17], T[18], T[19], T[20]), (QR[0], QR[1], QR[2]),
            np.empty((6, 6, nl)), np.empty((6, 6, nl)), np.empty((6, nl)), np.empty((6, MAX_SETS, nl)),
            np.empty((MAX_SETS, nl)), np.empty((4, MAX_SETS, nl)), np.empty((NY, nl)), (E[0], E[1], E[2]),
            np.empty((MAX_SETS, nl)), np.empty((3, npts, nl)), (dZ[0], dZ[1], dZ[2]), np.empty((NY, nl)),
            np.empty((MAX_SETS, nl)), np.empty((NY, nl)), np.empty((6, nl)), np.empty((6, nl)), np.empty((npts, nl)),
            np.empty((14, nl)), np.zeros(nl, dtype=np.int64), np.zeros(nl, dtype=np.int64), np.empty(12 * nv),
            np.empty(6), np.empty(6), np.empty((3, 6, 4 * nv)), np.empty((3, 4 * nv)), np.empty(NY), np.empty((6, nl)))


# --- the lockstep arithmetic: every function works on all lanes -------------------------------------------------

@nb.njit(cache=True, inline="always")
def _slacks(rows, y, sets, ps, S, with_m, nl):  # type: ignore[no-untyped-def]
    """S (3, 4V, nl) = M y per lane, as `dual._slacks`."""
    npts = sets * ps
    for c in range(3):
        for k in range(npts):
            for ln in range(nl):
                S[c][k, ln] = 0.0
    for a in range(6):
        for c in range(3):
            for k in range(npts):
                for ln in range(nl):
                    S[c][k, ln] += rows[c, a, k, ln] * y[a, ln]
    if with_m:
        for j in range(sets):
            for v in range(ps):
                for ln in range(nl):
                    S[0][j * ps + v, ln] += y[6 + j, ln]


@nb.njit(cache=True, inline="always")
def _add_transpose(rows, X, Xm, sets, ps, out, nl):  # type: ignore[no-untyped-def]
    """out (NY, nl) += Mᵀ(X, Xm) per lane, as `dual._add_transpose`."""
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


@nb.njit(cache=True, inline="always")
def _scaling(S, Z, y, zm, sets, npts, V, T, lin, nl):  # type: ignore[no-untyped-def]
    """The Nesterov-Todd scalings of every lane's cone pairs, as `dual._scaling`."""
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
            z0 = Z[0][k, ln]
            z1 = Z[1][k, ln]
            z2 = Z[2][k, ln]
            T[LAM_ROW + 0][k, ln] = w00 * z0 + w01 * z1 + w02 * z2
            T[LAM_ROW + 1][k, ln] = w01 * z0 + w11 * z1 + w12 * z2
            T[LAM_ROW + 2][k, ln] = w02 * z0 + w12 * z1 + w22 * z2
    for j in range(sets):
        for ln in range(nl):
            m = y[6 + j, ln]
            lin[0, j, ln] = _sqrt(m / zm[j, ln])
            lin[1, j, ln] = 1.0 / lin[0, j, ln]
            lin[2, j, ln] = zm[j, ln] / m
            lin[3, j, ln] = _sqrt(m * zm[j, ln])


@nb.njit(cache=True, inline="always")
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


@nb.njit(cache=True, inline="always")
def _cholesky_one(H, L, dinv, ln):  # type: ignore[no-untyped-def]
    """`capacity._cholesky6` on lane ln alone; False if that lane's H is not positive definite."""
    for r in range(6):
        for c in range(r + 1):
            acc = H[r, c, ln]
            for k in range(c):
                acc -= L[r, k, ln] * L[c, k, ln]
            if r == c:
                if acc <= 0.0:
                    return False
                L[r, r, ln] = np.sqrt(acc)
                dinv[r, ln] = 1.0 / L[r, r, ln]
            else:
                L[r, c, ln] = acc * dinv[c, ln]
    return True


@nb.njit(cache=True, inline="always")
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


@nb.njit(cache=True, inline="always")
def _factor(rows, T, lin, sets, ps, QR, H, L, dinv, B, D, scale, wsol, w_unit, wx, bad, nl):  # type: ignore[no-untyped-def]
    """`dual._factor` on every lane: wx (nl) = ŵᵀ wsol, −1 where the Schur complement is singular."""
    npts = sets * ps
    for a in range(6):
        for k in range(npts):
            for ln in range(nl):
                r0 = rows[0, a, k, ln]
                r1 = rows[1, a, k, ln]
                r2 = rows[2, a, k, ln]
                QR[0][a, k, ln] = T[Q_ROW + 0][k, ln] * r0 + T[Q_ROW + 3][k, ln] * r1 + T[Q_ROW + 4][k, ln] * r2
                QR[1][a, k, ln] = T[Q_ROW + 3][k, ln] * r0 + T[Q_ROW + 1][k, ln] * r1 + T[Q_ROW + 5][k, ln] * r2
                QR[2][a, k, ln] = T[Q_ROW + 4][k, ln] * r0 + T[Q_ROW + 5][k, ln] * r1 + T[Q_ROW + 2][k, ln] * r2
    for a in range(6):
        for b in range(a + 1):
            for ln in range(nl):
                H[a, b, ln] = 0.0
            for k in range(npts):
                for ln in range(nl):
                    H[a, b, ln] += (rows[0, a, k, ln] * QR[0][b, k, ln] + rows[1, a, k, ln] * QR[1][b, k, ln]
                                    + rows[2, a, k, ln] * QR[2][b, k, ln])
    for j in range(sets):
        for ln in range(nl):
            D[j, ln] = lin[2, j, ln]
        for k in range(j * ps, (j + 1) * ps):
            for ln in range(nl):
                D[j, ln] += T[Q_ROW + 0][k, ln]
        for b in range(6):
            for ln in range(nl):
                B[b, j, ln] = 0.0
            for k in range(j * ps, (j + 1) * ps):
                for ln in range(nl):
                    B[b, j, ln] += QR[0][b, k, ln]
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
        if bad[ln]:  # rank(G) < 6 on this lane: the tiny ridge of `dual._factor`
            for a in range(6):
                H[a, a, ln] += 1e-12
            bad[ln] = 0 if _cholesky_one(H, L, dinv, ln) else 1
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


@nb.njit(cache=True, inline="always")
def _direction(rows, rd, E, Em, T, lin, sets, ps, L, dinv, B, D, scale, wsol, wx, w_unit, g, dy, dS, dZ, dZm, dnu,  # type: ignore[no-untyped-def]
               g_given, nl):
    """`dual._direction` on every lane; Δν into dnu (nl)."""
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
            d0 = dS[0][k, ln]
            d1 = dS[1][k, ln]
            d2 = dS[2][k, ln]
            dZ[0][k, ln] = E[0][k, ln] - (T[Q_ROW + 0][k, ln] * d0 + T[Q_ROW + 3][k, ln] * d1 + T[Q_ROW + 4][k, ln] * d2)
            dZ[1][k, ln] = E[1][k, ln] - (T[Q_ROW + 3][k, ln] * d0 + T[Q_ROW + 1][k, ln] * d1 + T[Q_ROW + 5][k, ln] * d2)
            dZ[2][k, ln] = E[2][k, ln] - (T[Q_ROW + 4][k, ln] * d0 + T[Q_ROW + 5][k, ln] * d1 + T[Q_ROW + 2][k, ln] * d2)


@nb.njit(cache=True, inline="always")
def _cone_inverse_step(X, rnorm, dX, npts, out, inv, nl):  # type: ignore[no-untyped-def]
    """inv (nl) = max(inv, max_k 1/α_k) per lane, as `dual._cone_inverse_step` (inv starts at 0)."""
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


@nb.njit(cache=True, inline="always")
def _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, fraction, nl):  # type: ignore[no-untyped-def]
    """step (nl) = min(1, fraction × `dual._max_step`) per lane."""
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
        step[ln] = min(1.0, fraction * (1.0 / max(inv[ln], 1e-300)))


@nb.njit(cache=True, inline="always")
def _corrector(Z, zm, T, lin, dS, dZ, dy, dZm, smu, sets, npts, E, Em, nl):  # type: ignore[no-untyped-def]
    """`dual._corrector` on every lane, with σμ in smu (nl)."""
    for k in range(npts):
        for ln in range(nl):
            d0 = dS[0][k, ln]
            d1 = dS[1][k, ln]
            d2 = dS[2][k, ln]
            a0 = T[WI_ROW + 0][k, ln] * d0 + T[WI_ROW + 3][k, ln] * d1 + T[WI_ROW + 4][k, ln] * d2
            a1 = T[WI_ROW + 3][k, ln] * d0 + T[WI_ROW + 1][k, ln] * d1 + T[WI_ROW + 5][k, ln] * d2
            a2 = T[WI_ROW + 4][k, ln] * d0 + T[WI_ROW + 5][k, ln] * d1 + T[WI_ROW + 2][k, ln] * d2
            e0 = dZ[0][k, ln]
            e1 = dZ[1][k, ln]
            e2 = dZ[2][k, ln]
            b0 = T[W_ROW + 0][k, ln] * e0 + T[W_ROW + 3][k, ln] * e1 + T[W_ROW + 4][k, ln] * e2
            b1 = T[W_ROW + 3][k, ln] * e0 + T[W_ROW + 1][k, ln] * e1 + T[W_ROW + 5][k, ln] * e2
            b2 = T[W_ROW + 4][k, ln] * e0 + T[W_ROW + 5][k, ln] * e1 + T[W_ROW + 2][k, ln] * e2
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

@nb.njit(cache=True, inline="always")
def _bound(rows, y, wl, cap, sets, ps, lam, S, best, bound, nl):  # type: ignore[no-untyped-def]
    """bound (nl) = σ_K(−Gᵀλ) (`dual._upper`, same order) at λ = y[:6]/wl, into lam (6, nl), on every
    lane; S (3, 4V, nl) and best (nl) are scratch."""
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
def _held_one(G, Z, mu, cap, sets, ps, w_unit, lam_best, f, wr, ln):  # type: ignore[no-untyped-def]
    """`dual._held` for lane ln's forces."""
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


@nb.njit(cache=True)
def _start(G, w_unit, wn2, mu, cap, sets, ps, atol, rows1, S1, y1, rows, y, zm, Z, nu, ln, lam_best):  # type: ignore[no-untyped-def]
    """Put a pair on lane ln: `dual_one`'s start, computed on the one-pair scratch rows1 (3, 6, 4V),
    S1 (3, 4V), y1 (NY,) with `dual`'s helpers, then copied onto the lane. Returns σ_K(−Gᵀλ) at
    the start λ (lam_best (6,) gets that λ); the caller retires the pair at once when that is ≤ atol."""
    npts = sets * ps
    _rows(G, mu, npts, rows1)
    for a in range(6):
        y1[a] = w_unit[a] / wn2
        lam_best[a] = y1[a]
    upper = _upper(rows1, y1, cap, sets, ps, S1)
    if upper <= atol:
        return upper
    _slacks1(rows1, y1, sets, ps, S1, False)
    top = 0.0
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
    acc_nu = 0.0
    for a in range(6):
        acc = 0.0
        for k in range(npts):
            acc += rows1[0, a, k] * fill
        acc_nu += w_unit[a] * acc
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


# No fast-math here either (see `dual`): every lane computes exactly what `dual_one` computes.
@nb.njit(cache=True, error_model="numpy", pipeline_class=NoAliasCompiler)
def dual_lanes(Gs, count, w_unit, mu, fmax, mode, rtol, atol, max_iter, stop_at, work, x_best, lam_best, lower_out,  # type: ignore[no-untyped-def]
               upper_out, settled_out, iterations_out):
    """`dual.dual_one` for pairs q < count with grasp maps Gs (≥count, 6, 12V), "normal" or
    "gripper" limit: (lower, upper, settled, iterations) into lower_out, upper_out, settled_out,
    iterations_out (≥count,), the certified primal point into x_best (≥count, 12V + 1) and the dual
    λ into lam_best (≥count, 6), each equal to what `dual_one` returns for that pair; `work` from
    `lanes_work`, whose lane count sets how many pairs run in lockstep."""
    (y, zm, rows, S, Z, V, T, QR, H, L, dinv, B, D, lin, rd, E, Em, dS, dZ, dy, dZm, g, scale, wsol, out,
     lane, it, bad, f, wr, lam, rows1, S1, y1, lamv) = work
    nl = y.shape[1]
    n = Gs.shape[2]
    npts = n // 3
    sets, ps = force_sets(mode, npts)
    cap = set_cap(fmax, mode)
    wn2 = 0.0
    for a in range(6):
        wn2 += w_unit[a] * w_unit[a]
    # per-lane scalars (rows of `lane`): ν, the bracket, the duality measure, ŵᵀ(Schur⁻¹ ŵ), Δν, the step and the
    # inverse steps of the two cone sets, σμ and the step's probe (sᵀz after the predictor, then a finiteness sum)
    nu, upper, lower, gap, wx, dnu, step, inv, inv2, smu, probe = (lane[0], lane[1], lane[2], lane[3], lane[4],
                                                                   lane[5], lane[6], lane[7], lane[8], lane[9],
                                                                   lane[10])
    wl, bound, near = lane[11], lane[12], lane[13]  # ŵᵀλ, σ_K(−Gᵀλ/ŵᵀλ), and whether that is wanted (1.0)
    lane_pair = np.full(nl, -1, dtype=np.int64)
    next_q = 0
    active = 0
    for ln in range(nl):
        next_q = _refill(Gs, count, next_q, w_unit, wn2, mu, cap, sets, ps, rtol, atol, max_iter, rows1, S1, y1, rows,
                         y, zm, Z, nu, upper, lower, it, lane_pair, x_best, lam_best, lower_out, upper_out, settled_out,
                         iterations_out, ln)
        if lane_pair[ln] >= 0:
            active += 1
        elif count > 0:  # a lane with no pair computes on a start, not on uninitialised memory
            _start(Gs[0], w_unit, wn2, mu, cap, sets, ps, atol, rows1, S1, y1, rows, y, zm, Z, nu, ln, lam)
    while active > 0:
        _slacks(rows, y, sets, ps, S, True, nl)
        # the residual Mᵀz − c − ν(ŵ, 0) and the duality measure (`dual._residual`)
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
        _factor(rows, T, lin, sets, ps, QR, H, L, dinv, B, D, scale, wsol, w_unit, wx, bad, nl)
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
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, 1.0, nl)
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
        _max_step(S, dS, Z, dZ, y, dy, zm, dZm, sets, npts, V, out, inv, inv2, step, STEP_FRACTION, nl)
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
        # each lane's bookkeeping, as `dual_one` after its step
        for ln in range(nl):
            q = lane_pair[ln]
            if q < 0:
                continue
            it[ln] += 1
            done = False
            if not (wx[ln] > 0.0 and step[ln] > MIN_STEP and np.isfinite(probe[ln])):
                done = True  # a singular complement or a stalled step: `dual_one` breaks before its step
                # its bracket is the one before this iteration's step
                lower_out[q] = min(lower[ln], upper[ln])
                upper_out[q] = upper[ln]
                settled_out[q] = upper[ln] - lower[ln] <= rtol * upper[ln] + atol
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
                if upper[ln] - lower[ln] <= tol or upper[ln] <= 0.0:
                    done = True
                    settled_out[q] = True
                elif stop_at >= 0.0 and (lower[ln] > stop_at or upper[ln] < stop_at):
                    done = True
                    settled_out[q] = False
                elif it[ln] >= max_iter:
                    done = True
                    settled_out[q] = upper[ln] - lower[ln] <= rtol * upper[ln] + atol
                if done:
                    lower_out[q] = min(lower[ln], upper[ln])
                    upper_out[q] = upper[ln]
            if done:
                iterations_out[q] = it[ln]
                next_q = _refill(Gs, count, next_q, w_unit, wn2, mu, cap, sets, ps, rtol, atol, max_iter, rows1, S1,
                                 y1, rows, y, zm, Z, nu, upper, lower, it, lane_pair, x_best, lam_best, lower_out, upper_out,
                                 settled_out, iterations_out, ln)
                if lane_pair[ln] < 0:
                    active -= 1


@nb.njit(cache=True)
def _refill(Gs, count, next_q, w_unit, wn2, mu, cap, sets, ps, rtol, atol, max_iter, rows1, S1, y1, rows, y, zm, Z,  # type: ignore[no-untyped-def]
            nu, upper, lower, it, lane_pair, x_best, lam_best, lower_out, upper_out, settled_out, iterations_out, ln):
    """Put the next pair that needs iterations on lane ln (lane_pair[ln] = −1 when none is left);
    pairs settled at their start are retired on the way. Returns the next pair's index."""
    n = Gs.shape[2]
    lane_pair[ln] = -1
    while next_q < count:
        q = next_q
        next_q += 1
        for jj in range(n + 1):
            x_best[q, jj] = 0.0
        hi = _start(Gs[q], w_unit, wn2, mu, cap, sets, ps, atol, rows1, S1, y1, rows, y, zm, Z, nu, ln, lam_best[q])
        if hi <= atol or max_iter <= 0:  # no set pushes against ŵ enough to matter: k* ≤ atol
            lower_out[q] = 0.0
            upper_out[q] = hi
            settled_out[q] = hi <= atol or hi <= rtol * hi + atol
            iterations_out[q] = 0
            continue
        upper[ln] = hi
        lower[ln] = 0.0
        it[ln] = 0
        lane_pair[ln] = q
        break
    return next_q
