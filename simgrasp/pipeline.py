"""The analytic pipeline for one object: NMS → pairs → distance pruning → collision → contacts → force closure."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from simgrasp.collision.rules import CollisionResult, CollisionScene, collision_stage
from simgrasp.config import Config, PairingConfig
from simgrasp.forceclosure.contacts import GraspContacts, JawContact, PadFace, jaw_contacts, uses_mesh_normals
from simgrasp.forceclosure.problem import FCResult, FCStatus, make_problem
from simgrasp.forceclosure.solve import solve_force_closure
from simgrasp.grasps.array import Grasps
from simgrasp.grasps.nms import grasp_nms
from simgrasp.grasps.pairing import PairSet, form_pairs
from simgrasp.gripper.geometry import GripperGeometry, gripper_for, squeeze_force
from simgrasp.gripper.placement import centre_shift, centred, opening_widths
from simgrasp.objects.model import ObjectModel


@dataclass(frozen=True)
class PairsResult:
    """What the analytic pipeline concluded for one object. Pair arrays have M rows."""

    obj: ObjectModel
    grasps: Grasps  # (N, 17) after NMS, object frame
    grasp_contacts: GraspContacts  # per grasp after NMS
    pairs: PairSet  # the M pairs that reached force closure
    contacts: NDArray[np.float64]  # (M, 4, 3)
    normals: NDArray[np.float64]  # (M, 4, 3), inward
    fc: FCResult
    stats: dict[str, int]
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage
    collision: CollisionResult | None = None  # per-grasp status (N,); pair_status covers the distance-pruned pairs
    patches: NDArray[np.float64] | None = None  # (M, 4, V, 3) the jaws' patch points (pad model)
    fmax: float = float("nan")  # N, the force limit F used by force closure (the gripper's squeeze force)
    force_limit: str = "normal"  # which limit: "normal" (0 ≤ f_n ≤ F per jaw) or "norm" (‖f‖ ≤ F)


def pair_contacts(gc: GraspContacts, index: NDArray[np.int32]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """contacts and normals (M, 4, 3): jaws 1, 2 of grasp index[:,0], then of grasp index[:,1]."""
    contacts = np.concatenate([gc.points[index[:, 0]], gc.points[index[:, 1]]], axis=1)
    normals = np.concatenate([gc.normals[index[:, 0]], gc.normals[index[:, 1]]], axis=1)
    return contacts, normals


def closed_widths(grasps: Grasps, gc: GraspContacts) -> NDArray[np.float64]:
    """(N,) each gripper's finger gap once closed on its two contacts (along its closing axis).

    A grasp without both contacts keeps its own width; its pairs are dropped at the contact stage.
    """
    gap = np.abs(np.einsum("ni,ni->n", gc.points[:, 1] - gc.points[:, 0], grasps.rotations[:, :, 1]))
    return np.where(gc.ok, gap, grasps.widths)


def pair_patches(gc: GraspContacts, index: NDArray[np.int32]) -> NDArray[np.float64] | None:
    """(M, 4, V, 3) the jaws' patch points in pair_contacts order; None for point contacts."""
    if gc.patches is None:
        return None
    return np.concatenate([gc.patches[index[:, 0]], gc.patches[index[:, 1]]], axis=1)


def without_distance_pruning(cfg: PairingConfig) -> PairingConfig:
    """The pairing config with every threshold off: all n(n-1)/2 pairs are kept."""
    inf = float("inf")
    return dataclasses.replace(cfg, d_c2c_min=-inf, d_c2c_fallback=-inf, d_w2w_min=-inf)


