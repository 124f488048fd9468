"""Collision pruning: the rules, in order, and what each one rejected.

Per grasp (the gripper placed by `simgrasp.gripper.placement`, open at width + opening_margin), the first
rule that fails is the grasp's status:

1. OBJECT   — a finger, the palm or the wrist proxy reaches deeper than `penetration_tolerance`
              into the object (its SDF);
2. EMPTY    — the region between the fingers holds no object (no point with φ ≤ 0);
3. TABLE    — a part reaches below the table plane by more than the tolerance (when checked);
4. SCENE    — a part penetrates a neighbouring object of the scene (their SDFs, placed by
              object_T_obstacle);
5. APPROACH — the volume the gripper sweeps while it backs off along −x by `approach_distance`
              hits the object, the table or a neighbour (the exact swept volume of each part), or,
              leaving out its last `approach_arrival`, comes within `approach_clearance` of the object
              or a neighbour: a part that grazes a free object at approach speed knocks it away.

A pair is dropped when either grasp failed; it takes the earlier of their two rules. The remaining
pairs are tested gripper against gripper (GRIPPER_GRIPPER), every part against every part.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from simgrasp.collision.pairs import grippers_collide
from simgrasp.collision.sdf import (
    boxes_below_plane,
    boxes_hold_surface,
    boxes_reach_below,
    capsules_below_plane,
    capsules_reach_below,
)
from simgrasp.config import CollisionConfig, Config
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.placement import Boxes, GripperParts, closing_regions, gripper_parts
from simgrasp.objects.model import ObjectModel
from simgrasp.objects.sdf import SDFGrid


class Rule(IntEnum):
    """Why a grasp or a pair was rejected; 0 is kept. Stored per grasp in /grasp_collision."""

    FREE = 0
    OBJECT = 1
    EMPTY = 2
    TABLE = 3
    SCENE = 4
    APPROACH = 5
    GRIPPER_GRIPPER = 6  # pairs only


GRASP_RULES = (Rule.OBJECT, Rule.EMPTY, Rule.TABLE, Rule.SCENE, Rule.APPROACH)
PAIR_RULES = GRASP_RULES + (Rule.GRIPPER_GRIPPER,)


@dataclass(frozen=True)
class Plane:
    """A plane through `point` (3,) with unit `normal` (3,) pointing to the free side, object frame."""

    point: NDArray[np.float64]
    normal: NDArray[np.float64]


@dataclass(frozen=True)
class Obstacle:
    """A neighbouring object: its SDF in its own frame and its pose in the grasped object's frame."""

    sdf: SDFGrid
    object_T_obstacle: NDArray[np.float64]  # (4, 4)
    name: str = ""


@dataclass(frozen=True)
class CollisionScene:
    """What surrounds the object in a scene: the table plane and the other objects."""

    table: Plane | None = None
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class CollisionResult:
    """grasp_status (N,) uint8 Rule per grasp; pair_status (M,) uint8 Rule per input pair (0 kept)."""

    grasp_status: NDArray[np.uint8]
    pair_status: NDArray[np.uint8]
    enabled: bool = True

    @property
    def keep(self) -> NDArray[np.bool_]:
        """(M,) pairs that pass every rule."""
        return self.pair_status == Rule.FREE

    def stats(self) -> dict[str, int]:
        """Counts for /stats: grasps per rule, pairs per rule, pairs after collision."""
        out = {"collision_enabled": int(self.enabled),
               "collision_failed_grasps": int(np.count_nonzero(self.grasp_status))}
        for rule in GRASP_RULES:
            out[f"collision_grasps_{rule.name.lower()}"] = int(np.count_nonzero(self.grasp_status == rule))
        for rule in PAIR_RULES:
            out[f"pruned_collision_{rule.name.lower()}"] = int(np.count_nonzero(self.pair_status == rule))
        out["pairs_after_collision"] = int(np.count_nonzero(self.keep))
        return out

    @staticmethod
    def skipped(n_grasps: int, n_pairs: int) -> "CollisionResult":
        """The result when collision checks are switched off: everything kept."""
        return CollisionResult(np.zeros(n_grasps, np.uint8), np.zeros(n_pairs, np.uint8), enabled=False)


def support_plane(vertices: NDArray[np.float64], gravity: NDArray[np.float64]) -> Plane:
    """The table a lone object rests on: normal −gravity, through the vertex lowest along gravity."""
    g = np.asarray(gravity, dtype=np.float64)
    normal = -g / np.linalg.norm(g)
    lowest = vertices[np.argmin(vertices @ normal)]
    return Plane(np.asarray(lowest, dtype=np.float64), normal)


