"""The report's numbers: the funnel, analytic against dynamic, rates with Wilson intervals, calibration,
and the dynamic load k_sim against the analytic k*.

The analytic label is `/pairs/fc/passed`; the dynamic label is the simulated outcome, positive for
held (code 1) and negative for every other outcome of a trial that ran: dropped (code 0), supported,
pushed, knocked, and any outcome a newer simulator stores. Only sim errors (code 2) are counted
apart, split by the analytic label, and enter no rate; pairs not simulated (code -1) are no trial.
The counting is simgrasp.sim.agreement's, the one `simgrasp sim` prints. With n = trials that ran
less sim errors:

- precision = TP / (TP + FP): of the analytically passing trials, the share held;
- recall = TP / (TP + FN): of the held trials, the share that pass analytically;
- agreement = (TP + TN) / n: passed and held, or failed and not held;
- F1 = 2TP / (2TP + FP + FN). F1 is not a proportion of trials, but F1 = 2J / (1 + J) with
  J = TP / (TP + FP + FN) (the Jaccard index), which is one; its interval is J's Wilson interval
  mapped through that increasing function.
Each rate has a 95 % Wilson score interval (k successes of n); a rate with n = 0 has no value and no
interval. The agreement over the held or dropped trials alone is kept, under that name, for
comparison with older figures.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from simgrasp.report.collect import DROPPED, HELD, NOT_RUN, RunFile
from simgrasp.sim.agreement import Agreement
from simgrasp.sim.outcomes import SIM_ERROR

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


@dataclass(frozen=True)
class Rate:
    """k of n, with its value and 95 % Wilson interval (None where n = 0)."""

    k: int
    n: int
    value: float | None
    low: float | None
    high: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        return {"k": self.k, "n": self.n, "value": self.value, "low": self.low, "high": self.high}


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials (n > 0): (low, high), inside [0, 1].

    For k = 0 the low end is exactly 0 and for k = n the high end exactly 1; the other end stays
    strictly inside, so even 0 of n or n of n gives a proper interval.
    """
    if n <= 0 or not 0 <= k <= n:
        raise ValueError(f"wilson needs 0 <= k <= n and n > 0, got k={k}, n={n}")
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def rate(k: int, n: int) -> Rate:
    if n == 0:
        return Rate(int(k), 0, None, None, None)
    low, high = wilson(int(k), int(n))
    return Rate(int(k), int(n), k / n, low, high)


AGREEMENT_DEFINITION = ("(analytic pass & held + analytic fail & not held) / n, n = trials that ran less sim "
                        "errors; not held: every outcome but held and sim error")


@dataclass(frozen=True)
class Confusion(Agreement):
    """Analytic (pass/fail) against dynamic (held/not held) for the simulated pairs: simgrasp.sim's
    Agreement with its rates. tp: pass, held; fp: pass, not held; fn: fail, held; tn: fail, not held."""

    @property
    def simulated(self) -> int:
        """Every trial that ran, sim errors included."""
        return self.trials

    @property
    def table_dict(self) -> dict[str, tuple[int, int]]:
        """Outcome name -> (analytic pass, analytic fail), one entry per column of the table."""
        out: dict[str, tuple[int, int]] = {}
        for code, name in self.columns:
            a, b = self.counts.get((code, name), (0, 0))
            x, y = out.get(name, (0, 0))
            out[name] = (x + a, y + b)
        return out

    def precision(self) -> Rate:
        return rate(self.tp, self.tp + self.fp)

    def recall(self) -> Rate:
        return rate(self.tp, self.tp + self.fn)

    def agreement(self) -> Rate:
        return rate(self.tp + self.tn, self.n)

    def held_or_dropped_agreement(self) -> Rate:
        """The agreement over the held or dropped trials only (older figures); never the headline."""
        return rate(*self.held_or_dropped)

    def f1(self) -> Rate:
        d = 2 * self.tp + self.fp + self.fn
        if d == 0:
            return Rate(0, 0, None, None, None)
        j = rate(self.tp, self.tp + self.fp + self.fn)
        assert j.low is not None and j.high is not None
        return Rate(2 * self.tp, d, 2 * self.tp / d, 2 * j.low / (1 + j.low), 2 * j.high / (1 + j.high))

    def rates(self) -> dict[str, Rate]:
        return {"precision": self.precision(), "recall": self.recall(), "f1": self.f1(),
                "agreement": self.agreement()}

    def as_dict(self) -> dict[str, object]:
        def split(a: int, b: int) -> dict[str, int]:
            return {"analytic_pass": a, "analytic_fail": b}

        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "tn": self.tn, "n": self.n,
                "simulated": self.simulated, "not_run": self.not_run,
                "table": {name: split(a, b) for name, (a, b) in self.table_dict.items()},
                "sim_error": split(*self.sim_error),
                "rates": {k: r.as_dict() for k, r in self.rates().items()},
                "held_or_dropped_only": {"agreement": self.held_or_dropped_agreement().as_dict()},
                "definition": AGREEMENT_DEFINITION}


