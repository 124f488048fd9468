"""Shards: the unit of work of `simgrasp generate`, one object (or one object of one scene frame).

A shard runs sampling or loading of its grasps, then the analytic pipeline and the simulation of
a seeded sample of pairs, and writes one HDF5 file. Everything random in it is seeded from the run
seed and the shard's id (`shard_seed`), never from the worker that runs it.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.fileio.digest import file_sha256
from simgrasp.generate.seeds import scene_seed, shard_seed
from simgrasp.generate.spec import GraspNetEntry, LoadedRun, MeshEntry

SHARD_DIR = "shards"
WORK_DIR = ".work"  # shard files being written; renamed into SHARD_DIR once complete
GRASPS_DIR = "grasps"  # sampled grasps, one .npy per object


@dataclass(frozen=True)
class ShardSpec:
    """One shard. id: 'shipped/mug', 'mesh/<stem>' or 'graspnet/scene_0000/kinect/0000/obj_005'."""

    id: str
    kind: str  # shipped | mesh | graspnet
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def file_name(self) -> str:
        return self.id.replace("/", "__") + ".h5"


@dataclass(frozen=True)
class ShardOutput:
    """What a finished shard reports to the driver."""

    id: str
    file: str  # relative to the run directory
    sha256: str
    counts: dict[str, int]
    wall_s: float


def _mesh_shard(i: int, entry: MeshEntry) -> ShardSpec:
    if entry.shipped:
        return ShardSpec(f"shipped/{entry.shipped}", "shipped", dataclasses.asdict(entry))
    return ShardSpec(f"mesh/{i:03d}_{Path(entry.mesh).stem}", "mesh", dataclasses.asdict(entry))


def _graspnet_shards(entry: GraspNetEntry) -> list[ShardSpec]:
    from simgrasp.graspnet.reader import SceneLayout, read_object_list

    shards = []
    for scene in entry.scenes:
        layout = SceneLayout(Path(entry.root), scene, entry.camera)
        ids = read_object_list(layout.object_list)
        keep = [o for o in ids if not entry.objects or o in entry.objects]
        for ann in entry.annotations:
            for obj in keep:
                sid = f"graspnet/scene_{scene:04d}/{entry.camera}/{ann:04d}/obj_{obj:03d}"
                shards.append(ShardSpec(sid, "graspnet", {"root": entry.root, "scene": scene, "ann": ann,
                                                          "camera": entry.camera, "object": obj,
                                                          "mass": entry.mass, "density": entry.density}))
    return shards


def _scene_shards(run: LoadedRun) -> list[ShardSpec]:
    """Per composed scene: its export (images, poses, meshes), then one shard per object."""
    from simgrasp.generate.scenes import scene_names

    shards = []
    for index in range(run.spec.scenes.count):
        names = scene_names(run.spec.scenes, scene_seed(run.spec.seed, index))
        shards.append(ShardSpec(f"scene/scene_{index:04d}", "scene", {"index": index}))
        shards += [ShardSpec(f"scene/scene_{index:04d}/obj_{name}", "scene_object", {"index": index, "target": t})
                   for t, name in enumerate(names)]
    return shards


def plan_shards(run: LoadedRun) -> list[ShardSpec]:
    """Every shard of the run, in a fixed order (the config's)."""
    shards = [_mesh_shard(i, e) for i, e in enumerate(run.spec.objects)]
    shards += _scene_shards(run)
    for entry in run.spec.graspnet:
        shards += _graspnet_shards(entry)
    ids = [s.id for s in shards]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ValueError(f"shard {dup} appears twice in the run")
    return shards


def save_grasps(root: Path, name: str, grasps: Any) -> Path:
    """RUN/grasps/<name>_grasps.npy: a shard's sampled grasps, reusable with `simgrasp pairs --grasps`."""
    from simgrasp.fileio.atomic import atomic_output

    path = root / GRASPS_DIR / f"{name}_grasps.npy"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.save(fh, grasps.array)
    return path


def _shard_config(cfg: Config, seed: int, cores: int) -> Config:
    """The pipeline config of one shard: its own seed, and at most `cores` threads and sim processes."""
    return dataclasses.replace(
        cfg, seed=seed,
        force_closure=dataclasses.replace(cfg.force_closure, threads=cores),
        sim=dataclasses.replace(cfg.sim, workers=cores))


def run_shard(shard: ShardSpec, run_dir: str, canonical: dict[str, Any], cores: int) -> ShardOutput:
    """Run one shard and write RUN/shards/<id>.h5 (through RUN/.work, renamed when complete)."""
    from simgrasp.fileio.mujoco_gl import choose_mujoco_gl

    choose_mujoco_gl()  # a worker's entry (local or Ray): MuJoCo's offscreen OpenGL before mujoco is imported
    from simgrasp.config import config_from_dict
    from simgrasp.grasps.array import load_grasps
    from simgrasp.objects.model import load_mesh, make_object
    from simgrasp.objects.shipped import load_shipped, shipped_config
    from simgrasp.pipeline import run_pairs
    from simgrasp.sampler import sample_grasps
    from simgrasp.sim.run import simulate_file
    from simgrasp.sim.trial import HELD, KNOCKED
    from simgrasp.store.dataset import write_dataset

    start = time.perf_counter()
    root = Path(run_dir)
    seed = shard_seed(int(canonical["seed"]), shard.id)
    cfg = _shard_config(config_from_dict(canonical["pipeline"], "run config (pipeline)"), seed, cores)
    p = shard.params
    scene = None
    views = None
    if shard.kind == "scene":
        return _export_scene_shard(shard, root, canonical, cfg, start)
    if shard.kind == "scene_object":
        from simgrasp.generate.scenes import collision_scene, compose_and_render, scenes_spec

        views = compose_and_render(scenes_spec(canonical), p["index"], int(canonical["seed"]), cfg)
        target = views.objects[p["target"]]
        pose = views.scene.table_T_object[p["target"]]
        cfg = dataclasses.replace(cfg, object=dataclasses.replace(cfg.object, friction=target.friction))
        obj = make_object(target.mesh, cfg, name=target.name, mesh_path=target.name, mass=target.mass,
                          gravity=pose[:3, :3].T @ np.array([0.0, 0.0, -1.0]), world_T_object=pose)
        scene = collision_scene(views, p["target"], cfg)
        # sampled clear of the scene's table and neighbours: every grasp is one the arm can take there
        grasps = sample_grasps(obj, cfg, np.random.default_rng(seed), count=int(canonical["grasps"]["count"]),
                               scene=scene).grasps
        save_grasps(root, shard.file_name[:-3], grasps)
        source = f"generate:{shard.id}"
    elif shard.kind == "graspnet":
        from simgrasp.graspnet.input import graspnet_input

        gn = graspnet_input(p["root"], p["scene"], p["ann"], p["camera"], p["object"], cfg,
                            mass=p["mass"], density=p["density"])
        obj, grasps, scene, source = gn.obj, gn.grasps, gn.scene, gn.source
    else:
        if shard.kind == "shipped":
            mesh, meta = load_shipped(p["shipped"])
            cfg = shipped_config(cfg, meta)  # the object's own friction ...
            name, mesh_path, mass = p["shipped"], str(meta.mesh_path), meta.mass if p["mass"] is None else p["mass"]
        else:
            mesh = load_mesh(p["mesh"], p["scale"], cfg.object.repair)
            name, mesh_path, mass = Path(p["mesh"]).stem, p["mesh"], p["mass"]
        if p["friction"] is not None:  # ... unless the run config gives one
            cfg = dataclasses.replace(cfg, object=dataclasses.replace(cfg.object, friction=p["friction"]))
        obj = make_object(mesh, cfg, name=name, mesh_path=mesh_path, scale=p["scale"], mass=mass,
                          density=p["density"])
        if p["grasps"]:
            grasps = load_grasps(p["grasps"], cfg.gripper.max_width)
        else:
            count = int(canonical["grasps"]["count"])
            grasps = sample_grasps(obj, cfg, np.random.default_rng(seed), count=count).grasps
            save_grasps(root, name, grasps)
        source = f"generate:{shard.id}"
    work = root / WORK_DIR / shard.file_name
    final = root / SHARD_DIR / shard.file_name
    final.parent.mkdir(parents=True, exist_ok=True)
    work.parent.mkdir(parents=True, exist_ok=True)
    counts: dict[str, int] = {"grasps_in": len(grasps)}
    if len(grasps) >= 2:
        result = run_pairs(obj, grasps, cfg, scene=scene)
        try:  # a shard that fails here (a full disk, ...) leaves no half-made file in RUN/.work
            write_dataset(work, result, cfg, source=source)
            if views is not None:
                from simgrasp.generate.scenes import write_cameras, write_scene

                gc = result.grasp_contacts
                write_cameras(str(work), views, p["target"], result.grasps, gc.points, gc.ok)
                write_scene(str(work), views, p["target"])
            counts.update({k: int(result.stats[k]) for k in ("grasps_after_nms", "fc_input", "fc_passed")})
            trials = int(canonical["simulate"]["trials"])
            if trials > 0 and len(result.pairs):
                summary = simulate_file(work, cfg, str(trials), progress=False)
                done = summary.outcome[summary.selected]
                counts.update(sim_run=int(len(done)), sim_held=int((done == HELD).sum()),
                              sim_knocked=int((done == KNOCKED).sum()))
            digest = file_sha256(work)  # before the rename, the shard's last step: a complete file is reported
            os.replace(work, final)
        except BaseException as exc:
            work.unlink(missing_ok=True)
            from simgrasp.fileio.atomic import environment_fault

            fault = environment_fault(exc)
            if fault is not None and not isinstance(exc, InputError):  # write_cameras, write_scene, the rename
                raise InputError(final, f"cannot write it: {fault}") from None
            raise
    else:  # nothing to pair: a finished shard without a file
        return ShardOutput(shard.id, "", "", counts, time.perf_counter() - start)
    return ShardOutput(shard.id, str(final.relative_to(root)), digest, counts, time.perf_counter() - start)


def _export_scene_shard(shard: ShardSpec, root: Path, canonical: dict[str, Any], cfg: Config,
                        start: float) -> ShardOutput:
    """A composed scene's GraspNet-1B export under RUN/graspnet, and RUN/scenes/scene_NNNN.json."""
    import json

    from simgrasp.fileio.atomic import atomic_output
    from simgrasp.generate.export import export_scene
    from simgrasp.generate.scenes import compose_and_render, scenes_spec

    index = int(shard.params["index"])
    views = compose_and_render(scenes_spec(canonical), index, int(canonical["seed"]), cfg)
    exported = export_scene(root / "graspnet", index, views.scene, views.objects, views.views, views.intrinsics,
                            views.observations)
    summary = root / "scenes" / f"scene_{index:04d}.json"
    summary.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(summary) as tmp:
        tmp.write_text(json.dumps({
            "names": list(views.scene.names), "object_ids": list(exported.object_ids), "seed": views.scene.seed,
            "table_T_object": views.scene.table_T_object.tolist(), "table_T_camera": views.views.tolist(),
            "intrinsics": views.intrinsics.K.tolist(), "image_size": [views.intrinsics.width, views.intrinsics.height],
            "graspnet_scene": str(exported.scene_dir.relative_to(root)), "attempts": views.scene.attempts,
        }, indent=1))
    counts = {"objects": len(views.scene.names), "views": len(views.views)}
    return ShardOutput(shard.id, str(summary.relative_to(root)), file_sha256(summary), counts,
                       time.perf_counter() - start)
