"""A composed scene in GraspNet-1B's own layout, so graspnetAPI's scene loaders read it.

    ROOT/scenes/scene_NNNN/object_id_list.txt
    ROOT/scenes/scene_NNNN/<camera>/{rgb,depth,label}/VVVV.png, annotations/VVVV.xml,
                                    camera_poses.npy (V, 4, 4) cam0_T_camV, cam0_wrt_table.npy, camK.npy
    ROOT/models/XXX/nontextured.ply

Frame VVVV is view V. Depth is uint16 millimetres, label 0 for background and the table, object
id + 1 for an object; object ids are the shipped objects' indices in name order. Poses in the XML
carry 9 decimals (GraspNet-1B's own files carry 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from simgrasp.generate.cameras import Intrinsics
from simgrasp.generate.compose import ComposedScene, SceneObject
from simgrasp.generate.render import Observation
from simgrasp.graspnet.fixture import annotation_xml, write_png
from simgrasp.graspnet.labels import invert_rigid

POSE_DECIMALS = 9


@dataclass(frozen=True)
class ExportedScene:
    root: Path
    scene_dir: Path
    object_ids: tuple[int, ...]


def shipped_id(name: str) -> int:
    """The GraspNet-style object id of a shipped object: its index in the sorted shipped names."""
    from simgrasp.objects.shipped import shipped_objects

    return shipped_objects().index(name)


def export_scene(root: Path, scene_id: int, scene: ComposedScene, objects: list[SceneObject],
                 views: NDArray[np.float64], intrinsics: Intrinsics, observations: list[Observation]) -> ExportedScene:
    """Write one composed scene's images, poses and meshes under `root`."""
    scene_dir = root / "scenes" / f"scene_{scene_id:04d}"
    cam_dir = scene_dir / intrinsics.name
    for sub in ("rgb", "depth", "label", "annotations"):
        (cam_dir / sub).mkdir(parents=True, exist_ok=True)
    ids = tuple(shipped_id(n) for n in scene.names)
    (scene_dir / "object_id_list.txt").write_text("".join(f"{i}\n" for i in ids))
    cam0_T_table = invert_rigid(views[0])
    np.save(cam_dir / "cam0_wrt_table.npy", views[0])
    np.save(cam_dir / "camera_poses.npy", np.stack([cam0_T_table @ v for v in views]))
    np.save(cam_dir / "camK.npy", intrinsics.K)
    to_label = np.zeros(256, np.uint8)
    for k, i in enumerate(ids):
        to_label[k + 1] = i + 1
    for v, (view, obs) in enumerate(zip(views, observations)):
        name = f"{v:04d}.png"
        write_png(cam_dir / "rgb" / name, obs.rgb)
        write_png(cam_dir / "depth" / name, np.clip(np.round(obs.depth * 1000.0), 0, 65535).astype(np.uint16))
        write_png(cam_dir / "label" / name, to_label[obs.label])
        camera_T_table = invert_rigid(view)
        entries = [(i, n, f"models/{i:03d}/nontextured.ply", camera_T_table @ pose)
                   for i, n, pose in zip(ids, scene.names, scene.table_T_object)]
        (cam_dir / "annotations" / f"{v:04d}.xml").write_text(annotation_xml(entries, POSE_DECIMALS))
    for i, obj in zip(ids, objects):
        model = root / "models" / f"{i:03d}" / "nontextured.ply"
        if not model.is_file():
            model.parent.mkdir(parents=True, exist_ok=True)
            obj.mesh.export(model)
    return ExportedScene(root, scene_dir, ids)
