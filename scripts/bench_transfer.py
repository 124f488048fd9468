#!/usr/bin/env python
"""Label fidelity on objects nobody tuned on: the analytic label against the MuJoCo trial, on
seeded procedural objects (simgrasp.objects.procedural, eight shape families).

    python scripts/bench_transfer.py [--seed 1000] [--count 40] [--families wedge,ring] [--objects pen_00,blob_01]
                                     [--grasps 60] [--trials 16] [--regimes realistic,threshold] [--workers 2]
                                     [--config C.yaml] [--set KEY=VALUE ...] [--dump trials.npz] [--plot kstar.png]
                                     [--keep DIR]

The rule. The shipped objects and the tests are what the model (contacts, force closure, the
simulated trial) was tuned on; a figure from them says how well it was fitted, not how well it
transfers. A model change is judged on this benchmark with a generator seed (`--seed`) that was not
looked at while tuning, and the figures reported are those of such a seed. Tune on other seeds
(or on the shipped objects), never on the seed you report; once a seed's figures have steered a
change, it is spent: report the next one.

For each generated object (index i in `generate_objects(seed, count)`; `--families`/`--objects` pick
a subset, the others keep their index, so a subset prints the same numbers for its objects): the
mesh is exported to an STL, made an object of mass density x volume, `--grasps` grasps are sampled
with the built-in sampler (rng = default_rng([cfg.seed, i])), the analytic pipeline pairs and labels
them (force closure against k = force_closure.k weights, k* the largest multiple held), and
`--trials` pairs are simulated (`select_pairs`, half passing where possible, seeded by cfg.seed and i)
in each mass regime:

- realistic: the object's own mass (density x volume);
- threshold: the mass scaled so that the object's median k* over its pairs (finite values) becomes
  12, m' = m * median(k*) / 12 (k* scales as 1/m), force closure re-solved with m' (labels, stored
  mass and trials agree): about half the pairs sit near the label's threshold k = 10, where the label
  is hardest to get right.

An object without pairs (the sampler found no grasp pair on it) is skipped and replaced by the next
object of its family beyond --count (four spares per family; said on stderr and in the output), so
that --count objects are simulated; not so for an --objects selection. A threshold regime is skipped
where the object's median k* is 0. Every trial counts: held is outcome `held`; every other outcome
(dropped, supported, pushed, knocked, displaced, ... whatever codes simgrasp.sim.outcomes defines) is
"not held"; sim errors are counted apart and enter no rate. The analytic label is `passed` (k* >= k).

It prints, per regime, per family and pooled ("all"):

1. agreement = (#passed & held + #failed & not held) / n, n = trials less sim errors, with its 95 %
   Wilson interval;
2. the label x outcome table (rows passed / failed, a column per outcome that occurred);
3. the hold rate (held / trials less sim errors) per k* bin: k* = 0 (k* <= 1e-3), (0, 5], (5, 10),
   [10, 15), [15, 20), >= 20, with Wilson intervals;
4. Spearman's rank correlation of k* and k_sim (/pairs/sim/k_sim: the load multiple at which the
   simulated grasp let go in the slow ramp; sim.ramp_max where it never did, 0 where it let go under
   its bare weight) over the trials where both are finite, with k* censored at sim.ramp_max as
   k_sim is (simgrasp.report.metrics.k_sim_agreement), and the median k_sim / k* over the trials
   with 0 < k* < sim.ramp_max;
5. the sim errors;

then one pooled line for both regimes together, the trial count and the wall time. Progress (one
line per object) goes to stderr. `--dump` writes every trial (regime, object, family, pair, k*,
label, outcome, k_sim, mass and every /pairs/sim figure as fig_<name>) to an .npz; `--plot` draws
k* against k_sim (log-log, one panel per regime, coloured by outcome); `--keep DIR` keeps each object's
mesh and its dataset files (`<name>_<regime>.h5`, trials included) for `simgrasp report` or a closer look.

The configuration is the built-in default, or `--config C.yaml`, with `--set KEY=VALUE` overrides
(YAML values, dotted keys: `--set contacts.jaw=line`); `--workers` sets sim.workers. The same
command prints the same numbers. Run it with the package importable (`pip install -e .`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from simgrasp.report.metrics import k_sim_agreement
from simgrasp.sim.agreement import Agreement
from simgrasp.sim.outcomes import OUTCOME_NAMES

K_ZERO = 1e-3  # k* at most this is 0: the fast path brackets k* to within quality_atol = 1e-3 weights
THRESHOLD_TARGET = 12.0  # the threshold regime puts each object's median k* here
REGIMES = ("realistic", "threshold")
# (label, low, high, low inclusive, high inclusive); k* = 0 is k* <= K_ZERO
BINS: tuple[tuple[str, float, float, bool, bool], ...] = (
    ("k* = 0", -math.inf, K_ZERO, True, True),
    ("(0, 5]", K_ZERO, 5.0, False, True),
    ("(5, 10)", 5.0, 10.0, False, False),
    ("[10, 15)", 10.0, 15.0, True, False),
    ("[15, 20)", 15.0, 20.0, True, False),
    (">= 20", 20.0, math.inf, True, True),
)


# --- pure helpers (tests/test_bench_transfer.py) ---------------------------------------------------


def k_bin(quality: np.ndarray) -> np.ndarray:
    """(n,) the BINS index of each k*, -1 for NaN."""
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    out = np.full(q.shape, -1, dtype=np.int64)
    for i, (_, lo, hi, lo_in, hi_in) in enumerate(BINS):
        above = q >= lo if lo_in else q > lo
        below = q <= hi if hi_in else q < hi
        out[above & below & (out < 0)] = i
    return out


def agreement_counts(passed: np.ndarray, outcome: np.ndarray) -> dict:
    """The agreement's counts, by simgrasp's one rule (simgrasp.sim.agreement.Agreement): held against
    not held, sim errors apart, not-run pairs no trials.
    {"trials", "n" (trials less sim errors), "agree", "tp", "fp", "fn", "tn", "sim_errors"}."""
    a = Agreement.of(passed, outcome, OUTCOME_NAMES)
    return {"trials": a.trials, "n": a.n, "agree": a.agree, "tp": a.tp, "fp": a.fp, "fn": a.fn, "tn": a.tn,
            "sim_errors": sum(a.sim_error)}


def hold_by_bin(quality: np.ndarray, outcome: np.ndarray, held: int, sim_error: int, not_run: int = -1
                ) -> list[tuple[int, int]]:
    """Per BINS entry (held, trials less sim errors)."""
    b = k_bin(quality)
    o = np.asarray(outcome).reshape(-1)
    counted = (o != not_run) & (o != sim_error)
    return [(int((counted & (b == i) & (o == held)).sum()), int((counted & (b == i)).sum())) for i in range(len(BINS))]


def threshold_mass(mass: float, quality: np.ndarray, target: float = THRESHOLD_TARGET) -> float | None:
    """m' = m * median(k*) / target over the finite k*; None where there is none or the median is 0."""
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    q = q[np.isfinite(q)]
    if q.size == 0:
        return None
    med = float(np.median(q))
    if not med > K_ZERO:
        return None
    return float(mass) * med / target


