"""The report's numbers: the funnel, analytic against dynamic, rates with Wilson intervals, calibration.

The analytic label is `/pairs/fc/passed`; the dynamic label is the simulated outcome, positive for
held (code 1) and negative for dropped (code 0). Every other simulated outcome (sim error, and any
outcome a newer simulator stores) is counted apart under its name, split by the analytic label, and
enters no rate.

Rates, each with a 95 % Wilson score interval (k successes of n):
- precision = TP / (TP + FP): of the analytically passing pairs, the share held;
- recall = TP / (TP + FN): of the held pairs, the share that pass analytically;
- agreement = (TP + TN) / n;
- F1 = 2TP / (2TP + FP + FN). F1 is not a proportion of trials, but F1 = 2J / (1 + J) with
  J = TP / (TP + FP + FN) (the Jaccard index), which is one; its interval is J's Wilson interval
  mapped through that increasing function.
A rate with n = 0 has no value and no interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from simgrasp.report.collect import DROPPED, HELD, NOT_RUN, RunFile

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


@dataclass(frozen=True)
class Confusion:
    """Analytic (pass/fail) against dynamic (held/dropped) for the simulated pairs."""

    tp: int  # pass, held
    fp: int  # pass, dropped
    fn: int  # fail, held
    tn: int  # fail, dropped
    other: dict[str, tuple[int, int]] = field(default_factory=dict)  # outcome name -> (pass, fail) counts
    not_run: int = 0  # pairs not simulated

    @property
    def n(self) -> int:
        """Pairs with a held or dropped outcome: the rates' population."""
        return self.tp + self.fp + self.fn + self.tn

    @property
    def simulated(self) -> int:
        return self.n + sum(a + b for a, b in self.other.values())

    def __add__(self, o: "Confusion") -> "Confusion":
        other = dict(self.other)
        for name, (a, b) in o.other.items():
            x, y = other.get(name, (0, 0))
            other[name] = (x + a, y + b)
        return Confusion(self.tp + o.tp, self.fp + o.fp, self.fn + o.fn, self.tn + o.tn, other,
                         self.not_run + o.not_run)

    def precision(self) -> Rate:
        return rate(self.tp, self.tp + self.fp)

    def recall(self) -> Rate:
        return rate(self.tp, self.tp + self.fn)

    def agreement(self) -> Rate:
        return rate(self.tp + self.tn, self.n)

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
        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "tn": self.tn, "n": self.n,
                "simulated": self.simulated, "not_run": self.not_run,
                "other": {k: {"analytic_pass": a, "analytic_fail": b} for k, (a, b) in self.other.items()},
                "rates": {k: r.as_dict() for k, r in self.rates().items()}}


def confusion(passed: NDArray[np.bool_], outcome: NDArray[np.integer], codes: Mapping[int, str]) -> Confusion:
    """The confusion of the analytic label against the simulated outcome (codes: the file's table)."""
    passed = np.asarray(passed, dtype=bool)
    outcome = np.asarray(outcome)
    held, dropped = outcome == HELD, outcome == DROPPED
    other: dict[str, tuple[int, int]] = {}
    for code in sorted(set(np.unique(outcome).tolist()) - {NOT_RUN, HELD, DROPPED}):
        sel = outcome == code
        name = codes.get(int(code), f"code {int(code)}")
        a, b = other.get(name, (0, 0))
        other[name] = (a + int(np.sum(sel & passed)), b + int(np.sum(sel & ~passed)))
    return Confusion(tp=int(np.sum(passed & held)), fp=int(np.sum(passed & dropped)),
                     fn=int(np.sum(~passed & held)), tn=int(np.sum(~passed & dropped)), other=other,
                     not_run=int(np.sum(outcome == NOT_RUN)))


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
    hold: Rate  # held of held + dropped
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
    """The hold rate of the held-or-dropped pairs per k* bin (bin edges in multiples of k; a bin
    holds low <= k* < high). Bins with no such pair are left out."""
    quality = np.asarray(quality, dtype=np.float64)
    outcome = np.asarray(outcome)
    decided = ((outcome == HELD) | (outcome == DROPPED)) & np.isfinite(quality)
    e = [x * k for x in edges]
    out = []
    for lo, hi in zip(e[:-1], e[1:]):
        sel = decided & (quality >= lo) & (quality < hi)
        n = int(sel.sum())
        if n:
            out.append(KBin(lo, hi, rate(int(np.sum(sel & (outcome == HELD))), n), float(np.median(quality[sel]))))
    return out
