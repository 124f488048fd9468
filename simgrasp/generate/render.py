"""RGB, depth (metres, float32) and instance segmentation of a composed scene, with MuJoCo's renderer.

The render model holds the table and every object's real mesh (not its hulls), posed as the scene
left them. Off screen, `MUJOCO_GL=egl` (Mesa's EGL on a machine without a GPU) or `osmesa` works;
importing simgrasp picks EGL when nothing is set and there is no display.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.generate.cameras import Intrinsics
from simgrasp.generate.compose import ComposedScene, SceneObject

BACKGROUND = 0  # segmentation of pixels that show no object (the table, or nothing)
ZNEAR = 0.02  # m
ZFAR = 5.0  # m


@dataclass(frozen=True)
class Observation:
    """One camera's images. rgb (H, W, 3) uint8; depth (H, W) float32 m along the optical axis (0: no
    surface); label (H, W) uint8: 0 background or table, i + 1 for object i of the scene."""

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    label: NDArray[np.uint8]


def _mj_camera_quat(table_T_camera: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo camera orientation (w, x, y, z): its x right, y up, looking along −z."""
    cv = table_T_camera[:3, :3]
    mj = np.stack([cv[:, 0], -cv[:, 1], -cv[:, 2]], axis=1)
    xyzw = Rotation.from_matrix(mj).as_quat()
    return np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])


def build_render_model(scene: ComposedScene, objects: list[SceneObject], views: NDArray[np.float64],
                       intrinsics: Intrinsics, table_half: float):  # type: ignore[no-untyped-def]
    import mujoco  # offscreen OpenGL chosen before: shards.run_shard, cli.main

    spec = mujoco.MjSpec()
    spec.modelname = "simgrasp_render"
    spec.visual.global_.offwidth = intrinsics.width
    spec.visual.global_.offheight = intrinsics.height
    spec.stat.extent = 1.0
    spec.visual.map.znear = ZNEAR
    spec.visual.map.zfar = ZFAR
    spec.visual.headlight.ambient = [0.45, 0.45, 0.45]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.worldbody.add_light(pos=[0.3, -0.3, 1.5], dir=[-0.2, 0.2, -1.0], diffuse=[0.5, 0.5, 0.5])
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[table_half, table_half, 0.02],
                            pos=[0, 0, -0.02], rgba=[0.62, 0.58, 0.52, 1])
    palette = np.array([[0.85, 0.33, 0.1], [0.0, 0.45, 0.74], [0.47, 0.67, 0.19], [0.49, 0.18, 0.56],
                        [0.93, 0.69, 0.13], [0.3, 0.75, 0.93], [0.64, 0.08, 0.18]])
    for i, (obj, pose) in enumerate(zip(objects, scene.table_T_object)):
        spec.add_mesh(name=f"mesh_{i}", uservert=np.asarray(obj.mesh.vertices).reshape(-1).tolist(),
                      userface=np.asarray(obj.mesh.faces).reshape(-1).tolist())
        xyzw = Rotation.from_matrix(pose[:3, :3]).as_quat()
        body = spec.worldbody.add_body(name=f"object_{i}", pos=pose[:3, 3], quat=[xyzw[3], *xyzw[:3]])
        body.add_geom(name=f"object_{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"mesh_{i}",
                      rgba=[*palette[i % len(palette)], 1.0])
    for j, view in enumerate(views):
        cam = spec.worldbody.add_camera(name=f"view_{j}", pos=view[:3, 3], quat=_mj_camera_quat(view))
        cam.resolution = [intrinsics.width, intrinsics.height]
        cam.sensor_size = [intrinsics.width * 1e-6, intrinsics.height * 1e-6]  # 1 µm pixels
        cam.focal_pixel = [intrinsics.fx, intrinsics.fy]
        # MuJoCo takes the image centre's offset from the principal point (checked against a ray cast)
        cam.principal_pixel = [intrinsics.width / 2 - intrinsics.cx, intrinsics.height / 2 - intrinsics.cy]
    return spec.compile()


def render_views(scene: ComposedScene, objects: list[SceneObject], views: NDArray[np.float64],
                 intrinsics: Intrinsics, table_half: float = 0.3) -> list[Observation]:
    """One Observation per view (table_T_camera (V, 4, 4), OpenCV camera frames)."""
    import mujoco  # offscreen OpenGL chosen before: shards.run_shard, cli.main

    model = build_render_model(scene, objects, views, intrinsics, table_half)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    object_of_geom = np.full(model.ngeom, BACKGROUND, np.int32)
    for i in range(len(objects)):
        object_of_geom[model.geom(f"object_{i}").id] = i + 1
    out = []
    with mujoco.Renderer(model, intrinsics.height, intrinsics.width) as renderer:
        for j in range(len(views)):
            renderer.update_scene(data, camera=f"view_{j}")
            rgb = renderer.render().copy()
            renderer.enable_depth_rendering()
            renderer.update_scene(data, camera=f"view_{j}")
            depth = renderer.render().astype(np.float32)
            renderer.disable_depth_rendering()
            renderer.enable_segmentation_rendering()
            renderer.update_scene(data, camera=f"view_{j}")
            seg = renderer.render()
            renderer.disable_segmentation_rendering()
            geom = seg[..., 0]
            is_geom = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & (geom >= 0)
            label = np.where(is_geom, object_of_geom[np.clip(geom, 0, model.ngeom - 1)], BACKGROUND).astype(np.uint8)
            depth = np.where(is_geom, depth, 0.0).astype(np.float32)
            out.append(Observation(rgb, depth, label))
    return out
