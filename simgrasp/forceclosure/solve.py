"""The force-closure dispatcher: the reference (cvxpy + Clarabel) or the fast (certified, compiled) path."""

from __future__ import annotations

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.problem import FCProblem, FCResult


def solve_force_closure(problem: FCProblem, solver: str = "reference", quality: bool = True,
                        progress: bool = False, cfg: ForceClosureConfig | None = None) -> FCResult:
    """Dispatch to the reference (cvxpy + Clarabel) or the fast (certified, compiled) path."""
    if solver == "reference":
        from simgrasp.forceclosure.reference import solve_reference

        return solve_reference(problem, quality=quality, progress=progress)
    if solver == "fast":
        from simgrasp.forceclosure.fast import FastSettings, solve_fast

        settings = FastSettings() if cfg is None else FastSettings.from_config(cfg)
        return solve_fast(problem, quality=quality, settings=settings, progress=progress)
    raise ValueError(f"unknown force-closure solver {solver!r}")