def rate_text(k: int, n: int) -> str:
    """'62 % [36, 83] (8/13)'; '-' for n = 0."""
    if n == 0:
        return "-"
    from simgrasp.report.metrics import wilson

    lo, hi = wilson(k, n)
    return f"{100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] ({k}/{n})"


def num(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None or not np.isfinite(v) else format(v, fmt)


# --- the run ---------------------------------------------------------------------------------------


def build_config(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from simgrasp.config import config_from_dict

    data = yaml.safe_load(Path(args.config).read_text()) if args.config else {}
    data = data or {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set needs KEY=VALUE, got {item!r}")
        node = data
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    cfg = config_from_dict(data, args.config or "bench_transfer")
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, workers=args.workers))


SPARE_ROUNDS = 4  # spares per family: an object without pairs is replaced by its family's next one beyond --count


def spare_objects(args: argparse.Namespace) -> dict[str, list[tuple[int, object]]]:
    """Per family, the objects after the first --count (indices count, count + 1, ...; the generator's list
    for a larger count extends the one for --count), in order: the replacements for objects without
    pairs. None are drawn for an --objects selection, whose names the user chose."""
    from simgrasp.objects.procedural import FAMILIES, generate_objects

    if args.objects:
        return {}
    spares: dict[str, list[tuple[int, object]]] = {f: [] for f in FAMILIES}
    for i, o in list(enumerate(generate_objects(args.seed, args.count + SPARE_ROUNDS * len(FAMILIES))))[args.count:]:
        spares[o.family].append((i, o))
    return spares


def pick_objects(args: argparse.Namespace) -> list[tuple[int, object]]:
    from simgrasp.objects.procedural import FAMILIES, generate_objects

    objects = list(enumerate(generate_objects(args.seed, args.count)))
    if args.families:
        fams = [f.strip() for f in args.families.split(",") if f.strip()]
        unknown = sorted(set(fams) - set(FAMILIES))
        if unknown:
            raise SystemExit(f"--families: unknown {', '.join(unknown)}; known: {', '.join(FAMILIES)}")
        objects = [(i, o) for i, o in objects if o.family in fams]
    if args.objects:
        names = [n.strip() for n in args.objects.split(",") if n.strip()]
        have = {o.name for _, o in objects}
        unknown = [n for n in names if n not in have]
        if unknown:
            raise SystemExit(f"--objects: {', '.join(unknown)} not among the {len(have)} objects of seed {args.seed}, "
                             f"count {args.count}" + (f", families {args.families}" if args.families else ""))
        objects = [(i, o) for i, o in objects if o.name in names]
    return objects


def with_mass(result, obj, cfg):  # type: ignore[no-untyped-def]
    """`result` relabelled for the object `obj` (a new mass): force closure re-solved, labels, stats and object agree."""
    from simgrasp.forceclosure.problem import FCStatus, make_problem
    from simgrasp.forceclosure.solve import solve_force_closure

    problem = make_problem(result.contacts, result.normals, obj.com, obj.mass, obj.gravity, obj.friction,
                           cfg.force_closure, fmax=result.fmax, patches=result.patches)
    fc = solve_force_closure(problem, cfg.force_closure.solver, cfg.force_closure.quality, cfg=cfg.force_closure)
    stats = dict(result.stats)
    stats.update({
        "fc_rank_deficient": int(np.count_nonzero(fc.rank < 6)),
        "fc_solver_failed": int(np.count_nonzero(np.isin(fc.status, [FCStatus.SOLVER_ERROR, FCStatus.INACCURATE,
                                                                      FCStatus.UNEXPECTED]))),
        "fc_undecided_fallback": int(fc.undecided),
        "fc_quality_fallback": int(fc.quality_undecided),
        "fc_passed": int(np.count_nonzero(fc.passed)),
    })
    return dataclasses.replace(result, obj=obj, fc=fc, stats=stats)


def simulate(path: Path, cfg, sel_cfg, trials: int, gripper):  # type: ignore[no-untyped-def]
    """Write the dataset, select and run the trials; (chosen pairs, SimSummary)."""
    from simgrasp.sim.run import read_sim_input, run_sim, select_pairs

    inp = read_sim_input(path, cfg)
    chosen = select_pairs(inp.passed, str(trials), sel_cfg)
    summary = run_sim(inp, chosen, cfg, gripper, progress=False)
    return chosen, summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=1000, help="the object generator's seed (default 1000)")
    parser.add_argument("--count", type=int, default=40, help="objects generated (families round-robin)")
    parser.add_argument("--families", default=None, help="comma-separated families (default: all)")
    parser.add_argument("--objects", default=None, help="comma-separated object names, e.g. wedge_00,pen_01")
    parser.add_argument("--grasps", type=int, default=60, help="grasps sampled per object")
    parser.add_argument("--trials", type=int, default=16, help="trials per object per regime")
    parser.add_argument("--regimes", default="realistic,threshold", help="comma-separated: realistic, threshold")
    parser.add_argument("--workers", type=int, default=2, help="simulation processes (sim.workers)")
    parser.add_argument("--config", default=None, help="a config file (default: the built-in defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config key (YAML value), repeatable")
    parser.add_argument("--dump", default=None, help="write every trial to this .npz")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="keep each object's mesh (.stl) and dataset files (one per regime) in DIR")
    parser.add_argument("--plot", default=None, help="draw k* against k_sim to this .png")
    args = parser.parse_args()
    regimes = [r.strip() for r in args.regimes.split(",") if r.strip()]
    if not regimes or any(r not in REGIMES for r in regimes):
        raise SystemExit(f"--regimes: give some of {', '.join(REGIMES)}, got {args.regimes!r}")
    if args.trials < 1 or args.grasps < 2:
        raise SystemExit("--trials must be >= 1 and --grasps >= 2")

    t_start = time.perf_counter()
    from simgrasp.gripper.geometry import gripper_for
    from simgrasp.objects.model import make_object
    from simgrasp.pipeline import run_pairs
    from simgrasp.sampler import sample_grasps
    from simgrasp.sim.outcomes import HELD, NOT_RUN, OUTCOME_NAMES, SIM_ERROR
    from simgrasp.store.dataset import write_dataset

    cfg = build_config(args)
    objects = pick_objects(args)
    spares: dict[str, list[tuple[int, object]]] | None = None  # drawn when an object first needs one
    gripper = gripper_for(cfg.gripper.model, cfg.gripper.max_width)
    k_label = cfg.force_closure.k
    names = dict(OUTCOME_NAMES)

    cols = ("regime", "object", "family", "pair", "quality", "passed", "outcome", "k_sim", "mass")
    rows: dict[str, list] = {c: [] for c in cols}
    figures: dict[str, list] = {}
    skipped: list[str] = []
    simulated: list[str] = []  # objects with pairs, in order
    errors_seen: list[str] = []
    print(f"bench_transfer: {len(objects)} objects of generator seed {args.seed} (count {args.count}), "
          f"{args.grasps} grasps, {args.trials} trials per object per regime ({', '.join(regimes)}), "
          f"config seed {cfg.seed}, {args.workers} workers", file=sys.stderr)

    keep = Path(args.keep) if args.keep else None
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
    with (contextlib.nullcontext(str(keep)) if keep is not None
          else tempfile.TemporaryDirectory(prefix="bench_transfer_")) as tmp:
        queue = list(objects)
        while queue:
            idx, po = queue.pop(0)
            t0 = time.perf_counter()
            mesh_path = Path(tmp) / f"{po.name}.stl"
            po.mesh.export(mesh_path)
            obj = make_object(po.mesh, cfg, name=po.name, mesh_path=str(mesh_path), mass=po.mass)
            sampled = sample_grasps(obj, cfg, np.random.default_rng([cfg.seed, idx]), count=args.grasps)
            result = run_pairs(obj, sampled.grasps, cfg)
            m_pairs = len(result.pairs)
            head = f"{po.name} ({po.family}, {po.material}, {1e3 * obj.mass:.0f} g): {len(sampled.grasps)} grasps, {m_pairs} pairs"
            if m_pairs == 0:
                spares = spare_objects(args) if spares is None else spares
                spare = spares.get(po.family, [])
                instead = f", replaced by {spare[0][1].name}" if spare else ""
                skipped.append(f"{po.name}: no pairs ({len(sampled.grasps)} grasps){instead}")
                print(f"{head}; skipped (no pairs){instead}", file=sys.stderr)
                if spare:
                    queue.insert(0, spare.pop(0))
                continue
            simulated.append(po.name)
            sel_seed = int(np.random.SeedSequence([cfg.seed, idx]).generate_state(1)[0])
            sel_cfg = dataclasses.replace(cfg, seed=sel_seed)
            parts = []
            for regime in regimes:
                res = result
                if regime == "threshold":
                    m2 = threshold_mass(obj.mass, result.fc.quality)
                    if m2 is None:
                        skipped.append(f"{po.name} threshold: median k* is 0 or undefined")
                        parts.append("threshold skipped (median k* 0)")
                        continue
                    obj2 = make_object(po.mesh, cfg, name=po.name, mesh_path=str(mesh_path), mass=m2, sdf=obj.sdf)
                    res = with_mass(result, obj2, cfg)
                path = write_dataset(Path(tmp) / f"{po.name}_{regime}.h5", res, cfg,
                                     source=f"bench_transfer:seed{args.seed}:{po.name}:{regime}")
                chosen, summary = simulate(path, cfg, sel_cfg, args.trials, gripper)
                n = len(chosen)
                outc = summary.outcome[chosen].astype(int)
                k_sim = (np.asarray(summary.figures["k_sim"], dtype=float)[chosen] if "k_sim" in summary.figures
                         else np.full(n, np.nan))
                rows["regime"] += [regime] * n
                rows["object"] += [po.name] * n
                rows["family"] += [po.family] * n
                rows["pair"] += chosen.tolist()
                rows["quality"] += res.fc.quality[chosen].tolist()
                rows["passed"] += res.fc.passed[chosen].tolist()
                rows["outcome"] += outc.tolist()
                rows["k_sim"] += k_sim.tolist()
                rows["mass"] += [res.obj.mass] * n
                for key, values in summary.figures.items():
                    figures.setdefault(key, []).append(np.asarray(values, dtype=float)[chosen])
                for p, err in list(summary.errors.items())[:2]:
                    errors_seen.append(f"{po.name} {regime} pair {p}: {err.splitlines()[0] if err else ''}")
                n_err = int((outc == SIM_ERROR).sum())
                parts.append(f"{regime}{'' if regime == 'realistic' else f' (x{res.obj.mass / obj.mass:.2f})'} "
                             f"{int(res.fc.passed.sum())} passed, {n} trials, {int((outc == HELD).sum())} held"
                             + (f", {n_err} sim errors" if n_err else ""))
            print(f"{head}; " + "; ".join(parts) + f" [{time.perf_counter() - t0:.0f} s]", file=sys.stderr)

    regime_col = np.asarray(rows["regime"], dtype=str)
    family_col = np.asarray(rows["family"], dtype=str)
    quality = np.asarray(rows["quality"], dtype=float)
    passed = np.asarray(rows["passed"], dtype=bool)
    outcome = np.asarray(rows["outcome"], dtype=int)
    k_sim = np.asarray(rows["k_sim"], dtype=float)
    families = [f for f in dict.fromkeys(po.family for _, po in objects) if f in set(family_col.tolist())]
    total = len(outcome)

    def agree_row(label: str, sel: np.ndarray) -> str:
        c = agreement_counts(passed[sel], outcome[sel])
        ks = k_sim_agreement(quality[sel], k_sim[sel], cfg.sim.ramp_max)
        rho, ratio, nk = ks["spearman"], ks["median_ratio"], ks["n"]
        return (f"| {label} | {c['trials']} | {c['n']} | {rate_text(c['agree'], c['n'])} | {num(rho)} | {num(ratio)} "
                f"| {nk} | {c['sim_errors']} |")

    agree_head = ("| family | trials | n | agreement [95 % CI] (agree/n) | Spearman ρ(k*, k_sim) | median k_sim/k* "
                  "| k_sim trials | sim errors |\n|---|---|---|---|---|---|---|---|")
    print(f"# bench_transfer: generator seed {args.seed}, {len(simulated)} objects simulated, k = {k_label:g}\n")
    if skipped:
        print("Skipped: " + "; ".join(skipped) + "\n")
    for regime in regimes:
        in_regime = regime_col == regime
        if not in_regime.any():
            print(f"## {regime}: no trials\n")
            continue
        masses = np.asarray(rows["mass"], dtype=float)[in_regime]
        print(f"## {regime} ({int(in_regime.sum())} trials; masses {1e3 * masses.min():.0f}-{1e3 * masses.max():.0f} g)\n")
        print("Agreement: (passed & held + failed & not held) / n, n = trials less sim errors.\n")
        print(agree_head)
        groups = [(f, in_regime & (family_col == f)) for f in families if (in_regime & (family_col == f)).any()]
        groups.append(("**all**", in_regime))
        for label, sel in groups:
            print(agree_row(label, sel))

        codes = sorted(set(outcome[in_regime].tolist()) - {NOT_RUN},
                       key=lambda c: (c == SIM_ERROR, c != HELD, c))
        code_names = [names.get(c, f"code {c}") for c in codes]
        print("\nAnalytic label x outcome (trials):\n")
        print("| family | label | " + " | ".join(code_names) + " |\n|---|---|" + "---|" * len(codes))
        for label, sel in groups:
            for lab, lsel in (("passed", passed), ("failed", ~passed)):
                s = sel & lsel
                print(f"| {label} | {lab} | " + " | ".join(str(int((s & (outcome == c)).sum())) for c in codes) + " |")

        print("\nHold rate per k* bin: held / (trials less sim errors), 95 % CI:\n")
        print("| family | " + " | ".join(b[0] for b in BINS) + " |\n|---|" + "---|" * len(BINS))
        for label, sel in groups:
            cells = hold_by_bin(quality[sel], outcome[sel], HELD, SIM_ERROR, NOT_RUN)
            print(f"| {label} | " + " | ".join(rate_text(h, n) for h, n in cells) + " |")
        print()

    if len(regimes) > 1 and total:
        print("## both regimes pooled\n")
        print(agree_head)
        print(agree_row("**all**", np.ones(total, dtype=bool)))
        print()
    if errors_seen:
        print("Sim errors (first two per object and regime):\n")
        for line in errors_seen:
            print(f"- {line}")
        print()
    wall = time.perf_counter() - t_start
    n_err = int((outcome == SIM_ERROR).sum())
    print(f"{total} trials ({n_err} sim errors) on {len(simulated)} objects in {wall:.0f} s wall "
          f"({args.workers} workers)")

    if args.dump:
        extra = {}
        for key, values in figures.items():
            extra[f"fig_{key}"] = np.concatenate(values) if values else np.zeros(0)
        np.savez(args.dump, regime=regime_col, object=np.asarray(rows["object"], dtype=str), family=family_col,
                 pair=np.asarray(rows["pair"], dtype=np.int64), quality=quality, passed=passed, outcome=outcome,
                 k_sim=k_sim, mass=np.asarray(rows["mass"], dtype=float),
                 outcome_codes=np.asarray(sorted(names), dtype=np.int64),
                 outcome_labels=np.asarray([names[c] for c in sorted(names)], dtype=str),
                 generator_seed=np.int64(args.seed), config_seed=np.int64(cfg.seed), **extra)
        print(f"wrote {args.dump}")
    if args.plot:
        plot(args.plot, regimes, regime_col, quality, k_sim, outcome, names, k_label, cfg.sim.ramp_max, args.seed)
        print(f"wrote {args.plot}")


