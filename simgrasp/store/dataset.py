"""The HDF5 dataset file (schema in README 'Dataset format'), written atomically: a temp file, then a rename.

Every dataset states its units (and frame, where it has one) as attributes, and every coded
dataset its code table.
"""

from __future__ import annotations

import datetime as dt
from enum import IntEnum
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp import SCHEMA_VERSION, __version__
from simgrasp.collision.rules import Rule
from simgrasp.config import Config
from simgrasp.fileio.atomic import atomic_output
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


def write_dataset(path: str | Path, result: PairsResult, cfg: Config, source: str) -> Path:
    path = Path(path)
    with atomic_output(path) as tmp, h5py.File(tmp, "w") as h5:
        _fill(h5, result, cfg, source)
    return path


def write_body(group: h5py.Group, mesh: MeshLike, mass: float, com: NDArray[np.float64],
               inertia: NDArray[np.float64], friction: float, vertices_doc: str) -> None:
    """A rigid body's mesh and mass properties into `group`, in its own object frame: vertices
    (V, 3), faces (F, 3), mass, com (3,), inertia (3, 3) about the com and friction, each described.
    /object and each neighbour of /scene are written by it."""
    describe(group.create_dataset("vertices", data=np.asarray(mesh.vertices, np.float64)), "m", "object",
             doc=vertices_doc)
    describe(group.create_dataset("faces", data=np.asarray(mesh.faces, np.int32)), "1",
             doc="(F, 3) vertex indices, outward winding")
    describe(group.create_dataset("mass", data=np.float64(mass)), "kg")
    describe(group.create_dataset("com", data=com), "m", "object", doc="(3,) centre of mass")
    describe(group.create_dataset("inertia", data=inertia), "kg m^2", "object axes about the centre of mass")
    describe(group.create_dataset("friction", data=np.float64(friction)), "1", doc="Coulomb coefficient mu")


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
    g_obj.attrs["mesh_sha256"] = mesh_sha256(obj.solid)
    g_obj.attrs["frame"] = "object: the mesh frame, metres"
    write_body(g_obj, obj.solid, obj.mass, obj.com, obj.inertia, obj.friction,
               "(V, 3) the mesh as the pipeline used it (scaled, repaired, merged), so the file is self-contained")
    describe(g_obj.create_dataset("gravity", data=obj.gravity), "1", "object",
             doc="(3,) unit direction of gravity")
    if obj.world_T_object is not None:
        describe(g_obj.create_dataset("world_T_object", data=obj.world_T_object), "m", "world (table) <- object",
                 doc="(4, 4) maps object-frame points into the world (table, z up) frame")

    grasps = h5.create_dataset("grasps", data=result.grasps.array)
    describe(grasps, "m (width, height, depth, t), 1 (score, R, object_id)", "object",
             doc="(N, 17) GraspNet-1B rows after NMS; R's columns: approach x, closing y, z = x cross y")
    grasps.attrs["columns"] = np.array(GRASP_COLUMNS, dtype=h5py.string_dtype())
    describe(h5.create_dataset("grasp_jaw_status", data=result.grasp_contacts.status), "code",
             codes=code_table(JawContact), doc="(N, 2) contact search per jaw")
    n_grasps = len(result.grasps)
    collision = result.collision.grasp_status if result.collision is not None else np.zeros(n_grasps, np.uint8)
    describe(h5.create_dataset("grasp_collision", data=collision.astype(np.uint8).reshape(n_grasps)), "code",
             codes=code_table(Rule), doc="(N,) the first collision rule each grasp failed")

    m = len(result.pairs)
    g_pairs = h5.create_group("pairs")
    describe(g_pairs.create_dataset("index", data=result.pairs.index.astype(np.int32).reshape(m, 2)), "1",
             doc="(M, 2) rows of /grasps")
    describe(g_pairs.create_dataset("d_c2c", data=result.pairs.d_c2c), "m",
             doc="(M,) centre distance plus alpha times the closing-axis term")
    describe(g_pairs.create_dataset("d_w2w", data=result.pairs.d_w2w), "m", doc="(M,) wrist distance")
    describe(g_pairs.create_dataset("contacts", data=result.contacts.reshape(m, 4, 3)), "m", "object",
             doc="(M, 4, 3) jaw contacts; 0, 1 of grasp index[:, 0], 2, 3 of index[:, 1]")
    describe(g_pairs.create_dataset("normals", data=result.normals.reshape(m, 4, 3)), "1", "object",
             doc="(M, 4, 3) unit normals pointing into the object")
    if result.patches is not None:
        describe(g_pairs.create_dataset("patches", data=result.patches), "m", "object",
                 doc="(M, 4, V, 3) the points of each jaw's contact patch that force closure uses (its extremes "
                     "along the pad's length and height); jaws as in contacts")

    fc = result.fc
    g_fc = g_pairs.create_group("fc")
    g_fc.attrs["force_limit"] = result.force_limit
    g_fc.attrs["fmax"] = float(result.fmax)
    g_fc.attrs["force_limit_meaning"] = FORCE_LIMIT_MEANING[result.force_limit]
    lower, upper = fc.loss_bounds()
    describe(g_fc.create_dataset("loss", data=upper), "N, N m (wrench residual norm)",
             doc="(M,) ||G f + w_ext|| of the stored forces: the upper end of the certified bracket of "
                 "min ||G f + w_ext||, whose lower end is loss_lower")
    describe(g_fc.create_dataset("loss_lower", data=lower), "N, N m (wrench residual norm)",
             doc="(M,) a certified lower bound of min ||G f + w_ext|| (weak duality; equal to loss where the "
                 "solver returned the optimum)")
    describe(g_fc.create_dataset("passed", data=fc.passed.astype(bool)), "1", doc="(M,) force closure against k m g")
    describe(g_fc.create_dataset("forces", data=fc.forces.reshape(m, 4, 3)), "N", "object",
             doc="(M, 4, 3) contact forces applied to the object (a patch's total force)")
    describe(g_fc.create_dataset("status", data=fc.status.astype(np.uint8)), "code", codes=code_table(FCStatus),
             doc="(M,) the solver's outcome for the decision")
    describe(g_fc.create_dataset("rank", data=fc.rank.astype(np.int8)), "1", doc="(M,) rank of the grasp map G")
    describe(g_fc.create_dataset("quality", data=fc.quality), "multiples of the object's weight",
             doc="(M,) k*, the largest load along gravity the contacts hold (0 when rank(G) < 6)")
    describe(g_fc.create_dataset("quality_status", data=fc.quality_status.astype(np.uint8)), "code",
             codes=code_table(FCStatus), doc="(M,) the solver's outcome for k*")

    from simgrasp.sim.outcomes import OUTCOME_TABLE  # the simulator's code table (no MuJoCo import)

    g_sim = g_pairs.create_group("sim")
    outcome = g_sim.create_dataset("outcome", data=np.full(m, SIM_NOT_RUN, dtype=np.int8))
    describe(outcome, "code", codes=OUTCOME_TABLE, doc="(M,) `simgrasp sim` fills it")
    outcome.attrs["outcome_codes"] = OUTCOME_TABLE
    g_sim.attrs["outcome_codes"] = OUTCOME_TABLE

    g_stats = h5.create_group("stats")
    for key, value in result.stats.items():
        g_stats.attrs[key] = int(value)