def confusion(passed: NDArray[np.bool_], outcome: NDArray[np.integer], codes: Mapping[int, str]) -> Confusion:
    """The confusion of the analytic label against the simulated outcome (codes: the file's table)."""
    return Confusion.of(passed, outcome, codes)


def file_confusion(f: RunFile) -> Confusion:
    return confusion(f.passed, f.outcome, f.codes)


def outcome_counts(f: RunFile) -> dict[str, int]:
    """Simulated pairs per outcome name (not run left out), in code order."""
    counts = {}
    for code in sorted(set(np.unique(f.outcome).tolist()) | {HELD, DROPPED}):
        if code != NOT_RUN:
            counts[f.code_name(code)] = int(np.sum(f.outcome == code))
    return counts


# --- the funnel -------------------------------------------------------------------------------

RULE_ORDER = ("object", "empty", "table", "scene", "approach", "gripper_gripper")  # the order the rules apply


@dataclass(frozen=True)
class Stage:
    name: str
    count: int | None  # None where the file does not say
    detail: dict[str, int] = field(default_factory=dict)  # e.g. pairs per collision rule


def funnel(f: RunFile) -> list[Stage]:
    """grasps in → after NMS → pairs formed → after distance pruning → after collision pruning (per
    rule) → contacts found → FC passed → simulated → held. Stage counts come from /stats, the last
    four from the stored pairs themselves (the file stores every pair that reached force closure)."""
    s = f.stats
    rules = {k[len("pruned_collision_"):]: v for k, v in s.items() if k.startswith("pruned_collision_")}
    rules = {r: rules[r] for r in sorted(rules, key=lambda r: (RULE_ORDER.index(r) if r in RULE_ORDER else
                                                                len(RULE_ORDER), r))}
    collision = s.get("pairs_after_collision") if s.get("collision_enabled", 1) else s.get("pairs_after_distance")
    distance = {k: s[f"pruned_{k}"] for k in ("d_c2c", "d_w2w") if f"pruned_{k}" in s}
    contact = {"pairs dropped": s["pruned_contact"]} if "pruned_contact" in s else {}
    return [
        Stage("grasps in", s.get("grasps_in")),
        Stage("after NMS", s.get("grasps_after_nms")),
        Stage("pairs formed", s.get("pairs_formed")),
        Stage("after distance pruning", s.get("pairs_after_distance"), distance),
        Stage("after collision pruning", collision, rules if s.get("collision_enabled", 1) else {}),
        Stage("contacts found", len(f.index), contact),
        Stage("FC passed", int(f.passed.sum())),
        Stage("simulated", int(f.simulated.sum())),
        Stage("held", int(np.sum(f.outcome == HELD))),
    ]


