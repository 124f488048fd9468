"""`simgrasp sim`: run the dynamic double check on pairs of a dataset file and store the outcomes.

Trials run in worker processes (each builds the object's MuJoCo scene once per batch of pairs);
results are identical to a serial run because every trial is deterministic. The file is updated
atomically: a copy is written next to it and renamed over it.
"""

from __future__ import annotations

import os
import shutil
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import yaml
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from simgrasp.config import Config, config_from_dict
from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry, gripper_for, squeeze_force
from simgrasp.objects.model import load_mesh
from simgrasp.sim.decomposition import convex_parts
from simgrasp.sim.scene import SimObject, build_scene
from simgrasp.sim.trial import DROPPED, HELD, OUTCOME_NAMES, PUSHED, SIM_ERROR, SUPPORTED, TrialResult, run_trial

NOT_RUN = -1
# the code table of /pairs/sim/outcome (its attribute `outcome_codes`); codes 0-2 never change meaning
OUTCOME_CODES = {NOT_RUN: "not run", **OUTCOME_NAMES}
FIGURES = ("slip_close_translation", "slip_close_rotation", "slip_shake_translation", "slip_shake_rotation",
           "final_slip_translation", "final_slip_rotation", "time_contact_lost", "peak_penetration", "sim_time",
           "close_penetration", "squeeze_penetration", "pad_contact_distance", "peak_acceleration",
           "support_fraction", "close_time", "approach_motion", "pad_contact_centroid", "centre_shift",
           "pad_patch_distance")
OUTCOME_TABLE = ", ".join(f"{code} {name}" for code, name in sorted(OUTCOME_CODES.items()))
FIGURE_SHAPES = {"pad_contact_distance": (4,), "pad_contact_centroid": (4, 3), "centre_shift": (2,),
                 "pad_patch_distance": (4,)}  # per pair; every other figure is one number per pair
# units and frame of each /pairs/sim dataset (their `units` and `meaning` attributes)
FIGURE_UNITS = {
    "slip_close_translation": ("m", "the object's motion while the grippers close (world frame; they stand still)"),
    "slip_close_rotation": ("rad", "the object's rotation while the grippers close"),
    "slip_shake_translation": ("m", "the largest slip under load: a gripper's analytic contact point moving in its frame"),
    "slip_shake_rotation": ("rad", "the largest rotation of the object relative to a gripper under load"),
    "final_slip_translation": ("m", "that slip at the end, which decides dropped"),
    "final_slip_rotation": ("rad", "that rotation at the end, which decides dropped"),
    "time_contact_lost": ("s", "from the start of the load until a gripper stopped gripping (both pads); NaN if never"),
    "peak_penetration": ("m", "the deepest object-gripper contact once the squeeze has settled (under load)"),
    "sim_time": ("s", "time simulated"),
    "close_penetration": ("m", "the deepest object-gripper contact while closing"),
    "squeeze_penetration": ("m", "the deepest pad contact when the squeeze has settled, before the load"),
    "pad_contact_distance": ("m", "(M, 4) each pad's force-weighted contact centroid to its analytic contact "
                                  "(/pairs/contacts order), object frame, when the squeeze has settled; NaN: no contact"),
    "peak_acceleration": ("m/s^2", "the object's largest centre-of-mass acceleration under load, world frame, "
                                   "10 ms means, gravity excluded"),
    "support_fraction": ("1", "mean share of the load k m g carried by palm, wrist or fingertip contacts under load"),
    "close_time": ("s", "how long closing took: approach of the jaws, squeeze ramp, settling"),
    "approach_motion": ("m", "the object's motion while the grippers approach, before closing (a collision)"),
    "pad_patch_distance": ("m", "(M, 4) each pad's force-weighted contact centroid to its jaw's analytic contact "
                                "patch (the hull of /pairs/patches), object frame; 0 inside the patch"),
    "centre_shift": ("m", "(M, 2) how far each gripper was moved along its closing axis to close centred on its "
                          "two analytic contacts (left, right)"),
    "pad_contact_centroid": ("m", "(M, 4, 3) each pad's force-weighted contact centroid, object frame, when the "
                                  "squeeze has settled; NaN: no contact"),
}
BATCH = 8  # pairs per worker task at most (each task builds the scene once)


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


