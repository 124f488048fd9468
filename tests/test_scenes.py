"""Composed cluttered scenes: at rest, rendered truthfully, exported in GraspNet-1B's layout."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh
from conftest import grasp_row

from simgrasp.config import CoACDConfig, Config, SDFConfig
from simgrasp.generate.cameras import KINECT_AZURE, REALSENSE_D435, hemisphere_views
from simgrasp.generate.compose import (
    SceneSettings,
    build_drop_model,
    compose_scene,
    on_table,
    read_poses,
    scene_object,
)
from simgrasp.generate.export import export_scene
from simgrasp.generate.render import render_views
from simgrasp.generate.scenes import SceneViews, grasps_in_camera
from simgrasp.graspnet.labels import invert_rigid
from simgrasp.graspnet.reader import SceneLayout, read_annotation, read_object_list, read_table_T_camera
from simgrasp.grasps.array import Grasps

NAMES = ["box", "can", "mug"]
SEED = 11


@pytest.fixture(scope="module")
def cfg(tmp_path_factory) -> Config:
    cache = tmp_path_factory.mktemp("cache")
    return Config(sdf=SDFConfig(cache_dir=str(cache / "sdf")), coacd=CoACDConfig(cache_dir=str(cache / "coacd")))


@pytest.fixture(scope="module")
def composed(cfg):
    return compose_scene(NAMES, cfg, SEED), [scene_object(n, cfg) for n in NAMES]


def test_the_same_seed_gives_the_same_scene_bit_for_bit(cfg, composed):
    scene, _ = composed
    again = compose_scene(NAMES, cfg, SEED)
    assert again.table_T_object.tobytes() == scene.table_T_object.tobytes()
    other = compose_scene(NAMES, cfg, SEED + 1)
    assert not np.allclose(other.table_T_object, scene.table_T_object)


def test_a_composed_scene_is_at_rest_on_the_table(composed):
    scene, objects = composed
    settings = SceneSettings()
    assert on_table(objects, scene.table_T_object, settings)
    model = build_drop_model(objects, settings)
    data = mujoco.MjData(model)
    for i, pose in enumerate(scene.table_T_object):
        adr = model.joint(f"object_{i}").qposadr[0]
        w = trimesh.transformations.quaternion_from_matrix(pose)  # (w, x, y, z)
        data.qpos[adr:adr + 7] = [*pose[:3, 3], *w]
    mujoco.mj_forward(model, data)
    deepest = min((data.contact[c].dist for c in range(data.ncon)), default=0.0)
    assert deepest > -0.002  # no two objects (or an object and the table) interpenetrate beyond 2 mm
    start = [o.mesh.vertices @ p[:3, :3].T + p[:3, 3] for o, p in zip(objects, scene.table_T_object)]
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    end_poses = read_poses(model, data, len(objects))
    for o, before, pose in zip(objects, start, end_poses):
        after = o.mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
        assert np.max(np.linalg.norm(after - before, axis=1)) < 1e-3, o.name
        assert after[:, 2].min() > -0.002  # on the table, not through it


def posed_scene_mesh(scene, objects):
    meshes = []
    for obj, pose in zip(objects, scene.table_T_object):
        m = obj.mesh.copy()
        m.apply_transform(pose)
        meshes.append(m)
    table = trimesh.creation.box((0.6, 0.6, 0.04))
    table.apply_translation([0, 0, -0.02])
    labels = np.concatenate([np.full(len(m.faces), i + 1) for i, m in enumerate(meshes)] + [np.zeros(len(table.faces))])
    return trimesh.util.concatenate(meshes + [table]), labels.astype(int)


@pytest.mark.parametrize("sensor", [REALSENSE_D435, KINECT_AZURE])
def test_rendered_depth_and_labels_agree_with_a_ray_cast(composed, sensor):
    scene, objects = composed
    intrinsics = sensor.scaled(0.25)
    views = hemisphere_views(2, 0.6, (40.0, 70.0), np.random.default_rng(0))
    observations = render_views(scene, objects, views, intrinsics)
    mesh, face_label = posed_scene_mesh(scene, objects)
    caster = trimesh.ray.ray_triangle.RayMeshIntersector(mesh)
    rng = np.random.default_rng(1)
    for view, obs in zip(views, observations):
        assert obs.depth.dtype == np.float32 and obs.rgb.shape == (intrinsics.height, intrinsics.width, 3)
        u = rng.integers(0, intrinsics.width, 300)
        v = rng.integers(0, intrinsics.height, 300)
        rays = np.stack([(u + 0.5 - intrinsics.cx) / intrinsics.fx, (v + 0.5 - intrinsics.cy) / intrinsics.fy,
                         np.ones(len(u))], axis=1) @ view[:3, :3].T
        hits, ray, tri = caster.intersects_location(np.repeat(view[None, :3, 3], len(u), 0), rays, multiple_hits=False)
        depth = np.zeros(len(u))
        label = np.zeros(len(u), int)
        depth[ray] = ((hits - view[:3, 3]) @ view[:3, :3])[:, 2]
        label[ray] = face_label[tri]
        both = (depth > 0) & (obs.depth[v, u] > 0)
        assert both.sum() > 100 and np.count_nonzero(label) > 10
        assert np.max(np.abs(obs.depth[v, u][both] - depth[both])) < 0.002
        assert np.array_equal(obs.label[v, u], label)


def test_a_grasp_in_a_camera_frame_and_back_is_the_original():
    grasps = Grasps(np.stack([grasp_row([0.01, 0.02, 0.03], [1, 0, 0], [0, 1, 0], 0.05),
                              grasp_row([0.0, -0.01, 0.05], [0, 0, -1], [1, 0, 0], 0.04)]))
    view = hemisphere_views(1, 0.6, (50.0, 50.0), np.random.default_rng(3))[0]
    table_T_object = np.eye(4)
    table_T_object[:3, 3] = [0.05, -0.02, 0.0]
    camera_T_object = invert_rigid(view) @ table_T_object
    in_camera = Grasps(grasps_in_camera(grasps, camera_T_object))
    back = grasps_in_camera(in_camera, invert_rigid(camera_T_object))
    assert np.allclose(back, grasps.array, atol=1e-12)
    assert not np.allclose(in_camera.translations, grasps.translations)


def test_the_export_reads_back_through_the_graspnet_reader(composed, tmp_path):
    scene, objects = composed
    intrinsics = REALSENSE_D435.scaled(0.25)
    views = hemisphere_views(3, 0.6, (40.0, 70.0), np.random.default_rng(4))
    exported = export_scene(tmp_path, 0, scene, objects, views, intrinsics, render_views(scene, objects, views, intrinsics))
    layout = SceneLayout(tmp_path, 0, "realsense")
    assert read_object_list(layout.object_list) == exported.object_ids
    for v, view in enumerate(views):
        table_T_camera = read_table_T_camera(layout, v)
        assert np.allclose(table_T_camera, view, atol=1e-9)
        annotated = read_annotation(layout.annotation(v))
        assert [a.object_id for a in annotated] == list(exported.object_ids)
        for a, pose in zip(annotated, scene.table_T_object):
            assert np.allclose(table_T_camera @ a.camera_T_object, pose, atol=1e-7)
    from PIL import Image

    label = np.asarray(Image.open(layout.camera_dir / "label" / "0000.png"))
    assert set(np.unique(label)) <= {0, *[i + 1 for i in exported.object_ids]}
    assert np.asarray(Image.open(layout.camera_dir / "depth" / "0000.png")).max() > 300  # mm
    assert (tmp_path / "models" / f"{exported.object_ids[0]:03d}" / "nontextured.ply").is_file()


def test_generate_runs_a_composed_scene_end_to_end(tmp_path, cfg):
    import json

    import h5py
    import yaml

    from simgrasp.cli import main
    from simgrasp.store.run import open_run

    spec = {"seed": 2, "config": {"sdf": {"cache_dir": cfg.sdf.cache_dir}, "coacd": {"cache_dir": cfg.coacd.cache_dir}},
            "scenes": {"count": 1, "objects": 2, "names": ["mug", "can"], "views": 2, "image_scale": 0.25},
            "grasps": {"count": 8}, "simulate": {"trials": 1}, "executor": {"workers": 1}}
    config = tmp_path / "run.yaml"
    config.write_text(yaml.safe_dump(spec))
    out = tmp_path / "run"
    assert main(["generate", str(config), "--out", str(out), "--no-progress"]) == 0
    shards = list(open_run(out))
    assert sorted(s.object_name for s in shards) == ["can", "mug"]
    for shard in shards:
        with h5py.File(shard.path) as h5:
            n = len(h5["grasps"])
            assert h5["cameras/view_1/grasps"].shape == (n, 17)
            assert h5["cameras/view_0/contact_visible"].shape == (n, 2)
            assert h5["cameras/view_0/intrinsics"].shape == (3, 3)
            assert "collision_grasps_scene" in h5["stats"].attrs
            # sampled clear of the table it rests on and of its neighbours
            assert h5["stats"].attrs["collision_grasps_table"] == h5["stats"].attrs["collision_grasps_scene"] == 0
            world = h5["object/world_T_object"][()]
        assert abs(np.linalg.det(world[:3, :3]) - 1) < 1e-9
        # the grasps in a camera frame are /grasps moved by camera_T_object
        with h5py.File(shard.path) as h5:
            view = h5["cameras/view_0/table_T_camera"][()]
            in_camera = h5["cameras/view_0/grasps"][()]
        expected = grasps_in_camera(Grasps(shard.grasps), invert_rigid(view) @ world)
        assert np.allclose(in_camera, expected)
        # the file holds its composed scene, for `simgrasp sim` among its neighbours
        composed = json.loads((out / "scenes" / "scene_0000.json").read_text())
        with h5py.File(shard.path) as h5:
            assert h5["scene"].attrs["names"].split(",") == composed["names"]
            assert np.array_equal(h5["scene/table_T_object"][()], np.asarray(composed["table_T_object"]))
            target = int(h5["scene"].attrs["target"])
            assert composed["names"][target] == shard.object_name
            assert sorted(k for k in h5["scene"] if k.startswith("object_")) == [
                f"object_{i}" for i in range(len(composed["names"])) if i != target]
    assert (out / "graspnet" / "scenes" / "scene_0000" / "realsense" / "rgb" / "0001.png").is_file()



def scene_object_file(tmp_path, cfg, composed, target: int, context: str, collision: bool = True):
    """A dataset file of one object of the composed scene, as a scene shard writes it: the object at
    its settled pose (world = table frame) and /scene, with two grasps (no pair needs to pass)."""
    import dataclasses

    from simgrasp.generate.scenes import SceneViews, write_scene
    from simgrasp.objects.model import make_object
    from simgrasp.pipeline import run_pairs
    from simgrasp.store.dataset import write_dataset

    scene, objects = composed
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, scene_context=context, workers=1),
                              collision=dataclasses.replace(cfg.collision, enabled=collision))
    pose = scene.table_T_object[target]
    obj = make_object(objects[target].mesh, cfg, name=objects[target].name, mass=objects[target].mass,
                      gravity=pose[:3, :3].T @ np.array([0.0, 0.0, -1.0]), world_T_object=pose)
    grasps = Grasps(np.stack([grasp_row([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.05),
                              grasp_row([0, 0, 0.01], [0, 1, 0], [1, 0, 0], 0.05)]))
    path = tmp_path / f"{objects[target].name}_{context}_{collision}.h5"
    write_dataset(path, run_pairs(obj, grasps, cfg), cfg, source="test")
    write_scene(str(path), SceneViews(scene, objects, np.zeros((0, 4, 4)), REALSENSE_D435, []), target)
    return path, cfg


@pytest.mark.parametrize("target", [0, 2])
def test_a_scene_objects_trial_model_holds_its_neighbours_at_their_settled_poses(tmp_path, cfg, composed, target):
    """sim.scene_context neighbours: the compiled trial model holds every other object of the composed
    scene at its settled pose relative to the target (1e-6), on the scene's table top; target: none."""
    from simgrasp.gripper.geometry import gripper_for
    from simgrasp.sim.run import read_sim_input, trial_scene

    scene, objects = composed
    path, with_cfg = scene_object_file(tmp_path, cfg, composed, target, "neighbours")
    inp = read_sim_input(path, with_cfg)
    gripper = gripper_for(with_cfg.gripper.model, with_cfg.gripper.max_width)
    model, index = trial_scene(inp, gripper, with_cfg)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    table_T_object = scene.table_T_object
    # the trial's world: the target's settled rotation at the origin, so gravity is the table's −z
    assert np.allclose(inp.world_T_object[:3, :3], table_T_object[target][:3, :3], rtol=0.0, atol=1e-12)
    assert np.allclose(inp.world_T_object[:3, 3], 0.0)
    others = [i for i in range(len(objects)) if i != target]
    assert len(index.neighbour_bodies) == len(others) == 2
    for body, i in zip(index.neighbour_bodies, others):
        offset = table_T_object[i][:3, 3] - table_T_object[target][:3, 3]
        assert np.allclose(data.xpos[body], offset, rtol=0.0, atol=1e-6), objects[i].name
        assert np.allclose(data.xmat[body].reshape(3, 3), table_T_object[i][:3, :3], rtol=0.0, atol=1e-6)
        assert model.body_mass[body] == pytest.approx(objects[i].mass)
    assert index.table_geom >= 0
    assert model.geom_pos[index.table_geom][2] == pytest.approx(-table_T_object[target][2, 3], abs=1e-9)
    # the same file with the target alone: no neighbour in the model
    alone_path, alone_cfg = scene_object_file(tmp_path, cfg, composed, target, "target")
    inp_alone = read_sim_input(alone_path, alone_cfg)
    assert inp_alone.scene is None
    model_alone, index_alone = trial_scene(inp_alone, gripper, alone_cfg)
    assert len(index_alone.neighbour_bodies) == 0
    assert not any(model_alone.body(b).name.startswith("neighbour") for b in range(model_alone.nbody))
    assert model_alone.nbody == model.nbody - len(others)


