"""Compiled per-pair kernels shared by the fast force-closure paths: the grasp map, and the support
function and projection of each jaw's force set.

A pair has four jaws; jaw j touches the object at V patch points p_jv (V = 1: a point contact),
all with the jaw's inward normal n_j and its contact frame R_j = [t1 t2 n_j]. Each point carries a
force f_jv (3,) in that frame; column block 3(jV + v) of G (6, 12V) belongs to it. The jaw's force
set K_j (the force limit F, `force_limit`):

- NORMAL: every point in its friction cone ‖f_t‖ ≤ μ f_n, and the jaw's normal force Σ_v f_n,jv at
  most F: the jaw presses with at most its squeeze force, friction comes on top. For V = 1 this is
  the truncated cone {‖f_t‖ ≤ μ f_n, 0 ≤ f_n ≤ F}.
- NORM: the cone with ‖f‖ ≤ F per point (the point-contact limit of earlier versions; V = 1).
- GRIPPER: as NORMAL, but the cap is on each gripper: the normal forces of its two jaws together at
  most 2F — coupled fingers squeezed with F each pass load from one jaw to the other, as the
  simulated rack-and-pinion gripper does. The kernels loop over *force sets* (`force_sets`): the
  4 jaws, or the 2 grippers' 2V points each.
"""

from __future__ import annotations

import numpy as np

from simgrasp.fileio.jit import njit

# The force limit of a jaw, FCProblem.force_limit:
NORMAL = 0  # "normal": the jaw's normal force at most F, friction on top
NORM = 1  # "norm": each contact force's norm at most F
GRIPPER = 2  # "gripper": each gripper's two jaws' normal forces together at most 2F (coupled fingers)
LIMIT_CODES = {"normal": NORMAL, "norm": NORM, "gripper": GRIPPER}


@njit(cache=True, inline="always")
def force_sets(mode: int, points: int) -> tuple[int, int]:
    """(sets, points per set) of a pair's `points` (4V) patch points: the force sets that share one
    normal-force cap — each jaw (NORMAL, NORM) or each gripper's two jaws (GRIPPER). A set's points
    are contiguous: jaws 0, 1 are the first gripper, 2, 3 the second."""
    if mode == GRIPPER:
        return 2, points // 2
    return 4, points // 4


@njit(cache=True, inline="always")
def set_cap(fmax: float, mode: int) -> float:
    """The normal-force cap of one force set: F for a jaw, 2F for a gripper's two coupled jaws."""
    return 2.0 * fmax if mode == GRIPPER else fmax


@njit(cache=True, inline="always")
def add_wrench(G, f, out):  # type: ignore[no-untyped-def]
    """out (6,) += G f for G (6, n), f (n,): each row summed over the columns in order, the six
    sums side by side (one row after another they are six long chains of additions, each waiting
    on the last)."""
    r0 = out[0]
    r1 = out[1]
    r2 = out[2]
    r3 = out[3]
    r4 = out[4]
    r5 = out[5]
    for j in range(G.shape[1]):
        fj = f[j]
        r0 += G[0, j] * fj
        r1 += G[1, j] * fj
        r2 += G[2, j] * fj
        r3 += G[3, j] * fj
        r4 += G[4, j] * fj
        r5 += G[5, j] * fj
    out[0] = r0
    out[1] = r1
    out[2] = r2
    out[3] = r3
    out[4] = r4
    out[5] = r5


@njit(cache=True, inline="always")
def patch_frames(normals, R):  # type: ignore[no-untyped-def]
    """The jaws' contact frames R (4, 3, 3) for one pair's jaw normals (4, 3): columns t, b, n with
    n the unit normal and t ⟂ n from the coordinate axis least aligned with n; exactly
    grasp_map.contact_frames'."""
    for i in range(4):
        n0 = normals[i, 0]
        n1 = normals[i, 1]
        n2 = normals[i, 2]
        nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        n0 /= nn
        n1 /= nn
        n2 /= nn
        # helper axis: the first coordinate axis least aligned with n (np.argmin semantics)
        a0 = abs(n0)
        a1 = abs(n1)
        a2 = abs(n2)
        k = 0
        if a1 < a0:
            k = 1
        if a2 < (a1 if k == 1 else a0):
            k = 2
        h0 = 1.0 if k == 0 else 0.0
        h1 = 1.0 if k == 1 else 0.0
        h2 = 1.0 if k == 2 else 0.0
        t0 = h1 * n2 - h2 * n1
        t1 = h2 * n0 - h0 * n2
        t2 = h0 * n1 - h1 * n0
        tn = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0 /= tn
        t1 /= tn
        t2 /= tn
        b0 = n1 * t2 - n2 * t1
        b1 = n2 * t0 - n0 * t2
        b2 = n0 * t1 - n1 * t0
        R[i, 0, 0] = t0
        R[i, 1, 0] = t1
        R[i, 2, 0] = t2
        R[i, 0, 1] = b0
        R[i, 1, 1] = b1
        R[i, 2, 1] = b2
        R[i, 0, 2] = n0
        R[i, 1, 2] = n1
        R[i, 2, 2] = n2