def plot(path: str, regimes: list[str], regime_col: np.ndarray, quality: np.ndarray, k_sim: np.ndarray,
         outcome: np.ndarray, names: dict[int, str], k_label: float, ramp_max: float, seed: int) -> None:
    """k* (x) against k_sim (y), log-log, one panel per regime, coloured by outcome; zeros drawn at a floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floor = 0.1
    fig, axes = plt.subplots(1, len(regimes), figsize=(5.2 * len(regimes), 4.8), squeeze=False)
    others = ("tab:orange", "tab:purple", "tab:blue", "tab:brown", "tab:pink", "tab:cyan", "tab:olive", "tab:gray")
    fixed = {1: "tab:green", 0: "tab:red", 2: "black"}  # held, dropped, sim error (codes 0-2 never change meaning)
    top = max(ramp_max, float(np.nanmax(quality)) if np.isfinite(quality).any() else 1.0, k_label) * 1.5
    for ax, regime in zip(axes[0], regimes):
        sel = (regime_col == regime) & np.isfinite(quality) & np.isfinite(k_sim)
        for code in sorted(set(outcome[sel].tolist()), key=lambda c: (c != 1, c)):
            s = sel & (outcome == code)
            colour = fixed.get(code, others[code % len(others)])  # one colour per outcome code in every panel
            ax.scatter(np.maximum(quality[s], floor), np.maximum(k_sim[s], floor), s=14, alpha=0.7,
                       color=colour, label=f"{names.get(code, f'code {code}')} ({int(s.sum())})")
        ax.plot([floor, top], [floor, top], color="#888", lw=1, label="k_sim = k*")
        ax.axvline(k_label, color="#c33", ls="--", lw=1, label=f"k = {k_label:g}")
        ax.axhline(k_label, color="#c33", ls="--", lw=1)
        ax.axhline(ramp_max, color="#777", ls=":", lw=1, label=f"ramp end {ramp_max:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(floor * 0.8, top)
        ax.set_ylim(floor * 0.8, top)
        ax.set_xlabel(f"k* (analytic, weights; <= {floor:g} drawn at {floor:g})")
        ax.set_ylabel("k_sim (simulated ramp, weights)")
        ax.set_title(f"{regime}: {int(sel.sum())} trials (generator seed {seed})", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
