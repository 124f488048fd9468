"""Force-closure decision for dual-arm pairs: the problem and its result type.

For each pair with contacts p (4, 3) and inward normals n (4, 3), solve

    minimise ‖G f + w_ext‖   s.t.   ‖(f_ix, f_iy)‖ ≤ μ f_iz,  f_iz ≤ F   (i = 1..4)

with G (6, 12) about the centre of mass and w_ext = k·m·g·ĝ. F is the gripper's squeeze force:
each jaw presses with at most F along its normal, and friction comes on top (force limit
"normal"); the force limit "norm" caps ‖f_i‖ ≤ F instead. A pair passes when rank(G) = 6,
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
    fmax: float  # N, the force limit F of each contact
    eps: float
    rank_tol: float
    force_limit: str = "normal"  # "normal": the jaw's normal force ≤ F; "norm": ‖f‖ ≤ F (both with ‖f_t‖ ≤ μ f_n);
    # "gripper": each gripper's two jaws' normal forces sum to at most 2F (jaws 0, 1 and 2, 3)
    patches: NDArray[np.float64] | None = None  # (M, 4, V, 3) each jaw's patch points; None: point contacts

    def __len__(self) -> int:
        return int(self.contacts.shape[0])

    def points(self) -> NDArray[np.float64]:
        """(M, 4, V, 3): the points each jaw's force acts at (V = 1 for point contacts)."""
        if self.patches is None:
            return self.contacts[:, :, None, :]
        return self.patches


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
    first_order: int = 0  # fast path: pairs the k* bracket left open, decided by the first-order method
    loss_lower: NDArray[np.float64] | None = None  # (M,) certified lower bound of min ‖G f + w‖; None: = loss

    def loss_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lower, upper) (M,) each: min ‖G f + w‖ over the feasible forces lies in [lower, upper].

        upper is `loss`, the residual of the returned forces; lower is the fast path's weak-duality
        bound, or `loss` itself where a solver returned the optimum (the reference path)."""
        return (self.loss if self.loss_lower is None else self.loss_lower), self.loss

def make_problem(contacts: NDArray[np.float64], normals: NDArray[np.float64], com: NDArray[np.float64],
                 mass: float, gravity_dir: NDArray[np.float64], mu: float, cfg: ForceClosureConfig,
                 fmax: float | None = None, patches: NDArray[np.float64] | None = None) -> FCProblem:
    """The problem for M pairs. fmax: the force limit F (N), the gripper's squeeze force
    (`simgrasp.gripper.geometry.squeeze_force`); without it, `cfg.fmax`, which must then be set.
    patches (M, 4, V, 3): each jaw's patch points (the pad model); None: the contacts are points.
    The "norm" limit is a point-contact limit: with it the patches are not used."""
    force = fmax if fmax is not None else cfg.fmax
    if force is None:
        raise ValueError("make_problem needs the force limit: pass fmax (the gripper's squeeze force) or set cfg.fmax")
    m = np.asarray(contacts).reshape(-1, 4, 3).shape[0]
    if patches is not None and cfg.force_limit in ("normal", "gripper"):
        arr = np.asarray(patches, dtype=np.float64)
        patches = np.ascontiguousarray(arr.reshape(m, 4, arr.shape[-2] if arr.ndim == 4 else 1, 3))
    else:
        patches = None
    return FCProblem(
        contacts=np.asarray(contacts, dtype=np.float64).reshape(-1, 4, 3),
        normals=np.asarray(normals, dtype=np.float64).reshape(-1, 4, 3),
        com=np.asarray(com, dtype=np.float64),
        wrench=external_wrench(mass, gravity_dir, cfg.k, cfg.g),
        unit_wrench=external_wrench(mass, gravity_dir, 1.0, cfg.g),
        mu=mu,
        fmax=float(force),
        eps=cfg.eps,
        rank_tol=cfg.rank_tol,
        force_limit=cfg.force_limit,
        patches=patches,
    )


def problem_matrices(problem: FCProblem) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """G (M, 6, 12V), the jaws' contact frames (M, 4, 3, 3) and rank(G) (M,).

    Columns 3(jV + v) .. +2 of G belong to patch point v of jaw j, in jaw j's frame."""
    pts = problem.points()
    m, _, nv, _ = pts.shape
    normals = np.repeat(problem.normals[:, :, None, :], nv, axis=2).reshape(m, 4 * nv, 3)
    grasp, frames = grasp_matrix(pts.reshape(m, 4 * nv, 3), normals, problem.com)
    return grasp, frames.reshape(m, 4, nv, 3, 3)[:, :, 0], grasp_rank(grasp, problem.rank_tol)


def decide(problem: FCProblem, rank: NDArray[np.int64], status: NDArray[np.uint8],
           loss: NDArray[np.float64]) -> NDArray[np.bool_]:
    trusted = np.isin(status, np.asarray(TRUSTED, dtype=np.uint8))
    accept_status = (status == FCStatus.OPTIMAL) | (status == FCStatus.CERT_ACCEPT)
    return (rank == 6) & trusted & accept_status & (loss < problem.eps)
