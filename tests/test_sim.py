"""The MuJoCo double check: hand-derivable holds and drops, determinism, sim errors, CoACD cache."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest
import trimesh
from conftest import critical_mass, grasp_row
from scipy.spatial.transform import Rotation

import simgrasp.sim.decomposition as decomposition
from simgrasp.config import CoACDConfig
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import load_gripper, squeeze_force
from simgrasp.objects.model import make_object
from simgrasp.objects.shipped import load_shipped, objects_dir, shipped_objects
from simgrasp.pipeline import pair_contacts, run_pairs
from simgrasp.record.trials import SimRecorder
from simgrasp.sim.decomposition import convex_parts
from simgrasp.sim.motion import SHAKE_AXES
from simgrasp.sim.run import NOT_RUN, read_sim_input, run_sim, select_pairs, simulate_file
from simgrasp.sim.scene import SimObject, build_scene
from simgrasp.sim.trial import DISPLACED, DROPPED, HELD, PUSHED, SIM_ERROR, SUPPORTED, Carrier, run_trial, shake_wave
from simgrasp.store.dataset import write_dataset


def trial(mesh, grasps, mass, cfg, sim=None, record=False):
    obj = make_object(mesh, cfg, mass=mass)
    parts = convex_parts(mesh, cfg.coacd)
    sim = sim or cfg.sim
    gripper = load_gripper()
    model, index = build_scene(SimObject(parts, obj.mass, obj.com, obj.inertia, cfg.object.friction), gripper, sim,
                               squeeze_force(gripper, cfg.force_closure.fmax))
    return run_trial(model, index, grasps, np.eye(4), gripper, sim, record=record,
                     opening_margin=cfg.gripper.opening_margin)


def test_box_held_by_two_antipodal_pairs(tall_box, perpendicular_pair, sim_cfg):
    r = trial(tall_box, perpendicular_pair, 0.5 * critical_mass(), sim_cfg, record=True)
    assert r.outcome == HELD, r
    # half the critical mass: the four jaws carry 4·μ·F = 2 × 10 weights, so the ramp lets go near k* = 20
    assert r.k_sim == pytest.approx(20.0, rel=0.15)
    # back at 10 g the shake and hold do not move it past the slip limits
    assert r.shake_held == 1.0 and r.slip_shake_translation < sim_cfg.sim.slip_translation
    assert np.isnan(r.time_contact_lost)
    tr = r.trajectory
    assert tr is not None and tr.load is not None
    ramp = tr.phase == 3
    load, t = tr.load[ramp], tr.time[ramp]
    assert load.max() == pytest.approx(r.k_sim, rel=0.05) and np.all(np.diff(load) >= 0)
    # it rises all the way but for the pause at the label's load k = 10, dwell_time long
    paused = load == 10.0
    assert np.all(np.diff(load)[~paused[1:]] > 0)
    assert t[paused].max() - t[paused].min() == pytest.approx(sim_cfg.sim.dwell_time, abs=0.03)
    assert tr is not None and tr.contact_count[-1] >= 4
    # under 10 g the contact forces on the object carry its weight: their vertical sum ≈ 10·m·g
    hold = tr.phase == 5
    lift_force = tr.contact_force[hold].sum(axis=1)[:, 2].mean()
    assert lift_force == pytest.approx(10 * 9.81 * 0.5 * critical_mass(), rel=0.15)


def test_box_far_too_heavy_for_the_finger_force_is_dropped(tall_box, perpendicular_pair, sim_cfg):
    # the pads can carry 4·μ·F ≈ 84 N at most; three times the critical mass needs ~250 N
    r = trial(tall_box, perpendicular_pair, 3.0 * critical_mass(), sim_cfg)
    assert r.outcome == DROPPED
    # k* = 10 / 3: the ramp lets go there, below the label's 10 weights, and the trial ends unshaken. It
    # reads k* plus the ramp's lag: past k* the excess load slides the box the slip limit d while the
    # load rises on, by c^(2/3) (6 d / (k* g))^(1/3), c = ln(ramp_max) / ramp_time (25 % here)
    s, k_star = sim_cfg.sim, 10.0 / 3.0
    lag = (np.log(s.ramp_max) / s.ramp_time) ** (2 / 3) * (6 * s.slip_translation / (k_star * 9.81)) ** (1 / 3)
    assert r.k_sim == pytest.approx(k_star * (1 + lag), rel=0.05)
    assert np.isnan(r.shake_held) and r.final_slip_translation > sim_cfg.sim.slip_translation


def test_a_box_just_too_heavy_for_the_label_is_dropped_in_the_dwell_at_k(tall_box, perpendicular_pair, sim_cfg):
    # k* = 4·μ·F / (m g) = 9.5 weights, under the label's k = 10
    mass = critical_mass() * 10 / 9.5
    r = trial(tall_box, perpendicular_pair, mass, sim_cfg)
    # the ramp holds the load at k for dwell_time: the excess 0.5 weights slides the box the slip limit
    # within √(2 d / (0.5 g)) = 45 ms of it, so the grasp lets go while the load is k
    assert r.outcome == DROPPED and r.k_sim == pytest.approx(10.0, abs=1e-9), r
    assert np.isnan(r.shake_held)
    # without the pause the ramp runs past k before the box has slid the limit (the lag
    # c^(2/3) (6 d / (k* g))^(1/3), 11 % at k* = 10): the same grasp would read as held
    no_dwell = dataclasses.replace(sim_cfg.sim, dwell_time=0.0)
    late = trial(tall_box, perpendicular_pair, mass, sim_cfg, sim=no_dwell)
    assert late.outcome == HELD and 10.0 < late.k_sim < 9.5 * 1.2, late


def test_a_pair_whose_second_gripper_misses_is_dropped(tall_box, sim_cfg):
    g1 = grasp_row([0, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    # 20 cm beside the box, approaching along y so that its wrist (15 cm behind the palm) clears the box
    # too: approaching along x, the wrist reached into the box and threw it off at the start
    g2 = grasp_row([0.2, 0, -0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    r = trial(tall_box, Grasps(np.stack([g1, g2])), 0.3 * critical_mass(), sim_cfg)
    assert r.outcome == DROPPED


def test_same_seed_same_outcomes_and_figures(tall_box, perpendicular_pair, sim_cfg):
    a = trial(tall_box, perpendicular_pair, 0.6 * critical_mass(), sim_cfg)
    b = trial(tall_box, perpendicular_pair, 0.6 * critical_mass(), sim_cfg)
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, (float, np.ndarray)):
            assert np.array_equal(x, y, equal_nan=True), field.name
        else:
            assert x == y, field.name


def test_a_diverging_trial_is_a_sim_error(tall_box, perpendicular_pair, sim_cfg):
    # 25x the default timestep with the explicit RK4 integrator: the contacts go unstable (implicitfast,
    # the default, damps the squeeze servo implicitly and survives even this)
    absurd = dataclasses.replace(sim_cfg.sim, timestep=0.05, integrator="RK4")
    r = trial(tall_box, perpendicular_pair, 0.5 * critical_mass(), sim_cfg, sim=absurd)
    assert r.outcome == SIM_ERROR and r.error


def test_coacd_cache_is_reused_and_a_corrupt_file_rebuilt(tmp_path, monkeypatch):
    mesh = trimesh.creation.box(extents=(0.03, 0.04, 0.05))
    cfg = CoACDConfig(cache_dir=str(tmp_path))
    calls = []
    real = decomposition.run_coacd

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(decomposition, "run_coacd", counting)
    first = convex_parts(mesh, cfg)
    second = convex_parts(mesh, cfg)
    assert len(calls) == 1 and len(first) == len(second) >= 1
    assert all(np.array_equal(a, b) for a, b in zip(first.vertices, second.vertices))
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"
    files[0].write_bytes(b"\x00garbage")
    third = convex_parts(mesh, cfg)
    assert len(calls) == 2 and all(np.array_equal(a, b) for a, b in zip(first.vertices, third.vertices))
    convex_parts(mesh, dataclasses.replace(cfg, threshold=0.1))  # other parameters, other key
    assert len(calls) == 3


@pytest.mark.parametrize("name", shipped_objects())
def test_a_shipped_object_carries_its_hulls_at_the_default_coacd_settings(name):
    """One hulls-<key>.npz beside the mesh, keyed as the cache is: stale hulls (a changed mesh or
    changed coacd defaults) fail here instead of silently sending every first run to CoACD."""
    mesh, _ = load_shipped(name)
    files = sorted((objects_dir() / name).glob(f"{decomposition.SHIPPED_PREFIX}*.npz"))
    key = decomposition.cache_key(mesh, CoACDConfig())
    assert [f.name for f in files] == [f"{decomposition.SHIPPED_PREFIX}{key}.npz"]
    parts = decomposition.shipped_parts(key)
    assert parts is not None and 1 <= len(parts) <= CoACDConfig().max_convex_hull
    lo, hi = mesh.bounds
    for v in parts.vertices:  # the hulls cover the mesh: within its bounds, up to CoACD's slack
        assert np.all(v >= lo - 0.003) and np.all(v <= hi + 0.003)


def test_shipped_hulls_are_used_without_coacd_or_the_cache(tmp_path, monkeypatch):
    mesh, _ = load_shipped("box")
    calls = []

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    real = decomposition.run_coacd
    monkeypatch.setattr(decomposition, "run_coacd", counting)
    cfg = CoACDConfig(cache_dir=str(tmp_path))
    parts = convex_parts(mesh, cfg)
    assert calls == [] and list(tmp_path.iterdir()) == []  # no CoACD, nothing written to the cache
    assert len(parts) == 1 and np.allclose(np.sort(parts.vertices[0], axis=0)[[0, -1]], mesh.bounds, atol=1e-3)
    convex_parts(mesh, dataclasses.replace(cfg, threshold=0.1))  # other settings: CoACD, as before
    assert calls == [1] and len(list(tmp_path.iterdir())) == 1


def test_default_selection_is_passing_plus_as_many_failing(sim_cfg):
    passed = np.array([True, False, False, True, False, False, False, True])
    sel = select_pairs(passed, "passing", sim_cfg)
    assert set(np.flatnonzero(passed)) <= set(sel) and len(sel) == 6
    assert np.array_equal(sel, select_pairs(passed, "passing", sim_cfg))  # seeded
    assert len(select_pairs(passed, "all", sim_cfg)) == 8 and len(select_pairs(passed, "3", sim_cfg)) == 3


def test_sim_writes_outcomes_into_the_dataset(tmp_path, tall_box, perpendicular_pair, sim_cfg):
    mesh_path = tmp_path / "box.stl"
    tall_box.export(mesh_path)
    heavy = grasp_row([0, 0, 0.0], x=[0, 1, 0], y=[1, 0, 0], width=0.07)  # a third grasp: more pairs
    grasps = Grasps(np.vstack([perpendicular_pair.array, heavy]))
    obj = make_object(tall_box, sim_cfg, mesh_path=str(mesh_path), mass=0.5 * critical_mass())
    result = run_pairs(obj, grasps, sim_cfg)
    out = write_dataset(tmp_path / "box.h5", result, sim_cfg, source="test")
    summary = simulate_file(out, sim_cfg, select="all", recorder=SimRecorder(tmp_path / "rec", "npz"), progress=False)
    # two worker processes give exactly the serial answer
    parallel_cfg = dataclasses.replace(sim_cfg, sim=dataclasses.replace(sim_cfg.sim, workers=2))
    inp = read_sim_input(out, parallel_cfg)
    parallel = run_sim(inp, summary.selected, parallel_cfg, load_gripper(), progress=False)
    assert np.array_equal(parallel.outcome, summary.outcome)
    for name, values in summary.figures.items():
        assert np.array_equal(parallel.figures[name], values, equal_nan=True), name
    with h5py.File(out) as h5:
        outcome = h5["pairs/sim/outcome"][()]
        assert outcome.dtype == np.int8 and outcome.shape == (len(result.pairs),)
        assert np.all(outcome != NOT_RUN)
        assert h5["stats"].attrs["sim_run"] == len(result.pairs)
        assert h5["stats"].attrs["sim_held"] == int((outcome == HELD).sum())
        assert h5["pairs/sim/peak_penetration"].shape == outcome.shape
    assert np.array_equal(summary.outcome, outcome)
    assert len(list((tmp_path / "rec").glob("pair_*.npz"))) == len(result.pairs)


def test_optional_table_carries_the_object_while_the_grippers_close(tall_box, perpendicular_pair, sim_cfg):
    from simgrasp.sim.run import table_height

    obj = make_object(tall_box, sim_cfg, mass=0.5 * critical_mass())
    so = SimObject(convex_parts(tall_box, sim_cfg.coacd), obj.mass, obj.com, obj.inertia, 0.35)
    height = table_height(so, np.eye(4))
    assert height == pytest.approx(-0.10)  # the box's bottom face, its gravity being −z
    gripper = load_gripper()
    model, index = build_scene(so, gripper, sim_cfg.sim, 60.0, height)  # object.table: true builds it so
    assert index.table_geom >= 0
    r = run_trial(model, index, perpendicular_pair, np.eye(4), gripper, sim_cfg.sim,
                  opening_margin=sim_cfg.gripper.opening_margin)
    assert r.outcome == HELD


def test_sim_verb_exit_codes(tmp_path, capsys):
    from simgrasp.cli import main

    assert main(["sim", str(tmp_path / "missing.h5")]) == 2
    assert "missing.h5: dataset file not found" in capsys.readouterr().err
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    assert main(["sim", str(bad)]) == 2
    assert "bad.h5" in capsys.readouterr().err


def test_finger_force_limit_is_the_analytic_cap(tall_box, sim_cfg):
    so = SimObject(convex_parts(tall_box, sim_cfg.coacd), 0.3, np.zeros(3), np.diag([1e-3, 1e-3, 1e-4]), 0.35)
    model, index = build_scene(so, load_gripper(), sim_cfg.sim, squeeze_force=30.0)
    assert index.actuators.shape == (2,)  # one squeeze actuator per gripper
    assert np.allclose(model.actuator_forcerange[index.actuators], [[-30.0, 30.0]] * 2)
    assert np.all(model.actuator_forcelimited[index.actuators])


def test_rotated_object_frame_gives_the_same_outcome(tall_box, perpendicular_pair, sim_cfg):
    from scipy.spatial.transform import Rotation

    from simgrasp.sim.run import gravity_aligned

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [90, 20, 0], degrees=True).as_matrix()
    mesh = tall_box.copy().apply_transform(T)
    grasps = perpendicular_pair.transformed(T)
    gravity = T[:3, :3] @ np.array([0.0, 0.0, -1.0])  # the box's gravity, now in its rotated frame
    world_T_object = gravity_aligned(gravity)
    assert np.allclose(world_T_object[:3, :3] @ gravity, [0, 0, -1])
    gripper = load_gripper()
    for mass, expected in ((0.5 * critical_mass(), HELD), (3.0 * critical_mass(), DROPPED)):
        obj = make_object(mesh, sim_cfg, mass=mass, gravity=gravity)
        so = SimObject(convex_parts(mesh, sim_cfg.coacd), obj.mass, obj.com, obj.inertia, 0.35)
        model, index = build_scene(so, gripper, sim_cfg.sim, 60.0)
        r = run_trial(model, index, grasps, world_T_object, gripper, sim_cfg.sim,
                      opening_margin=sim_cfg.gripper.opening_margin)
        upright = trial(tall_box, perpendicular_pair, mass, sim_cfg)
        assert r.outcome == upright.outcome == expected
        if expected == HELD:
            assert abs(r.final_slip_translation - upright.final_slip_translation) < 2e-3


@pytest.fixture
def box_file(tmp_path, tall_box, perpendicular_pair, sim_cfg):
    mesh_path = tmp_path / "box.stl"
    tall_box.export(mesh_path)
    obj = make_object(tall_box, sim_cfg, mesh_path=str(mesh_path), mass=0.3)
    return write_dataset(tmp_path / "box.h5", run_pairs(obj, perpendicular_pair, sim_cfg), sim_cfg, source="test")


@pytest.mark.parametrize("dataset,value,message", [
    ("object/mass", -1.0, "/object/mass must be a positive number"),
    ("object/gravity", np.zeros(3), "/object/gravity must be a finite non-zero"),
    ("pairs/index", np.array([[0, 5]], dtype=np.int32), "/pairs/index must hold rows of /grasps"),
])
def test_a_broken_dataset_file_is_bad_input(box_file, dataset, value, message, capsys):
    from simgrasp.cli import main

    with h5py.File(box_file, "r+") as h5:
        del h5[dataset]
        h5.create_dataset(dataset, data=value)
    before = box_file.read_bytes()
    assert main(["sim", str(box_file), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and "box.h5" in err
    assert box_file.read_bytes() == before  # untouched


def test_sim_uses_the_files_own_config_and_refuses_a_conflicting_one(box_file, sim_cfg):
    from simgrasp.errors import InputError
    from simgrasp.sim.run import sim_config

    assert sim_config(box_file, None) == sim_cfg
    other = dataclasses.replace(sim_cfg, force_closure=dataclasses.replace(sim_cfg.force_closure, fmax=30.0))
    with pytest.raises(InputError, match=r"made with force_closure.fmax null \(the gripper's squeeze force\), "
                                          "the config has 30.0 N"):
        sim_config(box_file, other)


def test_the_default_selection_is_a_bounded_balanced_nested_sample(sim_cfg):
    from simgrasp.sim.run import DEFAULT_SELECT, describe_selection

    assert DEFAULT_SELECT == "200"
    passed = np.zeros(1787, dtype=bool)
    passed[::3] = True  # 596 passing, 1191 failing
    sel = select_pairs(passed, DEFAULT_SELECT, sim_cfg)
    assert len(sel) == 200 and np.count_nonzero(passed[sel]) == 100
    assert describe_selection(passed, sel) == "200 pairs: 100 of 596 passing, 100 of 1191 failing"
    few = np.ones(1000, dtype=bool)
    few[:29] = False  # 29 failing pairs: all of them, and passing ones for the rest
    sel_few = select_pairs(few, DEFAULT_SELECT, sim_cfg)
    assert len(sel_few) == 200 and np.count_nonzero(~few[sel_few]) == 29
    small = select_pairs(passed, "50", sim_cfg)
    assert set(small) <= set(sel) <= set(select_pairs(passed, "400", sim_cfg))  # nested
    only_passing = np.ones(40, dtype=bool)
    assert describe_selection(only_passing, select_pairs(only_passing, "16", sim_cfg)).endswith("0 of 0 failing")


def test_a_rerun_merges_with_the_stored_trials(six_pair_file):
    from simgrasp.errors import InputError

    path, cfg = six_pair_file
    first = simulate_file(path, cfg, select="2", progress=False)
    with h5py.File(path) as h5:
        stored = h5["pairs/sim/outcome"][()]
        slip = h5["pairs/sim/final_slip_translation"][()]
    assert np.count_nonzero(stored != NOT_RUN) == 2 and len(first.simulated_now) == 2
    plan: list[str] = []
    second = simulate_file(path, cfg, select="4", progress=False, report=plan.append)
    assert "2 already simulated with this config, skipped; 2 trials to run, " in plan[0] and " on 1 process" in plan[0]
    assert len(second.simulated_now) == 2 and not set(second.simulated_now) & set(first.selected)
    with h5py.File(path) as h5:
        merged = h5["pairs/sim/outcome"][()]
        assert h5["stats"].attrs["sim_run"] == 4 == np.count_nonzero(merged != NOT_RUN)
        kept = stored != NOT_RUN
        assert np.array_equal(merged[kept], stored[kept])  # the first two trials are kept, not re-run
        assert np.array_equal(h5["pairs/sim/final_slip_translation"][()][kept], slip[kept])
    before = path.read_bytes()
    again = simulate_file(path, cfg, select="4", progress=False)  # nothing new: the file is left as it was
    assert len(again.simulated_now) == 0 and path.read_bytes() == before
    # workers do not change a trial: still the same config
    assert len(simulate_file(path, dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=2)),
                             select="4", progress=False).simulated_now) == 0
    # trials stored before sim.table and sim.opening_margin became object.table and gripper.opening_margin:
    # the same config under the old names, so they are kept too
    with h5py.File(path, "r+") as h5:
        text = h5["pairs/sim"].attrs["trial_config"]
        text = text.decode() if isinstance(text, bytes) else text
        assert "object.table" in text and "gripper.opening_margin" in text
        h5["pairs/sim"].attrs["trial_config"] = (text.replace("object.table", "sim.table")
                                                 .replace("gripper.opening_margin", "sim.opening_margin"))
    assert len(simulate_file(path, cfg, select="5", progress=False).simulated_now) == 1
    before = path.read_bytes()
    other = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, hold_time=0.2))
    with pytest.raises(InputError, match=r"holds 5 simulated trials from another config \(they ran with "
                                         r"sim.hold_time 0.3, now 0.2\); --overwrite replaces them"):
        simulate_file(path, other, select="4", progress=False)
    assert path.read_bytes() == before
    replaced = simulate_file(path, other, select="1", progress=False, overwrite=True)
    with h5py.File(path) as h5:
        assert h5["stats"].attrs["sim_run"] == 1 == len(replaced.simulated_now)


def test_the_summary_prints_the_table_and_the_agreement(six_pair_file, capsys):
    from simgrasp.cli import main
    from simgrasp.sim.run import Agreement, file_agreement, parse_outcome_codes

    path, cfg = six_pair_file
    assert main(["sim", str(path), "--select", "all", "--no-progress"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].startswith("sim: 6 pairs: 3 of 3 passing, 3 of 3 failing; 6 trials to run, ")
    with h5py.File(path) as h5:
        outcome = h5["pairs/sim/outcome"][()]
        passed = h5["pairs/fc/passed"][()]
        assert parse_outcome_codes(h5["pairs/sim/outcome"].attrs["outcome_codes"])[HELD] == "held"
    held = outcome == HELD
    counted = outcome != SIM_ERROR  # every trial counts, sim errors apart
    agree = int(np.count_nonzero((held == passed) & counted))
    n = int(np.count_nonzero(counted))
    assert f"agreement {agree} of {n} ({100 * agree / n:.0f} %) over every trial less sim errors" in out
    # the table: one column per outcome that occurred (held and dropped always), sim errors apart
    codes = [HELD, DROPPED] + sorted(set(outcome.tolist()) - {HELD, DROPPED, SIM_ERROR, NOT_RUN})
    row = next(line for line in lines if "analytic passed" in line).split()
    assert [int(v) for v in row[2:]] == [int(np.count_nonzero(passed & (outcome == c))) for c in codes]
    assert f"sim error (apart, in no count): {int(np.count_nonzero(outcome == SIM_ERROR))}" in out
    # an outcome the old table left apart is a column and counts as not held, by the name the file gives it
    with h5py.File(path, "r+") as h5:
        h5["pairs/sim/outcome"][0] = 3  # pair 0 passes analytically: a disagreement now
        h5["pairs/sim/outcome"].attrs["outcome_codes"] = "-1 not run, 0 dropped, 1 held, 2 sim error, 3 supported"
        outcome = h5["pairs/sim/outcome"][()]
    agreement = file_agreement(path)
    assert agreement.column(3) == (1, 0) and (3, "supported") in agreement.columns
    assert agreement.n == int(np.count_nonzero(outcome != SIM_ERROR))
    assert agreement.agree == int(np.count_nonzero((passed == (outcome == HELD)) & (outcome != SIM_ERROR)))
    assert "sim supported" in agreement.lines()[0]
    assert agreement.lines()[-1].startswith(f"agreement {agreement.agree} of {agreement.n} ")
    total = agreement + agreement
    assert total.trials == 12 and total.column(3) == (2, 0) and total.agree == 2 * agreement.agree
    empty = Agreement.of(np.zeros(0, bool), np.zeros(0, np.int8), {})
    assert empty.lines()[-1] == "agreement: no trial ran" and empty.n == 0


def test_every_trial_counts_in_the_agreement_and_sim_errors_stand_apart():
    from simgrasp.sim.run import Agreement, parse_outcome_codes

    names = parse_outcome_codes("-1 not run, 0 dropped, 1 held, 2 sim error, 3 supported, 4 pushed")
    passed = np.array([True, True, False, False, True])
    outcome = np.array([HELD, SUPPORTED, PUSHED, DROPPED, SIM_ERROR])
    a = Agreement.of(passed, outcome, names)
    # passed & held (pair 0) + failed & not held (pairs 2, 3) of the 4 trials less the sim error;
    # the old held-or-dropped agreement counted 2 of 2 here
    assert (a.tp, a.fp, a.fn, a.tn) == (1, 1, 0, 2) and (a.agree, a.n) == (3, 4)
    assert a.sim_error == (1, 0) and a.trials == 5 and a.held_or_dropped == (2, 2)
    assert [name for _, name in a.columns] == ["held", "dropped", "supported", "pushed"]
    assert a.table.tolist() == [[1, 0, 1, 0], [0, 1, 0, 1]]
    lines = a.lines()
    assert lines[-1].startswith("agreement 3 of 4 (75 %) over every trial less sim errors")
    assert "sim error (apart, in no count): 1 (1 passed, 0 failed)" in lines
    assert "held or dropped only: 2 of 2 (100 %)" in lines
    # a code no table names yet (a newer simulator's) is a not-held column too, never held
    newer = Agreement.of(np.array([True, False]), np.array([7, 7]), names)
    assert newer.columns[-1] == (7, "code 7") and (newer.fp, newer.tn, newer.agree, newer.n) == (1, 1, 1, 2)
    both = a + newer
    assert (both.agree, both.n, both.sim_error) == (4, 6, (1, 0))
    # only sim errors: no agreement at all
    errors = Agreement.of(np.array([True, False]), np.array([SIM_ERROR, SIM_ERROR]), names)
    assert errors.n == 0 and errors.lines()[-1] == "agreement: no trial but sim errors (2)"
# ---------------------------------------------------------------------------------------------
# label fidelity: the simulated gripper is the analytic one


def _one_gripper_scene(mass: float = 0.1, offset: float = 0.01):
    """A fixed gripper (closing along world y) around a free 2 x 4 x 6 cm box, `offset` off-centre."""
    import mujoco

    from simgrasp.gripper.mjcf import mjcf_path

    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0, 0, 0]
    spec.worldbody.add_frame().attach_body(mujoco.MjSpec.from_file(str(mjcf_path(load_gripper()))).body("base"), "g/", "")
    body = spec.worldbody.add_body(name="box", pos=[0.08, offset, 0])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.02, 0.03], mass=mass)
    return spec.compile()


def test_coupled_fingers_stay_symmetric_under_an_off_centre_push():
    import mujoco

    m = _one_gripper_scene(offset=0.01)
    d = mujoco.MjData(m)
    q1, q2 = m.joint("g/finger_1").qposadr[0], m.joint("g/finger_2").qposadr[0]
    box = m.body("box").id
    d.qpos[q1] = d.qpos[q2] = 0.04
    target = 0.08
    worst = 0.0
    for i in range(1500):
        target = max(target - 0.1 * 0.002, -0.1)  # close at 5 cm/s per jaw, then squeeze at F
        d.ctrl[0] = target
        if i > 900:  # push the box toward finger 2 with up to 100 N: off-centre, along the closing axis
            d.xfrc_applied[box, 1] = min(100.0, (i - 900) * 0.5)
        mujoco.mj_step(m, d)
        worst = max(worst, abs(d.qpos[q1] - d.qpos[q2]))
    assert worst < 0.5e-3
    assert abs(d.xpos[box][1]) < 1e-3  # the coupled jaws pushed the box from 1 cm off-centre to the middle
    assert d.actuator_force[0] == pytest.approx(-60.0)  # squeezing at F throughout the push


def test_palm_and_wrist_friction_is_the_objects(tall_box, sim_cfg):
    mu = 0.23
    so = SimObject(convex_parts(tall_box, sim_cfg.coacd), 0.3, np.zeros(3), np.diag([1e-3, 1e-3, 1e-4]), mu)
    model, index = build_scene(so, load_gripper(), sim_cfg.sim, 60.0)
    for side in ("left", "right"):
        for name in ("palm", "wrist", "finger_1_pad", "finger_2_pad"):
            geom = model.geom(f"{side}/{name}")
            assert geom.friction[0] == pytest.approx(mu), name
            assert geom.condim[0] == 3
    assert np.allclose(model.geom_friction[index.object_geoms, 0], mu)
    # MuJoCo mixes by priority, then the maximum: equal priority everywhere on the gripper, and the
    # object's μ on both sides, so every object-gripper contact has μ = 0.23, none MuJoCo's default 1
    collide = np.concatenate(index.gripper_geoms)
    assert len(set(model.geom_priority[collide])) == 1


def test_the_shake_commanded_velocity_is_continuous(sim_cfg):
    cfg = sim_cfg.sim
    carrier = Carrier(cfg, pivot=np.array([0.0, 0.0, 0.05]))
    dt = 1e-4
    schedule = [("settle", cfg.settle_time), ("lift", cfg.lift_time), ("shake", SHAKE_AXES / cfg.shake_frequency),
                ("hold", cfg.hold_time)]
    poses = []
    for phase, duration in schedule:
        for i in range(int(round(duration / dt))):
            poses.append(carrier.at(phase, (i + 1) * dt) if phase != "settle" else np.eye(4))
    poses = np.stack(poses)
    probe = np.array([0.05, -0.03, 0.08, 1.0])  # a point on the carried grippers, off the pivot
    path = poses @ probe
    vel = np.diff(path[:, :3], axis=0) / dt
    jump = np.linalg.norm(np.diff(vel, axis=0), axis=1)
    # continuous velocity: no step between samples beyond what the largest acceleration gives in dt
    acc = jump / dt
    assert jump.max() < 0.01 * np.abs(vel).max()
    assert acc.max() < 4 * 9.81 * 3  # peaks of about 2 g of translation plus the rotation's at the probe
    assert np.linalg.norm(vel[0]) < 1e-3 and np.linalg.norm(vel[-1]) < 1e-9  # starts and ends at rest
    # one period: minimum jerk through 0, +1, -1, 0 — zero velocity at each segment's ends
    s = np.linspace(0, 1, 2001)
    wave = np.array([shake_wave(x) for x in s])
    assert wave.max() == pytest.approx(1.0) and wave.min() == pytest.approx(-1.0)
    assert np.abs(np.diff(wave, 2)).max() < 1e-4


def test_the_shake_turns_about_the_lifted_pivot_while_it_moves_along_the_same_axis(sim_cfg):
    # one period per axis: the pivot (lifted with the grippers) moves only along that axis, by
    # shake_translation x the wave, while the grippers turn about that axis by shake_rotation_deg x the wave
    cfg = sim_cfg.sim
    pivot = np.array([0.1, -0.2, 0.05])
    carrier = Carrier(cfg, pivot=pivot)
    top = np.array([0.0, 0.0, cfg.lift_height])
    period = 1.0 / cfg.shake_frequency
    assert carrier.shake_duration == pytest.approx(3 * period)
    for axis in range(3):
        for s in (0.1, 0.25, 0.6, 0.75, 0.9):
            M = carrier.at("shake", (axis + s) * period)
            wave = shake_wave(s)
            moved = M[:3, :3] @ pivot + M[:3, 3] - (pivot + top)
            expected = np.zeros(3)
            expected[axis] = cfg.shake_translation * wave
            np.testing.assert_allclose(moved, expected, atol=1e-12)
            rotvec = Rotation.from_matrix(M[:3, :3]).as_rotvec()
            turn = np.zeros(3)
            turn[axis] = np.deg2rad(cfg.shake_rotation_deg) * wave
            np.testing.assert_allclose(rotvec, turn, atol=1e-12)
    np.testing.assert_allclose(carrier.at("shake", carrier.shake_duration + 0.01), carrier.at("hold", 0.0), atol=1e-12)


def test_a_40_kg_object_is_still_dropped(tall_box, perpendicular_pair, sim_cfg):
    r = trial(tall_box, perpendicular_pair, 40.0, sim_cfg)
    assert r.outcome == DROPPED
    assert r.final_slip_translation > 0.02 or not np.isnan(r.time_contact_lost)


def test_without_one_gripper_the_pair_drops(tall_box, sim_cfg):
    # 0.8 x the critical mass: the two grippers hold it (4 jaws, 4·μ·F); one gripper alone (2·μ·F) cannot
    g1 = grasp_row([0, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    g2 = grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07)
    both = trial(tall_box, Grasps(np.stack([g1, g2])), 0.8 * critical_mass(), sim_cfg)
    assert both.outcome == HELD
    # the second gripper 30 cm away, approaching along y: approaching along x, its wrist, backed off
    # 5 cm at the start, reached into the box and threw it off (a push, not a test of the hold)
    away = grasp_row([0.3, 0, -0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    one = trial(tall_box, Grasps(np.stack([g1, away])), 0.8 * critical_mass(), sim_cfg)
    assert one.outcome == DROPPED


def test_the_outcome_code_table_keeps_the_old_codes_and_adds_the_new(box_file, sim_cfg):
    simulate_file(box_file, sim_cfg, select="all", progress=False)
    with h5py.File(box_file) as h5:
        table = h5["pairs/sim/outcome"].attrs["outcome_codes"]
        assert table.startswith("-1 not run, 0 dropped, 1 held, 2 sim error")
        assert "3 supported" in table and "4 pushed" in table and "5 knocked" in table
        assert (SUPPORTED, PUSHED) == (3, 4)
        assert np.isnan(h5["pairs/sim/knock_translation"][()]).all()  # a lone object: no neighbours
        assert h5["stats"].attrs["sim_knocked"] == 0
        assert h5["pairs/sim/pad_contact_distance"].shape == (len(h5["pairs/index"]), 4)
        assert h5["pairs/sim/peak_acceleration"].attrs["units"] == "m/s^2"
        fc = h5["pairs/fc"].attrs
        assert fc["force_limit"] == "gripper" and fc["fmax"] == 60.0  # the default: coupled jaws


def test_the_trial_measures_closing_without_impact(tall_box, perpendicular_pair, sim_cfg):
    r = trial(tall_box, perpendicular_pair, 0.5 * critical_mass(), sim_cfg)
    assert r.outcome == HELD
    assert r.squeeze_penetration < 1e-3 and r.close_penetration < 1.5e-3  # soft contacts, no impact
    assert r.slip_close_translation < 2e-3  # the object is not pushed while the jaws close
    assert np.all(np.isfinite(r.pad_contact_centroid))  # all four pads touch
    assert 0 < r.peak_acceleration < 60.0  # the smooth shake: ~2 g commanded, no velocity steps
    assert r.support_fraction < 0.05  # the pads carry the load, not the palm


def test_closing_motion_is_measured_at_the_contacts_not_at_the_mesh_origin(tall_box, sim_cfg):
    # a closing axis tilted 6° about z: the box turns ~4° to seat on the jaws while they close. The
    # same box with its mesh origin 30 cm away (a hammer's origin lies at its handle's end) gives the
    # same closing motion at the contacts; the origin itself would move 2 cm and the trial read "pushed"
    a = np.deg2rad(6.0)
    results = []
    for shift in (0.0, 0.3):
        mesh = tall_box.copy()
        mesh.apply_translation([shift, 0.0, 0.0])
        g1 = grasp_row([shift, 0, 0.05], x=[-np.sin(a), np.cos(a), 0], y=[np.cos(a), np.sin(a), 0], width=0.07)
        g2 = grasp_row([shift, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07)
        results.append(trial(mesh, Grasps(np.stack([g1, g2])), 0.5 * critical_mass(), sim_cfg))
    centred, far = results
    assert np.deg2rad(1.0) < far.slip_close_rotation < np.deg2rad(sim_cfg.sim.push_rotation_deg)
    assert far.outcome == centred.outcome == HELD
    assert far.slip_close_translation == pytest.approx(centred.slip_close_translation, abs=5e-4)
    assert far.slip_close_translation < 0.3 * far.slip_close_rotation / 2  # far less than the origin's motion


def test_points_motion_is_the_largest_displacement_of_the_points():
    from simgrasp.sim.trial import points_motion

    ref = np.eye(4)
    now = np.eye(4)
    angle = np.deg2rad(4.0)
    now[:3, :3] = [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    pivot = np.array([0.17, 0.0, 0.0])  # turn about a point 17 cm from the origin
    now[:3, 3] = pivot - now[:3, :3] @ pivot
    points = np.array([[0.17, 0.0, 0.01], [0.17, 0.0, -0.01], [0.18, 0.0, 0.0]])
    assert points_motion(ref, now, points) == pytest.approx(0.01 * angle, rel=1e-3)
    assert points_motion(ref, now, np.zeros((1, 3))) == pytest.approx(0.17 * angle, rel=1e-3)


def test_pad_patch_distance_is_the_distance_to_the_patch_polygon():
    from simgrasp.sim.trial import hull_distance

    # a 20 x 10 mm patch in the plane z = 0, its corners in a crossed order: the hull does not need an order
    square = np.array([[0.0, 0.0, 0.0], [0.02, 0.01, 0.0], [0.02, 0.0, 0.0], [0.0, 0.01, 0.0]])
    assert hull_distance(np.array([0.012, 0.004, 0.0]), square) == pytest.approx(0.0, abs=1e-12)  # inside
    assert hull_distance(np.array([0.012, 0.004, 0.0005]), square) == pytest.approx(0.0005)  # above it
    assert hull_distance(np.array([0.03, 0.004, 0.0]), square) == pytest.approx(0.01)  # beside an edge
    assert hull_distance(np.array([0.023, 0.014, 0.0]), square) == pytest.approx(0.005)  # off a corner
    # far from the centroid (1 cm here) yet on the patch: distance 0, where the point measure says 1 cm
    assert hull_distance(np.array([0.0, 0.005, 0.0]), square) == pytest.approx(0.0, abs=1e-12)
    line = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.01, 0.0, 0.0]])  # a line patch
    assert hull_distance(np.array([0.005, 0.002, 0.0]), line) == pytest.approx(0.002)
    point = np.zeros((4, 3))  # a point patch: the distance to the point
    assert hull_distance(np.array([0.003, 0.004, 0.0]), point) == pytest.approx(0.005)


def box_trial_with_patches(tall_box, perpendicular_pair, sim_cfg, patch_shift=(0.0, 0.0, 0.0)):
    """The perpendicular pair on the tall box at half its critical mass, the analytic patches moved by
    patch_shift (object frame), where classify compares the pads' pressure centres."""
    obj = make_object(tall_box, sim_cfg, mass=0.5 * critical_mass())
    result = run_pairs(obj, perpendicular_pair, sim_cfg)
    contacts, _ = pair_contacts(result.grasp_contacts, result.pairs.index)
    gripper = load_gripper()
    parts = convex_parts(tall_box, sim_cfg.coacd)
    model, index = build_scene(SimObject(parts, obj.mass, obj.com, obj.inertia, sim_cfg.object.friction), gripper,
                               sim_cfg.sim, squeeze_force(gripper, None))
    grasps = Grasps(result.grasps.array[result.pairs.index[0]])
    return run_trial(model, index, grasps, np.eye(4), gripper, sim_cfg.sim, contacts=contacts[0],
                     patches=result.patches[0] + np.asarray(patch_shift), opening_margin=sim_cfg.gripper.opening_margin)