def sum_funnels(funnels: Sequence[Sequence[Stage]]) -> list[Stage]:
    """The run's funnel: stage counts and details summed over files (None if any file lacks it)."""
    if not funnels:
        return []
    out = []
    for stages in zip(*funnels):
        counts = [st.count for st in stages]
        detail: dict[str, int] = {}
        for st in stages:
            for k, v in st.detail.items():
                detail[k] = detail.get(k, 0) + v
        out.append(Stage(stages[0].name, None if any(c is None for c in counts) else int(sum(counts)), detail))
    return out


# --- calibration: the hold rate per k* bin -----------------------------------------------------

K_BIN_EDGES = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0, math.inf)  # in multiples of k


@dataclass(frozen=True)
class KBin:
    low: float  # k*, weights
    high: float
    hold: Rate  # held of the bin's trials less sim errors
    median_k: float | None  # median k* of the bin's pairs

    @property
    def label(self) -> str:
        hi = "∞" if math.isinf(self.high) else f"{self.high:g}"
        return f"{self.low:g}–{hi}"

    def as_dict(self) -> dict[str, object]:
        return {"low": self.low, "high": None if math.isinf(self.high) else self.high, "hold_rate": self.hold.as_dict(),
                "median_k": self.median_k}


def hold_by_k(quality: NDArray[np.float64], outcome: NDArray[np.integer], k: float,
              edges: Iterable[float] = K_BIN_EDGES) -> list[KBin]:
    """The hold rate per k* bin: held of every trial in the bin less sim errors (every other outcome
    counts as not held); bin edges in multiples of k, a bin holds low <= k* < high. Bins with no such
    trial are left out."""
    quality = np.asarray(quality, dtype=np.float64)
    outcome = np.asarray(outcome)
    counted = (outcome != NOT_RUN) & (outcome != SIM_ERROR) & np.isfinite(quality)
    e = [x * k for x in edges]
    out = []
    for lo, hi in zip(e[:-1], e[1:]):
        sel = counted & (quality >= lo) & (quality < hi)
        n = int(sel.sum())
        if n:
            out.append(KBin(lo, hi, rate(int(np.sum(sel & (outcome == HELD))), n), float(np.median(quality[sel]))))
    return out


# --- the dynamic load k_sim against the analytic k* ---------------------------------------------


def k_sim_agreement(quality: NDArray[np.float64], k_sim: NDArray[np.float64] | None,
                    ramp_max: float | None = None) -> dict[str, float | int | None]:
    """How the simulated grasp's largest held load k_sim follows the analytic k* (both in weights):
    {"spearman": Spearman's rank correlation over the trials where both are finite, "median_ratio":
    the median of k_sim / k* over those with k* > 0, "n": how many trials have both}. None where
    there is no such trial (or no `k_sim` at all), or where a rank correlation is undefined (fewer
    than two trials, or one of them constant).

    k_sim is right-censored at the ramp's end: a grasp that never let go reads `ramp_max` whatever
    its true limit. Given `ramp_max`, k* is censored the same way before ranking (min(k*, ramp_max)),
    so two grasps that both outlast the ramp tie on both sides instead of counting as a discordant
    pair the simulator cannot order; and the median ratio is taken over the trials with
    0 < k* < ramp_max, the ones whose limit the ramp can reach."""
    from scipy.stats import spearmanr

    if k_sim is None:
        return {"spearman": None, "median_ratio": None, "n": 0}
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    ks = np.asarray(k_sim, dtype=np.float64).reshape(-1)
    both = np.isfinite(q) & np.isfinite(ks)
    n = int(both.sum())
    ranked = q if ramp_max is None else np.minimum(q, ramp_max)
    rho = None
    if n >= 2 and np.ptp(ranked[both]) > 0 and np.ptp(ks[both]) > 0:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            value = float(spearmanr(ranked[both], ks[both]).statistic)
        rho = value if math.isfinite(value) else None
    positive = both & (q > 0) & (q < (math.inf if ramp_max is None else ramp_max))
    ratio = float(np.median(ks[positive] / q[positive])) if positive.any() else None
    return {"spearman": rho, "median_ratio": ratio if ratio is None or math.isfinite(ratio) else None, "n": n}
