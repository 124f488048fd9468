"""One dynamic trial: two grippers approach, close, the load becomes 10 g, they lift and shake.

Protocol (all durations and amplitudes in `SimConfig`):
1. both grippers spawn open (width + margin), backed off along −approach by `backoff`;
2. approach along the approach axis in `approach_time`;
3. close at the actuator force limit (= fmax) until all four pads touch the object and the fingers
   stop (or `close_time` passes);
4. gravity becomes `gravity_scale`·g (world −z, i.e. the object's gravity direction); settle;
5. lift `lift_height` along +z in `lift_time`;
6. shake: one sine period of `shake_translation` along x, y, z, then of `shake_rotation_deg` about
   x, y, z through the midpoint of the two grasp centres, both grippers moving rigidly together;
7. hold for `hold_time`.

The object's slip is its motion relative to the grippers' mid-frame (the mean position of the two
gripper bases as simulated, turned by the mean of their rotations), during closing and from the
end of closing on. "Held" means the final slip is below
`slip_translation` and `slip_rotation_deg` and both grippers still touch the object. NaN, a
diverging state or a MuJoCo warning makes the trial a sim error, never held or dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import SimConfig
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.placement import finger_joint_positions, object_T_base
from simgrasp.sim.scene import SceneIndex

DROPPED, HELD, SIM_ERROR = 0, 1, 2
MAX_SPEED = 50.0  # m/s; faster than this is divergence
MAX_CONTACTS_RECORDED = 32
CHECK_EVERY = 5  # steps between slip and contact checks under load


@dataclass(frozen=True)
class Trajectory:
    """Samples at `record_rate`: T frames. Poses are [x y z qw qx qy qz] in the world frame."""

    time: NDArray[np.float64]  # (T,)
    object_pose: NDArray[np.float64]  # (T, 7)
    base_pose: NDArray[np.float64]  # (T, 2, 7) left, right
    fingers: NDArray[np.float64]  # (T, 2, 2) finger joint positions (m), [side, finger]
    contact_count: NDArray[np.int64]  # (T,) object–gripper contacts, at most MAX_CONTACTS_RECORDED
    contact_pos: NDArray[np.float64]  # (T, C, 3) world frame, zero-padded
    contact_force: NDArray[np.float64]  # (T, C, 3) world frame, force on the object, zero-padded
    phase: NDArray[np.int8]  # (T,) 0 approach, 1 close, 2 settle, 3 lift, 4 shake, 5 hold


@dataclass(frozen=True)
class TrialResult:
    outcome: int  # DROPPED, HELD or SIM_ERROR
    slip_close_translation: float  # m, object motion relative to the grippers during closing
    slip_close_rotation: float  # rad
    slip_shake_translation: float  # m, the largest slip from the end of closing on, under load
    slip_shake_rotation: float  # rad
    final_slip_translation: float  # m, at the end of the hold
    final_slip_rotation: float  # rad
    time_contact_lost: float  # s from the start of the load, NaN if both grippers kept contact
    peak_penetration: float  # m, the deepest object–gripper contact
    sim_time: float  # s simulated
    error: str  # "" unless outcome is SIM_ERROR
    trajectory: Trajectory | None


def _quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(w, x, y, z) of a rotation matrix (3, 3)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).reshape(9))
    return q


def _pose7(T: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([T[:3, 3], _quat(T[:3, :3])])


def _rigid_inverse(T: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _slip(ref: NDArray[np.float64], now: NDArray[np.float64]) -> tuple[float, float]:
    """Translation (m) and rotation (rad) between two poses (4, 4)."""
    cos = 0.5 * (float(np.sum(ref[:3, :3] * now[:3, :3])) - 1.0)  # trace(refᵀ now)
    return float(np.linalg.norm(now[:3, 3] - ref[:3, 3])), float(np.arccos(min(1.0, max(-1.0, cos))))


def _smooth(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


class _Carrier:
    """The rigid motion shared by both grippers after closing: lift, then the shake sequence."""

    def __init__(self, cfg: SimConfig, pivot: NDArray[np.float64]) -> None:
        self.cfg = cfg
        self.pivot = pivot
        self.period = 1.0 / cfg.shake_frequency

    def at(self, phase: str, tau: float) -> NDArray[np.float64]:
        cfg = self.cfg
        M = np.eye(4)
        if phase == "lift":
            M[2, 3] = cfg.lift_height * _smooth(tau / cfg.lift_time)
            return M
        M[2, 3] = cfg.lift_height
        if phase != "shake":
            return M
        segment = min(int(tau / self.period), 5)
        wave = np.sin(2.0 * np.pi * (tau - segment * self.period) / self.period)
        if tau >= 6 * self.period:
            wave = 0.0
        axis = np.eye(3)[segment % 3]
        if segment < 3:
            M[:3, 3] += cfg.shake_translation * wave * axis
        else:
            R = Rotation.from_rotvec(np.deg2rad(cfg.shake_rotation_deg) * wave * axis).as_matrix()
            pivot = self.pivot + M[:3, 3]
            M[:3, :3] = R
            M[:3, 3] = pivot - R @ pivot + M[:3, 3]
        return M


def run_trial(model: mujoco.MjModel, index: SceneIndex, grasps: Grasps, world_T_object: NDArray[np.float64],
              gripper: GripperGeometry, cfg: SimConfig, record: bool = False, g: float = 9.81) -> TrialResult:
    """Simulate one pair. `grasps` holds the pair's two rows in the object frame; g in m/s².

    MuJoCo's warning messages are captured for the trial (not printed or logged to a file) and
    become the error text of a sim error.
    """
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: messages.append(" ".join(str(text).split())))
    try:
        result = _run_trial(model, index, grasps, world_T_object, gripper, cfg, record, g)
    finally:
        mujoco.set_mju_user_warning(previous)
    if result.outcome == SIM_ERROR and messages:
        result = replace(result, error=f"{result.error}: {messages[0]}")
    return result


def _run_trial(model: mujoco.MjModel, index: SceneIndex, grasps: Grasps, world_T_object: NDArray[np.float64],
               gripper: GripperGeometry, cfg: SimConfig, record: bool, g: float) -> TrialResult:
    data = mujoco.MjData(model)
    model.opt.gravity[:] = 0.0
    if index.table_geom >= 0:
        model.opt.gravity[:] = (0.0, 0.0, -g)
    qp = index.object_qpos
    data.qpos[qp : qp + 7] = _pose7(world_T_object)
    world_T_base = world_T_object @ object_T_base(grasps, gripper)  # (2, 4, 4)
    approach = world_T_base[:, :3, 0]
    opening = finger_joint_positions(grasps, gripper, cfg.opening_margin)  # (2,) half openings
    start = world_T_base.copy()
    start[:, :3, 3] -= cfg.backoff * approach
    for k in range(2):
        pose = _pose7(start[k])
        data.qpos[index.base_qpos[k] : index.base_qpos[k] + 7] = pose
        data.mocap_pos[index.mocap[k]] = pose[:3]
        data.mocap_quat[index.mocap[k]] = pose[3:]
        data.qpos[index.finger_qpos[k]] = opening[k]
        data.ctrl[index.actuators[k]] = opening[k]
    mujoco.mj_forward(model, data)

    dt = model.opt.timestep
    record_every = max(1, int(round(1.0 / (cfg.record_rate * dt))))
    frames: dict[str, list] = {k: [] for k in ("time", "obj", "base", "fing", "cnt", "cpos", "cfrc", "phase")}
    grasp_world = world_T_base.copy()
    pivot = 0.5 * (world_T_object[:3, :3] @ grasps.translations.T).T.sum(axis=0) + world_T_object[:3, 3]
    carrier = _Carrier(cfg, pivot)
    gripper_geoms = index.gripper_geoms
    obj_geoms = index.object_geoms
    peak_pen = 0.0
    error = ""
    step = 0
    force_buf = np.zeros(6)

    def object_pose() -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = data.xmat[index.object_body].reshape(3, 3)
        T[:3, 3] = data.xpos[index.object_body]
        return T

    mid_reference = np.tile(np.eye(3), (2, 1, 1))  # base rotations when the reference was taken

    def set_mid_reference() -> None:
        for k in range(2):
            mid_reference[k] = data.xmat[index.base_body[k]].reshape(3, 3)

    def mid_frame() -> NDArray[np.float64]:
        """The grippers' mid-frame: the mean of the two base positions, rotated by the mean of the
        two bases' rotations since the reference (set_mid_reference)."""
        q = np.zeros(4)
        for k in range(2):
            qk = _quat(data.xmat[index.base_body[k]].reshape(3, 3) @ mid_reference[k].T)
            q += qk if float(q @ qk) >= 0.0 else -qk
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
        T = np.eye(4)
        T[:3, :3] = R.reshape(3, 3)
        T[:3, 3] = 0.5 * (data.xpos[index.base_body[0]] + data.xpos[index.base_body[1]])
        return T

    def object_in_mid() -> NDArray[np.float64]:
        """mid_T_object: the object's pose relative to the grippers' mid-frame."""
        return _rigid_inverse(mid_frame()) @ object_pose()

    # which body each geom belongs to: 1 object, 2 left gripper, 3 right gripper, 0 anything else
    owner = np.zeros(model.ngeom, dtype=np.int8)
    owner[obj_geoms] = 1
    owner[gripper_geoms[0]] = 2
    owner[gripper_geoms[1]] = 3

    def contact_owners() -> NDArray[np.int8]:
        """(ncon, 2) owners of the two geoms of every active contact."""
        return owner[data.contact.geom[: data.ncon]]

    def touching() -> tuple[bool, bool]:
        """Whether the left and the right gripper touch the object."""
        if data.ncon == 0:
            return False, False
        o = contact_owners()
        pair = o[:, 0] * o[:, 1]  # 2 object–left, 3 object–right (owners 1·2, 1·3)
        with_obj = (o[:, 0] == 1) | (o[:, 1] == 1)
        return bool(np.any(with_obj & (pair == 2))), bool(np.any(with_obj & (pair == 3)))

    pad_geoms = np.array([model.geom(f"{s}/finger_{f}_pad").id for s in ("left", "right") for f in (1, 2)])

    def pads_in_contact() -> int:
        """How many of the four finger pads touch the object."""
        n = data.ncon
        if n == 0:
            return 0
        g = data.contact.geom[:n]
        on_obj = owner[g] == 1
        other = np.where(on_obj[:, 0], g[:, 1], g[:, 0])[on_obj.any(axis=1)]
        return int(np.isin(pad_geoms, other).sum())

    def advance(phase_id: int) -> bool:
        nonlocal step, peak_pen, error
        mujoco.mj_step(model, data)
        step += 1
        if data.ncon:
            o = contact_owners()
            gripper_contact = ((o[:, 0] == 1) & (o[:, 1] >= 2)) | ((o[:, 1] == 1) & (o[:, 0] >= 2))
            if gripper_contact.any():
                peak_pen = max(peak_pen, float(-data.contact.dist[: data.ncon][gripper_contact].min()))
        if record and step % record_every == 0:
            _record(phase_id)
        if step % CHECK_EVERY:
            return True
        # NaN, divergence and MuJoCo's warning counters persist, so checking every few steps suffices
        if not np.all(np.isfinite(data.qpos)) or not np.all(np.isfinite(data.qvel)):
            error = "NaN in the state"
            return False
        if np.abs(data.qvel[index.object_dof : index.object_dof + 3]).max() > MAX_SPEED:
            error = "object speed diverged"
            return False
        counts = data.warning.number
        if counts.any():
            error = "MuJoCo warning: " + ", ".join(mujoco.mjtWarning(w).name for w in np.flatnonzero(counts))
            return False
        return True

    def _record(phase_id: int) -> None:
        frames["time"].append(data.time)
        frames["obj"].append(np.concatenate([data.xpos[index.object_body], data.xquat[index.object_body]]))
        frames["base"].append([np.concatenate([data.xpos[b], data.xquat[b]]) for b in index.base_body])
        frames["fing"].append(data.qpos[index.finger_qpos].copy())
        pos = np.zeros((MAX_CONTACTS_RECORDED, 3))
        frc = np.zeros((MAX_CONTACTS_RECORDED, 3))
        count = 0
        for i in range(data.ncon):
            c = data.contact[i]
            a, b = int(c.geom[0]), int(c.geom[1])
            if not ((owner[a] == 1 and owner[b] >= 2) or (owner[b] == 1 and owner[a] >= 2)):
                continue  # object–gripper contacts only
            if count >= MAX_CONTACTS_RECORDED:
                break
            mujoco.mj_contactForce(model, data, i, force_buf)
            frame = np.asarray(c.frame).reshape(3, 3)
            f_world = frame.T @ force_buf[:3]  # the force geom a exerts on geom b (normal from a to b)
            pos[count] = c.pos
            frc[count] = f_world if owner[b] == 1 else -f_world
            count += 1
        frames["cnt"].append(count)
        frames["cpos"].append(pos)
        frames["cfrc"].append(frc)
        frames["phase"].append(phase_id)


    def set_mocap(T_list: NDArray[np.float64], rotate: bool = True) -> None:
        for k in range(2):
            data.mocap_pos[index.mocap[k]] = T_list[k][:3, 3]
            if rotate:
                data.mocap_quat[index.mocap[k]] = _quat(T_list[k][:3, :3])

    ok = True
    # 2. approach
    n_approach = max(1, int(round(cfg.approach_time / dt)))
    for i in range(n_approach):
        s = _smooth((i + 1) / n_approach)
        now = start.copy()
        now[:, :3, 3] = start[:, :3, 3] + s * (grasp_world[:, :3, 3] - start[:, :3, 3])
        set_mocap(now, rotate=False)
        if not (ok := advance(0)):
            break
    set_mid_reference()
    ref_close = object_in_mid()
    # 3. close at the force limit
    if ok:
        for k in range(2):
            data.ctrl[index.actuators[k]] = -gripper.max_opening / 2
        n_close = max(1, int(round(cfg.close_time / dt)))
        min_steps = int(round(0.05 / dt))
        finger_dofs = _finger_dofs(model, index)
        for i in range(n_close):
            if not (ok := advance(1)):
                break
            if i >= min_steps and i % CHECK_EVERY == 0 and pads_in_contact() == 4 \
                    and np.abs(data.qvel[finger_dofs]).max() < 1e-3:
                break
    slip_close = _slip(ref_close, object_in_mid())
    set_mid_reference()
    after_close = object_in_mid()
    # 4.–7. load, lift, shake, hold
    slip_max = [0.0, 0.0]
    t_load = data.time
    lost = np.nan
    if ok:
        model.opt.gravity[:] = (0.0, 0.0, -g * cfg.gravity_scale)
        schedule = [("settle", cfg.settle_time, 2), ("lift", cfg.lift_time, 3),
                    ("shake", 6.0 / cfg.shake_frequency, 4), ("hold", cfg.hold_time, 5)]
        dropped = False
        for phase, duration, phase_id in schedule:
            for i in range(max(1, int(round(duration / dt)))):
                M = carrier.at(phase, (i + 1) * dt) if phase != "settle" else np.eye(4)
                set_mocap(M @ grasp_world, rotate=phase == "shake")
                if not (ok := advance(phase_id)):
                    break
                if step % CHECK_EVERY:
                    continue
                tr, rot = _slip(after_close, object_in_mid())
                slip_max[0] = max(slip_max[0], tr)
                slip_max[1] = max(slip_max[1], rot)
                left, right = touching()
                if np.isnan(lost) and not (left and right):
                    lost = data.time - t_load
                if not (left or right) and tr > 3.0 * cfg.slip_translation:
                    dropped = True  # free fall from here on: nothing more to learn
                    break
            if not ok or dropped:
                break
    final = _slip(after_close, object_in_mid()) if ok else (np.nan, np.nan)
    left, right = touching() if ok else (False, False)
    if not ok:
        outcome = SIM_ERROR
    elif final[0] < cfg.slip_translation and final[1] < np.deg2rad(cfg.slip_rotation_deg) and left and right:
        outcome = HELD
    else:
        outcome = DROPPED
    trajectory = None
    if record and frames["time"]:
        trajectory = Trajectory(
            time=np.asarray(frames["time"]), object_pose=np.asarray(frames["obj"]),
            base_pose=np.asarray(frames["base"]), fingers=np.asarray(frames["fing"]),
            contact_count=np.asarray(frames["cnt"], dtype=np.int64), contact_pos=np.asarray(frames["cpos"]),
            contact_force=np.asarray(frames["cfrc"]), phase=np.asarray(frames["phase"], dtype=np.int8))
    return TrialResult(
        outcome=outcome,
        slip_close_translation=slip_close[0], slip_close_rotation=slip_close[1],
        slip_shake_translation=slip_max[0], slip_shake_rotation=slip_max[1],
        final_slip_translation=float(final[0]), final_slip_rotation=float(final[1]),
        time_contact_lost=float(lost), peak_penetration=peak_pen, sim_time=float(data.time),
        error=error, trajectory=trajectory)


def _finger_dofs(model: mujoco.MjModel, index: SceneIndex) -> NDArray[np.int64]:
    joints = [model.joint(f"{s}/finger_{k}").id for s in ("left", "right") for k in (1, 2)]
    return model.jnt_dofadr[joints]
