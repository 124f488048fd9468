"""The analytic verdict of a pair as one static scene, and `pairs --record`.

The scene: the object's mesh, both grippers at their grasps with the fingers at the grasp width
(`simgrasp.gripper.placement`), the four contacts with their inward normals and optimal forces, and
loss, pass and k* as text. The object stands as the simulator puts it (its gravity along −z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import trimesh
from numpy.typing import NDArray

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import gripper_for, squeeze_force
from simgrasp.objects.model import load_mesh
from simgrasp.record.index import write_index
from simgrasp.record.samples import (
    Analytic,
    Part,
    Verdict,
    grasped_gripper_parts,
    object_parts,
)
from simgrasp.record.sink import DEFAULT_FORMATS, sink_for, suffix_of
from simgrasp.sim.run import gravity_aligned, select_pairs


@dataclass(frozen=True)
class AnalyticPairs:
    """The analytic stage's answer for some pairs of a file, by /pairs row."""

    rows: NDArray[np.int64]  # (K,) sorted
    index: NDArray[np.int64]  # (K, 2) rows of /grasps
    contacts: NDArray[np.float64]  # (K, 4, 3) object frame
    normals: NDArray[np.float64]  # (K, 4, 3) inward
    forces: NDArray[np.float64]  # (K, 4, 3)
    loss: NDArray[np.float64]  # (K,)
    passed: NDArray[np.bool_]  # (K,)
    quality: NDArray[np.float64]  # (K,) k*

    def of(self, pair: int) -> Analytic:
        k = int(np.searchsorted(self.rows, pair))
        if k >= len(self.rows) or self.rows[k] != pair:
            raise KeyError(pair)
        return Analytic(self.contacts[k], self.normals[k], self.forces[k], float(self.loss[k]),
                        bool(self.passed[k]), float(self.quality[k]))


def read_analytic(path: Path, rows: Sequence[int]) -> AnalyticPairs:
    """The given /pairs rows of a dataset file (any order; returned sorted)."""
    sel = np.unique(np.asarray(rows, dtype=np.int64))
    try:
        with h5py.File(path, "r") as h5:
            def take(node: S.Node) -> NDArray:
                return np.asarray(h5[node.key][sel]) if sel.size else np.asarray(h5[node.key][()])[:0]

            return AnalyticPairs(sel, take(S.PAIRS_INDEX).astype(np.int64), take(S.PAIRS_CONTACTS),
                                 take(S.PAIRS_NORMALS), take(S.FC_FORCES), take(S.FC_LOSS),
                                 take(S.FC_PASSED).astype(bool), take(S.FC_QUALITY))
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None


def object_mesh(path: Path, cfg: Config) -> tuple[trimesh.Trimesh, NDArray[np.float64], str]:
    """The object's mesh (its `mesh_path` and `scale`, loaded as the simulator loads it), world_T_object
    with gravity along world −z, and its name."""
    try:
        with h5py.File(path, "r") as h5:
            o = h5[S.OBJECT.key]
            mesh_path, scale, name = str(o.attrs["mesh_path"]), float(o.attrs["scale"]), str(o.attrs["name"])
            gravity = np.asarray(h5[S.OBJECT_GRAVITY.key][()], dtype=np.float64)
            pose = S.OBJECT_WORLD_T_OBJECT.key
            world = np.asarray(h5[pose][()], dtype=np.float64) if pose in h5 else None
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    if world is None:
        world = gravity_aligned(gravity)
    else:
        world = world.copy()
        world[:3, 3] = 0.0
    return load_mesh(mesh_path, scale, cfg.object.repair), world, name


def verdict_rows(passed: NDArray[np.bool_], select: str, cfg: Config) -> NDArray[np.int64]:
    """`--record-select` for verdicts: failed, passed, all or N (a seeded sample, half passing)."""
    key = select.strip().lower()
    if key == "passed":
        return np.flatnonzero(passed)
    if key == "failed":
        return np.flatnonzero(~passed)
    if key == "all":
        return np.arange(len(passed))
    try:
        count = int(key)
    except ValueError:
        raise InputError(None, f"--record-select must be failed, passed, all or a number, got {select!r}") from None
    if count < 1:
        raise InputError(None, f"--record-select N needs N >= 1, got {count}")
    return select_pairs(passed, str(count), cfg) if len(passed) else np.empty(0, dtype=np.int64)


def check_verdict_select(select: str) -> None:
    """Refuse a bad --record-select before any work."""
    verdict_rows(np.zeros(0, dtype=bool), select, Config())


def record_verdicts(path: str | Path, directory: str | Path, select: str, cfg: Config,
                    formats: Sequence[str] = DEFAULT_FORMATS) -> list[dict[str, object]]:
    """Write one verdict recording per selected pair of a dataset file, and DIR/index.json."""
    path, directory = Path(path), Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError(directory, "--record must be a directory, and this is a file")
    try:
        with h5py.File(path, "r") as h5:
            passed = np.asarray(h5[S.FC_PASSED.key][()], dtype=bool).reshape(-1)
            grasps = Grasps(np.asarray(h5[S.GRASPS.key][()], dtype=np.float64).reshape(-1, 17))
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    rows = verdict_rows(passed, select, cfg)
    analytic = read_analytic(path, rows)
    mesh, world_T_object, name = object_mesh(path, cfg)
    gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    sinks = {fmt: sink_for(fmt) for fmt in formats}
    common = {"source": str(path.resolve()), "object": name, "world_T_object": _matrix(world_T_object),
              "fmax": f"{squeeze_force(gripper, cfg.force_closure.fmax):g}", "config": cfg.to_yaml()}
    entries: list[dict[str, object]] = []
    directory.mkdir(parents=True, exist_ok=True)
    for pair in rows.tolist():
        a = analytic.of(pair)
        g = analytic.index[int(np.searchsorted(analytic.rows, pair))]
        scene: list[Part] = object_parts(mesh, None) + grasped_gripper_parts(grasps[g], gripper)
        meta = {"pair": str(pair), "grasps": f"{int(g[0])},{int(g[1])}", "verdict": "passed" if a.passed else "failed",
                **a.meta(), **common}
        verdict = Verdict(pair, a, meta, world_T_object)
        files = {}
        for fmt, sink in sinks.items():
            file = f"verdict_{pair:06d}{suffix_of(fmt)}"
            sink.verdict(directory / file, verdict, scene)
            files[fmt] = file
        entries.append({"pair": pair, "verdict": verdict.label, "files": files})
    write_index(directory, path, entries)
    return entries


def _matrix(T: NDArray[np.float64]) -> str:
    return " ".join(f"{v:.9g}" for v in T.reshape(-1))
