"""Compiled per-pair kernels shared by the fast force-closure paths: the grasp map and the support
function of the friction cones ∩ force caps."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def pair_grasp_map(contacts, normals, com, G, R):  # type: ignore[no-untyped-def]
    """Fill G (6, 12) and contact frames R (4, 3, 3) for one pair, exactly as grasp_map.grasp_matrix."""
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
        r0 = contacts[i, 0] - com[0]
        r1 = contacts[i, 1] - com[1]
        r2 = contacts[i, 2] - com[2]
        for c in range(3):
            x = R[i, 0, c]
            y = R[i, 1, c]
            z = R[i, 2, c]
            G[0, 3 * i + c] = x
            G[1, 3 * i + c] = y
            G[2, 3 * i + c] = z
            G[3, 3 * i + c] = r1 * z - r2 * y
            G[4, 3 * i + c] = r2 * x - r0 * z
            G[5, 3 * i + c] = r0 * y - r1 * x



@nb.njit(cache=True, inline="always")
def cone_projection_norm(x: float, y: float, z: float, mu: float) -> float:
    """‖Π_C(c)‖ for the friction cone C = {‖(x, y)‖ ≤ μ z} and c = (x, y, z)."""
    s = np.sqrt(x * x + y * y)
    if s <= mu * z:
        return np.sqrt(s * s + z * z)
    if mu * s <= -z:
        return 0.0
    return (mu * s + z) / np.sqrt(1.0 + mu * mu)


@nb.njit(cache=True)
def support(G, u, mu, fmax):  # type: ignore[no-untyped-def]
    """σ_K(−Gᵀu) = max over f ∈ K of −uᵀG f = fmax Σ_i ‖Π_Ci(−G_iᵀ u)‖, for G (6, 12), u (6,).

    K is the product of the four friction cones ∩ fmax balls; for a closed convex cone C,
    max over {f ∈ C, ‖f‖ ≤ fmax} of cᵀf is fmax·‖Π_C(c)‖ (Moreau).
    """
    total = 0.0
    for i in range(4):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for a in range(6):
            c0 -= G[a, 3 * i] * u[a]
            c1 -= G[a, 3 * i + 1] * u[a]
            c2 -= G[a, 3 * i + 2] * u[a]
        total += cone_projection_norm(c0, c1, c2, mu)
    return fmax * total