@njit(cache=True, inline="always")
def lever_arm(points, com, i, v):  # type: ignore[no-untyped-def]
    """Patch point v of jaw i (points (4, V, 3)) less the centre of mass com (3,): its lever arm r."""
    return points[i, v, 0] - com[0], points[i, v, 1] - com[1], points[i, v, 2] - com[2]


@njit(cache=True, inline="always")
def torque_column(r0, r1, r2, R, i, c):  # type: ignore[no-untyped-def]
    """Rows 3-5 of G's column for lever arm r (the point less the centre of mass) and jaw i's frame
    axis c: r × R[i, :, c], the same products as `patch_grasp_map`'s."""
    x = R[i, 0, c]
    y = R[i, 1, c]
    z = R[i, 2, c]
    return r1 * z - r2 * y, r2 * x - r0 * z, r0 * y - r1 * x


@njit(cache=True)
def patch_grasp_map(points, normals, com, G, R):  # type: ignore[no-untyped-def]
    """Fill G (6, 12V) and the jaws' contact frames R (4, 3, 3) for one pair's patch points (4, V, 3)
    and jaw normals (4, 3); the frames are exactly grasp_map.contact_frames'."""
    nv = points.shape[1]
    patch_frames(normals, R)
    for i in range(4):
        for v in range(nv):
            r0, r1, r2 = lever_arm(points, com, i, v)
            col = 3 * (i * nv + v)
            for c in range(3):
                G[0, col + c] = R[i, 0, c]
                G[1, col + c] = R[i, 1, c]
                G[2, col + c] = R[i, 2, c]
                G[3, col + c], G[4, col + c], G[5, col + c] = torque_column(r0, r1, r2, R, i, c)


@njit(cache=True, inline="always")
def patch_add_wrench(points, com, R, f, out):  # type: ignore[no-untyped-def]
    """out (6,) += G f for `patch_grasp_map`'s G of patch points (4, V, 3), com (3,) and frames R
    (4, 3, 3), without G: its columns made on the way, the sums in `add_wrench`'s order, so the
    result is the same to the bit."""
    nv = points.shape[1]
    w0 = out[0]
    w1 = out[1]
    w2 = out[2]
    w3 = out[3]
    w4 = out[4]
    w5 = out[5]
    for i in range(4):
        for v in range(nv):
            r0, r1, r2 = lever_arm(points, com, i, v)
            col = 3 * (i * nv + v)
            for c in range(3):
                fj = f[col + c]
                g3, g4, g5 = torque_column(r0, r1, r2, R, i, c)
                w0 += R[i, 0, c] * fj
                w1 += R[i, 1, c] * fj
                w2 += R[i, 2, c] * fj
                w3 += g3 * fj
                w4 += g4 * fj
                w5 += g5 * fj
    out[0] = w0
    out[1] = w1
    out[2] = w2
    out[3] = w3
    out[4] = w4
    out[5] = w5


@njit(cache=True, inline="always")
def patch_sub_transpose(points, com, R, u, f):  # type: ignore[no-untyped-def]
    """f (12V,) −= Gᵀu for `patch_grasp_map`'s G (as `patch_add_wrench`), u (6,); each entry's sum
    over G's rows in order, as from G."""
    nv = points.shape[1]
    for i in range(4):
        for v in range(nv):
            r0, r1, r2 = lever_arm(points, com, i, v)
            col = 3 * (i * nv + v)
            for c in range(3):
                g3, g4, g5 = torque_column(r0, r1, r2, R, i, c)
                acc = 0.0
                acc += R[i, 0, c] * u[0]
                acc += R[i, 1, c] * u[1]
                acc += R[i, 2, c] * u[2]
                acc += g3 * u[3]
                acc += g4 * u[4]
                acc += g5 * u[5]
                f[col + c] -= acc


