"""The compiled check step (simgrasp.sim.check_kernels): the contact table against MuJoCo's own
per-contact force, the slip against cases derived by hand, and the warm-up against a real trial."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import critical_mass
from scipy.spatial.transform import Rotation
from test_sim import trial

import simgrasp.sim.trial as trial_module
from simgrasp.demo import kernels
from simgrasp.sim.check_kernels import object_gripper_contacts, slip_since, warm_up
from simgrasp.sim.contact_table import ContactTable
from simgrasp.sim.trial import HELD


def reference_table(model: mujoco.MjModel, data: mujoco.MjData, index) -> ContactTable:  # type: ignore[no-untyped-def]
    """The object-gripper contacts one at a time, forces from mj_contactForce (MuJoCo's API)."""
    obj = set(index.object_geoms.tolist())
    side_of = {int(g): k for k in range(2) for g in index.gripper_geoms[k]}
    pad_of = {int(g): p for p, g in enumerate(index.pad_geoms.reshape(-1))}
    parts, forces, positions, depths = [], [], [], []
    for c in range(data.ncon):
        g1, g2 = (int(g) for g in data.contact.geom[c])
        if g1 in obj and g2 in side_of:
            gripper, sign = g2, -1.0
        elif g2 in obj and g1 in side_of:
            gripper, sign = g1, 1.0
        else:
            continue
        frame = data.contact.frame[c].reshape(3, 3)
        f6 = np.zeros(6)
        mujoco.mj_contactForce(model, data, c, f6)
        part = 4 + side_of[gripper]
        if gripper in pad_of:
            pad = pad_of[gripper]
            y = data.xmat[index.base_body[pad // 2]].reshape(3, 3)[:, 1]
            closing = y if pad % 2 == 0 else -y
            if sign * frame[0] @ closing >= 0.5:
                part = pad
        parts.append(part)
        forces.append(sign * frame.T @ f6[:3])
        positions.append(data.contact.pos[c].copy())
        depths.append(-data.contact.dist[c])
    return ContactTable(np.array(parts, np.int8), np.array(forces).reshape(-1, 3), np.array(positions).reshape(-1, 3),
                        np.array(depths), np.zeros(0, bool))


def test_the_contact_table_is_mujocos_own_contact_forces(tall_box, perpendicular_pair, sim_cfg, monkeypatch):
    seen = {}
    ramp = trial_module._Trial.ramp

    def at_the_ramp(self, after_close, t_load):  # the squeezed box at 1 g, lifted
        seen["table"] = self.reader.read(self.data)
        seen["reference"] = reference_table(self.model, self.data, self.index)
        dof = self.index.object_dof
        seen["mass"], seen["accel"] = self.weight / self.g, self.data.qacc[dof : dof + 3].copy()
        return ramp(self, after_close, t_load)

    monkeypatch.setattr(trial_module._Trial, "ramp", at_the_ramp)
    r = trial(tall_box, perpendicular_pair, 0.5 * critical_mass(), sim_cfg)
    assert r.outcome == HELD
    table, ref = seen["table"], seen["reference"]
    assert len(table.part) == len(ref.part) >= 4
    assert np.array_equal(table.part, ref.part) and set(table.part.tolist()) >= {0, 1, 2, 3}
    assert np.allclose(table.force, ref.force, rtol=1e-12, atol=1e-12)
    assert np.array_equal(table.pos, ref.pos) and np.array_equal(table.depth, ref.depth)
    # Newton on the box at 1 g (the lift just ended, the box still settling): the contact forces are
    # m (a − g), the weight carried and what accelerates the box
    expected = seen["mass"] * (seen["accel"] - np.array([0.0, 0.0, -9.81]))
    assert np.allclose(table.force.sum(axis=0), expected, atol=0.02 * seen["mass"] * 9.81)


def test_no_object_contact_gives_an_empty_table():
    model = mujoco.MjModel.from_xml_string("""<mujoco><option cone="elliptic"/><worldbody>
        <geom type="plane" size="1 1 0.1"/><body pos="0 0 0.049"><freejoint/><geom type="box" size="0.05 0.05 0.05"/>
        </body></worldbody></mujoco>""")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    n = data.ncon
    assert n == 4
    c = data.contact
    owner = np.zeros(model.ngeom, np.int8)  # neither geom is the object or a gripper
    count = object_gripper_contacts(c.geom, c.frame, c.pos, c.dist, c.efc_address, c.dim, data.efc_force, data.xmat,
                                    np.array([0, 1]), owner, np.full(model.ngeom, -1, np.int8), np.empty(n, np.int8),
                                    np.empty((n, 3)), np.empty((n, 3)), np.empty(n))
    assert count == 0
    owner[:] = (3, 1)  # the plane a right-gripper geom, the box the object: every contact is a right support
    part = np.empty(n, np.int8)
    force = np.empty((n, 3))
    count = object_gripper_contacts(c.geom, c.frame, c.pos, c.dist, c.efc_address, c.dim, data.efc_force, data.xmat,
                                    np.array([0, 1]), owner, np.full(model.ngeom, -1, np.int8), part, force,
                                    np.empty((n, 3)), np.empty(n))
    assert count == 4 and np.all(part == 5)
    assert np.all(force[:, 2] > 0)  # the plane pushes the box up


def _poses(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(count, 9) xmat and (count, 3) xpos of random rigid poses."""
    return Rotation.random(count, random_state=rng).as_matrix().reshape(count, 9), rng.normal(0, 0.1, (count, 3))


def _base_T_object(xmat: np.ndarray, xpos: np.ndarray, bases: np.ndarray, obj: int) -> np.ndarray:
    out = np.zeros((2, 4, 4))
    for k, b in enumerate(bases):
        Rb, Ro = xmat[b].reshape(3, 3), xmat[obj].reshape(3, 3)
        out[k, :3, :3] = Rb.T @ Ro
        out[k, :3, 3] = Rb.T @ (xpos[obj] - xpos[b])
        out[k, 3, 3] = 1.0
    return out


def test_slip_of_an_object_turned_about_an_axis_by_hand():
    rng = np.random.default_rng(7)
    xmat, xpos = _poses(rng, 3)  # bodies 0, 1: the bases; 2: the object
    bases, obj = np.array([0, 1]), 2
    ref = _base_T_object(xmat, xpos, bases, obj)
    # object-frame points: on the object's z axis through its origin, and 3 cm and 4 cm off it
    points = np.array([[[0, 0, 0.02], [0.03, 0, 0], [0, 0.04, 0.01]]] * 2, dtype=np.float64)
    t, r = slip_since(xmat, xpos, bases, obj, points, ref)
    assert t.shape == (2,) and t == pytest.approx(0.0, abs=1e-12) and r < 1e-7  # arccos near 1: √(2ε)
    # turn the object 10° about its own z axis: a point r from the axis moves 2 r sin(θ/2)
    theta = np.deg2rad(10.0)
    R_o = xmat[obj].reshape(3, 3)
    turned = xmat.copy()
    turned[obj] = (R_o @ Rotation.from_rotvec([0, 0, theta]).as_matrix()).reshape(9)
    t, r = slip_since(turned, xpos, bases, obj, points, ref)
    # (both grippers: the bases did not move)
    assert r == pytest.approx(theta, rel=1e-9) and t == pytest.approx([2 * 0.04 * np.sin(theta / 2)] * 2, rel=1e-9)
    # carried rigidly with both bases (any world motion of all three): no slip
    M = Rotation.random(random_state=rng).as_matrix()
    shift = rng.normal(0, 0.2, 3)
    carried_mat = np.stack([(M @ x.reshape(3, 3)).reshape(9) for x in xmat])
    carried_pos = xpos @ M.T + shift
    t, r = slip_since(carried_mat, carried_pos, bases, obj, points, ref)
    assert t == pytest.approx(0.0, abs=1e-9) and r < 1e-7
    # moved 4 mm along a world axis with base 0 but not base 1: the slip is base 1's, 4 mm and no turn
    moved_pos = xpos.copy()
    moved_pos[[0, 2]] += [0.0, 0.004, 0.0]
    t, r = slip_since(xmat, moved_pos, bases, obj, points, ref)
    assert t[0] == pytest.approx(0.0, abs=1e-12) and t[1] == pytest.approx(0.004, rel=1e-9)
    assert r == pytest.approx(0.0, abs=1e-7)


def test_the_warm_up_compiles_what_a_trial_calls(tall_box, perpendicular_pair, sim_cfg):
    warm_up()
    before = {k: list(f.signatures) for k, f in (("contacts", object_gripper_contacts), ("slip", slip_since))}
    trial(tall_box, perpendicular_pair, 0.5 * critical_mass(), sim_cfg)
    assert object_gripper_contacts.signatures == before["contacts"] and slip_since.signatures == before["slip"]
    # one version for MuJoCo's strided contact arrays and one for a single contact (flagged contiguous)
    assert len(before["contacts"]) == 2 and len(before["slip"]) == 1


def test_each_command_compiles_only_its_own_kernels(monkeypatch):
    monkeypatch.setattr(kernels, "_ready", lambda kernel: False)  # an empty cache
    simulation = kernels.kernels_to_compile(kernels.SIMULATION)
    analytic = kernels.kernels_to_compile(kernels.ANALYTIC)
    assert simulation == ["sim.check_kernels.object_gripper_contacts", "sim.check_kernels.slip_since"]
    assert analytic and not any(name.startswith("sim.") for name in analytic)
    assert sorted(simulation + analytic) == sorted(kernels.kernels_to_compile()) == sorted(kernels.COMPILE_LOOPS)
    assert "simulation checks" in kernels.compile_note(simulation)
    sampling = kernels.kernels_to_compile(kernels.SAMPLING)  # `sample`: the per-grasp rules and the contacts
    assert sampling and set(sampling) < set(analytic) and not any(".fast." in name for name in sampling)
