"""The run config of `simgrasp generate`: what to make a dataset of, and how.

A YAML mapping, every key checked (an unknown key or a wrong type is an InputError naming it):

    seed: 0                       # the run seed; each shard's seed derives from it and the shard's id
    config: {}                    # pipeline config: a mapping of overrides, or the path of a config YAML
    objects:                      # shipped objects by name, and mesh files
      - shipped: mug
      - mesh: parts/bracket.obj   # relative paths are relative to the run config's folder
        mass: 0.12                # or density: 2700 (kg/m^3); neither: config object.density
        friction: 0.5             # mu; absent: a shipped object's own, else config object.friction
        scale: 1.0
        grasps: parts/bracket_grasps.npy   # an (N, 17) array; absent: the built-in sampler
    scenes:                       # composed cluttered scenes of shipped objects, rendered
      count: 0
      objects: 4
      views: 4
      camera: realsense           # kinect | realsense intrinsics
    graspnet:                     # GraspNet-1B frames: every object of each (scene, annotation)
      - root: /data/graspnet
        scenes: [0, 1]
        annotations: [0]
        camera: kinect
        objects: []               # object ids to keep; empty: every object of the frame
        density: 600
    grasps:
      count: 100                  # sampled grasps per object (after NMS)
    simulate:
      trials: 16                  # MuJoCo trials per shard, a balanced seeded sample; 0: none
    executor:
      kind: local                 # local | ray
      workers: 0                  # local processes; 0: one per core
      address: ""                 # ray: the cluster (else RAY_ADDRESS, else a local ray.init())
      retries: 1                  # further attempts for a shard that raised or whose worker died
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from simgrasp.config import (MAX_DENSITY, MAX_FRICTION, MAX_MASS, Config, config_from_dict, load_config, setting,
                             typed_from_mapping)
from simgrasp.errors import InputError
from simgrasp.fileio.yaml_mapping import read_yaml_mapping


def _mass(doc: str) -> Any:
    return setting(None, unit="kg", gt=0, le=MAX_MASS, doc=doc)


def _density(doc: str) -> Any:
    return setting(None, unit="kg/m^3", gt=0, le=MAX_DENSITY, doc=doc)


@dataclass(frozen=True)
class MeshEntry:
    mesh: str | None = None  # a mesh file; exactly one of mesh and shipped
    shipped: str | None = None  # a shipped object's name
    mass: float | None = _mass("the object's mass; absent: from its density (a shipped object: its own mass)")
    density: float | None = _density("absent: config object.density; not with mass")
    scale: float = setting(1.0, gt=0, doc="the mesh's vertices are multiplied by this")
    grasps: str | None = None  # (N, 17) .npy in the mesh frame; absent: the built-in sampler
    friction: float | None = setting(None, gt=0, le=MAX_FRICTION,
                                     doc="Coulomb mu; absent: a shipped object's own, else config object.friction")


@dataclass(frozen=True)
class GraspNetEntry:
    root: str | None = None
    scenes: tuple[int, ...] = ()
    annotations: tuple[int, ...] = (0,)
    camera: Literal["kinect", "realsense"] = "kinect"
    objects: tuple[int, ...] = ()
    mass: float | None = _mass("each object's mass; absent: from its density")
    density: float | None = _density("absent: config object.density; not with mass")


@dataclass(frozen=True)
class GraspsSpec:
    count: int = 100


@dataclass(frozen=True)
class SimulateSpec:
    trials: int = 16


@dataclass(frozen=True)
class ExecutorSpec:
    kind: Literal["local", "ray"] = "local"
    workers: int = 0
    address: str = ""
    retries: int = 1


@dataclass(frozen=True)
class ScenesSpec:
    """Composed cluttered scenes (docs/generate.md)."""

    count: int = 0  # composed scenes
    objects: int = 4  # objects per scene, drawn from `names`
    names: tuple[str, ...] = ()  # the shipped objects to draw from; empty: all
    views: int = 4  # cameras on the hemisphere
    camera: Literal["kinect", "realsense"] = "realsense"
    image_scale: float = 0.5  # render at this fraction of the sensor's 1280 x 720
    radius: float = 0.6  # m, camera distance from the table centre
    elevation_deg: tuple[float, float] = (35.0, 70.0)  # degrees above the table


@dataclass(frozen=True)
class RunSpec:
    seed: int = 0
    config: Any = field(default_factory=dict)
    objects: tuple[MeshEntry, ...] = ()
    graspnet: tuple[GraspNetEntry, ...] = ()
    scenes: ScenesSpec = field(default_factory=ScenesSpec)
    grasps: GraspsSpec = field(default_factory=GraspsSpec)
    simulate: SimulateSpec = field(default_factory=SimulateSpec)
    executor: ExecutorSpec = field(default_factory=ExecutorSpec)


@dataclass(frozen=True)
class LoadedRun:
    """The checked run config, the pipeline config it names, and its canonical form and hash."""

    spec: RunSpec
    pipeline: Config
    canonical: dict[str, Any]  # what the manifest stores and `--resume` compares
    sha256: str
    source: Path


def _int_list(value: Any, where: str, source: str) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        return (value,)
    if not isinstance(value, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        raise InputError(source, f"'{where}' must be an integer or a list of integers")
    return tuple(value)


def _entries(data: Any, cls: type, key: str, source: str) -> tuple[Any, ...]:
    if data is None:
        return ()
    if not isinstance(data, list):
        raise InputError(source, f"'{key}' must be a list")
    out = []
    for i, item in enumerate(data):
        where = f"{key}[{i}]"
        if not isinstance(item, dict):
            raise InputError(source, f"'{where}' must be a mapping")
        item = dict(item)
        for name in ("scenes", "annotations", "objects"):
            if name in item and cls is GraspNetEntry:
                item[name] = list(_int_list(item[name], f"{where}.{name}", source))
        out.append(typed_from_mapping(cls, item, source, where))
    return tuple(out)


def _resolve(path: str, base: Path) -> str:
    p = Path(path).expanduser()
    return str(p if p.is_absolute() else (base / p).resolve())


def _pipeline_config(value: Any, base: Path, source: str) -> tuple[Config, Any]:
    if isinstance(value, str):
        path = Path(_resolve(value, base))
        return load_config(path), str(path)
    if isinstance(value, dict):
        return config_from_dict(value, f"{source} (config)"), value
    raise InputError(source, "'config' must be a mapping of pipeline settings or the path of a config YAML")


def _check_physical(entry: MeshEntry | GraspNetEntry, where: str, source: str) -> None:
    """Mass or density, not both. (A given mass in (0, MAX_MASS] kg, density in (0, MAX_DENSITY] kg/m^3 and
    friction in (0, MAX_FRICTION] are the fields' bounds, checked as typed_from_mapping reads the entry, as
    `objects.model.check_mass_density` checks them when the shard starts.)"""
    if entry.mass is not None and entry.density is not None:
        raise InputError(source, f"'{where}': give mass or density, not both")


def check_entries(spec: RunSpec, source: str) -> None:
    """Every input exists before any work: shipped names, mesh files, grasp files, GraspNet roots;
    the run seed and every object's mass, density and friction within their limits."""
    from simgrasp.objects.shipped import shipped_objects

    if spec.seed < 0:  # typed_from_mapping refused a seed that is not an integer
        raise InputError(source, f"'seed' must be a non-negative integer, got {spec.seed}")
    shipped = None
    for i, entry in enumerate(spec.objects):
        where = f"objects[{i}]"
        if bool(entry.mesh) == bool(entry.shipped):
            raise InputError(source, f"'{where}' needs exactly one of 'mesh' or 'shipped'")
        if entry.shipped:
            shipped = shipped_objects() if shipped is None else shipped
            if entry.shipped not in shipped:
                raise InputError(source, f"'{where}.shipped': unknown object '{entry.shipped}' "
                                 f"(shipped: {', '.join(shipped)})")
        elif not Path(entry.mesh).is_file():
            raise InputError(entry.mesh, f"mesh file not found ({source}: '{where}.mesh')")
        if entry.grasps and not Path(entry.grasps).is_file():
            raise InputError(entry.grasps, f"grasp file not found ({source}: '{where}.grasps')")
        _check_physical(entry, where, source)
    for i, entry in enumerate(spec.graspnet):
        where = f"graspnet[{i}]"
        if not entry.root or not Path(entry.root).is_dir():
            raise InputError(entry.root or source, f"GraspNet-1B root not found ({source}: '{where}.root')")
        if not entry.scenes:
            raise InputError(source, f"'{where}.scenes' must list at least one scene")
        _check_physical(entry, where, source)
    if not spec.objects and not spec.graspnet and spec.scenes.count == 0:
        raise InputError(source, "the run names no input: add 'objects', 'graspnet' or 'scenes'")
    sc = spec.scenes
    if sc.count < 0 or sc.objects < 1 or sc.views < 1 or not sc.image_scale > 0 or not sc.radius > 0:
        raise InputError(source, "'scenes': count >= 0, objects >= 1, views >= 1, image_scale and radius > 0")
    if sc.names:
        shipped = shipped_objects() if shipped is None else shipped
        unknown = [n for n in sc.names if n not in shipped]
        if unknown:
            raise InputError(source, f"'scenes.names': unknown object '{unknown[0]}' (shipped: {', '.join(shipped)})")
    if spec.grasps.count <= 0:
        raise InputError(source, f"'grasps.count' must be > 0, got {spec.grasps.count}")
    if spec.simulate.trials < 0:
        raise InputError(source, f"'simulate.trials' must be >= 0, got {spec.simulate.trials}")
    if spec.executor.workers < 0 or spec.executor.retries < 0:
        raise InputError(source, "'executor.workers' and 'executor.retries' must be >= 0")


