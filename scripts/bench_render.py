"""Cost of composing and rendering scenes: seconds per composed scene and per rendered frame.

    python scripts/bench_render.py [--scenes 3] [--views 4]

Baseline in the same run: the analytic ray cast (trimesh, no embree) of the same depth image at a
quarter of the pixels, the way a depth image would be made without a renderer.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

from simgrasp.fileio.mujoco_gl import choose_mujoco_gl

choose_mujoco_gl()  # an entry point: offscreen OpenGL before anything imports mujoco

from simgrasp.config import Config  # noqa: E402
from simgrasp.generate.cameras import REALSENSE_D435, hemisphere_views  # noqa: E402
from simgrasp.generate.compose import compose_scene, scene_object  # noqa: E402
from simgrasp.generate.render import render_views  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--views", type=int, default=4)
    args = parser.parse_args()
    cfg = Config()
    names = ["mug", "can", "box", "banana"]
    objects = [scene_object(n, cfg) for n in names]
    compose_times, scenes = [], []
    for seed in range(args.scenes):
        t = time.perf_counter()
        scenes.append(compose_scene(names, cfg, seed))
        compose_times.append(time.perf_counter() - t)
    print(f"compose: {np.mean(compose_times):.2f} s per scene of {len(names)} objects "
          f"(draws {[s.attempts for s in scenes]})")
    for scale in (0.5, 1.0):
        intrinsics = REALSENSE_D435.scaled(scale)
        views = hemisphere_views(args.views, 0.6, (35.0, 70.0), np.random.default_rng(0))
        render_views(scenes[0], objects, views[:1], intrinsics)  # context and shaders, once
        t = time.perf_counter()
        for scene in scenes:
            render_views(scene, objects, views, intrinsics)
        per_frame = (time.perf_counter() - t) / (len(scenes) * args.views)
        print(f"render {intrinsics.width}x{intrinsics.height}: {per_frame * 1000:.0f} ms per frame "
              "(RGB + depth + segmentation, model build included)")
    intrinsics = REALSENSE_D435.scaled(0.25)
    meshes = []
    for obj, pose in zip(objects, scenes[0].table_T_object):
        m = obj.mesh.copy()
        m.apply_transform(pose)
        meshes.append(m)
    caster = trimesh.ray.ray_triangle.RayMeshIntersector(trimesh.util.concatenate(meshes))
    view = hemisphere_views(1, 0.6, (50.0, 50.0), np.random.default_rng(0))[0]
    u, v = np.meshgrid(np.arange(intrinsics.width) + 0.5, np.arange(intrinsics.height) + 0.5)
    rays = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones_like(u)],
                    axis=-1).reshape(-1, 3) @ view[:3, :3].T
    t = time.perf_counter()
    caster.intersects_location(np.repeat(view[None, :3, 3], len(rays), 0), rays, multiple_hits=False)
    print(f"baseline ray cast {intrinsics.width}x{intrinsics.height} depth: {(time.perf_counter() - t) * 1000:.0f} ms "
          "per frame")


if __name__ == "__main__":
    main()
