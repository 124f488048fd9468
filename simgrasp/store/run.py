"""Reading a `simgrasp generate` run: its shards and their pairs as numpy arrays.

    run = open_run("runs/demo")
    for shard in run:                 # ShardData, in manifest order, done shards with a file
        shard.contacts                # (M, 4, 3) object frame, m
    pairs = run.pairs()               # every pair of the run, concatenated (PairTable)
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp.errors import InputError
from simgrasp.fileio import schema as S


@dataclass(frozen=True)
class ShardData:
    """One shard's file. N grasps, M pairs; object frame unless named otherwise."""

    id: str
    path: Path
    object_name: str
    grasps: NDArray[np.float64]  # (N, 17) GraspNet-1B rows after NMS
    pair_index: NDArray[np.int32]  # (M, 2) rows of grasps
    contacts: NDArray[np.float64]  # (M, 4, 3) m; 0, 1 of pair_index[:, 0], 2, 3 of pair_index[:, 1]
    normals: NDArray[np.float64]  # (M, 4, 3) unit, into the object
    fc_passed: NDArray[np.bool_]  # (M,) analytic label
    k_star: NDArray[np.float64]  # (M,) multiples of the weight the pair holds
    sim_outcome: NDArray[np.int8]  # (M,) -1 not run, 0 dropped, 1 held, 2 sim error, ... (outcome_codes)
    world_T_object: NDArray[np.float64]  # (4, 4); identity for a lone object
    gravity: NDArray[np.float64]  # (3,) unit, object frame

    def pair_grasps(self) -> NDArray[np.float64]:
        """(M, 2, 17) the two grasps of every pair."""
        return self.grasps[self.pair_index]


@dataclass(frozen=True)
class PairTable:
    """Every pair of a run. M pairs in all; shard (M,) indexes `shard_ids`."""

    shard_ids: tuple[str, ...]
    shard: NDArray[np.int32]
    grasps: NDArray[np.float64]  # (M, 2, 17)
    contacts: NDArray[np.float64]  # (M, 4, 3)
    normals: NDArray[np.float64]  # (M, 4, 3)
    fc_passed: NDArray[np.bool_]  # (M,)
    k_star: NDArray[np.float64]  # (M,)
    sim_outcome: NDArray[np.int8]  # (M,)

    def __len__(self) -> int:
        return int(self.shard.shape[0])


def read_shard(path: Path, shard_id: str = "") -> ShardData:
    try:
        with h5py.File(path, "r") as h5:
            def read(node: S.Node, dtype: type) -> NDArray:
                return np.asarray(h5[node.key][()], dtype)

            world = read(S.OBJECT_WORLD_T_OBJECT, np.float64) if S.OBJECT_WORLD_T_OBJECT.key in h5 else np.eye(4)
            return ShardData(
                id=shard_id or path.stem, path=path, object_name=str(h5[S.OBJECT.key].attrs["name"]),
                grasps=read(S.GRASPS, np.float64).reshape(-1, 17),
                pair_index=read(S.PAIRS_INDEX, np.int32).reshape(-1, 2),
                contacts=read(S.PAIRS_CONTACTS, np.float64).reshape(-1, 4, 3),
                normals=read(S.PAIRS_NORMALS, np.float64).reshape(-1, 4, 3),
                fc_passed=read(S.FC_PASSED, bool).reshape(-1),
                k_star=read(S.FC_QUALITY, np.float64).reshape(-1),
                sim_outcome=read(S.SIM_OUTCOME, np.int8).reshape(-1),
                world_T_object=world.astype(np.float64), gravity=read(S.OBJECT_GRAVITY, np.float64))
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(path, f"not a readable simgrasp dataset file ({type(exc).__name__}: {exc})") from None


@dataclass(frozen=True)
class Run:
    root: Path
    files: tuple[tuple[str, Path], ...]  # (shard id, .h5 file) of every done shard with pairs

    def __iter__(self) -> Iterator[ShardData]:
        for sid, path in self.files:
            yield read_shard(path, sid)

    def __len__(self) -> int:
        return len(self.files)

    def pairs(self) -> PairTable:
        shards = list(self)
        def cat(parts: list[NDArray], shape: tuple[int, ...], dtype: type) -> NDArray:
            return np.concatenate(parts) if parts else np.empty((0, *shape), dtype)
        return PairTable(
            tuple(s.id for s in shards),
            cat([np.full(len(s.pair_index), i, np.int32) for i, s in enumerate(shards)], (), np.int32),
            cat([s.pair_grasps() for s in shards], (2, 17), np.float64),
            cat([s.contacts for s in shards], (4, 3), np.float64),
            cat([s.normals for s in shards], (4, 3), np.float64),
            cat([s.fc_passed for s in shards], (), np.bool_),
            cat([s.k_star for s in shards], (), np.float64),
            cat([s.sim_outcome for s in shards], (), np.int8))


def open_run(root: str | Path) -> Run:
    """The done shards of a run directory, in manifest order."""
    root = Path(root)
    path = root / "manifest.json"
    if not path.is_file():
        raise InputError(root, "not a simgrasp run directory (no manifest.json)")
    try:
        shards = json.loads(path.read_text())["shards"]
    except (ValueError, KeyError) as exc:
        raise InputError(path, f"not a simgrasp run manifest ({exc})") from None
    files = tuple((sid, root / st["file"]) for sid, st in shards.items()
                  if st.get("status") == "done" and str(st.get("file", "")).endswith(".h5"))
    return Run(root, files)
