#!/usr/bin/env python
"""Force-closure throughput: per-pair cvxpy (the reference implementations' way), the reference
path (one parameterised cvxpy problem, Clarabel) and the fast certified path on 1 and 2 threads,
all on the same pairs of one 500-grasp object, in one run.

    python scripts/bench_fc.py [--object drill] [--grasps 500] [--baseline-pairs 300] [--reference-pairs 3000]

Every pair of the grasps (n(n-1)/2 = 124,750 for 500) goes to force closure, with no pruning.
numba's kernels are compiled (or loaded from its cache) before timing.
The two cvxpy paths are timed on the first pairs and reported per pair.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
import warnings
from pathlib import Path

import cvxpy as cp
import numpy as np
from bench_common import bench_object

from simgrasp.forceclosure.contacts import find_contacts
from simgrasp.forceclosure.fast import FastSettings, solve_fast
from simgrasp.forceclosure.problem import FCProblem, make_problem, problem_matrices
from simgrasp.forceclosure.reference import solve_reference
from simgrasp.gripper.geometry import gripper_for, squeeze_force
from simgrasp.pipeline import pair_contacts


def all_pairs_problem(name: str, n_grasps: int, seed: int, cache: Path) -> FCProblem:
    """Every pair of n_grasps sampled grasps on a shipped object, contacts from its SDF."""
    obj, grasps, cfg = bench_object(name, n_grasps, seed, cache)
    gc = find_contacts(grasps, obj.sdf)
    keep = np.flatnonzero(gc.ok)
    i, j = np.triu_indices(len(keep), k=1)
    contacts, normals = pair_contacts(gc, np.stack([keep[i], keep[j]], axis=1))
    gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    return make_problem(contacts, normals, obj.com, obj.mass, obj.gravity, obj.friction, cfg.force_closure,
                        fmax=squeeze_force(gripper, cfg.force_closure.fmax))


def per_pair_cvxpy(problem: FCProblem, count: int) -> tuple[float, np.ndarray]:
    """A new cvxpy problem for every pair, as the reference implementations do."""
    grasp, _, _ = problem_matrices(problem)
    passed = np.zeros(count, dtype=bool)
    start = time.perf_counter()
    for k in range(count):
        f = cp.Variable(12)
        cons = []
        for i in range(4):
            cap = f[3 * i + 2] <= problem.fmax if problem.force_limit == "normal" else cp.norm(f[3 * i : 3 * i + 3]) <= problem.fmax
            cons += [cp.SOC(problem.mu * f[3 * i + 2], f[3 * i : 3 * i + 2]), cap]
        prob = cp.Problem(cp.Minimize(cp.norm(grasp[k] @ f + problem.wrench)), cons)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=cp.CLARABEL)
        passed[k] = prob.status == cp.OPTIMAL and prob.value < problem.eps
    return (time.perf_counter() - start) / count, passed


def subset(problem: FCProblem, count: int) -> FCProblem:
    return dataclasses.replace(problem, contacts=problem.contacts[:count], normals=problem.normals[:count])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="drill")
    parser.add_argument("--grasps", type=int, default=500)
    parser.add_argument("--baseline-pairs", type=int, default=300)
    parser.add_argument("--reference-pairs", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        problem = all_pairs_problem(args.object, args.grasps, args.seed, Path(tmp))
    m = len(problem)
    print(f"{m} pairs of {args.grasps} sampled grasps on {args.object} (mu {problem.mu}, load 10 x its weight)")
    solve_fast(subset(problem, 100), quality=True)  # compile (or load numba's cache) before timing

    t_base, base_passed = per_pair_cvxpy(problem, args.baseline_pairs)
    t0 = time.perf_counter()
    ref = solve_reference(subset(problem, args.reference_pairs), quality=False)
    t_ref = (time.perf_counter() - t0) / args.reference_pairs

    rows = [("per-pair cvxpy (new problem each pair)", t_base, f"{args.baseline_pairs} pairs"),
            ("reference path (parameterised cvxpy + Clarabel)", t_ref, f"{args.reference_pairs} pairs")]
    fast_results = {}
    for threads in (1, 2):
        settings = FastSettings(threads=threads)
        t0 = time.perf_counter()
        fast_results[threads] = solve_fast(problem, quality=False, settings=settings)
        rows.append((f"fast path, decisions, {threads} thread{'s' if threads > 1 else ''}",
                     (time.perf_counter() - t0) / m, f"{m} pairs, {fast_results[threads].undecided} to reference"))
    for threads in (1, 2):
        t0 = time.perf_counter()
        with_q = solve_fast(problem, quality=True, settings=FastSettings(threads=threads))
        rows.append((f"fast path, decisions + quality k*, {threads} thread{'s' if threads > 1 else ''}",
                     (time.perf_counter() - t0) / m, f"{m} pairs, {with_q.quality_undecided} k* to reference"))

    print(f"\n{'path':<52}{'pairs/s':>12}{'x baseline':>12}  on")
    for name, per_pair, on in rows:
        print(f"{name:<52}{1 / per_pair:>12,.0f}{t_base / per_pair:>12,.0f}  {on}")
    fast = fast_results[2]
    agree_ref = np.array_equal(fast.passed[: args.reference_pairs], ref.passed)
    agree_base = np.array_equal(fast.passed[: args.baseline_pairs], base_passed)
    print(f"\nfast decisions equal the reference on its {args.reference_pairs} pairs: {agree_ref}; "
          f"equal per-pair cvxpy on its {args.baseline_pairs}: {agree_base}")
    print(f"passed {fast.passed.sum()} of {m} ({fast.passed.mean():.1%})")


if __name__ == "__main__":
    main()
