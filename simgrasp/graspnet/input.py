"""One object of a GraspNet-1B scene frame as input to the analytic pipeline.

Grasps go into the object's model frame, gravity comes from the z-up table frame, and world_T_object
is table_T_object (world = table). Only that object's labels are read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simgrasp.collision.rules import CollisionScene, Obstacle, Plane
from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.graspnet.labels import invert_rigid
from simgrasp.graspnet.reader import GraspNetFrame, GraspNetObject, SceneLayout, in_object_frame, read_frame
from simgrasp.grasps.array import Grasps, validate_grasp_array
from simgrasp.objects.model import ObjectModel, load_mesh, make_object
from simgrasp.objects.sdf import cached_sdf, read_sdfgen

WIDTH_ROUNDING = 1e-6  # m: float32 widths this far above the gripper's opening are that opening


@dataclass(frozen=True)
class GraspNetInput:
    obj: ObjectModel
    grasps: Grasps  # (N, 17) object frame
    dropped_too_wide: int  # labelled grasps wider than gripper.max_width, left out
    source: str  # for the HDF5 `source` attribute
    scene: CollisionScene  # the table and the frame's other objects, in the object frame


def fit_widths(grasps: Grasps, max_width: float) -> tuple[Grasps, int]:
    """Clip float32 round-up (≤ 1e-6 m over max_width) to max_width; drop grasps wider still."""
    arr = grasps.array.copy()
    widths = arr[:, 1]
    rounding = (widths > max_width) & (widths <= max_width + WIDTH_ROUNDING)
    widths[rounding] = max_width
    keep = widths <= max_width
    return Grasps(arr[keep]), int(np.count_nonzero(~keep))


def graspnet_input(root: str | Path, scene: int, ann: int, camera: str, object_id: int, cfg: Config, *,
                   mass: float | None = None, density: float | None = None,
                   dataset_sdf: bool = False) -> GraspNetInput:
    """Object `object_id` of the frame, ready for run_pairs. Mass: `mass`, `density`, or cfg density.

    GraspNet meshes and labels are in metres, so there is no scale. With `dataset_sdf` the object's
    SDF is models/XXX/textured.sdf; otherwise simgrasp builds (or takes from its cache) its own.
    """
    frame = read_frame(root, scene, ann, camera, object_ids=[object_id])
    view = in_object_frame(frame, object_id)
    label = view.object.label_path
    if len(view.grasps) == 0:
        raise InputError(label, f"object {object_id} has no grasp in scene {scene}, annotation {ann} ({camera}) "
                                "with 0 < mu <= 0.4 and no collision")
    grasps, dropped = fit_widths(view.grasps, cfg.gripper.max_width)
    if len(grasps) == 0:
        raise InputError(label, f"every grasp of object {object_id} is wider than gripper.max_width "
                                f"{cfg.gripper.max_width} m")
    validate_grasp_array(grasps.array, str(label), cfg.gripper.max_width)
    mesh_path = view.object.mesh_path
    if mesh_path is None:
        model_dir = SceneLayout(Path(root), scene, camera).model_dir(object_id)
        raise InputError(model_dir, "no mesh (nontextured.ply or textured.obj)")
    if dataset_sdf and view.object.sdf_path is None:
        raise InputError(mesh_path.parent / "textured.sdf", "SDF file not found")
    sdf = read_sdfgen(view.object.sdf_path) if dataset_sdf and view.object.sdf_path else None
    mesh = load_mesh(mesh_path, 1.0, cfg.object.repair)
    obj = make_object(mesh, cfg, name=f"{object_id:03d}", mesh_path=str(mesh_path.resolve()), scale=1.0,
                      mass=mass, density=density, gravity=view.gravity, world_T_object=view.world_T_object, sdf=sdf)
    source = f"graspnet:{Path(root)} scene:{scene} ann:{ann} camera:{camera} object:{object_id}"
    return GraspNetInput(obj, grasps, dropped, source, scene_around(frame, view.object, mesh, cfg))


def scene_around(frame: GraspNetFrame, target: GraspNetObject, target_mesh, cfg: Config) -> CollisionScene:  # type: ignore[no-untyped-def]
    """The frame's other objects (their meshes' SDFs, posed in the target's frame) and the table.

    The table is the z-up plane of the table frame through the lowest point of any object of the
    frame, so it does not depend on where the table frame's origin sits.
    """
    object_T_table = invert_rigid(target.table_T_object)
    obstacles = []
    lowest = float((target_mesh.vertices @ target.table_T_object[:3, :3].T + target.table_T_object[:3, 3])[:, 2].min())
    for other in frame.objects:
        if other.object_id == target.object_id:
            continue
        if other.mesh_path is None:
            raise InputError(SceneLayout(frame.root, frame.scene, frame.camera).model_dir(other.object_id),
                             "no mesh (nontextured.ply or textured.obj) for a neighbouring object")
        mesh = load_mesh(other.mesh_path, 1.0, cfg.object.repair)
        in_table = mesh.vertices @ other.table_T_object[:3, :3].T + other.table_T_object[:3, 3]
        lowest = min(lowest, float(in_table[:, 2].min()))
        obstacles.append(Obstacle(sdf=cached_sdf(mesh, cfg.sdf.spacing, cfg.sdf.padding, cfg.sdf.cache_dir,
                                                  f"neighbour {other.object_id:03d}"),
                                  object_T_obstacle=object_T_table @ other.table_T_object,
                                  name=f"{other.object_id:03d}"))
    table = Plane(point=object_T_table[:3, :3] @ np.array([0.0, 0.0, lowest]) + object_T_table[:3, 3],
                  normal=object_T_table[:3, :3] @ np.array([0.0, 0.0, 1.0]))
    return CollisionScene(table=table, obstacles=tuple(obstacles))
