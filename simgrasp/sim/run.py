"""`simgrasp sim`: run the dynamic double check on pairs of a dataset file and store the outcomes.

Trials run in worker processes (each builds the object's MuJoCo scene once per batch of pairs);
results are identical to a serial run because every trial is deterministic. The file is updated
atomically: a copy is written next to it and renamed over it.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol

import h5py
import mujoco
import numpy as np
import trimesh
import yaml
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from simgrasp.config import MOVED, Config, config_from_dict, flatten
from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.fileio.atomic import atomic_output
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry, gripper_for, squeeze_force
from simgrasp.objects.cache import mesh_sha256
from simgrasp.objects.model import load_mesh
from simgrasp.sim import DEFAULT_SELECT
from simgrasp.sim.checkpoint import Checkpoint, CheckpointTrials, checkpoint_path, file_identity, load_checkpoint
from simgrasp.sim.decomposition import convex_parts
from simgrasp.sim.outcomes import (  # noqa: F401 (DROPPED ... SUPPORTED: importable from here)
    DROPPED,
    HELD,
    KNOCKED,
    NOT_RUN,
    OUTCOME_TABLE,
    PUSHED,
    SIM_ERROR,
    SUPPORTED,
)
from simgrasp.sim.scene import SceneContext, SceneIndex, SimObject, build_scene
from simgrasp.sim.trial import TrialResult, run_trial
from simgrasp.sim.workers import worker_pool

# the trial's figures, /pairs/sim/<name>, each a TrialResult field: their dtype, shape, units and doc are the
# schema's (simgrasp.fileio.schema.FIGURES), in the order they are written
FIGURES = tuple(node.name for node in S.FIGURES)
FIGURE_SHAPES = {node.name: node.pair_shape() for node in S.FIGURES if node.pair_shape()}  # per pair; else one number
FIGURE_UNITS = {node.name: (node.unit, node.doc) for node in S.FIGURES}  # their `units` and `meaning` attributes
BATCH = 8  # pairs per worker task at most (each task builds the scene once)
# the plan's time estimate (`estimated_time`), measured on this machine (2 cores, its speed varying about 2x from
# run to run) with `simgrasp sim --select N` on the shipped mug (default config: 2 processes; 34 hulls; a held
# trial ramps the load and is shaken, about 3 s simulated), medians of 3 runs of 200, 20 and 5 trials, fitted
# to the busiest process's trials: an estimate for this machine only
SECONDS_PER_TRIAL = 0.073  # wall seconds per trial and process, two processes running
START_UP_SECONDS = 1.5  # imports, the file and the cached hulls read, the scene built, the workers started
# the config a trial's outcome depends on (the object's mass, friction and pairs come from the file) ...
TRIAL_CONFIG = ("sim", "coacd", "gripper", "force_closure.fmax", "force_closure.g", "object.repair", "object.table")
# ... less what only selects, schedules, records or caches trials: stored trials stay valid when these change
TRIAL_CONFIG_IGNORED = ("sim.workers", "sim.negatives", "sim.record_rate", "coacd.cache_dir")
# ... and the trial protocol's revision, raised whenever the same config would decide an outcome otherwise
# (2: a closing motion that leaves the grasp as it was is no push; 3: the shake turns about each axis while
# it moves along it, about the lifted pivot), so trials of an earlier one are refused
TRIAL_PROTOCOL = 3


@dataclass(frozen=True)
class SimInput:
    """What a trial needs from a dataset file."""

    obj: SimObject
    grasps: Grasps  # (N, 17) object frame
    index: NDArray[np.int32]  # (M, 2)
    passed: NDArray[np.bool_]  # (M,)
    world_T_object: NDArray[np.float64]  # (4, 4), gravity along world −z
    contacts: NDArray[np.float64] | None = None  # (M, 4, 3) the analytic contacts, object frame
    patches: NDArray[np.float64] | None = None  # (M, 4, V, 3) the jaws' analytic contact patches
    scene: SceneContext | None = None  # the composed scene, read when sim.scene_context is neighbours


@dataclass(frozen=True)
class SimSummary:
    selected: NDArray[np.int64]
    outcome: NDArray[np.int8]  # (M,) over all pairs, NOT_RUN where not simulated
    figures: dict[str, NDArray[np.float64]]
    errors: dict[int, str]
    ran: NDArray[np.int64] | None = None  # the selected pairs this run simulated (None: all; the rest were stored)

    @property
    def simulated_now(self) -> NDArray[np.int64]:
        return self.selected if self.ran is None else self.ran


class TrialRecorder(Protocol):
    """The `sim --record` hook, implemented by simgrasp.record (a later stage). It is pickled into the
    worker processes: `wants` says whether a trial samples its trajectory, `write` stores a finished
    trial there; `start` and `finish` run in the calling process, before and after the trials."""

    directory: Path

    def start(self, path: Path, inp: SimInput, selected: NDArray[np.int64], cfg: Config,
              gripper: GripperGeometry) -> None: ...

    def wants(self, pair: int) -> bool: ...

    def write(self, pair: int, result: TrialResult) -> None: ...

    def finish(self, summary: SimSummary) -> None: ...


def gravity_aligned(gravity: NDArray[np.float64]) -> NDArray[np.float64]:
    """world_T_object (4, 4) whose rotation takes the object-frame gravity to world −z."""
    T = np.eye(4)
    rot, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [gravity / np.linalg.norm(gravity)])
    T[:3, :3] = rot.as_matrix()
    return T


def _read(h5: h5py.File | h5py.Group, node: S.Node, dtype: type | None = np.float64, key: str | None = None
          ) -> NDArray:
    """The dataset of schema entry `node` (at `key`, a filled-in template, where given) as an array."""
    return np.asarray(h5[key or node.key][()], dtype=dtype)


def _checked_fields(h5: h5py.File) -> tuple:  # type: ignore[type-arg]
    """What check_sim_input checks, read from the file: the object's mass, com, inertia, friction,
    gravity and pose (None without one), the grasps, the pair index and the labels."""
    world = _read(h5, S.OBJECT_WORLD_T_OBJECT) if S.OBJECT_WORLD_T_OBJECT.key in h5 else None
    return (float(_read(h5, S.OBJECT_BODY.mass)), _read(h5, S.OBJECT_BODY.com), _read(h5, S.OBJECT_BODY.inertia),
            float(_read(h5, S.OBJECT_BODY.friction)), _read(h5, S.OBJECT_GRAVITY), world,
            Grasps(_read(h5, S.GRASPS).reshape(-1, 17)), _read(h5, S.PAIRS_INDEX, None).reshape(-1, 2),
            _read(h5, S.FC_PASSED, bool).reshape(-1))


def read_sim_input(path: Path, cfg: Config) -> SimInput:
    if not path.is_file():
        raise InputError(path, "dataset file not found")
    try:
        with h5py.File(path, "r") as h5:
            o = h5[S.OBJECT.key]
            mesh_path = str(o.attrs["mesh_path"])
            scale = float(o.attrs["scale"])
            fields = _checked_fields(h5)
            stored_mesh = stored_object_mesh(o)
            contacts = _read(h5, S.PAIRS_CONTACTS).reshape(-1, 4, 3)
            patches = _read(h5, S.PAIRS_PATCHES) if S.PAIRS_PATCHES.key in h5 else None
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    check_sim_input(path, *fields)
    mass, com, inertia, friction, gravity, world, grasps, index, passed = fields
    stored_world = None if world is None else world.copy()
    mesh = stored_mesh if stored_mesh is not None else load_mesh(mesh_path, scale, cfg.object.repair)
    check_mesh_unchanged(path, mesh_path, scale, mesh, cfg)
    parts = convex_parts(mesh, cfg.coacd, name=mesh_path)
    if world is None:
        world = gravity_aligned(gravity)
    else:  # a scene object: only the rotation matters, the object starts at the world origin
        world = world.copy()
        world[:3, 3] = 0.0
    if len(contacts) != len(index):
        raise InputError(path, f"{S.PAIRS_CONTACTS} has {len(contacts)} rows, {S.PAIRS_INDEX} {len(index)}")
    if patches is not None and (patches.ndim != 4 or patches.shape[:2] != (len(index), 4) or patches.shape[3] != 3):
        raise InputError(path, f"{S.PAIRS_PATCHES} must be {S.PAIRS_PATCHES.shape} with M = {len(index)}, "
                               f"got {patches.shape}")
    scene = read_scene_context(path, cfg) if cfg.sim.scene_context == "neighbours" else None
    if scene is not None:
        stored_pose = scene.table_T_object[scene.target]
        if stored_world is None or not np.allclose(stored_world, stored_pose, rtol=0.0, atol=1e-9):
            raise InputError(path, f"{S.OBJECT_WORLD_T_OBJECT} is not the target's pose in {S.SCENE_TABLE_T_OBJECT}")
    return SimInput(SimObject(parts, mass, com, inertia, friction), grasps, index.astype(np.int32), passed, world,
                    contacts, patches, scene)


def check_sim_file(path: Path) -> None:
    """`check_sim_input` on the file's object and pairs alone (no mesh, no decomposition): whenever a
    file is read, also when nothing of it is simulated."""
    try:
        with h5py.File(path, "r") as h5:
            check_sim_input(path, *_checked_fields(h5))
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None


def stored_neighbours(path: Path) -> int:
    """How many neighbours the file's stored scene (/scene) has; 0 without one."""
    try:
        with h5py.File(path, "r") as h5:
            poses = S.SCENE_TABLE_T_OBJECT.key
            return max(0, len(h5[poses]) - 1) if poses in h5 else 0
    except OSError:
        return 0


