"""The analytic label against the simulated outcome: one agreement, in which every trial counts.

A trial agrees when the analytic label passed and the simulation held (code 1), or the label failed
and the simulation did not hold: dropped (0), supported, pushed, knocked, and any code a newer
simulator adds. Only sim errors (code 2) are counted apart (split by analytic label) and enter no
figure; pairs not simulated (code -1) are not trials. So, over n = trials that ran less sim errors,

    agreement = (#(passed & held) + #(failed & not held)) / n.

The table behind it is the analytic label (passed, failed) against every outcome that occurred, one
column each (held and dropped always), with the sim errors beside it. The agreement over the held or
dropped trials alone is kept for comparison with older figures, always under that name.

No MuJoCo import: the report (simgrasp.report.metrics) and the benchmarks count with this module too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from simgrasp.sim.outcomes import DROPPED, HELD, NOT_RUN, SIM_ERROR

Column = tuple[int, str]  # (outcome code, its name)


def column_order(column: Column) -> tuple[int, int, int, str]:
    """Held first, then dropped, then every other outcome in code order."""
    code, name = column
    return (code != HELD, code != DROPPED, code, name)


def outcome_name(code: int, names: Mapping[int, str]) -> str:
    if code == SIM_ERROR:
        return "sim error"  # codes 0-2 never change meaning
    return names.get(int(code), {HELD: "held", DROPPED: "dropped"}.get(int(code), f"code {int(code)}"))


@dataclass(frozen=True)
class Agreement:
    """Analytic labels against simulated outcomes, over simulated pairs (see the module's doc)."""

    counts: dict[Column, tuple[int, int]] = field(default_factory=dict)  # outcome -> (analytic passed, failed)
    not_run: int = 0  # pairs given that were not simulated

    @classmethod
    def of(cls, passed: NDArray[np.bool_], outcome: NDArray[np.integer], names: Mapping[int, str]):  # type: ignore[no-untyped-def]
        """Count the pairs of `passed` (analytic labels) and `outcome` (their codes, NOT_RUN where not
        simulated); `names`: the file's code table."""
        passed = np.asarray(passed, dtype=bool).reshape(-1)
        outcome = np.asarray(outcome).reshape(-1)
        if passed.shape != outcome.shape:
            raise ValueError(f"{passed.shape[0]} analytic labels for {outcome.shape[0]} outcomes")
        counts: dict[Column, tuple[int, int]] = {}
        for code in sorted(set(np.unique(outcome).tolist()) - {NOT_RUN}):
            sel = outcome == code
            counts[(int(code), outcome_name(int(code), names))] = (int(np.count_nonzero(sel & passed)),
                                                                  int(np.count_nonzero(sel & ~passed)))
        return cls(counts, int(np.count_nonzero(outcome == NOT_RUN)))

    def __add__(self, more: Agreement):  # type: ignore[no-untyped-def]
        counts = dict(self.counts)
        for key, (a, b) in more.counts.items():
            x, y = counts.get(key, (0, 0))
            counts[key] = (x + a, y + b)
        return type(self)(counts, self.not_run + more.not_run)

    # --- the table ------------------------------------------------------------------------

    @property
    def columns(self) -> list[Column]:
        """The table's columns: held, dropped, then every other outcome that occurred (no sim error)."""
        keys = [k for k in self.counts if k[0] != SIM_ERROR]
        keys += [(code, name) for code, name in ((HELD, "held"), (DROPPED, "dropped"))
                 if not any(k[0] == code for k in keys)]
        return sorted(keys, key=column_order)

    @property
    def table(self) -> NDArray[np.int64]:
        """(2, columns): rows analytic passed, failed; one column per outcome of `columns`."""
        cols = self.columns
        return np.array([[self.counts.get(c, (0, 0))[row] for c in cols] for row in (0, 1)],
                        dtype=np.int64).reshape(2, len(cols))

    def column(self, code: int) -> tuple[int, int]:
        """(passed, failed) of every outcome with this code."""
        rows = [v for k, v in self.counts.items() if k[0] == code]
        return sum(a for a, _ in rows), sum(b for _, b in rows)

    @property
    def sim_error(self) -> tuple[int, int]:
        """Sim errors (analytic passed, failed): counted apart, in no figure."""
        return self.column(SIM_ERROR)

    # --- the four cells of the agreement: held against not held -----------------------------

    @property
    def tp(self) -> int:  # passed, held
        return self.column(HELD)[0]

    @property
    def fn(self) -> int:  # failed, held
        return self.column(HELD)[1]

    @property
    def fp(self) -> int:  # passed, not held (dropped, supported, pushed, knocked, ...)
        return sum(a for (code, _), (a, _b) in self.counts.items() if code not in (HELD, SIM_ERROR))

    @property
    def tn(self) -> int:  # failed, not held
        return sum(b for (code, _), (_a, b) in self.counts.items() if code not in (HELD, SIM_ERROR))

    @property
    def n(self) -> int:
        """The agreement's population: every trial that ran, less sim errors."""
        return self.tp + self.fp + self.fn + self.tn

    @property
    def agree(self) -> int:
        return self.tp + self.tn

    @property
    def trials(self) -> int:
        """Every trial that ran, sim errors included."""
        return self.n + sum(self.sim_error)

    @property
    def held_or_dropped(self) -> tuple[int, int]:
        """(agreeing, counted) over the held or dropped trials only: a comparison, never the headline."""
        held, dropped = self.column(HELD), self.column(DROPPED)
        return held[0] + dropped[1], sum(held) + sum(dropped)

    # --- text ---------------------------------------------------------------------------------

    def headline(self) -> str:
        """'agreement 5 of 6 (83 %) over every trial less sim errors: passed and held, or failed and not held'."""
        if not self.n:
            return ("agreement: no trial ran" if not self.trials else
                    f"agreement: no trial but sim errors ({self.trials})")
        return (f"agreement {self.agree} of {self.n} ({100 * self.agree / self.n:.0f} %) over every trial less "
                f"sim errors: analytic passed and held, or failed and not held")

    def lines(self) -> list[str]:
        """The label x outcome table, the sim errors apart, and the headline (last)."""
        cols = self.columns
        t = self.table
        heads = [f"sim {name}" for _, name in cols]
        widths = [max(len(h), 5) + 2 for h in heads]
        lines = [f"{'':18}" + "".join(f"{h:>{w}}" for h, w in zip(heads, widths))]
        for row, label in enumerate(("analytic passed", "analytic failed")):
            lines.append(f"{label:18}" + "".join(f"{int(v):>{w}}" for v, w in zip(t[row], widths)))
        a, b = self.sim_error
        lines.append(f"sim error (apart, in no count): {a + b}" + (f" ({a} passed, {b} failed)" if a + b else ""))
        agree, counted = self.held_or_dropped
        if counted != self.n:  # other outcomes occurred: the older figure, labelled, for comparison
            lines.append("held or dropped only: " + (f"{agree} of {counted} ({100 * agree / counted:.0f} %)"
                                                     if counted else "no such trial"))
        return lines + [self.headline()]