@njit(cache=True)
def patch_gram(points, com, GG):  # type: ignore[no-untyped-def]
    """GG (6, 6) = G Gᵀ of `patch_grasp_map`'s G for one pair's patch points (4, V, 3), from the
    points alone: a point's columns are [R; [r]× R] with R its jaw's orthonormal frame, so they add
    [I, [r]×ᵀ; [r]×, |r|² I − r rᵀ] whatever the frame, r the point less the centre of mass. With
    N = 4V points, s = Σ r and Q = Σ r rᵀ: G Gᵀ = [N I, [s]×ᵀ; [s]×, tr(Q) I − Q]."""
    nv = points.shape[1]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    q00 = 0.0
    q10 = 0.0
    q11 = 0.0
    q20 = 0.0
    q21 = 0.0
    q22 = 0.0
    for i in range(4):
        for v in range(nv):
            r0, r1, r2 = lever_arm(points, com, i, v)
            s0 += r0
            s1 += r1
            s2 += r2
            q00 += r0 * r0
            q10 += r1 * r0
            q11 += r1 * r1
            q20 += r2 * r0
            q21 += r2 * r1
            q22 += r2 * r2
    count = 4.0 * nv
    for a in range(6):
        for b in range(6):
            GG[a, b] = 0.0
    GG[0, 0] = count
    GG[1, 1] = count
    GG[2, 2] = count
    # [s]× in rows 3-5, columns 0-2, and its transpose
    GG[4, 0] = s2
    GG[5, 0] = -s1
    GG[3, 1] = -s2
    GG[5, 1] = s0
    GG[3, 2] = s1
    GG[4, 2] = -s0
    GG[0, 4] = s2
    GG[0, 5] = -s1
    GG[1, 3] = -s2
    GG[1, 5] = s0
    GG[2, 3] = s1
    GG[2, 4] = -s0
    trace = q00 + q11 + q22
    GG[3, 3] = trace - q00
    GG[4, 4] = trace - q11
    GG[5, 5] = trace - q22
    GG[4, 3] = -q10
    GG[3, 4] = -q10
    GG[5, 3] = -q20
    GG[3, 5] = -q20
    GG[5, 4] = -q21
    GG[4, 5] = -q21


@njit(cache=True, inline="always")
def cone_projection_norm(x: float, y: float, z: float, mu: float) -> float:
    """‖Π_C(c)‖ for the friction cone C = {‖(x, y)‖ ≤ μ z} and c = (x, y, z)."""
    s = np.sqrt(x * x + y * y)
    if s <= mu * z:
        return np.sqrt(s * s + z * z)
    if mu * s <= -z:
        return 0.0
    return (mu * s + z) / np.sqrt(1.0 + mu * mu)