def test_pad_distances_are_measured_in_the_jaw_plane(tall_box, perpendicular_pair, sim_cfg):
    # the pads sink ~0.7 mm into the box and MuJoCo's contact points lie inside its surface (0.2 mm here):
    # measured in 3-D a pressure centre right on the analytic patch reads as that depth. In the jaw's
    # plane it reads 0, the box's flat face lying under the whole pad
    r = box_trial_with_patches(tall_box, perpendicular_pair, sim_cfg)
    assert r.outcome == HELD and r.shake_held == 1.0
    assert r.squeeze_penetration > 3e-4  # the depth the 3-D distance would have counted
    np.testing.assert_allclose(r.pad_patch_distance, 0.0, atol=2e-5)


def test_a_trial_the_closing_decided_skips_the_shake(tall_box, perpendicular_pair, sim_cfg):
    # every analytic patch (the 2 cm pad's footprint) 3.5 cm up the box's long axis, in each jaw's plane:
    # the pads press 2.5 cm from them, past patch_tolerance, so the pads hold another grasp than the one
    # labelled: displaced, decided once squeezed. The ramp still measures k_sim; the shake, deciding
    # nothing, does not run
    r = box_trial_with_patches(tall_box, perpendicular_pair, sim_cfg, patch_shift=np.array([0.0, 0.0, 0.035]))
    assert r.outcome == DISPLACED
    np.testing.assert_allclose(r.pad_patch_distance, 0.025, atol=1e-3)
    assert r.k_sim > 10.0 and np.isnan(r.shake_held) and np.isnan(r.slip_shake_translation)


