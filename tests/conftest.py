"""Shared fixtures: small meshes and grasps generated in the test, configs with a private SDF cache."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import h5py
import numpy as np
import pytest
import trimesh
import yaml

from simgrasp.fileio.mujoco_gl import choose_mujoco_gl

choose_mujoco_gl()  # the test session is an entry point, as `simgrasp.cli.main` is: before any test imports mujoco

from simgrasp.config import CoACDConfig, Config, SDFConfig, SimConfig  # noqa: E402
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.store.dataset import write_dataset

MU = 0.35
FMAX = 60.0
K = 10.0
G = 9.81


def load_script(name: str) -> ModuleType:
    """scripts/<name>.py imported as a module `name` (the scripts are not a package)."""
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def critical_mass(mu: float = MU, fmax: float = FMAX, k: float = K) -> float:
    """Four horizontal-normal contacts, each pressing with at most F = fmax, carry at most μ·F each
    vertically (the force limit "normal": 0 ≤ f_n ≤ F, friction on top)."""
    return 4 * fmax * mu / (k * G)


@pytest.fixture
def cfg(tmp_path) -> Config:
    return dataclasses.replace(Config(), sdf=SDFConfig(spacing=0.002, padding=0.02, cache_dir=str(tmp_path / "sdf")))


def grasp_row(t, x, y, width, depth=0.02, score=1.0) -> np.ndarray:
    x = np.asarray(x, float) / np.linalg.norm(x)
    y = np.asarray(y, float) / np.linalg.norm(y)
    rot = np.stack([x, y, np.cross(x, y)], axis=1)
    return Grasps.from_rows(np.array([score]), np.array([width]), np.array([depth]), rot[None], np.asarray(t, float)[None]).array[0]


@pytest.fixture
def tall_box() -> trimesh.Trimesh:
    """6 x 6 x 20 cm box centred at the origin."""
    return trimesh.creation.box(extents=(0.06, 0.06, 0.20))


@pytest.fixture
def perpendicular_pair() -> Grasps:
    """Two antipodal grasps on the tall box: one across ±x at z=+5 cm, one across ±y at z=−5 cm."""
    g1 = grasp_row([0, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07, score=0.9)
    g2 = grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07, score=0.8)
    return Grasps(np.stack([g1, g2]))


@pytest.fixture
def inputs(tmp_path, tall_box, perpendicular_pair):
    """A box mesh, two grasps and a config with a private SDF cache, as files: (mesh, grasps, config)."""
    mesh_path = tmp_path / "box.stl"
    tall_box.export(mesh_path)
    grasps_path = tmp_path / "grasps.npy"
    perpendicular_pair.save(grasps_path)
    config_path = tmp_path / "c.yaml"
    config_path.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}}))
    return mesh_path, grasps_path, config_path


@pytest.fixture
def sim_cfg(tmp_path) -> Config:
    return dataclasses.replace(Config(), sdf=SDFConfig(cache_dir=str(tmp_path / "sdf")),
                               coacd=CoACDConfig(cache_dir=str(tmp_path / "coacd")), sim=SimConfig(workers=1))


@pytest.fixture
def six_pair_file(tmp_path, tall_box, sim_cfg) -> tuple[Path, Config]:
    """Four grasps on the 6 x 6 x 20 cm box, six pairs, labels set by hand: three passing, three failing."""
    mesh_path = tmp_path / "box.stl"
    tall_box.export(mesh_path)
    rows = [grasp_row([0, 0, z], x=[0, 1, 0], y=[1, 0, 0], width=0.07) for z in (-0.06, -0.02, 0.02, 0.06)]
    cfg = dataclasses.replace(sim_cfg, pairing=dataclasses.replace(sim_cfg.pairing, distance_pruning=False),
                              collision=dataclasses.replace(sim_cfg.collision, enabled=False))
    obj = make_object(tall_box, cfg, mesh_path=str(mesh_path), mass=0.5 * critical_mass())
    out = write_dataset(tmp_path / "six.h5", run_pairs(obj, Grasps(np.stack(rows)), cfg), cfg, source="test")
    with h5py.File(out, "r+") as h5:
        assert len(h5["pairs/index"]) == 6
        h5["pairs/fc/passed"][...] = [True, False, True, False, True, False]
    return out, cfg


def write_run_config(folder: Path, cache: Path, shipped: tuple[str, ...] = ("box", "can"), **extra: object) -> Path:
    """folder/run.yaml: a small `generate` run of the shipped objects `shipped` (8 grasps, 2 trials
    each, 2 workers, no retries), its SDF and CoACD caches under `cache`; extra keys replace the spec's."""
    import yaml

    spec = {
        "seed": 7,
        "config": {"sdf": {"cache_dir": str(cache / "sdf")}, "coacd": {"cache_dir": str(cache / "coacd")}},
        "objects": [{"shipped": name} for name in shipped],
        "grasps": {"count": 8},
        "simulate": {"trials": 2},
        "executor": {"workers": 2, "retries": 0},
        **extra,
    }
    path = folder / "run.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path
