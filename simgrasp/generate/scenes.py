"""The pipeline on composed scenes: each object with its table and neighbours, seen by K cameras.

A scene is drawn from the run seed and its index alone, so every shard of the scene (its export
and each of its objects) composes the same scene. Per object the grasps are pruned against the
table and the neighbours (the collision rules of GraspNet-1B input), and every grasp is given in
each camera's frame with a flag saying whether its two jaw contacts are visible in that view.
"""

from __future__ import annotations

from dataclasses import dataclass

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp.collision.rules import CollisionScene, Obstacle, Plane
from simgrasp.config import Config
from simgrasp.fileio import schema as S
from simgrasp.generate.cameras import SENSORS, Intrinsics, hemisphere_views, project
from simgrasp.generate.compose import ComposedScene, SceneObject, SceneSettings, compose_scene, scene_object
from simgrasp.generate.render import Observation, render_views
from simgrasp.generate.seeds import scene_seed
from simgrasp.generate.spec import ScenesSpec
from simgrasp.graspnet.labels import invert_rigid
from simgrasp.grasps.array import Grasps
from simgrasp.objects.sdf import cached_sdf

VISIBLE_DEPTH_TOLERANCE = 0.005  # m: a contact is seen when the rendered surface is within this of it


@dataclass(frozen=True)
class SceneViews:
    """A composed scene, its objects, its cameras (table_T_camera (V, 4, 4)) and their images."""

    scene: ComposedScene
    objects: list[SceneObject]
    views: NDArray[np.float64]
    intrinsics: Intrinsics
    observations: list[Observation]


def scenes_spec(canonical: dict) -> ScenesSpec:  # type: ignore[type-arg]
    """The ScenesSpec of a canonical run config (as the manifest stores it)."""
    raw = dict(canonical["scenes"])
    return ScenesSpec(**{**raw, "names": tuple(raw["names"]), "elevation_deg": tuple(raw["elevation_deg"])})


def scene_names(spec: ScenesSpec, seed: int) -> list[str]:
    from simgrasp.objects.shipped import shipped_objects

    pool = list(spec.names) or shipped_objects()
    rng = np.random.default_rng([seed, 1])
    return [pool[i] for i in rng.choice(len(pool), size=min(spec.objects, len(pool)), replace=False)]


def compose_and_render(spec: ScenesSpec, index: int, run_seed: int, cfg: Config) -> SceneViews:
    seed = scene_seed(run_seed, index)
    names = scene_names(spec, seed)
    scene = compose_scene(names, cfg, seed, SceneSettings(objects=len(names)))
    objects = [scene_object(n, cfg) for n in names]
    views = hemisphere_views(spec.views, spec.radius, spec.elevation_deg, np.random.default_rng([seed, 2]))
    intrinsics = SENSORS[spec.camera].scaled(spec.image_scale)
    return SceneViews(scene, objects, views, intrinsics, render_views(scene, objects, views, intrinsics))


def collision_scene(sv: SceneViews, target: int, cfg: Config) -> CollisionScene:
    """The table plane (z = 0 of the table frame) and the other objects, in the target's frame."""
    object_T_table = invert_rigid(sv.scene.table_T_object[target])
    obstacles = tuple(
        Obstacle(sdf=cached_sdf(o.mesh, cfg.sdf.spacing, cfg.sdf.padding, cfg.sdf.cache_dir),
                 object_T_obstacle=object_T_table @ sv.scene.table_T_object[i], name=o.name)
        for i, o in enumerate(sv.objects) if i != target)
    table = Plane(point=object_T_table[:3, 3].copy(), normal=object_T_table[:3, :3] @ np.array([0.0, 0.0, 1.0]))
    return CollisionScene(table=table, obstacles=obstacles)


def grasps_in_camera(grasps: Grasps, camera_T_object: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 17) the grasp rows in a camera's frame: R and t moved, the other columns kept."""
    out = grasps.array.copy()
    rot = np.einsum("ij,njk->nik", camera_T_object[:3, :3], grasps.rotations)
    out[:, 4:13] = rot.reshape(-1, 9)
    out[:, 13:16] = grasps.translations @ camera_T_object[:3, :3].T + camera_T_object[:3, 3]
    return out


