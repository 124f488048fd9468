"""All i<j grasp pairs with their centre and wrist distances, pruned by thresholds, in chunks.

``d_c2c = ‖t_i − t_j‖ + α·(2/π)·arccos(|y_i·y_j|)`` and ``d_w2w = ‖w_i − w_j‖`` with the wrist point
``w = t − d_approach·x``. A pair is kept when d_c2c > d_c2c_min and d_w2w > d_w2w_min; if no pair
passes, d_c2c > d_c2c_fallback (with the same wrist rule) is used instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simgrasp.config import PairingConfig
from simgrasp.grasps.array import Grasps


@dataclass(frozen=True)
class PairSet:
    """index (M, 2) int32 rows of the grasp array, i < j; d_c2c and d_w2w (M,)."""

    index: NDArray[np.int32]
    d_c2c: NDArray[np.float64]
    d_w2w: NDArray[np.float64]
    candidates: int  # n(n-1)/2
    pruned_d_c2c: int
    pruned_d_w2w: int  # among those that passed d_c2c
    used_fallback: bool

    def __len__(self) -> int:
        return int(self.index.shape[0])

    def subset(self, keep: NDArray[np.bool_]) -> "PairSet":
        return PairSet(self.index[keep], self.d_c2c[keep], self.d_w2w[keep], self.candidates,
                       self.pruned_d_c2c, self.pruned_d_w2w, self.used_fallback)


def axis_term(y_a: NDArray[np.float64], y_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """(2/π)·arccos(|y_a·y_b|), broadcast over leading axes; 0 for parallel closing axes."""
    dot = np.abs(np.sum(y_a * y_b, axis=-1))
    return (2.0 / np.pi) * np.arccos(np.clip(dot, 0.0, 1.0))


def form_pairs(grasps: Grasps, cfg: PairingConfig) -> PairSet:
    """Kept pairs. Memory is bounded by `cfg.chunk_rows` rows × n columns of temporaries."""
    n = len(grasps)
    t = grasps.translations
    y = grasps.closing
    w = grasps.wrist_points(cfg.d_approach)
    low = min(cfg.d_c2c_min, cfg.d_c2c_fallback)
    idx_parts: list[NDArray[np.int32]] = []
    c2c_parts: list[NDArray[np.float64]] = []
    w2w_parts: list[NDArray[np.float64]] = []
    pruned_w2w_main = 0
    pruned_w2w_fallback = 0
    n_main = 0
    for start in range(0, n, cfg.chunk_rows):
        stop = min(n, start + cfg.chunk_rows)
        rows = np.arange(start, stop)
        d_c2c = np.linalg.norm(t[rows, None, :] - t[None, :, :], axis=-1)
        d_c2c += cfg.alpha * axis_term(y[rows, None, :], y[None, :, :])
        upper = np.arange(n)[None, :] > rows[:, None]
        cand = upper & (d_c2c > low)
        r, c = np.nonzero(cand)
        d_w2w = np.linalg.norm(w[rows[r]] - w[c], axis=-1)
        dc = d_c2c[r, c]
        main = dc > cfg.d_c2c_min
        fb = dc > cfg.d_c2c_fallback
        wok = d_w2w > cfg.d_w2w_min
        pruned_w2w_main += int(np.count_nonzero(main & ~wok))
        pruned_w2w_fallback += int(np.count_nonzero(fb & ~wok))
        n_main += int(np.count_nonzero(main & wok))
        keep = (main | fb) & wok
        idx_parts.append(np.stack([rows[r[keep]], c[keep]], axis=1).astype(np.int32))
        c2c_parts.append(dc[keep])
        w2w_parts.append(d_w2w[keep])
    index = np.concatenate(idx_parts) if idx_parts else np.empty((0, 2), np.int32)
    d_c2c_all = np.concatenate(c2c_parts) if c2c_parts else np.empty(0)
    d_w2w_all = np.concatenate(w2w_parts) if w2w_parts else np.empty(0)
    candidates = n * (n - 1) // 2
    use_fallback = n_main == 0
    threshold = cfg.d_c2c_fallback if use_fallback else cfg.d_c2c_min
    keep = d_c2c_all > threshold
    passed_c2c = int(np.count_nonzero(keep)) + (pruned_w2w_fallback if use_fallback else pruned_w2w_main)
    return PairSet(
        index=index[keep],
        d_c2c=d_c2c_all[keep],
        d_w2w=d_w2w_all[keep],
        candidates=candidates,
        pruned_d_c2c=candidates - passed_c2c,
        pruned_d_w2w=pruned_w2w_fallback if use_fallback else pruned_w2w_main,
        used_fallback=use_fallback,
    )
