#!/usr/bin/env python
"""Time every stage of the analytic pipeline on one object with 500 grasps.

    python scripts/bench_pairs.py [--grasps 500] [--solver reference|fast] [--no-collision]
                                  [--no-distance-pruning]

The SDF is built (and cached) and the compiled collision kernels are loaded before timing starts:
the numbers exclude the first SDF build and numba's compilation. After the pipeline, collision
pruning is timed once more on all n(n-1)/2 pairs (124,750 for 500 grasps), distance pruning off.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from simgrasp.collision import prune_collisions
from simgrasp.collision_pairs import grippers_collide
from simgrasp.config import CollisionConfig, Config, ForceClosureConfig, NMSConfig, PairingConfig, SDFConfig
from simgrasp.dataset import write_dataset
from simgrasp.demo_data import box_face_grasps, demo_box
from simgrasp.gripper import load_gripper
from simgrasp.object_model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.placement import gripper_parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grasps", type=int, default=500)
    parser.add_argument("--solver", default="reference", choices=["reference", "fast"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-collision", action="store_true", help="switch the collision checks off")
    parser.add_argument("--no-distance-pruning", action="store_true", help="every pair goes to the collision checks")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        # NMS off so exactly --grasps grasps reach pairing
        cfg = dataclasses.replace(
            Config(seed=args.seed),
            sdf=SDFConfig(cache_dir=str(Path(tmp) / "sdf")),
            nms=NMSConfig(translation=0.0, rotation_deg=0.0),
            force_closure=ForceClosureConfig(solver=args.solver),
            collision=CollisionConfig(enabled=not args.no_collision),
            pairing=PairingConfig(distance_pruning=not args.no_distance_pruning),
        )
        mesh = demo_box()
        grasps = box_face_grasps(mesh.extents, args.grasps, np.random.default_rng(args.seed), tilt_deg=30.0)
        t0 = time.perf_counter()
        obj = make_object(mesh, cfg, name="demo_box", mass=0.4)
        sdf_build = time.perf_counter() - t0
        gripper = load_gripper(cfg.gripper.model)
        all_pairs = np.stack(np.triu_indices(len(grasps), 1), axis=1)
        prune_collisions(grasps, all_pairs[:1000], obj.sdf, gripper, cfg.collision)  # load the compiled kernels
        t0 = time.perf_counter()
        result = run_pairs(obj, grasps, cfg, progress=True)
        t1 = time.perf_counter()
        write_dataset(Path(tmp) / "bench.h5", result, cfg, source="bench")
        t_write = time.perf_counter() - t1
        total = time.perf_counter() - t0
        t0 = time.perf_counter()
        every = prune_collisions(grasps, all_pairs, obj.sdf, gripper, cfg.collision)
        t_every = time.perf_counter() - t0
        t0 = time.perf_counter()
        parts = gripper_parts(grasps, gripper, cfg.collision.opening_margin)
        gg_hit = grippers_collide(parts, all_pairs, cfg.collision.clearance)
        t_gg = time.perf_counter() - t0
    s = result.stats
    print(f"object demo_box, {len(grasps)} grasps, solver {args.solver}")
    print(f"first SDF build (excluded): {sdf_build:.3f} s")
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
