"""scripts/bench_sim.py's stepping limit replays the same trial: recorded inputs, stepped by mujoco.rollout,
carry the object where the trial itself carried it."""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout

from conftest import load_script
from simgrasp.gripper.geometry import gripper_for
from simgrasp.sim.outcomes import LOAD
from simgrasp.sim.run import pair_trial, read_sim_input, trial_scene


def test_the_replayed_inputs_reproduce_the_trial(six_pair_file):
    bench = load_script("bench_sim")
    path, cfg = six_pair_file
    inp = read_sim_input(path, cfg)
    gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    state, control = bench.record_inputs(inp, 0, gripper, cfg)
    model, scene = trial_scene(inp, gripper, cfg)
    trial = pair_trial(model, scene, inp, 0, gripper, cfg, record=True)
    assert len(control) == round(trial.sim_time / model.opt.timestep)  # one row a step
    model.opt.gravity[:] = 0.0  # the recorded weights stand in for gravity
    states, _ = rollout.rollout(model, mujoco.MjData(model), state[None], control[None],
                                control_spec=bench.CONTROL_SPEC)
    times, replayed = states[0, :, 0], states[0, :, 1 + scene.object_qpos:4 + scene.object_qpos]  # time, then qpos
    samples = trial.trajectory
    lifted = np.flatnonzero(samples.phase == LOAD)[-1]  # the last sample before the ramp: lifted, at 1 g
    assert samples.object_pose[lifted, 2] - samples.object_pose[0, 2] > 0.5 * cfg.sim.lift_height
    step = int(np.argmin(np.abs(times - samples.time[lifted])))
    assert np.linalg.norm(replayed[step] - samples.object_pose[lifted, :3]) < 0.002
    # to the end (the ramp, where this box lets go, amplifies rounding): still the same trial
    assert np.linalg.norm(replayed[-1] - samples.object_pose[-1, :3]) < 0.02
