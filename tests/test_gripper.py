"""The gripper definition: the YAML, the MJCF generated from it, and the placement convention
checked against MuJoCo's own kinematics of that MJCF."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from simgrasp.cli import main
from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import gripper_for, load_gripper, squeeze_force
from simgrasp.gripper.mjcf import gripper_mjcf, mjcf_path
from simgrasp.gripper.placement import (
    FINGER_1,
    FINGER_2,
    PALM,
    closing_regions,
    finger_joint_positions,
    gripper_parts,
    object_T_base,
    opening_widths,
)

G = load_gripper("compact_pj")
MARGIN = 0.01


def test_the_default_gripper_is_the_compact_parallel_jaw_of_the_issue():
    assert G.max_opening == 0.10
    assert (G.fingers.thickness, G.fingers.height) == (0.01, 0.02)
    assert G.palm.width > G.max_opening + 2 * G.fingers.thickness  # wider than the open fingers
    assert (G.wrist.shape, G.wrist.length, G.wrist.radius) == ("capsule", 0.15, 0.04)


def test_config_agrees_with_the_gripper():
    cfg = Config()
    g = load_gripper(cfg.gripper.model)
    assert cfg.gripper.max_width == g.max_opening
    assert cfg.force_closure.fmax is None  # the analytic force limit is the gripper's squeeze force
    assert squeeze_force(g, cfg.force_closure.fmax) == g.actuator.squeeze_force == 60.0
    assert squeeze_force(g, 30.0) == 30.0  # unless the config overrides it
    with pytest.raises(InputError, match="exceeds the maximum opening"):
        gripper_for("compact_pj", 0.12)


def _yaml_with(tmp_path, edit):
    data = yaml.safe_load(mjcf_path(G).with_name("gripper.yaml").read_text())
    edit(data)
    path = tmp_path / "gripper.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["palm"].pop("depth"), "missing key 'palm.depth'"),
    (lambda d: d["fingers"].update(length_mm=60), "unknown key 'fingers.length_mm'"),
    (lambda d: d["fingers"].update(thickness=-0.01), "'fingers.thickness' must be > 0"),
    (lambda d: d["fingers"].update(height="wide"), "'fingers.height' must be a finite number"),
    (lambda d: d["palm"].update(width=0.11), "'palm.width' .* must cover the fully open fingers"),
    (lambda d: d["wrist"].update(shape="cylinder"), "'wrist.shape' must be 'capsule'"),
    (lambda d: d["wrist"].update(length=0.05), "at least twice 'wrist.radius'"),
    (lambda d: d["pads"].update(friction=[0.3, 0.1]), "'pads.friction' must be a list of 3 numbers"),
])
def test_a_bad_gripper_yaml_is_an_input_error_naming_the_file(tmp_path, edit, message):
    path = _yaml_with(tmp_path, edit)
    with pytest.raises(InputError, match=message) as info:
        load_gripper(path)
    assert info.value.source == str(path)


def test_unreadable_or_missing_gripper_files(tmp_path):
    bad = tmp_path / "gripper.yaml"
    bad.write_text("fingers: [0.06,\n")
    with pytest.raises(InputError, match="not valid YAML") as info:
        load_gripper(bad)
    assert info.value.source == str(bad)
    with pytest.raises(InputError, match="gripper definition not found"):
        load_gripper("no_such_gripper")


def test_a_bad_gripper_in_the_config_exits_2_with_one_line(tmp_path, tall_box, perpendicular_pair, capsys):
    gripper = _yaml_with(tmp_path, lambda d: d["palm"].update(width=0.05))
    mesh, grasps, config = tmp_path / "box.stl", tmp_path / "g.npy", tmp_path / "c.yaml"
    tall_box.export(mesh)
    perpendicular_pair.save(grasps)
    config.write_text(yaml.safe_dump({"gripper": {"model": str(gripper)}, "sdf": {"cache_dir": str(tmp_path / "c")}}))
    code = main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps), "--config", str(config),
                 "--out", str(tmp_path / "o.h5"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not (tmp_path / "o.h5").exists()
    assert err.startswith(f"simgrasp: error: {gripper}: 'palm.width'") and "\n" not in err


def test_the_committed_mjcf_is_the_one_generated_from_the_yaml():
    assert mjcf_path(G).read_text() == gripper_mjcf(G)


def _model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(mjcf_path(G)))


def test_the_mjcf_holds_the_yaml_geometry():
    m = _model()
    f, p, w = G.fingers, G.palm, G.wrist

    def geom(name):
        return m.geom(name)

    for name in ("finger_1_pad", "finger_2_pad"):
        pad = geom(name)
        assert pad.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        assert np.allclose(pad.size, [f.length / 2, f.thickness / 2, f.height / 2])
        assert pad.group[0] == 3 and pad.contype[0] == 1 and pad.conaffinity[0] == 1
        assert pad.priority[0] == G.pads.priority and pad.condim[0] == G.pads.condim
        assert np.allclose(pad.friction, G.pads.friction)
    palm = geom("palm")
    assert palm.type[0] == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(palm.size, [p.depth / 2, p.width / 2, p.height / 2])
    wrist = geom("wrist")
    assert wrist.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
    radius, half_length = wrist.size[0], wrist.size[1]
    assert radius == pytest.approx(w.radius) and 2 * (half_length + radius) == pytest.approx(w.length)
    for name in ("palm_visual", "wrist_visual", "finger_1_visual", "finger_2_visual"):
        vis = geom(name)
        assert vis.contype[0] == 0 and vis.conaffinity[0] == 0 and vis.group[0] == 2
    for name, axis in (("finger_1", [0, -1, 0]), ("finger_2", [0, 1, 0])):
        joint = m.joint(name)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_SLIDE and np.allclose(joint.axis, axis)
        assert np.allclose(joint.range, [0, G.max_opening / 2])
    # one squeeze actuator on the opening q1 + q2, the fingers coupled by an equality q2 = q1
    assert m.nu == 1 and m.ntendon == 1 and m.neq == 1
    act = m.actuator("squeeze")
    assert act.trntype[0] == mujoco.mjtTrn.mjTRN_TENDON and act.trnid[0] == m.tendon("opening").id
    assert np.allclose(act.forcerange, [-G.actuator.squeeze_force, G.actuator.squeeze_force]) and act.forcelimited[0]
    assert np.allclose(act.ctrlrange, [-G.max_opening, G.max_opening])
    assert act.gainprm[0] == pytest.approx(G.actuator.kp) and act.biasprm[2] == pytest.approx(-G.actuator.kv)
    eq = m.eq("coupling")
    assert eq.type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert {eq.obj1id[0], eq.obj2id[0]} == {m.joint("finger_1").id, m.joint("finger_2").id}
    assert m.body("base").mass[0] == pytest.approx(G.mass.base)
    assert m.body("finger_1").mass[0] == pytest.approx(G.mass.finger)
    # Menagerie layout: a default class named after the model with visual / collision children
    spec = mujoco.MjSpec.from_file(str(mjcf_path(G)))
    for cls in (G.name, "visual", "collision", "pad"):
        assert spec.find_default(cls) is not None
    assert m.site("tcp").id >= 0


def _step_one_second(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    end = d.time + 1.0
    while d.time < end - 0.5 * m.opt.timestep:
        mujoco.mj_step(m, d)


def test_the_mjcf_compiles_and_steps_one_second_without_warnings():
    m = _model()
    d = mujoco.MjData(m)
    d.ctrl[:] = G.max_opening * 0.6  # open: the opening q1 + q2
    _step_one_second(m, d)
    assert np.allclose(d.qpos, G.max_opening / 2 * 0.6, atol=1e-4)
    d.ctrl[:] = m.actuator_ctrlrange[:, 0]  # squeeze on nothing
    _step_one_second(m, d)
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    assert np.allclose(d.actuator_force, -G.actuator.squeeze_force)  # saturated at the squeeze force
    assert np.all(d.qpos > -1e-3)  # the closed limit holds within a millimetre
    assert abs(d.qpos[0] - d.qpos[1]) < 1e-6  # coupled


def test_two_copies_attach_with_left_and_right_prefixes():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    box = spec.worldbody.add_body(name="object", pos=[0, 0, 0.03])
    box.add_freejoint()
    box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, 0.03], mass=0.2)
    for prefix, y, quat in (("left/", -0.15, [0.7071068, 0, 0, 0.7071068]), ("right/", 0.15, [0.7071068, 0, 0, -0.7071068])):
        frame = spec.worldbody.add_frame(pos=[0, y, 0.03], quat=quat)
        frame.attach_body(mujoco.MjSpec.from_file(str(mjcf_path(G))).body("base"), prefix, "")
    m = spec.compile()
    names = {m.actuator(i).name for i in range(m.nu)}
    assert names == {"left/squeeze", "right/squeeze"}
    assert {m.eq(i).name for i in range(m.neq)} == {"left/coupling", "right/coupling"}
    assert m.site("left/tcp").id >= 0 and m.site("right/tcp").id >= 0
    d = mujoco.MjData(m)
    d.ctrl[:] = 0.02
    _step_one_second(m, d)
    assert [w.number for w in d.warning] == [0] * len(d.warning)


def _random_grasps(n: int, seed: int) -> Grasps:
    rng = np.random.default_rng(seed)
    rot = Rotation.random(n, random_state=seed).as_matrix()
    return Grasps.from_rows(np.ones(n), rng.uniform(0.01, 0.1, n), rng.uniform(0.0, 0.04, n), rot,
                            rng.uniform(-0.1, 0.1, (n, 3)))


def test_placement_is_where_mujoco_puts_the_model():
    """The analytic parts equal MuJoCo's geoms with the base at object_T_base and q = w_o/2."""
    spec = mujoco.MjSpec()
    mocap = spec.worldbody.add_body(name="mount", mocap=True)
    mocap.add_frame().attach_body(mujoco.MjSpec.from_file(str(mjcf_path(G))).body("base"), "g/", "")
    m = spec.compile()
    d = mujoco.MjData(m)
    grasps = _random_grasps(20, 7)
    parts = gripper_parts(grasps, G, MARGIN)
    poses = object_T_base(grasps, G)
    q = finger_joint_positions(grasps, G, MARGIN)
    for n in range(len(grasps)):
        d.mocap_pos[0] = poses[n, :3, 3]
        d.mocap_quat[0] = Rotation.from_matrix(poses[n, :3, :3]).as_quat(scalar_first=True)
        d.qpos[m.joint("g/finger_1").qposadr[0]] = q[n]
        d.qpos[m.joint("g/finger_2").qposadr[0]] = q[n]
        mujoco.mj_kinematics(m, d)
        for box, name in ((FINGER_1, "g/finger_1_pad"), (FINGER_2, "g/finger_2_pad"), (PALM, "g/palm")):
            gid = m.geom(name).id
            assert np.allclose(d.geom_xpos[gid], parts.boxes.centre[n, box], atol=1e-9)
            assert np.allclose(d.geom_xmat[gid].reshape(3, 3), parts.boxes.rotation[n, box], atol=1e-9)
            assert np.allclose(m.geom_size[gid], parts.boxes.half[n, box])
        gid = m.geom("g/wrist").id
        axis = d.geom_xmat[gid].reshape(3, 3)[:, 2] * m.geom_size[gid, 1]
        ends = {tuple(np.round(d.geom_xpos[gid] + s * axis, 9)) for s in (1, -1)}
        assert ends == {tuple(np.round(e, 9)) for e in parts.wrist.ends[n]}
        assert m.geom_size[gid, 0] == pytest.approx(parts.wrist.radius[n])
        # the tcp site is the fingertip centre: t + depth·x
        tcp = d.site_xpos[m.site("g/tcp").id]
        assert np.allclose(tcp, grasps.translations[n] + grasps.depths[n] * grasps.approach[n], atol=1e-9)


