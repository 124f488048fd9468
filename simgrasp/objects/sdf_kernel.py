"""The SDF interpolant for compiled code: φ at one point, as `SDFGrid.query` computes it.

In its own module so that only the compiled stages (collision, contact search) import numba for it.
"""

from __future__ import annotations

import numpy as np

from simgrasp.fileio.jit import njit


@njit(cache=True, inline="always")
def phi_at(values, origin, spacing, x, y, z):  # type: ignore[no-untyped-def]
    """Trilinear φ at (x, y, z), exactly as SDFGrid.query (outside the grid: boundary value + distance)."""
    nx, ny, nz = values.shape
    px = min(max(x, origin[0]), origin[0] + spacing * (nx - 1))
    py = min(max(y, origin[1]), origin[1] + spacing * (ny - 1))
    pz = min(max(z, origin[2]), origin[2] + spacing * (nz - 1))
    ux = (px - origin[0]) / spacing
    uy = (py - origin[1]) / spacing
    uz = (pz - origin[2]) / spacing
    i = min(max(int(np.floor(ux)), 0), nx - 2)
    j = min(max(int(np.floor(uy)), 0), ny - 2)
    k = min(max(int(np.floor(uz)), 0), nz - 2)
    fx = ux - i
    fy = uy - j
    fz = uz - k
    c00 = values[i, j, k] * (1 - fz) + values[i, j, k + 1] * fz
    c01 = values[i, j + 1, k] * (1 - fz) + values[i, j + 1, k + 1] * fz
    c10 = values[i + 1, j, k] * (1 - fz) + values[i + 1, j, k + 1] * fz
    c11 = values[i + 1, j + 1, k] * (1 - fz) + values[i + 1, j + 1, k + 1] * fz
    c0 = c00 * (1 - fy) + c01 * fy
    c1 = c10 * (1 - fy) + c11 * fy
    phi = c0 * (1 - fx) + c1 * fx
    dx = x - px
    dy = y - py
    dz = z - pz
    out = np.sqrt(dx * dx + dy * dy + dz * dz)
    return phi + out
