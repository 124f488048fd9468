"""The HDF5 dataset file (schema in DESIGN.md), written atomically: a temp file, then a rename."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import h5py
import numpy as np

from simgrasp import SCHEMA_VERSION, __version__
from simgrasp.config import Config
from simgrasp.fileio.atomic import atomic_output
from simgrasp.pipeline import PairsResult

SIM_NOT_RUN = -1
FORCE_LIMIT_MEANING = {
    "normal": "each contact: |f_t| <= mu f_n and 0 <= f_n <= fmax (N), fmax the gripper's squeeze force per jaw",
    "norm": "each contact: |f_t| <= mu f_n and |f| <= fmax (N)",
}


def write_dataset(path: str | Path, result: PairsResult, cfg: Config, source: str) -> Path:
    path = Path(path)
    with atomic_output(path) as tmp, h5py.File(tmp, "w") as h5:
        _fill(h5, result, cfg, source)
    return path


def _fill(h5: h5py.File, result: PairsResult, cfg: Config, source: str) -> None:
    obj = result.obj
    h5.attrs["schema_version"] = SCHEMA_VERSION
    h5.attrs["simgrasp_version"] = __version__
    h5.attrs["config"] = cfg.to_yaml()
    h5.attrs["created"] = dt.datetime.now(dt.timezone.utc).isoformat()
    h5.attrs["source"] = source

    g_obj = h5.create_group("object")
    g_obj.attrs["name"] = obj.name
    g_obj.attrs["mesh_path"] = obj.mesh_path
    g_obj.attrs["scale"] = obj.scale
    g_obj.create_dataset("mass", data=np.float64(obj.mass))
    g_obj.create_dataset("com", data=obj.com)
    g_obj.create_dataset("inertia", data=obj.inertia)
    g_obj.create_dataset("friction", data=np.float64(obj.friction))
    g_obj.create_dataset("gravity", data=obj.gravity)
    if obj.world_T_object is not None:
        g_obj.create_dataset("world_T_object", data=obj.world_T_object)

    h5.create_dataset("grasps", data=result.grasps.array)
    h5.create_dataset("grasp_jaw_status", data=result.grasp_contacts.status)
    n_grasps = len(result.grasps)
    collision = result.collision.grasp_status if result.collision is not None else np.zeros(n_grasps, np.uint8)
    h5.create_dataset("grasp_collision", data=collision.astype(np.uint8).reshape(n_grasps))

    m = len(result.pairs)
    g_pairs = h5.create_group("pairs")
    g_pairs.create_dataset("index", data=result.pairs.index.astype(np.int32).reshape(m, 2))
    g_pairs.create_dataset("d_c2c", data=result.pairs.d_c2c)
    g_pairs.create_dataset("d_w2w", data=result.pairs.d_w2w)
    g_pairs.create_dataset("contacts", data=result.contacts.reshape(m, 4, 3))
    g_pairs.create_dataset("normals", data=result.normals.reshape(m, 4, 3))
    if result.patches is not None:
        patch = g_pairs.create_dataset("patches", data=result.patches)
        patch.attrs["units"] = "m"
        patch.attrs["meaning"] = ("(M, 4, V, 3) object frame: the points of each jaw's contact patch that force "
                                  "closure uses (its extremes along the pad's length and height); jaws as in contacts")

    fc = result.fc
    g_fc = g_pairs.create_group("fc")
    g_fc.attrs["force_limit"] = result.force_limit
    g_fc.attrs["fmax"] = float(result.fmax)
    g_fc.attrs["force_limit_meaning"] = FORCE_LIMIT_MEANING[result.force_limit]
    g_fc.create_dataset("loss", data=fc.loss)
    g_fc.create_dataset("passed", data=fc.passed.astype(bool))
    g_fc.create_dataset("forces", data=fc.forces.reshape(m, 4, 3))
    g_fc.create_dataset("status", data=fc.status.astype(np.uint8))
    g_fc.create_dataset("rank", data=fc.rank.astype(np.int8))
    g_fc.create_dataset("quality", data=fc.quality)
    g_fc.create_dataset("quality_status", data=fc.quality_status.astype(np.uint8))

    from simgrasp.sim.run import OUTCOME_TABLE  # the simulator's code table; deferred: it imports MuJoCo

    g_sim = g_pairs.create_group("sim")
    outcome = g_sim.create_dataset("outcome", data=np.full(m, SIM_NOT_RUN, dtype=np.int8))
    outcome.attrs["outcome_codes"] = OUTCOME_TABLE
    g_sim.attrs["outcome_codes"] = OUTCOME_TABLE

    g_stats = h5.create_group("stats")
    for key, value in result.stats.items():
        g_stats.attrs[key] = int(value)
