#!/usr/bin/env python
"""Dynamic double-check throughput: trials per second and simulated-to-wall time on a shipped object.

    python scripts/bench_sim.py [--object mug] [--grasps 100] [--trials 40] [--workers 2] [--rounds 5] [--record]

Samples grasps on the object, runs the analytic pipeline, then simulates a seeded sample of the
pairs with the default protocol (half failing where there are enough, the rest passing), in one
process, then in --workers processes, each followed by its stepping limit, for --rounds rounds; it
prints the round whose share of the limit is the median one, and every round's share (the machine's
speed drifts between rounds, less within one). CoACD's decomposition is built (and cached) before timing.
With --record it then runs the same trials in one process without and with `sim --record`, for
each format (mcap, rrd, npz, and mcap+rrd, the default), best of --repeats interleaved runs, and
prints trials per CPU second and the size per trial.

**The stepping limit.** The same trials, in the same scene, stepped with no Python in the loop: each
trial's inputs are recorded once (every step's actuator targets, mocap poses and load), then
replayed open loop by `mujoco.rollout` (the load as each body's weight in `xfrc_applied`, gravity
off, which is the same force), one trial after another in one process and on --workers processes
(the trials dealt out round robin; on several processes both the real run and the limit are timed
from starting the processes). The table prints trials/s for the real trials and for the limit, and
the real rate as a share of the limit, per process count.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from simgrasp.config import CoACDConfig, Config, SDFConfig
from simgrasp.demo.run import object_rng
from simgrasp.gripper.geometry import gripper_for
from simgrasp.objects.model import make_object
from simgrasp.objects.shipped import load_shipped, shipped_config
from simgrasp.pipeline import run_pairs
from simgrasp.sampler import sample_grasps
from simgrasp.sim.agreement import Agreement
from simgrasp.sim.outcomes import OUTCOME_NAMES
from simgrasp.sim.motion import SHAKE_AXES
from simgrasp.sim.run import pair_trial, read_sim_input, run_sim, trial_scene
from simgrasp.sim.trial import UNLOAD_TIME
from simgrasp.sim.workers import worker_pool
from simgrasp.store.dataset import write_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="mug")
    parser.add_argument("--grasps", type=int, default=100)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true", help="also measure the cost of sim --record")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of real trials and limit, interleaved")
    parser.add_argument("--repeats", type=int, default=3, help="--record: best of this many interleaved runs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = dataclasses.replace(Config(seed=args.seed), sdf=SDFConfig(cache_dir=str(Path(tmp) / "sdf")),
                                   coacd=CoACDConfig(cache_dir=str(Path(tmp) / "coacd")))
        mesh, meta = load_shipped(args.object)
        cfg = shipped_config(base, meta)
        obj = make_object(mesh, cfg, name=args.object, mesh_path=str(meta.mesh_path), mass=meta.mass)
        sampled = sample_grasps(obj, cfg, object_rng(args.seed, args.object), count=args.grasps)
        result = run_pairs(obj, sampled.grasps, cfg)
        path = write_dataset(Path(tmp) / f"{args.object}.h5", result, cfg, source="bench")
        t0 = time.perf_counter()
        inp = read_sim_input(path, cfg)  # includes the CoACD decomposition
        t_coacd = time.perf_counter() - t0
        passed = inp.passed
        rng = np.random.default_rng(args.seed)
        pos = np.flatnonzero(passed)
        neg = np.flatnonzero(~passed)
        n_neg = min(len(neg), args.trials // 2)  # half failing where there are enough, the rest passing
        n_pos = min(len(pos), args.trials - n_neg)
        chosen = np.concatenate([rng.choice(pos, n_pos, replace=False), rng.choice(neg, n_neg, replace=False)])
        chosen = np.sort(chosen)
        gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
        print(f"{args.object}: {len(mesh.faces)} faces -> {len(inp.obj.parts)} CoACD hulls ({t_coacd:.1f} s, cached after)")
        print(f"{len(result.pairs)} pairs after the analytic stages, {int(passed.sum())} passed; "
              f"simulating {len(chosen)} ({int(passed[chosen].sum())} passing)")
        inputs = [record_inputs(inp, int(pair), gripper, cfg) for pair in chosen]
        # each round: the real trials, then the limit, on 1 and on --workers processes; the share is
        # taken round by round, so that the machine's drift between rounds does not enter it
        timings: dict[int, list[tuple[float, float]]] = {1: [], args.workers: []}
        for _ in range(args.rounds):
            for workers in timings:
                wcfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=workers))
                t0 = time.perf_counter()
                summary = run_sim(inp, chosen, wcfg, gripper, progress=False)
                real = time.perf_counter() - t0
                timings[workers].append((real, stepping_limit(inp, inputs, gripper, cfg, workers)))
        sim_time = float(np.nansum(summary.figures["sim_time"]))
        if args.record:
            recorded = bench_record(path, inp, chosen, cfg, gripper, Path(tmp), args.repeats)
    steps = sum(len(control) for _, control in inputs)
    print(f"\n{'processes':>9}{'trials/s':>10}{'sim s / wall s':>16}{'limit, trials/s':>17}{'share of limit':>16}"
          f"   (the round of the median share, of {args.rounds}; all shares)")
    for workers, rounds in timings.items():
        shares = [lim / r for r, lim in rounds]
        real, limit = rounds[int(np.argsort(shares)[len(shares) // 2])]  # the median round, self-consistent
        print(f"{workers:>9}{len(chosen) / real:>10.1f}{sim_time / real:>16.1f}{len(chosen) / limit:>17.1f}"
              f"{limit / real:>15.0%}   ({', '.join(f'{x:.0%}' for x in sorted(shares))})")
    print(f"limit: {steps:,} steps of the same trials replayed by mujoco.rollout "
          f"({steps / np.median([r[1] for r in timings[1]]):,.0f} steps/s in one process, median); on several, "
          "both include starting the processes")
    out = summary.outcome[chosen]
    agreement = Agreement.of(passed[chosen], out, OUTCOME_NAMES)
    counts = ", ".join(f"{name} {int((out == code).sum())}" for code, name in OUTCOME_NAMES.items() if (out == code).any())
    print(f"\noutcomes: {counts}; {agreement.headline()}")
    if args.record:
        print(f"\n{'sim --record, 1 process':<24}{'trials/CPU s':>13}{'KB per trial':>14}   (best of {args.repeats})")
        for formats, rate, size in recorded:
            print(f"{formats:<24}{rate:>13.2f}{size / 1024 if size else float('nan'):>14.0f}")
    sim = cfg.sim
    print(f"protocol, at most: approach and close {sim.approach_time + sim.close_time:.2f} s, load "
          f"{sim.settle_time + sim.lift_time:.2f} s, ramp {sim.ramp_time + sim.dwell_time:.2f} s, shake and hold "
          f"{UNLOAD_TIME + SHAKE_AXES / sim.shake_frequency + sim.hold_time:.2f} s; "
          f"mean simulated {np.nanmean(summary.figures['sim_time'][chosen]):.2f} s per trial")


CONTROL_SPEC = (mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS
                | mujoco.mjtState.mjSTATE_MOCAP_QUAT | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


def record_inputs(inp, pair: int, gripper, cfg) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """(initial state (nstate,), controls (steps, ncontrol)) of one pair's trial as `simgrasp sim` runs it:
    before every mj_step, the actuator targets, mocap poses and each body's weight (mass × the
    trial's gravity at that step) as an applied force at its centre of mass."""
    model, scene = trial_scene(inp, gripper, cfg)
    real_step = mujoco.mj_step
    first: list[np.ndarray] = []
    rows: list[np.ndarray] = []
    weight = np.zeros((model.nbody, 6))

    def logged_step(m: mujoco.MjModel, d: mujoco.MjData, nstep: int = 1) -> None:
        if not first:
            state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
            mujoco.mj_getState(m, d, state, STATE_SPEC)
            first.append(state)
        weight[:, :3] = m.body_mass[:, None] * m.opt.gravity[None, :]
        rows.append(np.concatenate([d.ctrl, weight.ravel(), d.mocap_pos.ravel(), d.mocap_quat.ravel()]))  # mjtState order
        real_step(m, d, nstep)

    mujoco.mj_step = logged_step
    try:
        pair_trial(model, scene, inp, pair, gripper, cfg)
    finally:
        mujoco.mj_step = real_step
    return first[0], np.asarray(rows)


