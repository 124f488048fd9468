"""The HDF5 dataset file, written atomically: a temp file, then a rename.

Every path, dtype, unit, frame, doc and code table is an entry of simgrasp.fileio.schema (the docs'
dataset page is made from it): every dataset states its units (and frame, where it has one) as
attributes, and every coded dataset its code table.
"""

from __future__ import annotations

import inspect
from enum import IntEnum
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp import SCHEMA_VERSION, __version__
from simgrasp.config import Config
from simgrasp.fileio import schema as S
from simgrasp.fileio.atomic import atomic_output, check_free_space, estimated_size
from simgrasp.fileio.schema import FORCE_LIMIT_MEANING, GRASP_COLUMNS, Node
from simgrasp.objects.cache import mesh_sha256
from simgrasp.pipeline import PairsResult

if TYPE_CHECKING:
    from simgrasp.objects.cache import MeshLike

SIM_NOT_RUN = int(S.Outcome.NOT_RUN)
__all__ = ["FORCE_LIMIT_MEANING", "GRASP_COLUMNS", "code_table", "describe", "write", "write_attrs", "write_body",
           "write_dataset"]


def code_table(codes: type[IntEnum]) -> str:
    """'0 ok, 1 missed, ...': an IntEnum as the text of a `codes` attribute (as the schema spells it)."""
    return S.code_text((int(c), c.name.lower()) for c in codes)


def describe(dataset: h5py.Dataset, node: Node, **fields: object) -> h5py.Dataset:
    """The attributes the schema entry `node` gives its dataset: units and frame, its code table
    when it holds codes, its doc (the doc's template filled in with `fields`)."""
    for key, value in node.described(**fields).items():
        dataset.attrs[key] = value
    return dataset


def write_attrs(obj: h5py.File | h5py.Group | h5py.Dataset, node: Node, **values: object) -> None:
    """Attributes of `node`, in the order given; each must be one the schema declares for it."""
    for key, value in values.items():
        node.attr(key)  # KeyError: not in the schema
        obj.attrs[key] = value


# Reproducible bytes, safely written: the same inputs give the same file. No creation or modification
# times on any object (h5py's default for datasets, said here for every h5py the package accepts),
# link order by name, the oldest object formats that hold the data (libver pinned, not "whatever this
# HDF5 writes newest"), and no timestamp attribute (a run's wall-clock times are in generate's
# manifest.json). The driver is HDF5's default, plain POSIX write(2) ("sec2"): a disk that fills makes
# write(2) fail with ENOSPC, an error, never an mmap's SIGBUS.
H5_FILE = {"driver": "sec2", "libver": ("earliest", "v110"), "track_order": False}
_TIMES = {"track_times": False}
if "track_times" in inspect.signature(h5py.File.__init__).parameters:  # h5py >= 3.12: files and groups too
    H5_FILE.update(_TIMES)
_GROUP_TIMES = _TIMES if "track_times" in inspect.signature(h5py.Group.create_group).parameters else {}


def _dataset(group: h5py.Group, name: str, data: object) -> h5py.Dataset:
    """group.create_dataset without creation/modification times (same bytes for the same data)."""
    return group.create_dataset(name, data=data, track_times=False)


def _group(parent: h5py.Group, name: str) -> h5py.Group:
    return parent.create_group(name, **_GROUP_TIMES)


def write(group: h5py.Group, node: Node, data: object, **fields: object) -> h5py.Dataset:
    """The dataset of the schema entry `node` in `group` (its parent), described."""
    return describe(_dataset(group, node.name, data), node, **fields)


def dataset_nbytes(result: PairsResult) -> int:
    """The bytes of the arrays write_dataset stores for `result` (the file is a little larger)."""
    fc, obj = result.fc, result.obj
    arrays = [result.grasps.array, result.grasp_contacts.status, result.pairs.index, result.pairs.d_c2c,
              result.pairs.d_w2w, result.contacts, result.normals, fc.forces, fc.passed, fc.status, fc.rank,
              fc.quality, fc.quality_status, np.asarray(obj.solid.vertices), np.asarray(obj.solid.faces)]
    if result.patches is not None:
        arrays.append(result.patches)
    m, n = len(result.pairs), len(result.grasps)
    return sum(np.asarray(a).nbytes for a in arrays) + 2 * 8 * m + m + n  # loss, loss_lower; sim; collision


def write_dataset(path: str | Path, result: PairsResult, cfg: Config, source: str) -> Path:
    path = Path(path)
    check_free_space(path, estimated_size(dataset_nbytes(result)))  # refused early, before any byte
    with atomic_output(path) as tmp, h5py.File(tmp, "w", **H5_FILE) as h5:
        _fill(h5, result, cfg, source)
    return path