@dataclass(frozen=True)
class SimSummary:
    selected: NDArray[np.int64]
    outcome: NDArray[np.int8]  # (M,) over all pairs, NOT_RUN where not selected
    figures: dict[str, NDArray[np.float64]]
    errors: dict[int, str]


def gravity_aligned(gravity: NDArray[np.float64]) -> NDArray[np.float64]:
    """world_T_object (4, 4) whose rotation takes the object-frame gravity to world −z."""
    T = np.eye(4)
    rot, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [gravity / np.linalg.norm(gravity)])
    T[:3, :3] = rot.as_matrix()
    return T


def read_sim_input(path: Path, cfg: Config) -> SimInput:
    if not path.is_file():
        raise InputError(path, "dataset file not found")
    try:
        with h5py.File(path, "r") as h5:
            o = h5["object"]
            mesh_path = str(o.attrs["mesh_path"])
            scale = float(o.attrs["scale"])
            mass = float(o["mass"][()])
            com = np.asarray(o["com"][()], dtype=np.float64)
            inertia = np.asarray(o["inertia"][()], dtype=np.float64)
            friction = float(o["friction"][()])
            gravity = np.asarray(o["gravity"][()], dtype=np.float64)
            world = np.asarray(o["world_T_object"][()], dtype=np.float64) if "world_T_object" in o else None
            grasps = Grasps(np.asarray(h5["grasps"][()], dtype=np.float64).reshape(-1, 17))
            index = np.asarray(h5["pairs/index"][()]).reshape(-1, 2)
            passed = np.asarray(h5["pairs/fc/passed"][()], dtype=bool).reshape(-1)
            contacts = np.asarray(h5["pairs/contacts"][()], dtype=np.float64).reshape(-1, 4, 3)
            patches = np.asarray(h5["pairs/patches"][()], dtype=np.float64) if "pairs/patches" in h5 else None
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({exc})") from None
    check_sim_input(path, mass, com, inertia, friction, gravity, world, grasps, index, passed)
    mesh = load_mesh(mesh_path, scale, cfg.object.repair)
    parts = convex_parts(mesh, cfg.coacd, name=mesh_path)
    if world is None:
        world = gravity_aligned(gravity)
    else:  # a scene object: only the rotation matters, the object starts at the world origin
        world = world.copy()
        world[:3, 3] = 0.0
    if len(contacts) != len(index):
        raise InputError(path, f"/pairs/contacts has {len(contacts)} rows, /pairs/index {len(index)}")
    if patches is not None and (patches.ndim != 4 or patches.shape[:2] != (len(index), 4) or patches.shape[3] != 3):
        raise InputError(path, f"/pairs/patches must be (M, 4, V, 3) with M = {len(index)}, got {patches.shape}")
    return SimInput(SimObject(parts, mass, com, inertia, friction), grasps, index.astype(np.int32), passed, world,
                    contacts, patches)