def load_run(path: str | Path, pipeline_config: str | Path | None = None) -> LoadedRun:
    """Read and check a run config; paths in it become absolute, relative to its folder.
    pipeline_config (`generate --config`): a pipeline config YAML in place of the run config's
    `config` entry."""
    path = Path(path)
    data = read_yaml_mapping(path, "run config", "run config not found")
    if pipeline_config is not None:
        data = {**data, "config": str(Path(pipeline_config).resolve())}
    return run_from_mapping(data, path)


def run_from_mapping(data: dict[str, Any], path: Path) -> LoadedRun:
    """Check a run config given as a mapping; `path` names it in errors and anchors relative paths."""
    source = str(path)
    base = path.resolve().parent
    known = {f.name for f in dataclasses.fields(RunSpec)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(source, f"unknown run config key '{unknown[0]}'")
    pipeline, config_value = _pipeline_config(data.get("config", {}), base, source)
    objects = _entries(data.get("objects"), MeshEntry, "objects", source)
    objects = tuple(dataclasses.replace(o, mesh=_resolve(o.mesh, base) if o.mesh else None,
                                        grasps=_resolve(o.grasps, base) if o.grasps else None) for o in objects)
    graspnet = tuple(dataclasses.replace(g, root=_resolve(g.root, base) if g.root else None)
                     for g in _entries(data.get("graspnet"), GraspNetEntry, "graspnet", source))
    rest = {k: v for k, v in data.items() if k in ("seed", "scenes", "grasps", "simulate", "executor")}
    for key in ("scenes", "grasps", "simulate", "executor"):
        if key in rest and not isinstance(rest[key], dict):
            raise InputError(source, f"'{key}' must be a mapping")
    spec = typed_from_mapping(RunSpec, rest, source)
    spec = dataclasses.replace(spec, config=config_value, objects=objects, graspnet=graspnet)
    check_entries(spec, source)
    canonical = {
        "seed": spec.seed,
        "pipeline": pipeline.to_dict(),
        "objects": [dataclasses.asdict(o) for o in spec.objects],
        "graspnet": [{**dataclasses.asdict(g), "scenes": list(g.scenes), "annotations": list(g.annotations),
                      "objects": list(g.objects)} for g in spec.graspnet],
        "scenes": {**dataclasses.asdict(spec.scenes), "names": list(spec.scenes.names),
                   "elevation_deg": list(spec.scenes.elevation_deg)},
        "grasps": dataclasses.asdict(spec.grasps),
        "simulate": dataclasses.asdict(spec.simulate),
    }  # the executor is not part of the dataset: the same run on another executor gives the same arrays
    digest = hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()
    return LoadedRun(spec, pipeline, canonical, digest, Path(path))


def changed_keys(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two canonical run configs."""
    keys = sorted(set(old) | set(new))
    out: list[str] = []
    for key in keys:
        where = f"{prefix}{key}"
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += changed_keys(a, b, where + ".")
        elif a != b:
            out.append(where)
    return out
