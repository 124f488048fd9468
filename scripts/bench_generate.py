"""How `simgrasp generate` scales: one fixed run on 1 and 2 local workers and on local Ray.

    python scripts/bench_generate.py [--objects mug,can,box,drill] [--grasps 60] [--trials 8]

The baseline is the same run on one local worker, measured in the same invocation. Each run starts
from an empty run directory, with the SDF and CoACD caches and numba's kernels warm (a first run
fills them and is not counted). Ray's start-up (ray.init of a local instance) is timed apart.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import yaml

from simgrasp.generate.run import generate


def run_config(folder: Path, objects: list[str], grasps: int, trials: int) -> Path:
    path = folder / "run.yaml"
    path.write_text(yaml.safe_dump({"seed": 0, "objects": [{"shipped": o} for o in objects],
                                    "grasps": {"count": grasps}, "simulate": {"trials": trials}}))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", default="mug,can,box,drill")
    parser.add_argument("--grasps", type=int, default=60)
    parser.add_argument("--trials", type=int, default=8)
    args = parser.parse_args()
    objects = args.objects.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        config = run_config(root, objects, args.grasps, args.trials)
        generate(config, root / "warm", workers=1, progress=False)  # caches and kernels
        rows = []
        for label, executor, workers in (("local, 1 worker", "local", 1), ("local, 2 workers", "local", 2),
                                         ("ray (local), 2 CPUs", "ray", 2)):
            if executor == "ray":
                import ray

                start = time.perf_counter()
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
                print(f"ray.init (local, {workers} CPUs): {time.perf_counter() - start:.1f} s")
            start = time.perf_counter()
            summary = generate(config, root / label.replace(" ", "_").replace(",", ""), executor=executor,
                               workers=workers, progress=False)
            wall = time.perf_counter() - start
            assert not summary.failed, summary.failed
            rows.append((label, wall, summary.total("fc_input"), summary.total("sim_run")))
        base = rows[0][1]
        print(f"{len(objects)} objects x {args.grasps} grasps, {args.trials} trials each")
        print(f"{'executor':22s} {'wall s':>7s} {'objects/min':>11s} {'pairs/s':>8s} {'trials/s':>8s} {'speed-up':>8s}")
        for label, wall, pairs, trials in rows:
            print(f"{label:22s} {wall:7.1f} {60 * len(objects) / wall:11.1f} {pairs / wall:8.0f} "
                  f"{trials / wall:8.2f} {base / wall:7.2f}x")


if __name__ == "__main__":
    main()