def read_scene_context(path: Path, cfg: Config) -> SceneContext | None:
    """The composed scene of a scene object's file (/scene), its neighbours' hulls decomposed
    (CoACD, cached); None for a file without one (a lone object, a GraspNet-1B frame)."""
    try:
        with h5py.File(path, "r") as h5:
            if S.SCENE.key not in h5:
                return None
            g = h5[S.SCENE.key]
            names = tuple(n for n in _text(g.attrs["names"]).split(","))
            target = int(g.attrs["target"])
            poses = _read(h5, S.SCENE_TABLE_T_OBJECT)
            raw = []
            for i in range(len(names)):
                if i == target:
                    continue
                b = S.NEIGHBOUR_BODY
                raw.append((names[i], _read(h5, b.vertices, key=b.vertices.at(i=i)),
                            _read(h5, b.faces, np.int64, key=b.faces.at(i=i)),
                            float(_read(h5, b.mass, key=b.mass.at(i=i))), _read(h5, b.com, key=b.com.at(i=i)),
                            _read(h5, b.inertia, key=b.inertia.at(i=i)),
                            float(_read(h5, b.friction, key=b.friction.at(i=i)))))
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"its {S.SCENE} group is not readable ({exc})") from None
    if poses.shape != (len(names), 4, 4) or not np.all(np.isfinite(poses)) or not 0 <= target < len(names):
        raise InputError(path, f"{S.SCENE_TABLE_T_OBJECT} must be ({len(names)}, 4, 4), finite, with the target "
                               f"among them; got {poses.shape}, target {target}")
    neighbours = []
    for name, vertices, faces, mass, com, inertia, friction in raw:
        if not (mass > 0 and friction > 0 and com.shape == (3,) and inertia.shape == (3, 3)
                and np.all(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) > 0)):
            raise InputError(path, f"{S.SCENE} neighbour {name}: mass, friction, com or inertia is not valid")
        mesh = trimesh.Trimesh(vertices, faces, process=False)
        neighbours.append(SimObject(convex_parts(mesh, cfg.coacd, name=name), mass, com, inertia, friction))
    return SceneContext(names, target, poses, tuple(neighbours))


