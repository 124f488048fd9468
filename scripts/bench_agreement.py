#!/usr/bin/env python
"""Label fidelity: how often the analytic label (force closure at k = 10) and the MuJoCo trial agree.

    python scripts/bench_agreement.py [--objects banana,mug] [--grasps 150] [--trials 40] [--seeds 0,1,2,3]
                                      [--workers 2] [--dump trials.npz]

For each shipped object and each seed S, as `simgrasp demo --grasps 150 --sim 40` does with `seed: S`
in its config: sample the grasps (seeded by S and the object), run the analytic pipeline, then
simulate a seeded sample of the pairs, half analytically passing and half failing where the object
has failing pairs. One seed decides
about 20 trials of an object, too few to tell 80 % from 60 %, so the tables pool four seeds by
default, and a table per seed shows the spread. It prints

- per object, the analytic label (pass/fail) against held and not held, the agreement over every
  trial that ran less sim errors (passed and held, or failed and not held: dropped, supported, pushed,
  knocked, ... all count as not held; simgrasp.sim.agreement), the agreement over the held or dropped
  trials only (labelled so, for comparison with older figures), and each outcome's trials as
  analytic pass / fail, the sim errors apart;
- the hold rate per k* bin (held / (trials less sim errors)), with up to `--zero` more pairs per object
  whose k* is 0 (they enter only this table), and the constructed k* = 0 pairs below;
- the median, 90th percentile and maximum of every per-trial figure of /pairs/sim (closing motion,
  the pads' distance to the analytic contacts and patches, penetration, peak acceleration, ...).

k* = 0 pairs. Under the pad model a sampled pair has k* = 0 only when rank(G) < 6: a jaw's force
set holds every squeeze, and two antipodal jaws with friction can push a patch point in any
direction, so with rank(G) = 6 any load is held once it is small enough. rank(G) < 6 needs every
patch point of both grippers on one line, which the collision rules rule out for two grippers
closing on a sampled object. So the shipped objects have none, and the bench adds constructed ones
(`--zero 0` leaves them out): a spiked dumbbell, two octahedra joined by a bar off the line of their
apexes, each gripper closing on one octahedron's two apexes (above or below it). The four apexes lie
on one line, rank(G) = 5, k* = 0; the bar and a weight put the centre of mass off that line, so the
weight turns the object about it, which point contacts cannot stop.

`--relabel gripper` also labels the simulated pairs with another force limit (the coupled-finger
limit `gripper`, on the reference solver, for the simulated pairs only) and prints the agreement
of those labels with the same trials: the selection and the trials stay those of the configured
limit, only the label changes.

`--set KEY=VALUE` (repeatable) or `--config C.yaml` change the configuration, e.g.
`--set contacts.jaw=line --set contacts.normals=mesh` for the point-finger contact model. `--dump`
writes every trial's object, pair, k*, label, outcome and figures to an .npz file. Run it with the
package importable (`pip install -e .`, or `PYTHONPATH=.` from the checkout).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh
import yaml

from simgrasp.config import config_from_dict
from simgrasp.demo.run import object_rng
from simgrasp.forceclosure.problem import make_problem
from simgrasp.forceclosure.reference import solve_reference
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import gripper_for
from simgrasp.objects.model import make_object
from simgrasp.objects.shipped import load_shipped, shipped_config, shipped_objects
from simgrasp.pipeline import run_pairs
from simgrasp.sampler import sample_grasps
from simgrasp.sim.agreement import Agreement
from simgrasp.sim.outcomes import OUTCOME_CODES, SIM_ERROR
from simgrasp.sim.run import read_sim_input, run_sim, select_pairs
from simgrasp.store.dataset import write_dataset

K_ZERO = 1e-3  # k* at most this is 0: the fast path brackets k* to within quality_atol = 1e-3 weights
BINS = [(-np.inf, K_ZERO, "k* = 0"), (K_ZERO, 5.0, "(0, 5]"), (5.0, 9.0, "(5, 9]"), (9.0, 12.0, "(9, 12]"),
        (12.0, 20.0, "(12, 20]"), (20.0, np.inf, "> 20")]
HELD, DROPPED = 1, 0


def outcome_names() -> dict[int, str]:
    """Code -> name, from the simulator's own table (the /pairs/sim/outcome code table)."""
    return dict(OUTCOME_CODES)


ZERO_CASES = ((0.08, 0.035), (0.10, 0.06))  # the constructed k* = 0 objects: half spacing D (m), weight offset (m)