def check_sim_input(path: Path, mass: float, com: NDArray[np.float64], inertia: NDArray[np.float64], friction: float,
                    gravity: NDArray[np.float64], world: NDArray[np.float64] | None, grasps: Grasps,
                    index: NDArray, passed: NDArray[np.bool_]) -> None:
    """Refuse (InputError naming the file) what would make a trial meaningless or crash."""
    if not (np.isfinite(mass) and mass > 0):
        raise InputError(path, f"/object/mass must be a positive number, got {mass}")
    if com.shape != (3,) or inertia.shape != (3, 3) or not (np.all(np.isfinite(com)) and np.all(np.isfinite(inertia))):
        raise InputError(path, "/object/com must be (3,) and /object/inertia (3, 3), finite")
    if np.any(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0):
        raise InputError(path, "/object/inertia is not positive definite")
    if not (np.isfinite(friction) and friction > 0):
        raise InputError(path, f"/object/friction must be a positive number, got {friction}")
    if gravity.shape != (3,) or not np.all(np.isfinite(gravity)) or np.linalg.norm(gravity) == 0:
        raise InputError(path, "/object/gravity must be a finite non-zero (3,) vector")
    if world is not None and (world.shape != (4, 4) or not np.all(np.isfinite(world))):
        raise InputError(path, "/object/world_T_object must be a finite (4, 4) transform")
    if not np.all(np.isfinite(grasps.array)):
        raise InputError(path, "/grasps holds non-finite values")
    if len(passed) != len(index):
        raise InputError(path, f"/pairs/fc/passed has {len(passed)} rows, /pairs/index {len(index)}")
    if not np.issubdtype(index.dtype, np.integer) or (index.size and (index.min() < 0 or index.max() >= len(grasps))):
        raise InputError(path, f"/pairs/index must hold rows of /grasps (0..{len(grasps) - 1})")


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
    return config_from_dict(data if isinstance(data, dict) else {}, f"{path} (stored config)")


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
    'all': every pair; an integer N: a seeded sample of N pairs, half of them passing where possible."""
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
    pos = np.flatnonzero(passed)
    neg = np.flatnonzero(~passed)
    n_pos = min(len(pos), max(count - len(neg), count // 2))
    chosen = np.concatenate([rng.choice(pos, size=n_pos, replace=False),
                             rng.choice(neg, size=count - n_pos, replace=False)])
    return np.sort(chosen)


def _trial_batch(args: tuple) -> list[tuple[int, TrialResult]]:  # type: ignore[type-arg]
    obj, grasps_arr, index, contacts, patches, world, gripper, cfg, pairs, record_dir = args
    model, scene = build_scene(obj, gripper, cfg.sim, squeeze_force(gripper, cfg.force_closure.fmax),
                               table_height(obj, world) if cfg.sim.table else None)
    out = []
    for p in pairs:
        rows = Grasps(grasps_arr[index[p]])
        try:
            result = run_trial(model, scene, rows, world, gripper, cfg.sim, record=record_dir is not None,
                               g=cfg.force_closure.g, contacts=None if contacts is None else contacts[p],
                               load_factor=cfg.force_closure.k, patches=None if patches is None else patches[p])
        except Exception as exc:  # a simulator failure is recorded as a sim error, never a pass
            result = TrialResult(SIM_ERROR, *([np.nan] * 8), 0.0, f"{type(exc).__name__}: {exc}", None)
        if record_dir is not None and result.trajectory is not None:
            write_trajectory(Path(record_dir) / f"pair_{p:06d}.npz", result)
        out.append((int(p), _without_trajectory(result)))
    return out


def _without_trajectory(r: TrialResult) -> TrialResult:
    from dataclasses import replace

    return replace(r, trajectory=None)


def write_trajectory(path: Path, result: TrialResult) -> None:
    tr = result.trajectory
    assert tr is not None
    path.parent.mkdir(parents=True, exist_ok=True)
    extra = {name: getattr(tr, name) for name in ("contact_part", "squeeze_force") if getattr(tr, name) is not None}
    np.savez_compressed(path, time=tr.time, object_pose=tr.object_pose, base_pose=tr.base_pose, fingers=tr.fingers,
                        contact_count=tr.contact_count, contact_pos=tr.contact_pos, contact_force=tr.contact_force,
                        phase=tr.phase, outcome=np.int8(result.outcome), **extra)


def run_sim(inp: SimInput, selected: NDArray[np.int64], cfg: Config, gripper: GripperGeometry,
            record_dir: Path | None = None, progress: bool = True) -> SimSummary:
    m = len(inp.index)
    outcome = np.full(m, NOT_RUN, dtype=np.int8)
    figures = {name: np.full((m, *FIGURE_SHAPES.get(name, ())), np.nan) for name in FIGURES}
    errors: dict[int, str] = {}
    workers = cfg.sim.workers or os.cpu_count() or 1
    size = max(1, min(BATCH, -(-len(selected) // workers)))
    batches = [selected[i : i + size] for i in range(0, len(selected), size)]
    tasks = [(inp.obj, inp.grasps.array, inp.index, inp.contacts, inp.patches, inp.world_T_object, gripper, cfg, b,
              record_dir) for b in batches]
    bar = tqdm(total=len(selected), desc="sim trials", unit="trial", disable=not progress)

    def take(results: list[tuple[int, TrialResult]]) -> None:
        for p, r in results:
            outcome[p] = r.outcome
            for name in FIGURES:
                figures[name][p] = getattr(r, name)
            if r.error:
                errors[p] = r.error
        bar.update(len(results))

    if workers == 1 or len(batches) <= 1:
        for task in tasks:
            take(_trial_batch(task))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for results in pool.map(_trial_batch, tasks):
                take(results)
    bar.close()
    return SimSummary(selected, outcome, figures, errors)


def write_sim(path: Path, summary: SimSummary) -> None:
    """Replace /pairs/sim/* and the sim counts in /stats, atomically."""
    with atomic_output(path) as tmp:
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "r+") as h5:
            if "pairs/sim" in h5:
                del h5["pairs/sim"]
            g = h5.create_group("pairs/sim")
            out = g.create_dataset("outcome", data=summary.outcome)
            out.attrs["outcome_codes"] = OUTCOME_TABLE
            for name, values in summary.figures.items():
                d = g.create_dataset(name, data=values)
                units, meaning = FIGURE_UNITS[name]
                d.attrs["units"] = units
                d.attrs["meaning"] = meaning
            g.attrs["outcome_codes"] = OUTCOME_TABLE
            stats = h5.require_group("stats")
            run = summary.outcome != NOT_RUN
            stats.attrs["sim_run"] = int(run.sum())
            stats.attrs["sim_held"] = int((summary.outcome == HELD).sum())
            stats.attrs["sim_dropped"] = int((summary.outcome == DROPPED).sum())
            stats.attrs["sim_error"] = int((summary.outcome == SIM_ERROR).sum())
            stats.attrs["sim_supported"] = int((summary.outcome == SUPPORTED).sum())
            stats.attrs["sim_pushed"] = int((summary.outcome == PUSHED).sum())


def simulate_file(path: str | Path, cfg: Config | None = None, select: str = "passing",
                  record_dir: str | Path | None = None, progress: bool = True) -> SimSummary:
    """Simulate the selected pairs of a dataset file and store the outcomes in it.

    Without `cfg` the file's own stored config is used; a given config must agree with it on the
    gripper and on force_closure.fmax (the squeeze force F the simulated grippers squeeze with).
    """
    path = Path(path)
    cfg = sim_config(path, cfg)
    if record_dir is not None and Path(record_dir).exists() and not Path(record_dir).is_dir():
        raise InputError(record_dir, "--record must be a directory, and this is a file")
    inp = read_sim_input(path, cfg)
    gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    selected = select_pairs(inp.passed, select, cfg)
    summary = run_sim(inp, selected, cfg, gripper, None if record_dir is None else Path(record_dir), progress)
    write_sim(path, summary)
    return summary


def sim_summary_lines(path: Path, summary: SimSummary) -> list[str]:
    """A short human summary: counts per outcome, and agreement with the analytic label."""
    out = summary.outcome[summary.selected]
    lines = [f"simulated {len(out)} pairs of {path}: held {int((out == HELD).sum())}, "
             f"dropped {int((out == DROPPED).sum())}, supported {int((out == SUPPORTED).sum())}, "
             f"pushed {int((out == PUSHED).sum())}, sim error {int((out == SIM_ERROR).sum())}"]
    for p, err in list(summary.errors.items())[:3]:
        lines.append(f"  pair {p}: {err}")
    return lines
