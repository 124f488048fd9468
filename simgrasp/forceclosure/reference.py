"""Reference force-closure path: cvxpy + Clarabel, one parameterised problem reused for every pair.

The problem is built and canonicalised once (DPP); each pair only sets parameter values, so the
per-pair cost is the solve itself, not problem construction.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from simgrasp.forceclosure.problem import FCProblem, FCResult, FCStatus, decide, problem_matrices

N_CONTACTS = 4


def _cone_constraints(f: cp.Variable, mu: float, fmax: float, force_limit: str, nv: int = 1) -> list[cp.Constraint]:
    """Each jaw's force set: every patch point's force in its friction cone ‖f_t‖ ≤ μ f_n, with the
    force limit F on top: the jaw's normal force Σ_v f_n,v ≤ F ("normal": each jaw presses with at
    most F), ‖f‖ ≤ F per point ("norm"), or each gripper's two jaws' normal forces together at most
    2F ("gripper": coupled fingers, each squeezed with F, pass load from one jaw to the other; jaws
    0, 1 are one gripper, 2, 3 the other). Point v of jaw j is f[3(jV + v) : 3(jV + v) + 3]."""
    if force_limit not in ("normal", "norm", "gripper"):
        raise ValueError(f"unknown force limit {force_limit!r}")
    cons: list[cp.Constraint] = []
    jaw_normal = []
    for j in range(N_CONTACTS):
        normal_sum = 0
        for v in range(nv):
            o = 3 * (j * nv + v)
            fi = f[o : o + 3]
            cons.append(cp.SOC(mu * fi[2], fi[:2]))
            normal_sum = normal_sum + fi[2]
            if force_limit == "norm":
                cons.append(cp.SOC(cp.Constant(fmax), fi))
        if force_limit == "normal":
            cons.append(normal_sum <= fmax)
        jaw_normal.append(normal_sum)
    if force_limit == "gripper":
        cons += [jaw_normal[0] + jaw_normal[1] <= 2.0 * fmax, jaw_normal[2] + jaw_normal[3] <= 2.0 * fmax]
    return cons


class ResidualProblem:
    """minimise ‖G f + w‖ over the contacts' force sets, G and w as parameters."""

    def __init__(self, mu: float, fmax: float, force_limit: str = "normal", nv: int = 1) -> None:
        self.mu, self.fmax, self.force_limit, self.nv = mu, fmax, force_limit, nv
        self.G = cp.Parameter((6, 3 * N_CONTACTS * nv))
        self.w = cp.Parameter(6)
        self.f = cp.Variable(3 * N_CONTACTS * nv)
        self.problem = cp.Problem(cp.Minimize(cp.norm(self.G @ self.f + self.w, 2)),
                                  _cone_constraints(self.f, mu, fmax, force_limit, nv))

    def solve(self, grasp: NDArray[np.float64], wrench: NDArray[np.float64]) -> tuple[FCStatus, NDArray[np.float64]]:
        self.G.value = grasp
        self.w.value = wrench
        status, forces = _run(self.problem, self.f)
        if status != FCStatus.OPTIMAL:  # a reused solver can stall where a fresh one converges
            fresh = ResidualProblem(self.mu, self.fmax, self.force_limit, self.nv)
            fresh.G.value, fresh.w.value = grasp, wrench
            status, forces = _run(fresh.problem, fresh.f)
        return status, forces


class CapacityProblem:
    """maximise s such that G f + s·ŵ = 0 over the cones: k*, the weight multiple held."""

    def __init__(self, mu: float, fmax: float, force_limit: str = "normal", nv: int = 1) -> None:
        self.mu, self.fmax, self.force_limit, self.nv = mu, fmax, force_limit, nv
        self.G = cp.Parameter((6, 3 * N_CONTACTS * nv))
        self.w = cp.Parameter(6)
        self.f = cp.Variable(3 * N_CONTACTS * nv)
        self.s = cp.Variable()
        cons = _cone_constraints(self.f, mu, fmax, force_limit, nv) + [self.G @ self.f + self.s * self.w == 0, self.s >= 0]
        self.problem = cp.Problem(cp.Maximize(self.s), cons)

    def solve(self, grasp: NDArray[np.float64], unit_wrench: NDArray[np.float64]) -> tuple[FCStatus, float]:
        self.G.value = grasp
        self.w.value = unit_wrench
        status, _ = _run(self.problem, self.f)
        target = self
        if status != FCStatus.OPTIMAL:  # a reused solver can stall where a fresh one converges
            target = CapacityProblem(self.mu, self.fmax, self.force_limit, self.nv)
            target.G.value, target.w.value = grasp, unit_wrench
            status, _ = _run(target.problem, target.f)
        value = float(target.s.value) if status == FCStatus.OPTIMAL and target.s.value is not None else 0.0
        return status, max(value, 0.0)


def _run(problem: cp.Problem, f: cp.Variable) -> tuple[FCStatus, NDArray[np.float64]]:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return FCStatus.SOLVER_ERROR, np.zeros(f.shape[0])
    if problem.status == cp.OPTIMAL:
        status = FCStatus.OPTIMAL
    elif problem.status == cp.OPTIMAL_INACCURATE:
        status = FCStatus.INACCURATE
    else:
        status = FCStatus.UNEXPECTED
    if f.value is None:
        return (FCStatus.SOLVER_ERROR if status != FCStatus.UNEXPECTED else status), np.zeros(f.shape[0])
    return status, np.asarray(f.value, dtype=np.float64)


def solve_reference(problem: FCProblem, quality: bool = True, progress: bool = False,
                    subset: NDArray[np.int64] | None = None) -> FCResult:
    """Solve every pair (or the pairs in `subset`) with Clarabel."""
    grasp, frames, rank = problem_matrices(problem)
    m = len(problem)
    rows = np.arange(m) if subset is None else np.asarray(subset, dtype=np.int64)
    status = np.full(m, FCStatus.SOLVER_ERROR, dtype=np.uint8)
    quality_status = np.full(m, FCStatus.SOLVER_ERROR, dtype=np.uint8)
    nv = problem.points().shape[2]
    local = np.zeros((m, 3 * N_CONTACTS * nv))
    capacity = np.zeros(m)
    residual_problem = ResidualProblem(problem.mu, problem.fmax, problem.force_limit, nv)
    capacity_problem = CapacityProblem(problem.mu, problem.fmax, problem.force_limit, nv) if quality else None
    for i in tqdm(rows, desc="force closure (reference)", disable=not progress, leave=False):
        status[i], local[i] = residual_problem.solve(grasp[i], problem.wrench)
        if capacity_problem is not None and rank[i] == 6:
            quality_status[i], capacity[i] = capacity_problem.solve(grasp[i], problem.unit_wrench)
        elif capacity_problem is not None:
            quality_status[i] = FCStatus.OPTIMAL  # rank-deficient: quality is 0 by definition
    # loss is the residual of the returned forces, evaluated independently of the solver's objective
    loss = np.linalg.norm(np.einsum("mij,mj->mi", grasp, local) + problem.wrench, axis=1)
    jaw_local = local.reshape(m, N_CONTACTS, nv, 3).sum(axis=2)  # each jaw's total, in its frame
    forces = np.einsum("mcij,mcj->mci", frames, jaw_local)
    passed = decide(problem, rank, status, loss)
    if subset is not None:
        mask = np.zeros(m, dtype=bool)
        mask[rows] = True
        passed &= mask
    return FCResult(loss=loss, passed=passed, status=status, rank=rank, quality=capacity, forces=forces,
                    quality_status=quality_status)