def spiked_dumbbell(half_spacing: float, weight_offset: float, apex: float = 0.02) -> trimesh.Trimesh:
    """Two octahedra (apexes `apex` from their centres) at x = ±half_spacing, joined by a bar at
    y ∈ [12, 20] mm (clear of the pads, which span |y| ≤ 10 mm) carrying a weight that reaches to
    y = 15 mm + weight_offset: the centre of mass lies off the x axis, the line of the four apexes."""
    def octahedron(cx: float) -> trimesh.Trimesh:
        v = np.array([[apex, 0, 0], [-apex, 0, 0], [0, apex, 0], [0, -apex, 0], [0, 0, apex], [0, 0, -apex]])
        return trimesh.convex.convex_hull(v + [cx, 0.0, 0.0])
    d = half_spacing
    bar = trimesh.creation.box(bounds=[[-d, 0.012, -0.004], [d, 0.02, 0.004]])
    weight = trimesh.creation.box(bounds=[[-0.02, 0.015, -0.01], [0.02, 0.015 + weight_offset, 0.01]])
    return trimesh.boolean.union([octahedron(-d), octahedron(d), bar, weight], engine="manifold")


def apex_grasps(half_spacing: float, apex: float = 0.02) -> Grasps:
    """(4, 17): on each octahedron a grasp closing along x on its two x apexes, approaching from above
    (−z) or from below (+z); two grasps on one octahedron are too close to pair, the other four pairs remain."""
    rot, t = [], []
    for cx in (-half_spacing, half_spacing):
        for s in (1.0, -1.0):
            x, y = np.array([0.0, 0.0, -s]), np.array([1.0, 0.0, 0.0])  # approach, closing
            rot.append(np.stack([x, y, np.cross(x, y)], axis=1))
            t.append([cx, 0.0, 0.0])
    n = len(t)
    return Grasps.from_rows(np.full(n, 0.5), np.full(n, 2 * apex + 0.01), np.full(n, 0.02), np.asarray(rot),
                            np.asarray(t))