def run_pairs(obj: ObjectModel, grasps_in: Grasps, cfg: Config, progress: bool = False,
              scene: CollisionScene | None = None, gripper: GripperGeometry | None = None) -> PairsResult:
    """NMS, distance pruning, collision pruning, contacts and force closure for one object.

    scene: the table and neighbouring objects, for a scene frame; gripper: defaults to the
    configured `gripper.model`.
    """
    if gripper is None:
        gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    grasps = grasp_nms(grasps_in, cfg.nms.translation, cfg.nms.rotation_deg)
    lap("nms")
    pairs = form_pairs(grasps, cfg.pairing if cfg.pairing.distance_pruning else without_distance_pruning(cfg.pairing))
    n_distance = len(pairs)
    lap("pairing")
    mesh = obj.mesh if uses_mesh_normals(cfg.contacts) else None  # built (trimesh imported) only when used
    gc = jaw_contacts(grasps, obj.sdf, mesh, cfg.contacts, PadFace(gripper.fingers.length, gripper.fingers.height),
                      opening_widths(grasps, gripper, cfg.gripper.opening_margin))
    lap("contacts")
    # tested where the grippers close: each centred on its two jaw contacts, as the simulated one is
    shift = np.where(gc.ok, centre_shift(grasps, gc.points), 0.0)
    collision = collision_stage(obj, centred(grasps, shift), pairs.index, cfg, gripper, scene,
                                closed_widths(grasps, gc))
    pairs = pairs.subset(collision.keep)
    n_collision = len(pairs)
    lap("collision")
    grasp_ok = gc.ok
    keep = grasp_ok[pairs.index[:, 0]] & grasp_ok[pairs.index[:, 1]]
    pairs = pairs.subset(keep)
    contacts, normals = pair_contacts(gc, pairs.index)
    patches = pair_patches(gc, pairs.index)
    force = squeeze_force(gripper, cfg.force_closure.fmax)
    problem = make_problem(contacts, normals, obj.com, obj.mass, obj.gravity, obj.friction, cfg.force_closure,
                           fmax=force, patches=patches)
    fc = solve_force_closure(problem, cfg.force_closure.solver, cfg.force_closure.quality, progress=progress,
                             cfg=cfg.force_closure)
    lap("force_closure")
    jaw = gc.status
    stats = {
        "grasps_in": len(grasps_in),
        "grasps_after_nms": len(grasps),
        "pairs_formed": pairs.candidates,
        "pruned_d_c2c": pairs.pruned_d_c2c,
        "pruned_d_w2w": pairs.pruned_d_w2w,
        "used_fallback_threshold": int(pairs.used_fallback),
        "pairs_after_distance": n_distance,
        **collision.stats(),
        "contact_failed_grasps": int(np.count_nonzero(~grasp_ok)),
        "contact_missed_jaws": int(np.count_nonzero(jaw == JawContact.MISSED)),
        "contact_start_inside_jaws": int(np.count_nonzero(jaw == JawContact.STARTS_INSIDE)),
        "contact_no_normal_jaws": int(np.count_nonzero(jaw == JawContact.NO_NORMAL)),
        "contact_unbalanced_jaws": int(np.count_nonzero(jaw == JawContact.UNBALANCED)),
        "contact_elsewhere_jaws": int(np.count_nonzero(jaw == JawContact.ELSEWHERE)),
        "pruned_contact": n_collision - len(pairs),
        "fc_input": len(pairs),
        "fc_rank_deficient": int(np.count_nonzero(fc.rank < 6)),
        "fc_solver_failed": int(np.count_nonzero(np.isin(fc.status, [FCStatus.SOLVER_ERROR, FCStatus.INACCURATE, FCStatus.UNEXPECTED]))),
        "fc_undecided_fallback": int(fc.undecided),
        "fc_quality_fallback": int(fc.quality_undecided),
        "fc_passed": int(np.count_nonzero(fc.passed)),
        "sim_run": 0,
        "sim_held": 0,
    }
    return PairsResult(obj, grasps, gc, pairs, contacts, normals, fc, stats, timings, collision,
                       patches=problem.patches, fmax=force, force_limit=cfg.force_closure.force_limit)