def write_body(group: h5py.Group, mesh: MeshLike, mass: float, com: NDArray[np.float64],
               inertia: NDArray[np.float64], friction: float, nodes: S.Body) -> None:
    """A rigid body's mesh and mass properties into `group`, in its own object frame: vertices
    (V, 3), faces (F, 3), mass, com (3,), inertia (3, 3) about the com and friction, each described
    as its schema entry of `nodes` says. /object (schema.OBJECT_BODY) and each neighbour of /scene
    (schema.NEIGHBOUR_BODY) are written by it."""
    write(group, nodes.vertices, np.asarray(mesh.vertices, np.float64))
    write(group, nodes.faces, np.asarray(mesh.faces, np.int32))
    write(group, nodes.mass, np.float64(mass))
    write(group, nodes.com, com)
    write(group, nodes.inertia, inertia)
    write(group, nodes.friction, np.float64(friction))


def _fill(h5: h5py.File, result: PairsResult, cfg: Config, source: str) -> None:
    obj = result.obj
    write_attrs(h5, S.ROOT, schema_version=SCHEMA_VERSION, simgrasp_version=__version__, config=cfg.to_yaml(),
                source=source)

    g_obj = _group(h5, S.OBJECT.name)
    write_attrs(g_obj, S.OBJECT, name=obj.name, mesh_path=obj.mesh_path, scale=obj.scale,
                mesh_sha256=mesh_sha256(obj.solid), frame=S.OBJECT.value("frame"))
    write_body(g_obj, obj.solid, obj.mass, obj.com, obj.inertia, obj.friction, S.OBJECT_BODY)
    write(g_obj, S.OBJECT_GRAVITY, obj.gravity)
    if obj.world_T_object is not None:
        write(g_obj, S.OBJECT_WORLD_T_OBJECT, obj.world_T_object)

    grasps = write(h5, S.GRASPS, result.grasps.array)
    write_attrs(grasps, S.GRASPS, columns=np.array(GRASP_COLUMNS, dtype=h5py.string_dtype()))
    write(h5, S.GRASP_JAW_STATUS, result.grasp_contacts.status)
    n_grasps = len(result.grasps)
    collision = result.collision.grasp_status if result.collision is not None else np.zeros(n_grasps, np.uint8)
    write(h5, S.GRASP_COLLISION, collision.astype(np.uint8).reshape(n_grasps))
    _fill_pairs(_group(h5, S.PAIRS.name), result)

    g_stats = _group(h5, S.STATS.name)
    write_attrs(g_stats, S.STATS, **{key: int(value) for key, value in result.stats.items()})


def _fill_pairs(g_pairs: h5py.Group, result: PairsResult) -> None:
    """/pairs: the pairs, their force closure and the empty outcome `simgrasp sim` fills."""
    m = len(result.pairs)
    write(g_pairs, S.PAIRS_INDEX, result.pairs.index.astype(np.int32).reshape(m, 2))
    write(g_pairs, S.PAIRS_D_C2C, result.pairs.d_c2c)
    write(g_pairs, S.PAIRS_D_W2W, result.pairs.d_w2w)
    write(g_pairs, S.PAIRS_CONTACTS, result.contacts.reshape(m, 4, 3))
    write(g_pairs, S.PAIRS_NORMALS, result.normals.reshape(m, 4, 3))
    if result.patches is not None:
        write(g_pairs, S.PAIRS_PATCHES, result.patches)

    fc = result.fc
    g_fc = _group(g_pairs, S.FC.name)
    write_attrs(g_fc, S.FC, force_limit=result.force_limit, fmax=float(result.fmax),
                force_limit_meaning=FORCE_LIMIT_MEANING[result.force_limit])
    lower, upper = fc.loss_bounds()
    write(g_fc, S.FC_LOSS, upper)
    write(g_fc, S.FC_LOSS_LOWER, lower)
    write(g_fc, S.FC_PASSED, fc.passed.astype(bool))
    write(g_fc, S.FC_FORCES, fc.forces.reshape(m, 4, 3))
    write(g_fc, S.FC_STATUS, fc.status.astype(np.uint8))
    write(g_fc, S.FC_RANK, fc.rank.astype(np.int8))
    write(g_fc, S.FC_QUALITY, fc.quality)
    write(g_fc, S.FC_QUALITY_STATUS, fc.quality_status.astype(np.uint8))

    g_sim = _group(g_pairs, S.SIM.name)
    outcome = write(g_sim, S.SIM_OUTCOME, np.full(m, SIM_NOT_RUN, dtype=np.int8))
    write_attrs(outcome, S.SIM_OUTCOME, outcome_codes=S.SIM_OUTCOME.value("outcome_codes"))
    write_attrs(g_sim, S.SIM, outcome_codes=S.SIM.value("outcome_codes"))
