"""The HDF5 dataset file (schema in README 'Dataset format'), written atomically: a temp file, then a rename.

Every dataset states its units (and frame, where it has one) as attributes, and every coded
dataset its code table.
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
from simgrasp.collision.rules import Rule
from simgrasp.config import Config
from simgrasp.fileio.atomic import atomic_output, check_free_space, estimated_size
from simgrasp.forceclosure.contacts import JawContact
from simgrasp.forceclosure.problem import FCStatus
from simgrasp.objects.cache import mesh_sha256
from simgrasp.pipeline import PairsResult

if TYPE_CHECKING:
    from simgrasp.objects.cache import MeshLike

SIM_NOT_RUN = -1
FORCE_LIMIT_MEANING = {
    "normal": "each contact: |f_t| <= mu f_n and 0 <= f_n <= fmax (N), fmax the gripper's squeeze force per jaw",
    "norm": "each contact: |f_t| <= mu f_n and |f| <= fmax (N)",
    "gripper": "each contact: |f_t| <= mu f_n and f_n >= 0; each gripper's two jaws: f_n1 + f_n2 <= 2 fmax (N), "
               "coupled fingers squeezing with fmax each",
}

GRASP_COLUMNS = ("score", "width", "height", "depth", "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21",
                 "r22", "tx", "ty", "tz", "object_id")


def code_table(codes: type[IntEnum]) -> str:
    """'0 ok, 1 missed, ...': an IntEnum as the text of a `codes` attribute."""
    return ", ".join(f"{int(c)} {c.name.lower()}" for c in codes)


def describe(dataset: h5py.Dataset | h5py.Group, units: str, frame: str | None = None,
             codes: str | None = None, doc: str | None = None) -> None:
    """The attributes every dataset carries: units and frame, its code table when it holds codes."""
    dataset.attrs["units"] = units
    if frame is not None:
        dataset.attrs["frame"] = frame
    if codes is not None:
        dataset.attrs["codes"] = codes
    if doc is not None:
        dataset.attrs["doc"] = doc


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
               inertia: NDArray[np.float64], friction: float, vertices_doc: str) -> None:
    """A rigid body's mesh and mass properties into `group`, in its own object frame: vertices
    (V, 3), faces (F, 3), mass, com (3,), inertia (3, 3) about the com and friction, each described.
    /object and each neighbour of /scene are written by it."""
    describe(_dataset(group, "vertices", np.asarray(mesh.vertices, np.float64)), "m", "object",
             doc=vertices_doc)
    describe(_dataset(group, "faces", np.asarray(mesh.faces, np.int32)), "1",
             doc="(F, 3) vertex indices, outward winding")
    describe(_dataset(group, "mass", np.float64(mass)), "kg")
    describe(_dataset(group, "com", com), "m", "object", doc="(3,) centre of mass")
    describe(_dataset(group, "inertia", inertia), "kg m^2", "object axes about the centre of mass")
    describe(_dataset(group, "friction", np.float64(friction)), "1", doc="Coulomb coefficient mu")


def _fill(h5: h5py.File, result: PairsResult, cfg: Config, source: str) -> None:
    obj = result.obj
    h5.attrs["schema_version"] = SCHEMA_VERSION
    h5.attrs["simgrasp_version"] = __version__
    h5.attrs["config"] = cfg.to_yaml()
    h5.attrs["source"] = source

    g_obj = _group(h5, "object")
    g_obj.attrs["name"] = obj.name
    g_obj.attrs["mesh_path"] = obj.mesh_path
    g_obj.attrs["scale"] = obj.scale
    g_obj.attrs["mesh_sha256"] = mesh_sha256(obj.solid)
    g_obj.attrs["frame"] = "object: the mesh frame, metres"
    write_body(g_obj, obj.solid, obj.mass, obj.com, obj.inertia, obj.friction,
               "(V, 3) the mesh as the pipeline used it (scaled, repaired, merged), so the file is self-contained")
    describe(_dataset(g_obj, "gravity", obj.gravity), "1", "object",
             doc="(3,) unit direction of gravity")
    if obj.world_T_object is not None:
        describe(_dataset(g_obj, "world_T_object", obj.world_T_object), "m", "world (table) <- object",
                 doc="(4, 4) maps object-frame points into the world (table, z up) frame")

    grasps = _dataset(h5, "grasps", result.grasps.array)
    describe(grasps, "m (width, height, depth, t), 1 (score, R, object_id)", "object",
             doc="(N, 17) GraspNet-1B rows after NMS; R's columns: approach x, closing y, z = x cross y")
    grasps.attrs["columns"] = np.array(GRASP_COLUMNS, dtype=h5py.string_dtype())
    describe(_dataset(h5, "grasp_jaw_status", result.grasp_contacts.status), "code",
             codes=code_table(JawContact), doc="(N, 2) contact search per jaw")
    n_grasps = len(result.grasps)
    collision = result.collision.grasp_status if result.collision is not None else np.zeros(n_grasps, np.uint8)
    describe(_dataset(h5, "grasp_collision", collision.astype(np.uint8).reshape(n_grasps)), "code",
             codes=code_table(Rule), doc="(N,) the first collision rule each grasp failed")

    m = len(result.pairs)
    g_pairs = _group(h5, "pairs")
    describe(_dataset(g_pairs, "index", result.pairs.index.astype(np.int32).reshape(m, 2)), "1",
             doc="(M, 2) rows of /grasps")
    describe(_dataset(g_pairs, "d_c2c", result.pairs.d_c2c), "m",
             doc="(M,) centre distance plus alpha times the closing-axis term")
    describe(_dataset(g_pairs, "d_w2w", result.pairs.d_w2w), "m", doc="(M,) wrist distance")
    describe(_dataset(g_pairs, "contacts", result.contacts.reshape(m, 4, 3)), "m", "object",
             doc="(M, 4, 3) jaw contacts; 0, 1 of grasp index[:, 0], 2, 3 of index[:, 1]")
    describe(_dataset(g_pairs, "normals", result.normals.reshape(m, 4, 3)), "1", "object",
             doc="(M, 4, 3) unit normals pointing into the object")
    if result.patches is not None:
        describe(_dataset(g_pairs, "patches", result.patches), "m", "object",
                 doc="(M, 4, V, 3) the points of each jaw's contact patch that force closure uses (its extremes "
                     "along the pad's length and height); jaws as in contacts")

    fc = result.fc
    g_fc = _group(g_pairs, "fc")
    g_fc.attrs["force_limit"] = result.force_limit
    g_fc.attrs["fmax"] = float(result.fmax)
    g_fc.attrs["force_limit_meaning"] = FORCE_LIMIT_MEANING[result.force_limit]
    lower, upper = fc.loss_bounds()
    describe(_dataset(g_fc, "loss", upper), "N, N m (wrench residual norm)",
             doc="(M,) ||G f + w_ext|| of the stored forces: the upper end of the certified bracket of "
                 "min ||G f + w_ext||, whose lower end is loss_lower")
    describe(_dataset(g_fc, "loss_lower", lower), "N, N m (wrench residual norm)",
             doc="(M,) a certified lower bound of min ||G f + w_ext|| (weak duality; equal to loss where the "
                 "solver returned the optimum)")
    describe(_dataset(g_fc, "passed", fc.passed.astype(bool)), "1", doc="(M,) force closure against k m g")
    describe(_dataset(g_fc, "forces", fc.forces.reshape(m, 4, 3)), "N", "object",
             doc="(M, 4, 3) contact forces applied to the object (a patch's total force)")
    describe(_dataset(g_fc, "status", fc.status.astype(np.uint8)), "code", codes=code_table(FCStatus),
             doc="(M,) the solver's outcome for the decision")
    describe(_dataset(g_fc, "rank", fc.rank.astype(np.int8)), "1", doc="(M,) rank of the grasp map G")
    describe(_dataset(g_fc, "quality", fc.quality), "multiples of the object's weight",
             doc="(M,) k*, the largest load along gravity the contacts hold (0 when rank(G) < 6)")
    describe(_dataset(g_fc, "quality_status", fc.quality_status.astype(np.uint8)), "code",
             codes=code_table(FCStatus), doc="(M,) the solver's outcome for k*")

    from simgrasp.sim.outcomes import OUTCOME_TABLE  # the simulator's code table (no MuJoCo import)

    g_sim = _group(g_pairs, "sim")
    outcome = _dataset(g_sim, "outcome", np.full(m, SIM_NOT_RUN, dtype=np.int8))
    describe(outcome, "code", codes=OUTCOME_TABLE, doc="(M,) `simgrasp sim` fills it")
    outcome.attrs["outcome_codes"] = OUTCOME_TABLE
    g_sim.attrs["outcome_codes"] = OUTCOME_TABLE

    g_stats = _group(h5, "stats")
    for key, value in result.stats.items():
        g_stats.attrs[key] = int(value)