def stored_object_mesh(group: h5py.Group) -> trimesh.Trimesh | None:
    """The mesh the pipeline used, from /object/vertices and /object/faces (None in older files).

    Checked against /object's mesh_sha256, so a damaged copy is refused rather than simulated.
    """
    vertices, faces = S.OBJECT_BODY.vertices, S.OBJECT_BODY.faces
    if vertices.name not in group or faces.name not in group:
        return None
    mesh = trimesh.Trimesh(_read(group, vertices, key=vertices.name), _read(group, faces, np.int64, key=faces.name),
                           process=False)
    if "mesh_sha256" in group.attrs and mesh_sha256(mesh) != str(group.attrs["mesh_sha256"]):
        raise ValueError(f"{vertices} and {faces} do not match {S.OBJECT} mesh_sha256")
    return mesh


def _canonical_faces(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """Faces (F, 3) in an order-free form that keeps each face's orientation: every row turned to start
    at its smallest index, the rows sorted."""
    start = faces.argmin(axis=1)
    rolled = np.take_along_axis(faces, (start[:, None] + np.arange(3)) % 3, axis=1)
    return rolled[np.lexsort(rolled.T[::-1])]


def same_geometry(a: trimesh.Trimesh, b: trimesh.Trimesh) -> bool:
    """The same mesh content, or the same mesh within float32 rounding (a mesh file may store float32),
    whatever order its vertices and faces are listed in: each vertex of `a` lies within 1e-6 of the
    mesh's size (its largest extent or coordinate) of its own vertex of `b`, and through that matching
    the faces, each with its orientation, are the same set. Counts, bounds, volume and area alone would
    take a mirror image for the same mesh; a mirror of an asymmetric mesh matches no vertex set."""
    if mesh_sha256(a) == mesh_sha256(b):
        return True
    va, vb = np.asarray(a.vertices, np.float64), np.asarray(b.vertices, np.float64)
    fa, fb = np.asarray(a.faces, np.int64), np.asarray(b.faces, np.int64)
    if va.shape != vb.shape or not len(vb) or fa.shape != fb.shape:
        return False
    if not (np.all(np.isfinite(va)) and np.all(np.isfinite(vb))):
        return False
    size = max(float(np.ptp(vb, axis=0).max()), float(np.abs(vb).max()))
    distance, match = cKDTree(vb).query(va)  # a's vertex i is b's vertex match[i]
    if not np.all(distance <= 1e-6 * size) or len(np.unique(match)) != len(vb):
        return False
    return bool(np.array_equal(_canonical_faces(match[fa]), _canonical_faces(fb)))


def check_mesh_unchanged(path: Path, mesh_path: str, scale: float, mesh: trimesh.Trimesh, cfg: Config) -> None:
    """Refuse a file whose mesh file, still at its stored path, no longer holds the mesh it was made from."""
    if not mesh_path or not Path(mesh_path).is_file():
        return  # the file is self-contained: the stored mesh is simulated
    try:
        current = load_mesh(mesh_path, scale, cfg.object.repair)
    except InputError:
        current = None
    if current is None or not same_geometry(current, mesh):
        raise InputError(path, f"the mesh file {mesh_path} changed since this dataset was written "
                         f"(its vertices or faces no longer match the mesh stored in {S.OBJECT}, within float32 "
                         "rounding, in any order); rerun `simgrasp pairs` on it")


def check_sim_input(path: Path, mass: float, com: NDArray[np.float64], inertia: NDArray[np.float64], friction: float,
                    gravity: NDArray[np.float64], world: NDArray[np.float64] | None, grasps: Grasps,
                    index: NDArray, passed: NDArray[np.bool_]) -> None:
    """Refuse (InputError naming the file) what would make a trial meaningless or crash."""
    b = S.OBJECT_BODY
    if not (np.isfinite(mass) and mass > 0):
        raise InputError(path, f"{b.mass} must be a positive number, got {mass}")
    if com.shape != (3,) or inertia.shape != (3, 3) or not (np.all(np.isfinite(com)) and np.all(np.isfinite(inertia))):
        raise InputError(path, f"{b.com} must be (3,) and {b.inertia} (3, 3), finite")
    if np.any(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0):
        raise InputError(path, f"{b.inertia} is not positive definite")
    if not (np.isfinite(friction) and friction > 0):
        raise InputError(path, f"{b.friction} must be a positive number, got {friction}")
    if gravity.shape != (3,) or not np.all(np.isfinite(gravity)) or np.linalg.norm(gravity) == 0:
        raise InputError(path, f"{S.OBJECT_GRAVITY} must be a finite non-zero (3,) vector")
    if world is not None and (world.shape != (4, 4) or not np.all(np.isfinite(world))):
        raise InputError(path, f"{S.OBJECT_WORLD_T_OBJECT} must be a finite (4, 4) transform")
    if not np.all(np.isfinite(grasps.array)):
        raise InputError(path, f"{S.GRASPS} holds non-finite values")
    if len(passed) != len(index):
        raise InputError(path, f"{S.FC_PASSED} has {len(passed)} rows, {S.PAIRS_INDEX} {len(index)}")
    if not np.issubdtype(index.dtype, np.integer) or (index.size and (index.min() < 0 or index.max() >= len(grasps))):
        raise InputError(path, f"{S.PAIRS_INDEX} must hold rows of {S.GRASPS} (0..{len(grasps) - 1})")


def stored_config(path: Path) -> Config:
    """The resolved config the dataset file was written with (its root attribute `config`)."""
    try:
        with h5py.File(path, "r") as h5:
            text = h5.attrs["config"]
    except (OSError, KeyError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    try:
        data = yaml.safe_load(text if isinstance(text, str) else bytes(text).decode())
    except yaml.YAMLError:
        raise InputError(path, "its stored config is not valid YAML") from None
    return config_from_dict(data if isinstance(data, dict) else {}, f"{path} (stored config)", stored=True)


def sim_config(path: Path, given: Config | None) -> Config:
    """The file's own config, or the given one when it agrees on the gripper and the force limit."""
    if not path.is_file():
        raise InputError(path, "dataset file not found")
    stored = stored_config(path)
    if given is None:
        return stored
    if given.gripper.model != stored.gripper.model:
        raise InputError(path, f"made with gripper '{stored.gripper.model}', the config names '{given.gripper.model}'")
    if given.force_closure.fmax != stored.force_closure.fmax:
        def show(v: float | None) -> str:
            return "null (the gripper's squeeze force)" if v is None else f"{v} N"
        raise InputError(path, f"made with force_closure.fmax {show(stored.force_closure.fmax)}, "
                               f"the config has {show(given.force_closure.fmax)}")
    return given


def table_height(obj: SimObject, world_T_object: NDArray[np.float64]) -> float:
    """World z of the object's lowest hull vertex: a table there carries the object as it rests."""
    vertices = np.concatenate(obj.parts.vertices)
    return float((vertices @ world_T_object[:3, :3].T + world_T_object[:3, 3])[:, 2].min())


def select_pairs(passed: NDArray[np.bool_], select: str, cfg: Config) -> NDArray[np.int64]:
    """'passing': every passing pair plus an equal seeded sample of failing ones ('sim.negatives');
    'all': every pair; an integer N: a seeded sample of N pairs, half of them passing where possible.

    The samples of N are nested: a larger N keeps every pair of a smaller one (same seed), so a
    re-run with a larger N only adds trials to the stored ones."""
    rng = np.random.default_rng(cfg.seed)
    m = len(passed)
    if select == "all":
        return np.arange(m)
    if select == "passing":
        pos = np.flatnonzero(passed)
        neg = np.flatnonzero(~passed)
        if cfg.sim.negatives == "equal" and neg.size:
            neg = np.sort(rng.choice(neg, size=min(len(pos), len(neg)), replace=False))
        else:
            neg = np.empty(0, dtype=np.int64)
        return np.sort(np.concatenate([pos, neg]))
    try:
        count = int(select)
    except ValueError:
        raise InputError(None, f"--select must be passing, all or a number, got {select!r}") from None
    if count < 1:
        raise InputError(None, f"--select N needs N >= 1, got {count}")
    count = min(count, m)
    pos = rng.permutation(np.flatnonzero(passed))  # one seeded order each, whatever N is
    neg = rng.permutation(np.flatnonzero(~passed))
    n_pos = min(len(pos), max(count - len(neg), count // 2))
    return np.sort(np.concatenate([pos[:n_pos], neg[: count - n_pos]])).astype(np.int64)


def describe_selection(passed: NDArray[np.bool_], selected: NDArray[np.int64]) -> str:
    """'16 pairs: 8 of 40 passing, 8 of 12 failing': how many of each label there were to choose from."""
    n_pos = int(np.count_nonzero(passed[selected]))
    total_pos = int(np.count_nonzero(passed))
    return (f"{len(selected)} pairs: {n_pos} of {total_pos} passing, {len(selected) - n_pos} of "
            f"{len(passed) - total_pos} failing")


def plan_line(passed: NDArray[np.bool_], selected: NDArray[np.int64], to_run: NDArray[np.int64], cfg: Config) -> str:
    """What a run will do, said before it starts: the selection, what it skips, the trials and their time."""
    plan = f"sim: {describe_selection(passed, selected)}"
    if len(selected) > len(to_run):
        plan += f"; {len(selected) - len(to_run)} already simulated with this config, skipped"
    if not len(to_run):
        return f"{plan}; nothing new to simulate"
    return f"{plan}; {len(to_run)} trials to run, {estimated_time(len(to_run), cfg)}"


def estimated_time(trials: int, cfg: Config) -> str:
    """A rough wall time for `trials` trials on sim.workers processes, 'about 9 s on 2 processes': the
    start-up (START_UP_SECONDS) plus SECONDS_PER_TRIAL for each trial of the busiest process, which
    takes run_sim's batches as they come (trials / workers where the batches share out evenly).

    An estimate for the machine the constants were measured on (2 shared cores, the shipped mug):
    objects with more hulls, or a faster or idle machine, differ."""
    workers = cfg.sim.workers or os.cpu_count() or 1
    size = max(1, min(BATCH, -(-trials // workers)))  # the batches run_sim makes
    batches = [min(size, trials - start) for start in range(0, trials, size)]
    workers = 1 if workers == 1 else max(1, min(workers, len(batches)))
    load = [0] * workers  # trials per process, each batch to the first process free
    for batch in batches:
        load[load.index(min(load))] += batch
    seconds = START_UP_SECONDS + max(load) * SECONDS_PER_TRIAL
    when = f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"
    return f"about {when} on {workers} process{'es' if workers > 1 else ''}"


# ----------------------------------------------------------------------------------------------
# stored trials: merge with a re-run, or refuse one with another config


def trial_config(cfg: Config) -> str:
    """The config that decides a trial's outcome, as YAML: TRIAL_CONFIG less TRIAL_CONFIG_IGNORED, and
    the protocol's revision (`protocol`, TRIAL_PROTOCOL)."""
    full = flatten(cfg.to_dict())
    kept: dict[str, object] = {key: value for key, value in full.items()
                               if any(key == k or key.startswith(f"{k}.") for k in TRIAL_CONFIG)
                               and not any(key == k or key.startswith(f"{k}.") for k in TRIAL_CONFIG_IGNORED)}
    kept["protocol"] = TRIAL_PROTOCOL
    return yaml.safe_dump(kept, sort_keys=True)


def _same_trial_config(stored: str | None, current: str) -> bool:
    """Whether a stored trial_config() text says what `current` says once the keys that were merged
    (config.MOVED: sim.table, sim.opening_margin in files written before) take their new names."""
    try:
        old, new = yaml.safe_load(stored or ""), yaml.safe_load(current)
    except yaml.YAMLError:
        return False
    if not isinstance(old, dict):
        return False
    folded = {MOVED.get(key, key): value for key, value in old.items()}
    return len(folded) == len(old) and folded == new


def _config_difference(stored: str, current: str) -> str:
    """The first config key whose value differs, for the refusal message."""
    try:
        a, b = yaml.safe_load(stored), yaml.safe_load(current)
    except yaml.YAMLError:
        return "another config"
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return "another config"
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            return f"{key} {a.get(key)!r}, now {b.get(key)!r}"
    return "another config"


@dataclass(frozen=True)
class StoredTrials:
    """What a dataset file holds before a run: the analytic labels and the stored sim results."""

    passed: NDArray[np.bool_]  # (M,)
    outcome: NDArray[np.int8]  # (M,), NOT_RUN where not simulated
    figures: dict[str, NDArray[np.float64]]
    config: str | None  # trial_config() of the stored trials; None when the file does not say
    names: dict[int, str]  # the outcome code table (outcome_names)


def read_stored_trials(path: Path) -> StoredTrials:
    try:
        with h5py.File(path, "r") as h5:
            passed = _read(h5, S.FC_PASSED, bool).reshape(-1)
            m = len(passed)
            g = h5[S.SIM.key] if S.SIM.key in h5 else None
            outcome = np.full(m, NOT_RUN, dtype=np.int8)
            figures = {name: np.full((m, *FIGURE_SHAPES.get(name, ())), np.nan) for name in FIGURES}
            config = None
            key = S.SIM_OUTCOME.name
            if g is not None and key in g and g[key].shape == (m,):
                outcome = np.asarray(g[key][()], dtype=np.int8)
                for name in FIGURES:
                    if name in g and g[name].shape == figures[name].shape:
                        figures[name] = np.asarray(g[name][()], dtype=np.float64)
                if "trial_config" in g.attrs:
                    config = _text(g.attrs["trial_config"])
            names = outcome_names(h5)
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    return StoredTrials(passed, outcome, figures, config, names)


def _text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def trials_to_run(path: Path, stored: StoredTrials, selected: NDArray[np.int64], cfg: Config,
                  overwrite: bool) -> tuple[NDArray[np.int64], StoredTrials | None]:
    """The selected pairs still to simulate, and the stored trials they join (None: start afresh).

    Stored trials run with the same trial_config() are kept and their pairs skipped; trials run
    with another config are refused unless `overwrite`, which replaces them all."""
    done = stored.outcome != NOT_RUN
    if overwrite or not done.any():
        return selected, None
    current = trial_config(cfg)
    if stored.config != current and not _same_trial_config(stored.config, current):
        why = ("no config is stored with them (an earlier simgrasp)" if stored.config is None
               else f"they ran with {_config_difference(stored.config, current)}")
        raise InputError(path, f"holds {int(done.sum())} simulated trials from another config ({why}); "
                               "--overwrite replaces them")
    return selected[~done[selected]], stored


def merge_trials(stored: StoredTrials | None, new: SimSummary, selected: NDArray[np.int64]) -> SimSummary:
    """The new trials over the stored ones: the file's results after this run."""
    if stored is None:
        return SimSummary(selected, new.outcome, new.figures, new.errors, ran=new.selected)
    ran = new.outcome != NOT_RUN
    outcome = np.where(ran, new.outcome, stored.outcome).astype(np.int8)
    figures = {name: np.where(ran.reshape(-1, *[1] * (new.figures[name].ndim - 1)), new.figures[name],
                              stored.figures[name]) for name in FIGURES}
    return SimSummary(selected, outcome, figures, new.errors, ran=new.selected)


def trial_scene(inp: SimInput, gripper: GripperGeometry, cfg: Config) -> tuple[mujoco.MjModel, SceneIndex]:
    """The compiled scene that every trial of the file runs in (squeezing with F, the optional table).

    In its scene (`inp.scene`, read with sim.scene_context neighbours) the table is the scene's table
    top (z = 0 of the table frame) and the neighbours stand at their settled poses: the world frame is
    the table frame moved so that the target sits at inp.world_T_object, so gravity is the table's −z."""
    force = squeeze_force(gripper, cfg.force_closure.fmax)
    if inp.scene is not None:
        world_T_table, neighbours = inp.scene.placed(inp.world_T_object)
        return build_scene(inp.obj, gripper, cfg.sim, force, float(world_T_table[2, 3]), neighbours)
    return build_scene(inp.obj, gripper, cfg.sim, force,
                       table_height(inp.obj, inp.world_T_object) if cfg.object.table else None)


def pair_trial(model: mujoco.MjModel, scene: SceneIndex, inp: SimInput, pair: int, gripper: GripperGeometry,
               cfg: Config, record: bool = False) -> TrialResult:
    """One pair's trial exactly as `simgrasp sim` runs it: its grasps, analytic contacts and patches."""
    return run_trial(model, scene, Grasps(inp.grasps.array[inp.index[pair]]), inp.world_T_object, gripper, cfg.sim,
                     record=record, g=cfg.force_closure.g,
                     contacts=None if inp.contacts is None else inp.contacts[pair],
                     load_factor=cfg.force_closure.k, patches=None if inp.patches is None else inp.patches[pair],
                     opening_margin=cfg.gripper.opening_margin)


def _trial_batch(args: tuple) -> list[tuple[int, TrialResult]]:  # type: ignore[type-arg]
    inp, gripper, cfg, pairs, recorder = args
    model, scene = trial_scene(inp, gripper, cfg)
    out = []
    for p in pairs:
        try:
            result = pair_trial(model, scene, inp, int(p), gripper, cfg,
                                record=recorder is not None and recorder.wants(int(p)))
        except Exception as exc:  # a simulator failure is recorded as a sim error, never a pass
            result = TrialResult(SIM_ERROR, *([np.nan] * 8), 0.0, f"{type(exc).__name__}: {exc}", None)
        if recorder is not None and result.trajectory is not None:
            recorder.write(int(p), result)
        out.append((int(p), _without_trajectory(result)))
    return out


def _without_trajectory(r: TrialResult) -> TrialResult:
    from dataclasses import replace

    return replace(r, trajectory=None)


def run_sim(inp: SimInput, selected: NDArray[np.int64], cfg: Config, gripper: GripperGeometry,
            recorder: TrialRecorder | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> SimSummary:
    """Run the trials of the `selected` pairs, in batches (on sim.workers processes). Each finished batch
    goes to `checkpoint` too, which saves the trials so far now and then, and once more when the run
    ends, normally or not (an interrupt, an exception), so that a re-run keeps them."""
    m = len(inp.index)
    outcome = np.full(m, NOT_RUN, dtype=np.int8)
    figures = {name: np.full((m, *FIGURE_SHAPES.get(name, ())), np.nan) for name in FIGURES}
    errors: dict[int, str] = {}
    workers = cfg.sim.workers or os.cpu_count() or 1
    size = max(1, min(BATCH, -(-len(selected) // workers)))
    batches = [selected[i : i + size] for i in range(0, len(selected), size)]
    tasks = [(inp, gripper, cfg, b, recorder) for b in batches]
    bar = tqdm(total=len(selected), desc="sim trials", unit="trial", disable=not progress)

    def take(results: list[tuple[int, TrialResult]]) -> None:
        for p, r in results:
            outcome[p] = r.outcome
            for name in FIGURES:
                figures[name][p] = getattr(r, name)
            if r.error:
                errors[p] = r.error
        bar.update(len(results))
        if checkpoint is not None:
            checkpoint.add(results)

    try:
        if workers == 1 or len(batches) <= 1:
            for task in tasks:
                take(_trial_batch(task))
        else:
            with worker_pool(workers) as pool:
                for results in pool.map(_trial_batch, tasks):
                    take(results)
    finally:
        if checkpoint is not None:
            checkpoint.flush()
    bar.close()
    return SimSummary(selected, outcome, figures, errors)


def write_sim(path: Path, summary: SimSummary, config: str = "", record_dir: Path | None = None) -> None:
    """Replace /pairs/sim/* and the sim counts in /stats, atomically; `config`: trial_config() of the trials;
    `record_dir` becomes the string attribute /pairs/sim record_dir (absolute), where `sim --record`
    wrote index.json."""
    with atomic_output(path) as tmp:
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "r+") as h5:
            if S.SIM.key in h5:
                del h5[S.SIM.key]
            g = h5.create_group(S.SIM.key)
            outcome = g.create_dataset(S.SIM_OUTCOME.name, data=summary.outcome)
            for name, values in summary.figures.items():
                d = g.create_dataset(name, data=values)
                for key, text in S.FIGURE[name].described().items():  # units, meaning
                    d.attrs[key] = text
            described = {**S.SIM_OUTCOME.described(), "outcome_codes": S.SIM_OUTCOME.value("outcome_codes")}
            for key in S.SIM_OUTCOME_ATTRS:
                outcome.attrs[key] = described[key]
            g.attrs["outcome_codes"] = S.SIM.value("outcome_codes")
            g.attrs["trial_config"] = config
            if record_dir is not None:
                g.attrs["record_dir"] = str(Path(record_dir).resolve())
            stats = h5.require_group(S.STATS.key)
            for key, counted in S.SIM_COUNTS:
                hits = summary.outcome != NOT_RUN if counted is None else summary.outcome == counted
                stats.attrs[key] = int(hits.sum())


def simulate_file(path: str | Path, cfg: Config | None = None, select: str = DEFAULT_SELECT,
                  recorder: TrialRecorder | None = None, progress: bool = True, overwrite: bool = False,
                  report: Callable[[str], None] | None = None) -> SimSummary:
    """Simulate the selected pairs of a dataset file and store the outcomes in it; a `recorder`
    (simgrasp.record) writes the recordings of the trials run now.

    Without `cfg` the file's own stored config is used; a given config must agree with it on the
    gripper and on force_closure.fmax (the squeeze force F the simulated grippers squeeze with). Trials
    already stored with the same config are kept and not run again; stored trials of another config
    make the run refuse, unless `overwrite` replaces them. `report` gets the plan before any trial
    runs: how many trials, out of how many passing and failing pairs, and an estimated time.
    """
    path = Path(path)
    from simgrasp.fileio.atomic import check_replaceable

    check_replaceable(path)  # a read-only folder, or no room for the copy it writes: refused before any trial
    cfg = sim_config(path, cfg)
    check_sim_file(path)  # also when every selected pair is stored already
    if recorder is not None and recorder.directory.exists() and not recorder.directory.is_dir():
        raise InputError(recorder.directory, "--record must be a directory, and this is a file")
    if cfg.sim.scene_context == "neighbours" and stored_neighbours(path) and not stored_config(path).collision.enabled:
        raise InputError(path, "its grasps were not pruned against its scene (made with collision.enabled false), so "
                               "its pairs cannot be simulated among its neighbours on that table; remake it with "
                               "collision.enabled true, or simulate with sim.scene_context target")
    stored = read_stored_trials(path)
    selected = select_pairs(stored.passed, select, cfg)
    to_run, base = trials_to_run(path, stored, selected, cfg, overwrite)
    to_run, base, kept, identity = resume_checkpoint(path, stored, base, to_run, trial_config(cfg), report)
    if report is not None:
        plan = plan_line(stored.passed, selected, to_run, cfg)
        neighbours = stored_neighbours(path) if cfg.sim.scene_context == "neighbours" and len(to_run) else 0
        report(plan + (f"; in its scene, with {neighbours} neighbours" if neighbours else ""))
    if not len(to_run) and kept is None:  # every selected pair is stored already: the file stays as it is
        return SimSummary(selected, stored.outcome, stored.figures, {}, ran=to_run)
    checkpoint = Checkpoint(checkpoint_path(path), trial_config(cfg), identity or file_identity(path),
                            len(stored.passed), _figure_shapes(), NOT_RUN, kept, report)
    if len(to_run):
        inp = read_sim_input(path, cfg)
        gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width, source=str(path))
        if recorder is not None:
            recorder.start(path, inp, to_run, cfg, gripper)
        new = run_sim(inp, to_run, cfg, gripper, recorder, progress, checkpoint)
        if recorder is not None:
            recorder.finish(new)
    else:  # an interrupted run had finished every trial left, but not written them
        new = _no_trials(len(stored.passed), to_run)
    summary = merge_trials(base, new, selected)
    if kept is not None:  # their sim errors too, as the run that was interrupted would have said
        summary = SimSummary(summary.selected, summary.outcome, summary.figures, {**kept.errors, **summary.errors},
                             ran=summary.ran)
    write_sim(path, summary, trial_config(cfg), None if recorder is None else recorder.directory)
    checkpoint.remove()
    return summary


def _figure_shapes() -> dict[str, tuple[int, ...]]:
    """Each figure's shape per pair (FIGURE_SHAPES, () for one number)."""
    return {name: FIGURE_SHAPES.get(name, ()) for name in FIGURES}


def _no_trials(m: int, selected: NDArray[np.int64]) -> SimSummary:
    """A run of no trial over a file of `m` pairs."""
    return SimSummary(selected, np.full(m, NOT_RUN, dtype=np.int8),
                      {name: np.full((m, *shape), np.nan) for name, shape in _figure_shapes().items()}, {})


def resume_checkpoint(path: Path, stored: StoredTrials, base: StoredTrials | None, to_run: NDArray[np.int64],
                      config: str, report: Callable[[str], None] | None = None
                      ) -> tuple[NDArray[np.int64], StoredTrials | None, CheckpointTrials | None, str]:
    """Keep the trials an interrupted run saved in the file's checkpoint (checkpoint_path): the pairs
    still to run without them, the stored trials they join (`base` with them over it), the kept trials
    (None: no usable checkpoint) and the file's identity ("" when there was no checkpoint to check).

    A checkpoint of another trial config (`config`, trial_config()) or of another content of the file
    (file_identity) is ignored and removed, and `report` says so; a usable one is reported as the
    number of trials already simulated and kept."""
    where = checkpoint_path(path)
    if not where.exists():
        return to_run, base, None, ""
    identity = file_identity(path)
    loaded = load_checkpoint(where, config, identity, len(stored.passed), _figure_shapes())
    kept = loaded.trials
    if kept is None or not len(kept.pairs):
        where.unlink(missing_ok=True)
        if report is not None and loaded.why:
            report(f"sim: ignored the checkpoint {where.name} of an interrupted run, {loaded.why}; removed it")
        return to_run, base, None, identity
    if report is not None:
        report(f"sim: {len(kept.pairs)} already simulated in an interrupted run, kept (from {where.name})")
    outcome = (stored.outcome if base is None else base.outcome).copy()
    figures = {name: (stored.figures if base is None else base.figures)[name].copy() for name in FIGURES}
    if base is None:  # starting afresh (--overwrite, nothing stored): only the checkpoint's trials count
        outcome[:] = NOT_RUN
        for values in figures.values():
            values[...] = np.nan
    outcome[kept.pairs] = kept.outcome
    for name in FIGURES:
        figures[name][kept.pairs] = kept.figures[name]
    joined = StoredTrials(stored.passed, outcome, figures, config, stored.names)
    return to_run[~np.isin(to_run, kept.pairs)], joined, kept, identity


# ----------------------------------------------------------------------------------------------
# the summary: analytic label against simulated outcome


def parse_outcome_codes(text: object) -> dict[int, str]:
    """'-1 not run, 0 dropped, 1 held, 2 sim error' -> {-1: 'not run', 0: 'dropped', ...}; {} where the
    table cannot be read (simgrasp.fileio.schema.parse_code_table)."""
    return S.parse_code_table(text) or {}


def outcome_names(h5: h5py.File) -> dict[int, str]:
    """The code table of /pairs/sim/outcome (its `outcome_codes` attribute; older files: the group's)."""
    for holder in (S.SIM_OUTCOME.key, S.SIM.key):
        if holder in h5 and "outcome_codes" in h5[holder].attrs:
            names = parse_outcome_codes(h5[holder].attrs["outcome_codes"])
            if names:
                return names
    return dict(S.OUTCOME_CODES)


# the agreement (every trial counts; sim errors apart) lives in its own module, free of MuJoCo, so
# that the report and the benchmarks count with it too; it stays importable from here
from simgrasp.sim.agreement import Agreement  # noqa: E402


def file_agreement(path: Path) -> Agreement:
    """The Agreement over every simulated pair stored in a dataset file (pairs not simulated left out)."""
    stored = read_stored_trials(path)
    run = stored.outcome != NOT_RUN
    return Agreement.of(stored.passed[run], stored.outcome[run], stored.names)


def sim_summary_lines(path: Path, summary: SimSummary) -> list[str]:
    """A short human summary: what this run simulated, and for every trial the file holds, the
    analytic label against every outcome that occurred (sim errors apart) and the agreement, in
    which every trial but the sim errors counts (Agreement)."""
    now = summary.simulated_now
    skipped = len(summary.selected) - len(now)
    lines = [f"simulated {len(now)} pairs of {path}"
             + (f" ({skipped} selected pairs already simulated, kept)" if skipped else "")]
    agreement = file_agreement(path) if (summary.outcome != NOT_RUN).any() else None
    if agreement is not None:
        if agreement.trials != len(now):
            lines.append(f"the file holds {agreement.trials} trials:")
        lines += [f"  {line}" for line in agreement.lines()]
    for p, err in list(summary.errors.items())[:3]:
        lines.append(f"  pair {p}: {err}")
    return lines
