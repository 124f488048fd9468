"""Force closure against cases whose answer follows by hand."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from conftest import FMAX, MU, G, K, critical_mass

from simgrasp.config import ForceClosureConfig
from simgrasp.forceclosure.grasp_map import contact_frames, grasp_matrix
from simgrasp.forceclosure.problem import FCStatus, make_problem
from simgrasp.forceclosure.solve import solve_force_closure

A = 0.05
DOWN = np.array([0.0, 0.0, -1.0])
# two antipodal pairs on perpendicular faces of a 10 cm cube, at the height of the centre of mass
BOX_CONTACTS = np.array([[[-A, 0, 0], [A, 0, 0], [0, -A, 0], [0, A, 0]]])
BOX_NORMALS = np.array([[[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]], dtype=float)


def solve(contacts, normals, mass, com=np.zeros(3), gravity=DOWN, mu=MU, limit="normal", solver="reference"):
    problem = make_problem(contacts, normals, com, mass, gravity, mu, ForceClosureConfig(force_limit=limit), fmax=FMAX)
    return problem, solve_force_closure(problem, solver)


def test_box_antipodal_pairs_pass_below_friction_capacity():
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, 0.95 * critical_mass())
    assert res.passed[0] and res.rank[0] == 6 and res.status[0] == FCStatus.OPTIMAL
    assert res.loss[0] < 1e-5


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_box_fails_above_4_mu_F(solver):
    mass = 1.05 * critical_mass()
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, mass, solver=solver)
    assert not res.passed[0]
    # each jaw presses with at most F and carries μ·F of friction: the load left over is exact
    expected = K * mass * G - 4 * FMAX * MU
    if solver == "reference":
        assert res.loss[0] == pytest.approx(expected, rel=1e-4)
    else:  # the fast path stops at the rejection certificate: its loss is an upper bound
        assert res.loss[0] >= expected * (1 - 1e-4)


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_quality_is_the_hand_derived_weight_multiple(solver):
    mass = 0.3
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, mass, solver=solver)
    k_star = 4 * FMAX * MU / (mass * G)  # four jaws, each μ·F vertically
    assert res.quality[0] == pytest.approx(k_star, rel=2e-3 if solver == "fast" else 1e-5)


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_the_norm_limit_keeps_the_old_answer(solver):
    # force_limit "norm": ‖f_i‖ ≤ F, so each contact carries F·μ/√(1+μ²) vertically
    mass = 0.3
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, mass, limit="norm", solver=solver)
    k_star = 4 * FMAX * MU / np.sqrt(1 + MU**2) / (mass * G)
    assert res.quality[0] == pytest.approx(k_star, rel=2e-3 if solver == "fast" else 1e-5)
    _, between = solve(BOX_CONTACTS, BOX_NORMALS, 0.98 * critical_mass(), limit="norm", solver=solver)
    _, normal = solve(BOX_CONTACTS, BOX_NORMALS, 0.98 * critical_mass(), limit="normal", solver=solver)
    assert normal.passed[0] and not between.passed[0]  # 4μF holds it, 4μF/√(1+μ²) does not


def test_a_tilted_normal_meets_the_cap_on_its_normal_force():
    # one contact pair pressing along ±x carries ≤ 2μF vertically whatever the load's direction:
    # f_n ≤ F bounds the normal component, not the norm, so a force of norm F·√(1+μ²) is allowed
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, 0.5 * critical_mass())
    f = res.forces[0]
    fn = np.sum(f * BOX_NORMALS[0], axis=1)
    assert np.all(fn <= FMAX + 1e-6)
    assert np.max(np.linalg.norm(f, axis=1)) <= FMAX * np.sqrt(1 + MU**2) + 1e-6


def test_collinear_contacts_have_rank_5_and_are_rejected():
    contacts = np.array([[[-A, 0, 0], [A, 0, 0], [-A / 2, 0, 0], [A / 2, 0, 0]]])
    normals = np.array([[[1, 0, 0], [-1, 0, 0], [1, 0, 0], [-1, 0, 0]]], dtype=float)
    _, res = solve(contacts, normals, 0.2)
    assert res.rank[0] == 5
    assert res.loss[0] < 1e-5  # gravity through the centre of mass alone could be balanced
    assert not res.passed[0]
    assert res.quality[0] == 0.0


def test_parallel_jaw_lines_cannot_resist_torque_about_their_common_axis():
    contacts = np.array([[[-A, 0, 0], [A, 0, 0], [-A / 2, 0, 0], [A / 2, 0, 0]]])
    normals = np.array([[[1, 0, 0], [-1, 0, 0], [1, 0, 0], [-1, 0, 0]]], dtype=float)
    grasp, _ = grasp_matrix(contacts, normals, np.zeros(3))
    # the wrench "pure torque about x" is orthogonal to the range of G
    u, s, vt = np.linalg.svd(grasp[0])
    torque_x = np.array([0, 0, 0, 1.0, 0, 0])
    assert np.linalg.norm(grasp[0].T @ torque_x) == pytest.approx(0.0, abs=1e-12)
    assert s[-1] / s[0] < 1e-12


def test_inward_normals_are_what_the_cone_uses():
    # four fingertips under the bottom face push up: only an inward (+z) cone can carry the load
    z = -A
    contacts = np.array([[[-A / 2, -A / 2, z], [A / 2, -A / 2, z], [A / 2, A / 2, z], [-A / 2, A / 2, z]]])
    inward = np.tile([0.0, 0.0, 1.0], (1, 4, 1))
    _, res_in = solve(contacts, inward, 0.5)
    _, res_out = solve(contacts, -inward, 0.5)
    assert res_in.rank[0] == 6 and res_in.passed[0]
    assert not res_out.passed[0]
    assert res_out.loss[0] == pytest.approx(K * 0.5 * G, rel=1e-4)  # outward cones cannot push at all


def test_forces_are_returned_in_the_object_frame_and_balance_the_load():
    mass = 0.5
    problem, res = solve(BOX_CONTACTS, BOX_NORMALS, mass)
    f = res.forces[0]
    assert np.allclose(f.sum(axis=0), [0, 0, K * mass * G], atol=1e-4)
    torque = np.cross(BOX_CONTACTS[0], f).sum(axis=0)
    assert np.allclose(torque, 0, atol=1e-5)
    normals = BOX_NORMALS[0]
    fn = np.sum(f * normals, axis=1)
    ft = np.linalg.norm(f - fn[:, None] * normals, axis=1)
    assert np.all(ft <= MU * fn + 1e-6) and np.all(fn <= FMAX + 1e-6) and np.all(fn >= -1e-9)


def test_torque_is_about_the_centre_of_mass():
    # same contacts; a centre of mass 8 cm to the side needs a torque the friction cannot give
    mass = 0.6 * critical_mass()
    _, centred = solve(BOX_CONTACTS, BOX_NORMALS, mass)
    _, offset = solve(BOX_CONTACTS, BOX_NORMALS, mass, com=np.array([0.08, 0.0, 0.0]))
    assert centred.passed[0] and not offset.passed[0]


def test_rigid_transform_invariance_of_the_decision():
    from scipy.spatial.transform import Rotation

    rot = Rotation.random(random_state=4).as_matrix()
    shift = np.array([0.3, -0.1, 0.2])
    for mass in (0.9 * critical_mass(), 1.1 * critical_mass()):
        _, base = solve(BOX_CONTACTS, BOX_NORMALS, mass)
        _, moved = solve(BOX_CONTACTS @ rot.T + shift, BOX_NORMALS @ rot.T, mass, com=shift, gravity=rot @ DOWN)
        assert base.passed[0] == moved.passed[0]
        assert moved.quality[0] == pytest.approx(base.quality[0], rel=1e-5)


def test_contact_frames_are_rotations_with_the_normal_as_z():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(100, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    frames = contact_frames(n)
    assert np.allclose(frames[:, :, 2], n)
    assert np.allclose(np.einsum("nji,njk->nik", frames, frames), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(frames), 1.0)


def test_solver_failure_is_recorded_not_passed(monkeypatch):
    def boom(self, *args, **kwargs):
        raise cp.error.SolverError("forced failure")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, 0.1)
    assert res.status[0] == FCStatus.SOLVER_ERROR
    assert not res.passed[0]


def test_inaccurate_status_is_never_a_pass(monkeypatch):
    original = cp.Problem.solve

    def inaccurate(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        self._status = cp.OPTIMAL_INACCURATE
        return out

    monkeypatch.setattr(cp.Problem, "solve", inaccurate)
    _, res = solve(BOX_CONTACTS, BOX_NORMALS, 0.1)
    assert res.status[0] == FCStatus.INACCURATE
    assert res.loss[0] < 1e-5 and not res.passed[0]


@pytest.mark.parametrize("solver", ["reference", "fast"])
def test_coupled_jaws_carry_a_load_along_their_closing_axis_with_up_to_2F(solver):
    # the load along gripper 1's closing axis (x): with a per-jaw cap its far jaw pushes with at most F
    # (the near one lets go), with coupled fingers (f_n1 + f_n2 <= 2F) with up to 2F; gripper 2's
    # jaws add μF of friction each either way
    mass = 0.3
    along_x = np.array([-1.0, 0.0, 0.0])
    _, per_jaw = solve(BOX_CONTACTS, BOX_NORMALS, mass, gravity=along_x, limit="normal", solver="reference")
    _, coupled = solve(BOX_CONTACTS, BOX_NORMALS, mass, gravity=along_x, limit="gripper", solver=solver)
    assert per_jaw.quality[0] == pytest.approx(FMAX * (1 + 2 * MU) / (mass * G), rel=1e-4)
    rel = 1e-3 if solver == "fast" else 1e-4  # the fast path's k* is its bracket's midpoint (quality_rtol 1e-3)
    assert coupled.quality[0] == pytest.approx(FMAX * (2 + 2 * MU) / (mass * G), rel=rel)
    # along gravity across both closing axes nothing changes: 4 jaws, μF each, the squeeze F per jaw
    _, down = solve(BOX_CONTACTS, BOX_NORMALS, mass, limit="gripper", solver=solver)
    assert down.quality[0] == pytest.approx(4 * FMAX * MU / (mass * G), rel=rel)