def parts_penetrate(parts: GripperParts, sdf: SDFGrid, tolerance: float) -> NDArray[np.bool_]:
    """(N,) some part of each gripper and the SDF's object overlap by more than `tolerance`.

    Both ways: a part point deeper than tolerance inside the object (φ < −tolerance), or object
    material deeper than tolerance inside a part (φ < 0 in the part shrunk by tolerance). The second
    catches thin walls (a mug's 3.5 mm) that pass right through a finger while no point of the
    finger lies more than half the wall's thickness inside the object.
    Decided on cells down to tolerance/16 (`simgrasp.collision.sdf`): an overlap under about
    2/3 of the tolerance is always accepted, one beyond the tolerance always rejected.
    """
    resolution = tolerance / 16.0
    core = parts.eroded(tolerance)
    hit = boxes_reach_below(sdf, core.boxes, 0.0, resolution).any(axis=1)
    hit |= capsules_reach_below(sdf, core.wrist, 0.0, resolution)
    rest = np.flatnonzero(~hit)
    if rest.size:
        sub = parts.take(rest)
        deep = boxes_reach_below(sdf, sub.boxes, -tolerance, resolution).any(axis=1)
        deep |= capsules_reach_below(sdf, sub.wrist, -tolerance, resolution)
        hit[rest[deep]] = True
    return hit


def parts_near(parts: GripperParts, sdf: SDFGrid, clearance: float) -> NDArray[np.bool_]:
    """(N,) some part of each gripper comes within `clearance` of the SDF's object (a part point with
    φ < clearance), decided on cells down to clearance/16 as `parts_penetrate` (a gap of about 2/3 of
    the clearance or less always counts; one beyond it never does)."""
    near = boxes_reach_below(sdf, parts.boxes, clearance, clearance / 16.0).any(axis=1)
    return near | capsules_reach_below(sdf, parts.wrist, clearance, clearance / 16.0)


def _hits_plane(parts: GripperParts, plane: Plane, tolerance: float) -> NDArray[np.bool_]:
    return (boxes_below_plane(parts.boxes, plane.point, plane.normal, tolerance).any(axis=1)
            | capsules_below_plane(parts.wrist, plane.point, plane.normal, tolerance))


def _hits_obstacles(parts: GripperParts, obstacles: Sequence[Obstacle], tolerance: float,
                    test: Callable[[GripperParts, SDFGrid, float], NDArray[np.bool_]] = parts_penetrate
                    ) -> NDArray[np.bool_]:
    """(N,) `test(parts, sdf, tolerance)` holds against some obstacle, each in its own frame."""
    hit = np.zeros(len(parts), dtype=bool)
    for obstacle in obstacles:
        obstacle_T_object = np.linalg.inv(obstacle.object_T_obstacle)
        hit |= test(parts.transformed(obstacle_T_object), obstacle.sdf, tolerance)
    return hit


def check_grasps(parts: GripperParts, regions_between_fingers: Boxes, sdf: SDFGrid, cfg: CollisionConfig,
                 table: Plane | None = None, obstacles: Sequence[Obstacle] = ()) -> NDArray[np.uint8]:
    """(N,) uint8 Rule: the first per-grasp rule each gripper fails, 0 when it passes them all.

    parts: N grippers in the object frame; regions_between_fingers: (N,) Boxes (`closing_regions`).
    Each rule is evaluated only on the grasps that passed the earlier ones.
    """
    tol = cfg.penetration_tolerance
    status = np.zeros(len(parts), dtype=np.uint8)

    def apply(rule: Rule, failed: Callable[[NDArray[np.int_]], NDArray[np.bool_]]) -> None:
        rows = np.flatnonzero(status == Rule.FREE)
        if rows.size:
            status[rows[failed(rows)]] = rule

    apply(Rule.OBJECT, lambda r: parts_penetrate(parts.take(r), sdf, tol))
    apply(Rule.EMPTY, lambda r: ~boxes_hold_surface(sdf, regions_between_fingers.take(r)))
    if table is not None:
        apply(Rule.TABLE, lambda r: _hits_plane(parts.take(r), table, tol))
    if obstacles:
        apply(Rule.SCENE, lambda r: _hits_obstacles(parts.take(r), obstacles, tol))
    if cfg.approach_distance > 0:
        swept = parts.swept(cfg.approach_distance)
        on_the_way = cfg.approach_clearance > 0 and cfg.approach_distance > cfg.approach_arrival
        # the path before its last approach_arrival: the parts backed off that far, swept the rest of the way
        early = (parts.backed_off(cfg.approach_arrival).swept(cfg.approach_distance - cfg.approach_arrival)
                 if on_the_way else None)

        def approach_hits(rows: NDArray[np.int_]) -> NDArray[np.bool_]:
            sub = swept.take(rows)
            hit = parts_penetrate(sub, sdf, tol)
            if table is not None:
                hit |= _hits_plane(sub, table, tol)
            if obstacles:
                hit |= _hits_obstacles(sub, obstacles, tol)
            if early is not None:
                path = early.take(rows)
                hit |= parts_near(path, sdf, cfg.approach_clearance)
                hit |= _hits_obstacles(path, obstacles, cfg.approach_clearance, test=parts_near)
            return hit

        apply(Rule.APPROACH, approach_hits)
    return status