def _replay(args: tuple) -> float:  # type: ignore[type-arg]
    """Seconds to step these trials with mujoco.rollout, one after another (gravity off: the recorded
    weights stand in for it)."""
    inp, gripper, cfg, trials = args
    model, _ = trial_scene(inp, gripper, cfg)
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    t0 = time.perf_counter()
    for state, control in trials:
        rollout.rollout(model, data, state[None], control[None], control_spec=CONTROL_SPEC)
    return time.perf_counter() - t0


def stepping_limit(inp, inputs, gripper, cfg, workers: int) -> float:  # type: ignore[no-untyped-def]
    """Wall seconds of the recorded trials replayed on `workers` processes, dealt out round robin: in
    one process its stepping time; on several, from starting the processes to the last one's end,
    as `sim` on several workers is timed."""
    chunks = [(inp, gripper, cfg, inputs[w::workers]) for w in range(workers)]
    if workers == 1:
        return _replay(chunks[0])
    t0 = time.perf_counter()
    with worker_pool(workers) as pool:  # started as run_sim starts its workers
        list(pool.map(_replay, chunks))
    return time.perf_counter() - t0


def bench_record(path: Path, inp, chosen, cfg, gripper, tmp: Path, repeats: int) -> list[tuple[str, float, float]]:  # type: ignore[no-untyped-def]
    """Trials per CPU second in one process without and with `sim --record` (start, trials,
    index.json and outcomes.mcap included; the sinks imported beforehand; CPU time of the process,
    rerun's writer thread included, so that other load on the machine does not count), best of
    `repeats` interleaved runs, and the mean file size per trial."""
    from simgrasp.record.sink import FORMATS, sink_for
    from simgrasp.record.trials import SimRecorder

    for name in FORMATS:
        sink_for(name)  # import rerun and mcap once, outside the timing (about 1 s per process)
    wcfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=1))
    variants = ("", "mcap", "rrd", "npz", "mcap,rrd")
    best = dict.fromkeys(variants, 0.0)
    size = dict.fromkeys(variants, 0.0)
    for _ in range(repeats):
        for formats in variants:
            directory = tmp / f"rec_{formats.replace(',', '_')}"
            recorder = SimRecorder(directory, formats, "all") if formats else None
            t0 = time.process_time()
            if recorder is not None:
                recorder.start(path, inp, chosen, wcfg, gripper)
            summary = run_sim(inp, chosen, wcfg, gripper, recorder, progress=False)
            if recorder is not None:
                recorder.finish(summary)
            best[formats] = max(best[formats], len(chosen) / (time.process_time() - t0))
            if formats:
                size[formats] = sum(f.stat().st_size for f in directory.glob("pair_*")) / len(chosen)
    return [(f or "(no recording)", best[f], size[f]) for f in variants]


if __name__ == "__main__":
    main()
