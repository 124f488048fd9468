"""Shared by the benchmarks: a shipped object with N sampled grasps (NMS off by default, so exactly N remain)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from simgrasp.config import Config, NMSConfig, SDFConfig
from simgrasp.demo.run import object_rng
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import ObjectModel, make_object
from simgrasp.objects.shipped import load_shipped, shipped_config
from simgrasp.sampler import sample_grasps


def bench_object(name: str, count: int, seed: int, cache: Path, base: Config | None = None, nms: bool = False
                 ) -> tuple[ObjectModel, Grasps, Config]:
    """The shipped object `name`, `count` sampled grasps on it and the config used.

    nms False (the default): NMS off, exactly `count` grasps; True: the sampler's default NMS, as
    `simgrasp sample` and the demo sample, which may keep fewer."""
    base = base or Config(seed=seed)
    base = dataclasses.replace(base, sdf=SDFConfig(cache_dir=str(cache / "sdf")))
    if not nms:
        base = dataclasses.replace(base, nms=NMSConfig(translation=0.0, rotation_deg=0.0))
    mesh, meta = load_shipped(name)
    cfg = shipped_config(base, meta)
    obj = make_object(mesh, cfg, name=name, mesh_path=str(meta.mesh_path), mass=meta.mass)
    sampled = sample_grasps(obj, cfg, object_rng(seed, name), count=count)
    if not nms and len(sampled.grasps) < count:
        raise SystemExit(f"only {len(sampled.grasps)} grasps could be sampled on {name}")
    return obj, sampled.grasps, cfg
