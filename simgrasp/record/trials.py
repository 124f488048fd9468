"""`sim --record DIR`: one recording per trial in each asked format, DIR/index.json, DIR/outcomes.mcap.

`SimRecorder` is the hook `simgrasp.sim.run.simulate_file` calls (`TrialRecorder`): it is pickled
into the worker processes, which write the trials' files as they finish; the calling process writes
the index and the run's outcomes afterwards.

`--record-select`: `all` (default: every simulated trial), an outcome name of the dataset's
`outcome_codes` table (`dropped`, `held`, `sim_error`, ...), `disagree` (the analytic and the
dynamic label differ: passed but not held, or failed but held; sim errors excluded), or N (a seeded
sample of N of the simulated pairs, half passing where possible). Only the trials that may be
written sample their trajectory.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.fileio.schema import OUTCOME_CODES, Outcome
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.record.index import write_index
from simgrasp.record.samples import (
    Analytic,
    Part,
    code_key,
    gripper_body_parts,
    object_parts,
    outcome_name,
    trial_samples,
)
from simgrasp.record.sink import DEFAULT_FORMATS, parse_formats, sink_for, suffix_of
from simgrasp.record.verdict import object_mesh, read_analytic
from simgrasp.sim.run import SimInput, SimSummary, select_pairs
from simgrasp.sim.trial import HELD, SIM_ERROR, TrialResult

OUTCOMES = "outcomes.mcap"
NOT_RUN_CODE = int(Outcome.NOT_RUN)


def trial_file(pair: int, suffix: str) -> str:
    return f"pair_{pair:06d}{suffix}"


def outcome_table() -> dict[int, str]:
    """Outcome code -> name, the table the simulator stores as /pairs/sim outcome_codes."""
    return dict(OUTCOME_CODES)


def check_trial_select(select: str) -> str:
    """Refuse a bad --record-select before any work; returns it normalised."""
    key = code_key(select)
    if key in ("all", "disagree") or key in {code_key(n) for n in outcome_table().values()}:
        return key
    try:
        count = int(key)
    except ValueError:
        names = ", ".join(code_key(n) for c, n in sorted(outcome_table().items()) if c >= 0)
        raise InputError(None, f"--record-select must be all, disagree, an outcome ({names}) or a number, "
                               f"got {select!r}") from None
    if count < 1:
        raise InputError(None, f"--record-select N needs N >= 1, got {count}")
    return str(count)


class SimRecorder:
    """Writes the recordings of a `sim` run (see the module docstring)."""

    def __init__(self, directory: str | Path, formats: str | Sequence[str] = DEFAULT_FORMATS,
                 select: str = "all") -> None:
        self.directory = Path(directory)
        self.formats = parse_formats(formats if isinstance(formats, str) else ",".join(formats))
        self.select = check_trial_select(select)
        self.codes = outcome_table()
        self.source = Path()
        self.wanted: frozenset[int] = frozenset()
        self.passed: dict[int, bool] = {}
        self.analytic: dict[int, Analytic] = {}
        self.scene: list[Part] = []
        self.meta: dict[str, str] = {}

    # --- the calling process, before the trials
    def start(self, path: Path, inp: SimInput, selected: NDArray[np.int64], cfg: Config,
              gripper: GripperGeometry) -> None:
        self.source = Path(path).resolve()
        if self.select.isdigit():
            chosen = selected[select_pairs(inp.passed[selected], self.select, cfg)] if len(selected) else selected
        else:
            chosen = selected
        self.wanted = frozenset(int(p) for p in chosen)
        analytic = read_analytic(path, sorted(self.wanted))
        self.analytic = {p: analytic.of(p) for p in self.wanted}
        self.passed = {p: bool(inp.passed[p]) for p in self.wanted}
        mesh, _, name = object_mesh(path, cfg)
        self.scene = object_parts(mesh, inp.obj.parts) + gripper_body_parts(gripper)
        self.meta = {"source": str(self.source), "object": name, "gripper": gripper.name, "config": cfg.to_yaml()}
        self.directory.mkdir(parents=True, exist_ok=True)
        for p in self.wanted:  # a pair recorded anew: no file of an earlier run may stand for it
            for fmt in self.formats:
                (self.directory / trial_file(p, suffix_of(fmt))).unlink(missing_ok=True)

    # --- the workers
    def wants(self, pair: int) -> bool:
        return pair in self.wanted

    def keeps(self, pair: int, outcome: int) -> bool:
        """Whether a finished trial is written, by --record-select."""
        if pair not in self.wanted:
            return False
        if self.select == "all" or self.select.isdigit():
            return True
        if self.select == "disagree":
            return outcome >= 0 and outcome != SIM_ERROR and self.passed[pair] != (outcome == HELD)
        return code_key(outcome_name(self.codes, outcome)) == self.select

    def write(self, pair: int, result: TrialResult) -> None:
        if not self.keeps(pair, int(result.outcome)):
            return
        name = outcome_name(self.codes, result.outcome)
        samples = trial_samples(pair, result, name, self.analytic.get(pair), self.meta)
        for fmt in self.formats:
            sink_for(fmt).trial(self.directory / trial_file(pair, suffix_of(fmt)), samples, self.scene)

    # --- the calling process, after the trials
    def finish(self, summary: SimSummary) -> None:
        entries = []
        for p in summary.selected.tolist():
            code = int(summary.outcome[p])
            files = {fmt: trial_file(p, suffix_of(fmt)) for fmt in self.formats}
            if self.keeps(p, code) and all((self.directory / f).is_file() for f in files.values()):
                entries.append({"pair": p, "outcome": outcome_name(self.codes, code), "files": files})
        write_index(self.directory, self.source, entries)
        write_outcomes_file(self.directory / OUTCOMES, self.source, summary, self.codes, self.meta)


def outcome_rows(path: Path, summary: SimSummary, codes: dict[int, str]) -> list[dict[str, Any]]:
    """One row per simulated pair: the analytic verdict, the sim outcome and every sim figure."""
    rows_sel = summary.selected.astype(np.int64)
    analytic = read_analytic(path, rows_sel)
    rows = []
    for rank, p in enumerate(rows_sel.tolist()):
        a = analytic.of(p)
        code = int(summary.outcome[p])
        row: dict[str, Any] = {"rank": rank, "pair": p, "analytic_passed": a.passed,
                               "analytic_loss": _num(a.loss), "analytic_k_star": _num(a.quality),
                               "outcome": outcome_name(codes, code), "outcome_code": code,
                               "dynamic_held": code == HELD}
        row.update({name: _num(values[p]) for name, values in summary.figures.items()})
        rows.append(row)
    return rows


def _num(value: Any) -> Any:
    """A JSON number (None for NaN), or a list of them for a per-trial vector figure (e.g. per pad)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return float(arr) if np.isfinite(arr) else None
    return [float(v) if np.isfinite(v) else None for v in arr.ravel()]


def write_outcomes_file(path: Path, source: Path, summary: SimSummary, codes: dict[int, str],
                        meta: dict[str, str]) -> None:
    from simgrasp.record.mcap_sink import write_outcomes

    rows = outcome_rows(source, summary, codes)
    counts = {f"count_{code_key(outcome_name(codes, c))}": str(int((summary.outcome[summary.selected] == c).sum()))
              for c in sorted(set(summary.outcome[summary.selected].tolist()) | {c for c in codes if c >= 0})}
    write_outcomes(path, rows, {**meta, "trials": str(len(rows)), **counts})
