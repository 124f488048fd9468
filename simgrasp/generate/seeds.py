"""Seeds of a run: every random choice of a shard derives from the run seed and the shard's id."""

from __future__ import annotations

import zlib

import numpy as np


def shard_seed(run_seed: int, shard_id: str) -> int:
    """The shard's seed: from the run seed and the shard's id only (a 32-bit integer)."""
    return int(np.random.SeedSequence([run_seed, zlib.crc32(shard_id.encode())]).generate_state(1)[0])


def scene_seed(run_seed: int, index: int) -> int:
    """The seed of composed scene `index`: every shard of that scene composes the same scene."""
    return shard_seed(run_seed, f"scene/{index:04d}")
