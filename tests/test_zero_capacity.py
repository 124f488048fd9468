"""k* = 0: under the pad model only a rank-deficient grasp map gives it, and the simulator drops such a pair.

The constructed case is bench_agreement's own (scripts/bench_agreement.py: spiked_dumbbell,
apex_grasps): two grippers closing on the apexes of two octahedra, all four contacts on one line.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import load_script

from simgrasp.config import CoACDConfig, Config, SDFConfig, SimConfig
from simgrasp.gripper.geometry import gripper_for
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.sim.run import read_sim_input, run_sim
from simgrasp.sim.trial import DROPPED
from simgrasp.store.dataset import write_dataset


@pytest.fixture(scope="module")
def bench():
    return load_script("bench_agreement")


@pytest.fixture
def cfg(tmp_path) -> Config:
    return dataclasses.replace(Config(), sdf=SDFConfig(cache_dir=str(tmp_path / "sdf")),
                               coacd=CoACDConfig(cache_dir=str(tmp_path / "coacd")), sim=SimConfig(workers=1))


def test_contacts_on_one_line_give_k_zero_and_the_simulator_drops_the_pair(bench, cfg, tmp_path):
    mesh = bench.spiked_dumbbell(0.08, 0.035)
    mesh_path = tmp_path / "dumbbell.stl"
    mesh.export(mesh_path)
    obj = make_object(mesh, cfg, mesh_path=str(mesh_path), mass=0.2)
    assert abs(obj.com[1]) > 0.01  # the weight's centre lies off the apex line (the x axis)
    result = run_pairs(obj, bench.apex_grasps(0.08), cfg)
    assert len(result.pairs) == 4  # every pair of grasps on different octahedra: no collision
    np.testing.assert_allclose(result.contacts[:, :, 1:], 0.0, atol=1e-6)  # all on the x axis
    assert np.all(result.fc.rank == 5) and np.all(result.fc.quality == 0.0) and not result.fc.passed.any()
    path = write_dataset(tmp_path / "dumbbell.h5", result, cfg, source="test")
    inp = read_sim_input(path, cfg)
    summary = run_sim(inp, np.array([0]), cfg, gripper_for(cfg.gripper.model, cfg.gripper.max_width), progress=False)
    assert summary.outcome[0] == DROPPED
    assert summary.figures["final_slip_rotation"][0] > np.deg2rad(cfg.sim.slip_rotation_deg)  # it turns about the line


def test_off_the_line_the_same_pair_has_rank_six_and_k_above_zero(bench, cfg):
    # one octahedron moved 3 mm off the others' apex line: the grasp map has full rank, and squeeze
    # and friction hold a small enough load (k* > 0), as for every full-rank pair under the pad model
    mesh = bench.spiked_dumbbell(0.08, 0.035)
    left = mesh.vertices[:, 0] < -0.05
    mesh.vertices[left, 2] += 0.003
    grasps = bench.apex_grasps(0.08)
    grasps.array[:2, 15] += 0.003  # t_z of the two grasps on that octahedron
    result = run_pairs(make_object(mesh, cfg, mass=0.2), grasps, cfg)
    assert len(result.pairs) == 4
    assert np.all(result.fc.rank == 6) and np.all(result.fc.quality > 0.0)