def in_bin(k: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (k > lo) & (k <= hi)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", default=None, help="comma-separated shipped objects (default: all nine)")
    parser.add_argument("--grasps", type=int, default=150)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seeds", default="0,1,2,3",
                        help="comma-separated seeds; each one samples, selects and simulates anew, and the tables "
                             "pool them (default 0,1,2,3: 40 trials an object decide too few pairs for one seed)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--zero", type=int, default=10,
                        help="also simulate up to this many pairs with k* = 0 per object, for the k* table only")
    parser.add_argument("--dump", default=None, help="write every trial to this .npz")
    parser.add_argument("--relabel", default=None, choices=["normal", "norm", "gripper"],
                        help="also label the simulated pairs with this force limit and print that agreement")
    parser.add_argument("--config", default=None, help="a config file (default: the built-in defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config key, e.g. --set contacts.jaw=line (YAML value)")
    args = parser.parse_args()
    names = args.objects.split(",") if args.objects else shipped_objects()
    data = yaml.safe_load(Path(args.config).read_text()) if args.config else {}
    data = data or {}
    for item in args.set:
        key, _, value = item.partition("=")
        node = data
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    seeds = [int(v) for v in args.seeds.split(",")]
    data["seed"] = seeds[0]
    base = config_from_dict(data, "bench_agreement")
    base = dataclasses.replace(base, sim=dataclasses.replace(base.sim, workers=args.workers))
    codes = outcome_names()
    rows: dict[str, list] = {k: [] for k in ("object", "seed", "pair", "quality", "passed", "outcome", "extra",
                                             "constructed", "quality_alt", "passed_alt")}
    figures: dict[str, list] = {}
    extra: dict[str, list] = {"contacts": [], "normals": []}
    t_total = time.perf_counter()
    t_sim = 0.0
    def simulate(name: str, obj, grasps: Grasps, cfg, tmp: str, constructed: bool = False,  # type: ignore[no-untyped-def]
                 label: str | None = None) -> float:
        """The analytic pipeline and the trials of one object (its file `name`, its rows `label`); its rows
        go to `rows`, `figures`, `extra`."""
        result = run_pairs(obj, grasps, cfg)
        path = write_dataset(Path(tmp) / f"{name}.h5", result, cfg, source=f"bench:{name}")
        inp = read_sim_input(path, cfg)
        gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
        chosen = np.empty(0, np.int64) if constructed else select_pairs(inp.passed, str(args.trials), cfg)
        zero = np.setdiff1d(np.flatnonzero(result.fc.quality <= K_ZERO), chosen)
        zero = np.sort(np.random.default_rng(cfg.seed).permutation(zero)[: args.zero])
        is_zero = np.isin(np.sort(np.concatenate([chosen, zero])), zero)
        chosen = np.sort(np.concatenate([chosen, zero]))
        t0 = time.perf_counter()
        summary = run_sim(inp, chosen, cfg, gripper, progress=False)
        rows["extra"] += is_zero.tolist()
        rows["constructed"] += [constructed] * len(chosen)
        rows["object"] += [label or name] * len(chosen)
        rows["seed"] += [cfg.seed] * len(chosen)
        rows["pair"] += chosen.tolist()
        rows["quality"] += result.fc.quality[chosen].tolist()
        rows["passed"] += result.fc.passed[chosen].tolist()
        rows["outcome"] += summary.outcome[chosen].tolist()
        if args.relabel:  # the same pairs labelled with another force limit (reference solver)
            fc_cfg = dataclasses.replace(cfg.force_closure, force_limit=args.relabel)
            problem = make_problem(result.contacts[chosen], result.normals[chosen], obj.com, obj.mass, obj.gravity,
                                   obj.friction, fc_cfg, fmax=result.fmax,
                                   patches=None if result.patches is None else result.patches[chosen])
            alt = solve_reference(problem, quality=True)
            rows["quality_alt"] += alt.quality.tolist()
            rows["passed_alt"] += alt.passed.tolist()
        extra["contacts"].append(result.contacts[chosen])
        extra["normals"].append(result.normals[chosen])
        for key, values in summary.figures.items():
            figures.setdefault(key, []).append(np.asarray(values)[chosen])
        for p, err in list(summary.errors.items())[:2]:
            print(f"  {name} pair {p}: {err}")
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            seeded = dataclasses.replace(base, seed=seed)
            for name in names:
                mesh, meta = load_shipped(name)
                cfg = shipped_config(seeded, meta)
                obj = make_object(mesh, cfg, name=name, mesh_path=str(meta.mesh_path), mass=meta.mass)
                sampled = sample_grasps(obj, cfg, object_rng(seed, name), count=args.grasps)
                t_sim += simulate(f"{name}_{seed}", obj, sampled.grasps, cfg, tmp, label=name)
        for k, (half, offset) in enumerate(ZERO_CASES if args.zero > 0 else ()):
            name = f"dumbbell_{k}"
            mesh = spiked_dumbbell(half, offset)
            mesh_path = Path(tmp) / f"{name}.stl"
            mesh.export(mesh_path)
            obj = make_object(mesh, base, name=name, mesh_path=str(mesh_path), mass=0.2)
            t_sim += simulate(name, obj, apex_grasps(half), base, tmp, constructed=True)
    extra_all = np.asarray(rows["extra"], dtype=bool)
    k_all = np.asarray(rows["quality"], dtype=float)
    outcome_all = np.asarray(rows["outcome"], dtype=int)
    main = ~extra_all  # the balanced sample; the extra k* = 0 pairs only enter the k* table
    obj_col = np.asarray(rows["object"])[main]
    passed = np.asarray(rows["passed"], dtype=bool)[main]
    outcome = outcome_all[main]
    figs = {key: np.concatenate(v)[main] for key, v in figures.items()}
    # the not-held outcomes: every code of the table, and any the trials stored, but held, sim error, not run
    not_held = [c for c in sorted(set(codes) | set(np.unique(outcome_all).tolist())) if c not in (-1, HELD, SIM_ERROR)]
    label_of = {c: codes.get(c, f"code {c}") for c in not_held}

    head = ("| object | pass & held | pass & not held | fail & held | fail & not held | agree | held or dropped only | "
            + " | ".join(label_of[c] for c in not_held) + " | sim error |")
    rule = "|" + "---|" * (8 + len(not_held))
    print("Agreement over every trial less sim errors (analytic pass and held, or fail and not held); each outcome "
          "as analytic pass / fail:\n")
    print(head)
    print(rule)

    def pct(k: int, n: int) -> str:
        return f"{k / n:.0%}" if n else "-"

    def line(label: str, sel: np.ndarray, passed: np.ndarray = passed) -> str:
        a = Agreement.of(passed[sel], outcome[sel], codes)
        cells = [a.tp, a.fp, a.fn, a.tn]
        by_code = {code: a.column(code) for code in not_held}
        se = a.sim_error
        return (f"| {label} | " + " | ".join(map(str, cells)) + f" | {pct(a.agree, a.n)} | "
                f"{pct(*a.held_or_dropped)} | " + " | ".join(f"{p} / {f}" for p, f in by_code.values())
                + f" | {se[0]} / {se[1]} |")

    for obj_name in names:
        print(line(obj_name, obj_col == obj_name))
    print(line("**all**", np.ones(len(outcome), dtype=bool)))
    if len(seeds) > 1:
        seed_col = np.asarray(rows["seed"])[main]

        def cell(sel: np.ndarray) -> str:
            a = Agreement.of(passed[sel], outcome[sel], codes)
            return f"{a.agree / a.n:.0%} [{a.n}]" if a.n else "-"

        print("\nAgreement per seed [trials less sim errors]:\n\n| object | " + " | ".join(f"seed {v}" for v in seeds)
              + " |\n|---|" + "---|" * len(seeds))
        for obj_name in [*names, "**all**"]:
            sel = obj_col == obj_name if obj_name != "**all**" else np.ones(len(outcome), dtype=bool)
            print(f"| {obj_name} | " + " | ".join(cell(sel & (seed_col == v)) for v in seeds) + " |")
    if args.relabel:
        passed_alt = np.asarray(rows["passed_alt"], dtype=bool)[main]
        k_alt = np.asarray(rows["quality_alt"], dtype=float)[main]
        changed = int((passed_alt != passed).sum())
        print(f"\nThe same trials, labelled with force_limit {args.relabel} ({changed} labels change, k* rises a median "
              f"{np.median(k_alt / np.maximum(np.asarray(rows['quality'], dtype=float)[main], 1e-9)):.2f}x):\n")
        print(head)
        print(rule)
        for obj_name in names:
            print(line(obj_name, obj_col == obj_name, passed_alt))
        print(line("**all**", np.ones(len(outcome), dtype=bool), passed_alt))
    total = Agreement.of(passed, outcome, codes)
    print(f"\n{len(outcome)} trials: {total.n} count in the agreement (every trial but sim errors), "
          f"{int((outcome == HELD).sum())} held, "
          + ", ".join(f"{int((outcome == c).sum())} {label_of[c]}" for c in not_held)
          + f"; {int((outcome == SIM_ERROR).sum())} sim error (apart)")

    print(f"\n| k* | pairs | held | not held | of which dropped | hold rate | sim error |   (with up to {args.zero} "
          "more k* = 0 pairs per object; hold rate: held / (pairs less sim errors))")
    print("|---|---|---|---|---|---|---|")
    constructed = np.asarray(rows["constructed"], dtype=bool)

    def k_row(label: str, sel: np.ndarray) -> None:
        h = int((sel & (outcome_all == HELD)).sum())
        errors = int((sel & (outcome_all == SIM_ERROR)).sum())
        counted = int((sel & (outcome_all != -1)).sum()) - errors
        d = int((sel & (outcome_all == DROPPED)).sum())
        rate = f"{h / counted:.0%}" if counted else "-"
        print(f"| {label} | {int(sel.sum())} | {h} | {counted - h} | {d} | {rate} | {errors} |")

    for lo, hi, label in BINS:
        k_row(label, in_bin(k_all, lo, hi) & ~constructed)
    if constructed.any():
        k_row("k* = 0, constructed", constructed & (k_all <= K_ZERO))

    run = outcome >= 0
    print("\n| figure | median | 90 % | max |")
    print("|---|---|---|---|")
    for key in sorted(figs):
        if figs[key].ndim > 2:
            continue
        v = figs[key][run]
        v = v[np.isfinite(v)]
        if v.size == 0 or key in ("sim_time", "pad_contact_centroid"):
            continue
        v2 = np.asarray(v, dtype=float)
        print(f"| {key} | {np.median(v2):.4g} | {np.percentile(v2, 90):.4g} | {v2.max():.4g} |")
    wall = time.perf_counter() - t_total
    print(f"\n{len(outcome_all)} trials ({int(extra_all.sum())} of them the extra k* = 0 pairs, "
          f"{int(constructed.sum())} constructed) in {t_sim:.0f} s of "
          f"simulation ({args.workers} workers), {wall:.0f} s in all")
    if args.dump:
        np.savez(args.dump, object=np.asarray(rows["object"]), seed=np.asarray(rows["seed"]),
                 pair=np.asarray(rows["pair"]), quality=k_all, passed=np.asarray(rows["passed"], dtype=bool), outcome=outcome_all, extra=extra_all,
                 constructed=constructed,
                 contacts=np.concatenate(extra["contacts"]), normals=np.concatenate(extra["normals"]),
                 **{f"fig_{key}": np.concatenate(v) for key, v in figures.items()})
        print(f"wrote {args.dump}")


if __name__ == "__main__":
    main()