def test_neighbours_refuse_a_file_whose_grasps_ignored_the_scene(tmp_path, cfg, composed):
    import dataclasses

    from simgrasp.errors import InputError
    from simgrasp.sim.run import simulate_file

    path, made_with = scene_object_file(tmp_path, cfg, composed, 1, "target", collision=False)
    neighbours = dataclasses.replace(made_with, sim=dataclasses.replace(made_with.sim, scene_context="neighbours"),
                                     collision=dataclasses.replace(made_with.collision, enabled=True))
    with pytest.raises(InputError, match="not pruned against its scene"):
        simulate_file(path, neighbours, progress=False)


def test_a_scene_objects_grasps_are_pruned_against_its_table_by_default(cfg, composed):
    """The scene's table is checked whatever object.table says (that key adds a table for a lone
    object): a grasp whose fingers start below the table top is rejected by the TABLE rule."""
    from simgrasp.collision.rules import Rule
    from simgrasp.generate.scenes import collision_scene
    from simgrasp.objects.model import make_object
    from simgrasp.pipeline import run_pairs

    scene, objects = composed
    assert not cfg.object.table
    sv = SceneViews(scene, objects, np.zeros((0, 4, 4)), REALSENSE_D435, [])
    for target, body in enumerate(objects):
        pose = scene.table_T_object[target]
        obj = make_object(body.mesh, cfg, name=body.name, mass=body.mass,
                          gravity=pose[:3, :3].T @ np.array([0.0, 0.0, -1.0]), world_T_object=pose)
        # two side grasps on the object's near end, approaching along a horizontal table axis (the
        # fingertips 1.5 cm over the object) and closing across its narrower horizontal extent, so the
        # fingers' height is along the table's z (±1 cm): one 4 mm above the object's lowest point,
        # whose fingers reach into the table, one 4.5 cm up (apart by more than NMS's 3 cm)
        table_T_vertices = body.mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
        low, high = table_T_vertices.min(axis=0), table_T_vertices.max(axis=0)
        closing = int(np.argmin((high - low)[:2]))
        approach = 1 - closing
        width = min(0.095, high[closing] - low[closing] + 0.01)
        rows = []
        for height in (0.004, 0.045):
            centre = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, low[2] + height])
            centre[approach] = low[approach] + 0.015
            rows.append(grasp_row(pose[:3, :3].T @ (centre - pose[:3, 3]), pose[:3, :3].T @ np.eye(3)[approach],
                                  pose[:3, :3].T @ np.eye(3)[closing], width))
        result = run_pairs(obj, Grasps(np.stack(rows)), cfg, scene=collision_scene(sv, target, cfg))
        status = result.collision.grasp_status
        assert status[0] == Rule.TABLE, (body.name, Rule(status[0]).name)
        assert status[1] != Rule.TABLE, body.name
