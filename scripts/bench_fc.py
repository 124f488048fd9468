#!/usr/bin/env python
"""Force-closure throughput of the default run: the decision with k* (the default, `quality: true`)
beside the decision alone, on the pairs the analytic pipeline hands to force closure, against
per-pair cvxpy (a new problem for every pair, as the reference implementations do), in one run.

    python scripts/bench_fc.py [--drill-grasps 500] [--demo-grasps 100] [--baseline-pairs 200]
                               [--threads 2] [--objects drill,box,...]

Rows: the drill with the sampler's default NMS (as `simgrasp sample --grasps 500` gives), then each
of the demo's objects with its 100 sampled grasps (`configs/demo.yaml`). Contacts are the default
pad patches (4 points a jaw, G is 6 x 48), the default force limit (`gripper`: each gripper's two
jaws' normal forces at most 2F). Each problem is solved by:

- decision + k* (default): the k* bracket to quality_rtol, whose certificates decide the pairs;
- decision alone (`quality: false`): the same bracket, stopped once it excludes the load;
- per-pair cvxpy on the first --baseline-pairs pairs, timed per pair.

Numba's kernels are loaded before timing; a last row times the first call in a fresh process.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import cvxpy as cp
import numpy as np
from bench_common import bench_object

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.fast import FastSettings, solve_fast
from simgrasp.forceclosure.problem import FCProblem, FCResult, make_problem, problem_matrices
from simgrasp.objects.shipped import shipped_objects
from simgrasp.pipeline import run_pairs

FIRST_CALL = """
import time, numpy as np
t0 = time.perf_counter()
from simgrasp.forceclosure.fast import solve_fast, _residual
from simgrasp.forceclosure.problem import FCProblem
d = np.load({path!r})
p = FCProblem(**{{k: (d[k] if d[k].ndim else float(d[k])) for k in d.files}})
t1 = time.perf_counter()
_residual(np.zeros((6, 12)), np.zeros(12), np.zeros(6), np.zeros(6))  # numba's own start-up, paid once per process
t2 = time.perf_counter()
solve_fast(p)
print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}} {{time.perf_counter() - t2:.3f}}")
"""


def pipeline_problem(name: str, grasps: int, seed: int, cache: Path) -> tuple[FCProblem, int]:
    """The force-closure problem the analytic pipeline builds for `grasps` sampled grasps (default NMS)."""
    obj, sampled, cfg = bench_object(name, grasps, seed, cache, nms=True)
    decide_only = dataclasses.replace(cfg, force_closure=dataclasses.replace(cfg.force_closure, quality=False))
    result = run_pairs(obj, sampled, decide_only)
    problem = make_problem(result.contacts, result.normals, obj.com, obj.mass, obj.gravity, obj.friction,
                           cfg.force_closure, fmax=result.fmax, patches=result.patches)
    return problem, len(result.grasps)


def per_pair_cvxpy(problem: FCProblem, count: int) -> tuple[float, np.ndarray]:
    """A new cvxpy problem for every pair: patch points in their friction cones, the normal forces
    capped per jaw at F ("normal") or per gripper at 2F ("gripper", the default)."""
    grasp, _, _ = problem_matrices(problem)
    nv = grasp.shape[2] // 12
    jaws_per_cap, cap = (2, 2 * problem.fmax) if problem.force_limit == "gripper" else (1, problem.fmax)
    passed = np.zeros(count, dtype=bool)
    start = time.perf_counter()
    for k in range(count):
        f = cp.Variable(grasp.shape[2])
        cons = [cp.SOC(problem.mu * f[3 * q + 2], f[3 * q : 3 * q + 2]) for q in range(4 * nv)]
        per_cap = jaws_per_cap * nv  # contiguous points: jaws 0, 1 are one gripper
        cons += [sum(f[3 * (c * per_cap + v) + 2] for v in range(per_cap)) <= cap for c in range(4 // jaws_per_cap)]
        prob = cp.Problem(cp.Minimize(cp.norm(grasp[k] @ f + problem.wrench)), cons)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=cp.CLARABEL)
        passed[k] = prob.status == cp.OPTIMAL and prob.value < problem.eps
    return (time.perf_counter() - start) / count, passed


def timed(problem: FCProblem, quality: bool, settings: FastSettings, repeats: int = 3) -> tuple[float, FCResult]:
    """The best of `repeats` wall times (s) and the result."""
    best, result = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = solve_fast(problem, quality=quality, settings=settings)
        best = min(best, time.perf_counter() - t0)
    return best, result


def first_call(problem: FCProblem, folder: Path) -> tuple[float, float, float]:
    """In a fresh interpreter, seconds for: the imports, numba's start-up (the first call of any
    compiled function; the pipeline pays it in its first stage), the first solve_fast (loading its
    kernels from numba's cache), on 200 of the problem's pairs."""
    path = folder / "first.npz"
    sub = {f.name: getattr(problem, f.name) for f in dataclasses.fields(problem)}
    for key in ("contacts", "normals", "patches"):
        sub[key] = sub[key][:200]
    np.savez(path, **{k: v for k, v in sub.items() if not isinstance(v, str)})
    out = subprocess.run([sys.executable, "-c", FIRST_CALL.format(path=str(path))], capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[0]), float(out[1]), float(out[2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--drill-grasps", type=int, default=500)
    parser.add_argument("--demo-grasps", type=int, default=100)
    parser.add_argument("--baseline-pairs", type=int, default=200)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--objects", default=None, help="comma-separated demo objects (default: all nine)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    settings = FastSettings(threads=args.threads)
    names = args.objects.split(",") if args.objects else shipped_objects()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp)
        cases = [("drill", args.drill_grasps)] + [(name, args.demo_grasps) for name in names]
        problems = []
        for name, count in cases:
            problem, kept = pipeline_problem(name, count, args.seed, cache)
            problems.append((f"{name} ({kept} grasps)", problem))
        solve_fast(problems[0][1], quality=True, settings=settings)  # load numba's kernels before timing
        for label, problem in problems:
            t_k, with_k = timed(problem, True, settings)
            t_d, alone = timed(problem, False, settings)
            count = min(args.baseline_pairs, len(problem))
            t_base, base_passed = per_pair_cvxpy(problem, count)
            same = np.array_equal(with_k.passed, alone.passed) and np.array_equal(with_k.passed[:count], base_passed)
            rows.append((label, len(problem), len(problem) / t_d, len(problem) / t_k, t_k / t_d, 1 / t_base,
                         t_base * len(problem) / t_k, same, with_k.first_order, with_k.quality_undecided))
        t_import, t_numba, t_first = first_call(problems[0][1], cache)

    print(f"force closure, {args.threads} threads, pad patches (G 6 x 48), force limit "
          f"{problems[0][1].force_limit}, load 10 x the weight\n")
    print("| object | pairs | decision alone, pairs/s | decision + k*, pairs/s | k* time / decision time "
          "| per-pair cvxpy, pairs/s | default × cvxpy | decisions equal | first-order | k* to Clarabel |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, m, dec, dk, ratio, base, speed, same, fo, qu in rows:
        print(f"| {label} | {m:,} | {dec:,.0f} | {dk:,.0f} | {ratio:.2f} | {base:,.0f} | {speed:,.0f} | {same} | {fo} | {qu} |")
    total_m = sum(r[1] for r in rows[1:])
    if total_m:
        t_dec = sum(r[1] / r[2] for r in rows[1:])
        t_k = sum(r[1] / r[3] for r in rows[1:])
        print(f"| **demo objects, all** | {total_m:,} | {total_m / t_dec:,.0f} | {total_m / t_k:,.0f} | {t_k / t_dec:.2f} "
              "| | | | | |")
    print(f"first call in a fresh process: imports {t_import:.2f} s, numba's start-up {t_numba:.2f} s, "
          f"then the first solve_fast (its kernels from numba's cache) {t_first:.2f} s")
    print(f"(per-pair cvxpy on the first {args.baseline_pairs} pairs of each object; "
          f"default {ForceClosureConfig().quality_rtol:g} relative k* bracket)")


if __name__ == "__main__":
    main()
