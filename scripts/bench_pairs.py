#!/usr/bin/env python
"""Time every stage of the analytic pipeline on one shipped object with 500 sampled grasps.

    python scripts/bench_pairs.py [--object drill] [--grasps 500] [--solver fast|reference]
                                  [--no-collision] [--no-distance-pruning]

NMS is off, so exactly --grasps grasps reach pairing. The SDF is built (and cached) and the
compiled kernels are loaded before timing starts: the numbers exclude the first SDF build and
numba's compilation, which happen once per machine. After the pipeline, collision
pruning is timed once more on all n(n-1)/2 pairs (124,750 for 500 grasps), distance pruning off.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_common import bench_object

from simgrasp.collision.pairs import grippers_collide
from simgrasp.collision.rules import prune_collisions
from simgrasp.config import CollisionConfig, Config, ForceClosureConfig, PairingConfig
from simgrasp.gripper.geometry import load_gripper
from simgrasp.gripper.placement import gripper_parts
from simgrasp.pipeline import run_pairs
from simgrasp.store.dataset import write_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="drill")
    parser.add_argument("--grasps", type=int, default=500)
    parser.add_argument("--solver", default="fast", choices=["reference", "fast"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-collision", action="store_true", help="switch the collision checks off")
    parser.add_argument("--no-distance-pruning", action="store_true", help="every pair goes to the collision checks")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = dataclasses.replace(
            Config(seed=args.seed),
            force_closure=ForceClosureConfig(solver=args.solver),
            collision=CollisionConfig(enabled=not args.no_collision),
            pairing=PairingConfig(distance_pruning=not args.no_distance_pruning),
        )
        t0 = time.perf_counter()
        obj, grasps, cfg = bench_object(args.object, args.grasps, args.seed, Path(tmp), base)
        sdf_build = time.perf_counter() - t0
        if args.solver == "fast":  # load numba's compiled force-closure kernels
            run_pairs(obj, grasps[np.arange(20)], cfg)
        gripper = load_gripper(cfg.gripper.model)
        all_pairs = np.stack(np.triu_indices(len(grasps), 1), axis=1)
        prune_collisions(grasps, all_pairs[:1000], obj.sdf, gripper, cfg.collision,
                         opening_margin=cfg.gripper.opening_margin)  # load the compiled kernels
        t0 = time.perf_counter()
        result = run_pairs(obj, grasps, cfg, progress=True)
        t1 = time.perf_counter()
        write_dataset(Path(tmp) / "bench.h5", result, cfg, source="bench")
        t_write = time.perf_counter() - t1
        total = time.perf_counter() - t0
        t0 = time.perf_counter()
        every = prune_collisions(grasps, all_pairs, obj.sdf, gripper, cfg.collision,
                                 opening_margin=cfg.gripper.opening_margin)
        t_every = time.perf_counter() - t0
        t0 = time.perf_counter()
        parts = gripper_parts(grasps, gripper, cfg.gripper.opening_margin)
        gg_hit = grippers_collide(parts, all_pairs, cfg.collision.clearance)
        t_gg = time.perf_counter() - t0
    s = result.stats
    print(f"object {args.object} ({obj.mass:.3f} kg, mu {obj.friction}), {len(grasps)} sampled grasps, solver {args.solver}")
    print(f"SDF build and grasp sampling (excluded): {sdf_build:.3f} s")
    print(f"pairs formed {s['pairs_formed']}, after distance {s['pairs_after_distance']}, "
          f"after collision {s['pairs_after_collision']}, force closure on {s['fc_input']}, passed {s['fc_passed']}")
    print(f"{'stage':<16}{'seconds':>10}")
    for stage, seconds in result.timings.items():
        print(f"{stage:<16}{seconds:>10.3f}")
    print(f"{'write_hdf5':<16}{t_write:>10.3f}")
    print(f"{'total':<16}{total:>10.3f}")
    if s["fc_input"]:
        print(f"force closure: {s['fc_input'] / result.timings['force_closure']:.0f} pairs/s")
    es = every.stats()
    print(f"collision pruning of all {len(all_pairs)} pairs: {t_every:.3f} s "
          f"({es['collision_failed_grasps']} of {len(grasps)} grasps rejected, "
          f"{es['pruned_collision_gripper_gripper']} pairs gripper-gripper, {es['pairs_after_collision']} kept)")
    print(f"gripper-gripper test alone on all {len(all_pairs)} pairs: {t_gg:.3f} s ({int(gg_hit.sum())} collide)")


if __name__ == "__main__":
    main()
