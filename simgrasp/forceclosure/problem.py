"""Force-closure decision for dual-arm pairs: the problem and its result type.

For each pair with contacts p (4, 3) and inward normals n (4, 3), solve

    minimise ‖G f + w_ext‖   s.t.   ‖(f_ix, f_iy)‖ ≤ μ f_iz,  ‖f_i‖ ≤ fmax   (i = 1..4)

with G (6, 12) about the centre of mass and w_ext = k·m·g·ĝ. A pair passes when rank(G) = 6,
the solver's outcome is trustworthy and loss < eps. `quality` is k*, the largest multiple of the
object's weight along ĝ that the contacts can hold (0 when rank(G) < 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.grasp_map import external_wrench, grasp_matrix, grasp_rank


class FCStatus(IntEnum):
    OPTIMAL = 0  # reference solver: optimal
    INACCURATE = 1  # reference solver: optimal_inaccurate; never counted as a pass
    SOLVER_ERROR = 2  # the solver failed or raised
    UNEXPECTED = 3  # infeasible/unbounded: impossible for this problem, recorded as a failure
    CERT_ACCEPT = 4  # fast path: feasible forces with residual < eps
    CERT_REJECT = 5  # fast path: a dual bound proves the residual cannot reach eps


TRUSTED = (FCStatus.OPTIMAL, FCStatus.CERT_ACCEPT, FCStatus.CERT_REJECT)


@dataclass(frozen=True)
class FCProblem:
    """M pairs of one object. contacts, normals (M, 4, 3) in the object frame, normals inward."""

    contacts: NDArray[np.float64]
    normals: NDArray[np.float64]
    com: NDArray[np.float64]  # (3,)
    wrench: NDArray[np.float64]  # (6,) k·m·g·ĝ
    unit_wrench: NDArray[np.float64]  # (6,) m·g·ĝ, one weight, for quality
    mu: float
    fmax: float
    eps: float
    rank_tol: float

    def __len__(self) -> int:
        return int(self.contacts.shape[0])


@dataclass(frozen=True)
class FCResult:
    """Per pair: loss, passed, status, rank, quality (M,); forces (M, 4, 3) in the object frame."""

    loss: NDArray[np.float64]
    passed: NDArray[np.bool_]
    status: NDArray[np.uint8]
    rank: NDArray[np.int64]
    quality: NDArray[np.float64]
    forces: NDArray[np.float64]
    quality_status: NDArray[np.uint8]
    undecided: int = 0  # fast path: pairs whose decision was handed to the reference solver
    quality_undecided: int = 0  # fast path: pairs whose k* was handed to the reference solver


def make_problem(contacts: NDArray[np.float64], normals: NDArray[np.float64], com: NDArray[np.float64],
                 mass: float, gravity_dir: NDArray[np.float64], mu: float, cfg: ForceClosureConfig) -> FCProblem:
    return FCProblem(
        contacts=np.asarray(contacts, dtype=np.float64).reshape(-1, 4, 3),
        normals=np.asarray(normals, dtype=np.float64).reshape(-1, 4, 3),
        com=np.asarray(com, dtype=np.float64),
        wrench=external_wrench(mass, gravity_dir, cfg.k, cfg.g),
        unit_wrench=external_wrench(mass, gravity_dir, 1.0, cfg.g),
        mu=mu,
        fmax=cfg.fmax,
        eps=cfg.eps,
        rank_tol=cfg.rank_tol,
    )


def problem_matrices(problem: FCProblem) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """G (M, 6, 12), contact frames (M, 4, 3, 3) and rank(G) (M,)."""
    grasp, frames = grasp_matrix(problem.contacts, problem.normals, problem.com)
    return grasp, frames, grasp_rank(grasp, problem.rank_tol)


def decide(problem: FCProblem, rank: NDArray[np.int64], status: NDArray[np.uint8],
           loss: NDArray[np.float64]) -> NDArray[np.bool_]:
    trusted = np.isin(status, np.asarray(TRUSTED, dtype=np.uint8))
    accept_status = (status == FCStatus.OPTIMAL) | (status == FCStatus.CERT_ACCEPT)
    return (rank == 6) & trusted & accept_status & (loss < problem.eps)