def pair_rules(grasp_status: NDArray[np.uint8], index: NDArray[np.integer]) -> NDArray[np.uint8]:
    """(M,) the earlier of the two grasps' rules (0 when both pass)."""
    a = grasp_status[index[:, 0]]
    b = grasp_status[index[:, 1]]
    return np.where(a == 0, b, np.where(b == 0, a, np.minimum(a, b))).astype(np.uint8)


def grippers_collide_any_order(open_parts: GripperParts, closed_parts: GripperParts | None,
                               index: NDArray[np.integer], clearance: float) -> NDArray[np.bool_]:
    """(M,) the pair's grippers meet in some state: both open, both closed, or one of each.

    Whichever gripper closes first, the pair must be free in every state it passes through.
    closed_parts None: the open state only.
    """
    index = np.asarray(index).reshape(-1, 2)
    if closed_parts is None:
        return grippers_collide(open_parts, index, clearance)
    n = len(open_parts)
    both = open_parts.stacked(closed_parts)  # rows 0..N-1 open, N..2N-1 closed
    a, b = index[:, :1], index[:, 1:]
    states = np.concatenate([np.hstack([a, b]), np.hstack([a + n, b + n]),
                             np.hstack([a, b + n]), np.hstack([a + n, b])])
    return grippers_collide(both, states, clearance).reshape(4, -1).any(axis=0)


def prune_collisions(grasps: Grasps, index: NDArray[np.integer], sdf: SDFGrid, gripper: GripperGeometry,
                     cfg: CollisionConfig, table: Plane | None = None,
                     obstacles: Sequence[Obstacle] = (),
                     closed_widths: NDArray[np.float64] | None = None, *,
                     opening_margin: float) -> CollisionResult:
    """Every rule on N grasps (object frame) and the M candidate pairs index (M, 2), each gripper
    open at width + opening_margin (gripper.opening_margin).

    closed_widths (N,): each gripper's finger gap once closed on its contacts; gripper against
    gripper is then checked open, closed and mixed (`grippers_collide_any_order`).
    """
    parts = gripper_parts(grasps, gripper, opening_margin)
    regions = closing_regions(grasps, gripper, opening_margin)
    grasp_status = check_grasps(parts, regions, sdf, cfg, table, obstacles)
    index = np.asarray(index).reshape(-1, 2)
    pair_status = pair_rules(grasp_status, index)
    free = np.flatnonzero(pair_status == Rule.FREE)
    closed = None if closed_widths is None else gripper_parts(grasps, gripper, opening_margin, closed_widths)
    hit = grippers_collide_any_order(parts, closed, index[free], cfg.clearance)
    pair_status[free[hit]] = Rule.GRIPPER_GRIPPER
    return CollisionResult(grasp_status, pair_status)


def collision_stage(obj: ObjectModel, grasps: Grasps, index: NDArray[np.integer], cfg: Config,
                    gripper: GripperGeometry, scene: CollisionScene | None = None,
                    closed_widths: NDArray[np.float64] | None = None) -> CollisionResult:
    """The pipeline's collision stage, as configured: off, or every rule on the distance-pruned pairs.

    gripper: resolved once where the pipeline starts (`simgrasp.gripper.geometry.gripper_for`).

    A scene's table and neighbours are always checked (a GraspNet-1B frame, a composed scene): no
    gripper may start inside them. A lone object gets a table, the plane under it along gravity,
    with `object.table: true`.
    """
    if not cfg.collision.enabled:
        return CollisionResult.skipped(len(grasps), len(index))
    table = scene.table if scene is not None else None
    if table is None and cfg.object.table:
        table = support_plane(obj.solid.vertices, obj.gravity)
    obstacles = scene.obstacles if scene is not None else ()
    return prune_collisions(grasps, index, obj.sdf, gripper, cfg.collision, table, obstacles, closed_widths,
                            opening_margin=cfg.gripper.opening_margin)