def test_an_object_knocked_away_while_closing_is_pushed_though_a_gripper_never_grips(tall_box, sim_cfg):
    # the first gripper closes 1.5 cm off-centre: its near jaw pushes the box 1.5 cm before the far one
    # touches; the second gripper is 30 cm away and never grips. The pads did not close where the
    # grasps put them, so the trial is no test of the label: pushed, not dropped
    g1 = grasp_row([0.015, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.1)
    away = grasp_row([0.3, 0, -0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    r = trial(tall_box, Grasps(np.stack([g1, away])), 0.3 * critical_mass(), sim_cfg)
    assert r.slip_close_translation > sim_cfg.sim.push_translation
    assert not np.isfinite(r.pad_contact_centroid[2:]).any()  # the second gripper's pads touch nothing
    assert r.outcome == PUSHED


def neighbour_trial(tall_box, pair, sim_cfg, neighbour_x, sim=None):
    """The tall box on a table (its bottom, z = −0.10) with a light 3 x 4 x 20 cm box standing beside
    it at x = neighbour_x, in the path of the first gripper's finger when it is near (about 6.5 cm)."""
    from simgrasp.sim.scene import Neighbour

    sim = sim or sim_cfg.sim
    obj = make_object(tall_box, sim_cfg, mass=0.5 * critical_mass())
    target = SimObject(convex_parts(tall_box, sim_cfg.coacd), obj.mass, obj.com, obj.inertia, 0.35)
    slab = trimesh.creation.box(extents=(0.03, 0.04, 0.20))
    props = make_object(slab, sim_cfg, mass=0.1)
    other = SimObject(convex_parts(slab, sim_cfg.coacd), props.mass, props.com, props.inertia, 0.35)
    world_T_neighbour = np.eye(4)
    world_T_neighbour[:3, 3] = [neighbour_x, 0.0, 0.0]
    gripper = load_gripper()
    model, index = build_scene(target, gripper, sim, squeeze_force(gripper, sim_cfg.force_closure.fmax), -0.10,
                               (Neighbour("slab", other, world_T_neighbour),))
    return model, index, run_trial(model, index, pair, np.eye(4), gripper, sim,
                                   opening_margin=sim_cfg.gripper.opening_margin)


def test_a_gripper_that_knocks_a_neighbour_over_is_knocked(tall_box, perpendicular_pair, sim_cfg):
    from simgrasp.sim.trial import KNOCKED

    model, index, r = neighbour_trial(tall_box, perpendicular_pair, sim_cfg, 0.065)
    assert len(index.neighbour_bodies) == 1 and model.body("neighbour_0").id == index.neighbour_bodies[0]
    assert r.outcome == KNOCKED, r
    assert r.knock_translation > sim_cfg.sim.knock_translation or r.knock_rotation > np.deg2rad(15.0)
    # far from both grippers the same pair is held, the neighbour untouched and at rest
    _, _, far = neighbour_trial(tall_box, perpendicular_pair, sim_cfg, 0.3)
    assert far.outcome == HELD, far
    assert far.knock_translation == 0.0 and far.neighbour_motion < 1e-3


def test_a_neighbour_only_the_carried_target_moves_is_not_knocked(tall_box, perpendicular_pair, sim_cfg):
    # 8 cm away no gripper touches it, but a ±25° shake about the grasp midpoint swings the target's foot
    # (10 cm below it) 4 cm sideways, into it
    swing = dataclasses.replace(sim_cfg.sim, shake_rotation_deg=25.0)
    _, _, r = neighbour_trial(tall_box, perpendicular_pair, sim_cfg, 0.08, sim=swing)
    assert r.outcome == HELD, r
    assert r.knock_translation == 0.0 and r.neighbour_motion > 0.01
    calm = dataclasses.replace(sim_cfg.sim, shake_rotation_deg=1e-3)
    _, _, still = neighbour_trial(tall_box, perpendicular_pair, sim_cfg, 0.08, sim=calm)
    assert still.outcome == HELD and still.neighbour_motion < 1e-3


def test_a_bad_scene_context_is_a_config_error(tmp_path, capsys):
    import yaml

    from simgrasp.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"sim": {"scene_context": "everything"}}))
    code = main(["sim", str(tmp_path / "x.h5"), "--config", str(bad)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and len(err) == 1, err
    assert "bad.yaml" in err[0] and "sim.scene_context" in err[0] and "neighbours" in err[0]
    bad.write_text(yaml.safe_dump({"sim": {"scene_context": "neighbours"}, "collision": {"enabled": False}}))
    assert main(["sim", str(tmp_path / "x.h5"), "--config", str(bad)]) == 2
    assert "collision.enabled" in capsys.readouterr().err
    bad.write_text(yaml.safe_dump({"sim": {"knock_translation": 0.0}}))
    assert main(["sim", str(tmp_path / "x.h5"), "--config", str(bad)]) == 2
    assert "sim.knock_translation" in capsys.readouterr().err


def test_knocked_trials_count_as_not_held():
    from simgrasp.report.metrics import confusion
    from simgrasp.sim.run import OUTCOME_TABLE, Agreement, parse_outcome_codes
    from simgrasp.sim.trial import KNOCKED

    names = parse_outcome_codes(OUTCOME_TABLE)
    assert names[KNOCKED] == "knocked"
    passed = np.array([True, True, False, True])
    outcome = np.array([HELD, KNOCKED, KNOCKED, DROPPED])
    agreement = Agreement.of(passed, outcome, names)
    # columns held, dropped, knocked; the passing knocked pair disagrees, the failing one agrees
    assert agreement.table.tolist() == [[1, 1, 1], [0, 0, 1]] and agreement.column(KNOCKED) == (1, 1)
    assert "sim knocked" in agreement.lines()[0] and agreement.lines()[-1].startswith("agreement 2 of 4 (50 %)")
    conf = confusion(passed, outcome, names)
    assert (conf.tp, conf.fp, conf.fn, conf.tn) == (1, 2, 0, 1) and conf.table_dict["knocked"] == (1, 1)
    assert (conf.agreement().k, conf.agreement().n) == (2, 4)