def test_placement_by_hand():
    """A grasp at the origin with the identity rotation, width 0.05, depth 0.02, margin 0.01."""
    row = Grasps.from_rows(np.ones(1), np.array([0.05]), np.array([0.02]), np.eye(3)[None], np.zeros((1, 3)))
    parts = gripper_parts(row, G, MARGIN)
    # opening 0.06: finger centres at y = ±(0.03 + 0.005), spanning x from 0.02 − 0.06 to 0.02
    assert np.allclose(parts.boxes.centre[0, FINGER_1], [-0.01, -0.035, 0])
    assert np.allclose(parts.boxes.centre[0, FINGER_2], [-0.01, 0.035, 0])
    assert np.allclose(parts.boxes.half[0, FINGER_1], [0.03, 0.005, 0.01])
    # palm between x = −0.08 and −0.04; the wrist capsule fills x from −0.23 to −0.08
    assert np.allclose(parts.boxes.centre[0, PALM], [-0.06, 0, 0])
    assert np.allclose(parts.boxes.half[0, PALM], [0.02, 0.065, 0.025])
    assert np.allclose(parts.wrist.ends[0], [[-0.12, 0, 0], [-0.19, 0, 0]]) and parts.wrist.radius[0] == 0.04
    region = closing_regions(row, G, MARGIN)
    assert np.allclose(region.centre[0], [-0.01, 0, 0]) and np.allclose(region.half[0], [0.03, 0.03, 0.01])
    assert np.allclose(object_T_base(row, G)[0, :3, 3], [-0.08, 0, 0])
    # the opening is capped at the maximum
    wide = Grasps.from_rows(np.ones(1), np.array([0.098]), np.array([0.02]), np.eye(3)[None], np.zeros((1, 3)))
    assert opening_widths(wide, G, MARGIN)[0] == G.max_opening
    # swept back by 0.1: each box grows backward, the capsule's back end moves back
    swept = parts.swept(0.1)
    assert np.allclose(swept.boxes.centre[0, PALM], [-0.11, 0, 0]) and np.allclose(swept.boxes.half[0, PALM, 0], 0.07)
    assert np.allclose(swept.wrist.ends[0], [[-0.12, 0, 0], [-0.29, 0, 0]])