@njit(cache=True)
def support(G, u, mu, fmax, mode):  # type: ignore[no-untyped-def]
    """σ_K(−Gᵀu) = max over f ∈ K of −uᵀG f = Σ_j σ_Kj(−G_jᵀ u), for G (6, 12V), u (6,).

    NORMAL, GRIPPER: a set's normal force cap is best put on its best point (the maximum of a linear function
    over {Σ_v f_n,v ≤ F}, each f_t,v up to μ f_n,v), so σ_Kj(c) = F·max(0, max_v μ‖c_t,v‖ + c_n,v).
    NORM: for a closed convex cone C the maximum over {f ∈ C, ‖f‖ ≤ F} is F·‖Π_C(c)‖ (Moreau).
    """
    sets, ps = force_sets(mode, G.shape[1] // 3)
    cap = set_cap(fmax, mode)
    total = 0.0
    for j in range(sets):
        best = 0.0
        for v in range(ps):
            col = 3 * (j * ps + v)
            c0 = 0.0
            c1 = 0.0
            c2 = 0.0
            for a in range(6):
                c0 -= G[a, col] * u[a]
                c1 -= G[a, col + 1] * u[a]
                c2 -= G[a, col + 2] * u[a]
            if mode != NORM:
                val = mu * np.sqrt(c0 * c0 + c1 * c1) + c2
                if val > best:
                    best = val
            else:
                total += fmax * cone_projection_norm(c0, c1, c2, mu)
        total += cap * best
    return total


@njit(cache=True, inline="always")
def _cone_z(s: float, z: float, mu: float) -> float:
    """The normal component of the projection of (s, z) (s = ‖f_t‖) onto the friction cone."""
    if s <= mu * z:
        return z
    if mu * s <= -z:
        return 0.0
    return (mu * s + z) / (1.0 + mu * mu)


@njit(cache=True, inline="always")
def _project_cone(f, base, mu, shift):  # type: ignore[no-untyped-def]
    """In place: f[base:base+3] − shift·e_n projected onto the friction cone."""
    x = f[base]
    y = f[base + 1]
    z = f[base + 2] - shift
    s = np.sqrt(x * x + y * y)
    if s <= mu * z:
        f[base + 2] = z
        return
    if mu * s <= -z:
        f[base] = 0.0
        f[base + 1] = 0.0
        f[base + 2] = 0.0
        return
    a = (mu * s + z) / (1.0 + mu * mu)
    scale = mu * a / s
    f[base] = x * scale
    f[base + 1] = y * scale
    f[base + 2] = a


@njit(cache=True)
def project_jaw(f, base, nv, mu, fmax, mode, lam_buf):  # type: ignore[no-untyped-def]
    """In place: the Euclidean projection of a force set's nv point forces f[base : base + 3·nv] onto
    the set (a jaw, or a gripper's two jaws: `force_sets`); fmax is the set's cap (`set_cap`).

    NORMAL: min Σ_v ½‖x_v − f_v‖² over x_v in the cone with Σ_v x_n,v ≤ F. With the multiplier λ ≥ 0
    of the sum, x_v = Π_C(f_v − λ e_n); the sum of the normal parts is piecewise linear and
    decreasing in λ (each point: slope −1 inside the cone, −1/(1 + μ²) on its surface, 0 at the
    apex, with breakpoints z − s/μ and z + μ s), so the λ that makes it F is found exactly from the
    sorted breakpoints. For nv = 1 this is the projection onto the truncated cone.
    NORM: per point, onto the cone, then radially onto the ball (exact: the cone is a cone).
    lam_buf (≥ 2·nv) is scratch.
    """
    if mode == NORM:
        for v in range(nv):
            o = base + 3 * v
            _project_cone(f, o, mu, 0.0)
            n = np.sqrt(f[o] * f[o] + f[o + 1] * f[o + 1] + f[o + 2] * f[o + 2])
            if n > fmax:
                c = fmax / n
                f[o] *= c
                f[o + 1] *= c
                f[o + 2] *= c
        return
    total = 0.0
    for v in range(nv):
        o = base + 3 * v
        total += _cone_z(np.sqrt(f[o] * f[o] + f[o + 1] * f[o + 1]), f[o + 2], mu)
    lam = 0.0
    if total > fmax:
        # breakpoints of Σ_v z_v(λ) − F, sorted; it is > 0 at λ = 0 and 0 − F < 0 beyond the last one
        m = 0
        for v in range(nv):
            o = base + 3 * v
            s = np.sqrt(f[o] * f[o] + f[o + 1] * f[o + 1])
            z = f[o + 2]
            b1 = z - s / mu
            b2 = z + mu * s
            if b1 > 0.0:
                lam_buf[m] = b1
                m += 1
            if b2 > 0.0:
                lam_buf[m] = b2
                m += 1
        for i in range(1, m):  # insertion sort: m ≤ 2·nv
            key = lam_buf[i]
            k = i - 1
            while k >= 0 and lam_buf[k] > key:
                lam_buf[k + 1] = lam_buf[k]
                k -= 1
            lam_buf[k + 1] = key
        lo = 0.0
        g_lo = total - fmax
        lam = -1.0
        for i in range(m):
            hi = lam_buf[i]
            if hi <= lo:
                continue
            g_hi = -fmax
            for v in range(nv):
                o = base + 3 * v
                g_hi += _cone_z(np.sqrt(f[o] * f[o] + f[o + 1] * f[o + 1]), f[o + 2] - hi, mu)
            if g_hi <= 0.0:
                lam = lo + (hi - lo) * g_lo / (g_lo - g_hi)  # linear on [lo, hi]
                break
            lo = hi
            g_lo = g_hi
        if lam < 0.0:  # not reached (the sum is 0 beyond the last breakpoint); kept for safety
            lam = lo
    for v in range(nv):
        _project_cone(f, base + 3 * v, mu, lam)