def contacts_visible(contacts_object: NDArray[np.float64], ok: NDArray[np.bool_], camera_T_object: NDArray[np.float64],
                     intrinsics: Intrinsics, obs: Observation, label: int) -> NDArray[np.bool_]:
    """(N, 2) each jaw contact (N, 2, 3) projects into the image onto this object's own visible surface."""
    pts = contacts_object @ camera_T_object[:3, :3].T + camera_T_object[:3, 3]
    pix, z = project(intrinsics.K, pts)
    col, row = np.floor(pix[..., 0]).astype(np.int64), np.floor(pix[..., 1]).astype(np.int64)
    inside = (z > 0) & (col >= 0) & (col < intrinsics.width) & (row >= 0) & (row < intrinsics.height)
    r, c = np.clip(row, 0, intrinsics.height - 1), np.clip(col, 0, intrinsics.width - 1)
    seen = inside & (obs.label[r, c] == label) & (np.abs(obs.depth[r, c] - z) < VISIBLE_DEPTH_TOLERANCE)
    return ok[:, None] & seen


def write_cameras(path: str, sv: SceneViews, target: int, grasps: Grasps, contacts: NDArray[np.float64],
                  contacts_ok: NDArray[np.bool_]) -> None:
    """Append /cameras/view_J (intrinsics, table_T_camera, grasps in the camera frame, visibility)."""
    from simgrasp.store.dataset import describe, write_attrs

    table_T_object = sv.scene.table_T_object[target]
    with h5py.File(path, "a") as h5:
        group = h5.create_group(S.CAMERAS.key)
        write_attrs(group, S.CAMERAS, sensor=sv.intrinsics.name, scene_objects=",".join(sv.scene.names))
        for j, (view, obs) in enumerate(zip(sv.views, sv.observations)):
            camera_T_object = invert_rigid(view) @ table_T_object
            g = group.create_group(S.CAMERA_VIEW.named(j=j))

            def write(node: S.Node, data: object, **fields: object) -> None:
                describe(g.create_dataset(node.name, data=data), node, **fields)

            write(S.VIEW_INTRINSICS, sv.intrinsics.K, width=sv.intrinsics.width, height=sv.intrinsics.height)
            write(S.VIEW_TABLE_T_CAMERA, view)
            write(S.VIEW_GRASPS, grasps_in_camera(grasps, camera_T_object))
            seen = contacts_visible(contacts, contacts_ok, camera_T_object, sv.intrinsics, obs, target + 1)
            write(S.VIEW_CONTACT_VISIBLE, seen)
            write(S.VIEW_GRASP_VISIBLE, seen.all(axis=1))


def write_scene(path: str, sv: SceneViews, target: int) -> None:
    """Append /scene: the composed scene around the target, so that `simgrasp sim` can simulate its
    pairs among its neighbours (sim.scene_context neighbours) from the file alone.

    /scene attrs names (every object, scene order) and target (its index); /scene/table_T_object
    (k, 4, 4) every object's settled pose; /scene/object_I (I != target) each neighbour's mesh
    (object frame), mass, com, inertia and friction."""
    from simgrasp.store.dataset import describe, write_attrs, write_body

    with h5py.File(path, "a") as h5:
        group = h5.create_group(S.SCENE.key)
        write_attrs(group, S.SCENE, names=",".join(sv.scene.names), target=int(target), seed=int(sv.scene.seed),
                    doc=S.SCENE.value("doc"))
        describe(group.create_dataset(S.SCENE_TABLE_T_OBJECT.name, data=sv.scene.table_T_object),
                 S.SCENE_TABLE_T_OBJECT)
        for i, obj in enumerate(sv.objects):
            if i == target:
                continue
            g = group.create_group(S.SCENE_OBJECT.named(i=i))
            write_attrs(g, S.SCENE_OBJECT, name=obj.name)
            write_body(g, obj.mesh, obj.mass, obj.com, obj.inertia, obj.friction, S.NEIGHBOUR_BODY)
