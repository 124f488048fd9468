"""One dynamic trial: two grippers approach, close, the load becomes 10 g, they lift and shake.

Protocol (all durations, speeds and amplitudes in `SimConfig`):
1. both grippers spawn open (width + margin), backed off along −approach by `backoff`;
2. approach along the approach axis in `approach_time` (a minimum-jerk profile);
3. close without impact: each gripper's opening target falls at 2·`close_speed` (each jaw at
   `close_speed`), so the fingers arrive at that speed; once both of its pads touch the object, the
   target runs past the contact in `squeeze_time`, so the squeeze force rises smoothly to F (the
   actuator's force limit, the analytic force limit) and stays there. Closing ends when all four
   pads touch, both actuators squeeze at F and the fingers have stopped (or after `close_time`);
4. gravity becomes `gravity_scale`·g (world −z, i.e. the object's gravity direction); settle;
5. lift `lift_height` along +z in `lift_time` (minimum jerk);
6. shake, both grippers moving rigidly together: one period of `shake_translation` along x, y, z,
   then of `shake_rotation_deg` about x, y, z through the midpoint of the two grasp centres. Each
   period is minimum-jerk through 0, +A, −A, 0 (at 0, ¼, ¾ and 1 of the period), so the commanded
   position, velocity and acceleration are continuous everywhere;
7. hold for `hold_time`.

Contacts are told apart by where they touch a gripper: a *pad contact* is one on a finger's jaw
face (the contact normal within 60° of that finger's closing direction); everything else (palm,
wrist, fingertips, the fingers' outer faces) is a *support contact*. A gripper *grips* while both
of its pads touch the object.

Outcome, in this order:
- *sim error*: NaN, a diverging state or a MuJoCo warning; never held or dropped;
- *knocked* (in its scene only, below): a gripper knocked a neighbour over or moved it;
- *pushed*: closing moved the object's analytic contact points more than `push_translation` or
  turned the object more than `push_rotation_deg`, so the pads did not close where the analytic
  contacts are (whether or not all four pads grip then: an object pushed away tests no label);
- *dropped*: at the end a gripper no longer grips, or the object has slipped relative to a
  gripper: one of that gripper's two analytic contact points moved more than `slip_translation` in
  its frame, or the object turned more than `slip_rotation_deg` relative to it;
- *supported*: held, but the support contacts carried more than `support_fraction` of the load
  (k·m·g) on average under load: held with the palm's or the wrist's help, which the analytic
  four-contact model does not have;
- *held*: otherwise.

In its scene (`sim.scene_context: neighbours`) the trial also watches the neighbours: a gripper
*touches* a neighbour when any of its collision geoms is in contact with one of the neighbour's
hulls (checked every step); a neighbour's motion is its centre of mass's distance from, and its
rotation relative to, its settled pose (the scene composer's), measured every CHECK_EVERY steps
through the whole trial. *knocked* comes right after *sim error*: a neighbour that a gripper
touched moved more than `knock_translation` or turned more than `knock_rotation_deg` — the grasp
disturbed the scene, whatever then happened to the target (its slip figures are kept). A neighbour
that only the target (or another neighbour) moved, e.g. one leaning on the target as it is lifted,
or one settling under the trial's stiffer contacts, is not counted: its motion shows in
`neighbour_motion` only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import SimConfig
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.placement import object_T_base, opening_widths
from simgrasp.sim.outcomes import DROPPED, HELD, KNOCKED, PUSHED, SIM_ERROR, SUPPORTED
from simgrasp.sim.scene import SceneIndex

MAX_SPEED = 50.0  # m/s; faster than this is divergence
MAX_CONTACTS_RECORDED = 32
CHECK_EVERY = 5  # steps between slip, contact and acceleration checks (10 ms at 2 ms)
PAD_FACE_COS = 0.5  # a finger contact is a pad contact when its normal is within 60° of the closing direction
SQUEEZE_SATURATED = 0.995  # an actuator squeezes at F when its force is within 0.5 % of it
SQUEEZE_OVERSHOOT = 1.25  # the squeeze ramp ends this many F/kp past the contact opening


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
    # (T, C) which gripper part each contact touches: 0-3 the pads (left finger_1, left finger_2,
    # right finger_1, right finger_2), 4 a support contact of the left gripper, 5 of the right; -1 padding
    contact_part: NDArray[np.int8] | None = None
    squeeze_force: NDArray[np.float64] | None = None  # (T, 2) each gripper's actuator force (N, < 0 squeezes)


@dataclass(frozen=True)
class TrialResult:
    outcome: int  # DROPPED, HELD, SIM_ERROR, SUPPORTED, PUSHED or KNOCKED
    slip_close_translation: float  # m, the object's motion while the grippers close, at its analytic contacts
    slip_close_rotation: float  # rad
    slip_shake_translation: float  # m, the largest slip relative to a gripper, from the end of closing on
    slip_shake_rotation: float  # rad
    final_slip_translation: float  # m, at the end: the largest contact-point motion in its gripper's frame
    final_slip_rotation: float  # rad, at the end: the object's largest rotation relative to a gripper
    time_contact_lost: float  # s from the start of the load until a gripper stopped gripping, NaN if never
    peak_penetration: float  # m, the deepest object–gripper contact once the squeeze has settled
    sim_time: float  # s simulated
    error: str  # "" unless outcome is SIM_ERROR
    trajectory: Trajectory | None
    close_penetration: float = np.nan  # m, the deepest object–gripper contact while closing
    squeeze_penetration: float = np.nan  # m, the deepest pad contact when the squeeze has settled
    pad_contact_distance: NDArray[np.float64] = field(default_factory=lambda: np.full(4, np.nan))
    # (4,) m, each pad's force-weighted contact centroid to its analytic contact, object frame, in the
    # jaw's plane, when the squeeze has settled (pads in /pairs/contacts order); NaN without contact or
    # analytic contacts
    peak_acceleration: float = np.nan  # m/s², the object's largest centre-of-mass acceleration under load (10 ms means)
    support_fraction: float = np.nan  # mean share of the load k·m·g carried by support contacts, under load
    close_time: float = np.nan  # s, how long closing took (contact, squeeze ramp, settling)
    approach_motion: float = np.nan  # m, the object's motion during the approach at its contacts (a gripper hit it)
    centre_shift: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    # (2,) m, how far each gripper was moved along its closing axis to be centred on its two analytic contacts
    pad_contact_centroid: NDArray[np.float64] = field(default_factory=lambda: np.full((4, 3), np.nan))
    # (4, 3) m, each pad's force-weighted contact centroid in the object frame when the squeeze has settled
    pad_patch_distance: NDArray[np.float64] = field(default_factory=lambda: np.full(4, np.nan))
    # (4,) m, that centroid to its jaw's analytic contact patch (the hull of its patch points; 0 inside),
    # in the jaw's plane: where the analytic force may act, which the pad's pressure centre should be
    knock_translation: float = np.nan  # m, the largest motion of a neighbour a gripper touched (0: none touched)
    knock_rotation: float = np.nan  # rad, the largest rotation of a neighbour a gripper touched
    neighbour_motion: float = np.nan  # m, the largest motion of any neighbour, whatever moved it; NaN: no neighbours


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


def _angle(R: NDArray[np.float64]) -> float:
    """The rotation angle (rad) of a rotation matrix (3, 3)."""
    cos = 0.5 * (float(np.trace(R)) - 1.0)
    return float(np.arccos(min(1.0, max(-1.0, cos))))


def _slip(ref: NDArray[np.float64], now: NDArray[np.float64]) -> tuple[float, float]:
    """Translation (m) and rotation (rad) between two poses (4, 4)."""
    return float(np.linalg.norm(now[:3, 3] - ref[:3, 3])), _angle(ref[:3, :3].T @ now[:3, :3])


def points_motion(ref: NDArray[np.float64], now: NDArray[np.float64], points: NDArray[np.float64]) -> float:
    """The largest displacement (m) of object-frame points (P, 3) between two object poses (4, 4).

    The object's motion measured where the grippers hold it, not at its frame origin: a mesh's
    origin can lie far from the grasps (the hammer's at the handle's end, 17 cm from the head), where a
    4° turn about the grasps moves it 13 mm while the contacts move 2 mm."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    moved = p @ (now[:3, :3] - ref[:3, :3]).T + (now[:3, 3] - ref[:3, 3])
    return float(np.linalg.norm(moved, axis=1).max())


def in_plane(normal: NDArray[np.float64]):  # type: ignore[no-untyped-def]
    """The projection onto the plane through the origin perpendicular to `normal` (3,), for points (..., 3)."""
    n = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    return lambda p: np.asarray(p, dtype=np.float64) - (np.asarray(p, dtype=np.float64) @ n)[..., None] * n


def _segment_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom <= 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.linalg.norm(p - (a + t * ab)))


def _triangle_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                       c: NDArray[np.float64]) -> float:
    """Distance from p to the triangle abc (its inside if p projects there, else its edges)."""
    n = np.cross(b - a, c - a)
    area2 = float(n @ n)
    if area2 <= 1e-18:
        return min(_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, a, c))
    q = p - float((p - a) @ n) / area2 * n  # projection onto the plane
    inside = all(float(np.cross(v1 - v0, q - v0) @ n) >= 0.0 for v0, v1 in ((a, b), (b, c), (c, a)))
    if inside:
        return float(np.linalg.norm(p - q))
    return min(_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, a, c))


def hull_distance(p: NDArray[np.float64], vertices: NDArray[np.float64]) -> float:
    """Distance from p (3,) to the convex hull of up to four points (V, 3): 0 inside it."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    best = min(float(np.linalg.norm(p - x)) for x in v)
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            best = min(best, _segment_distance(p, v[i], v[j]))
            for k in range(j + 1, len(v)):
                best = min(best, _triangle_distance(p, v[i], v[j], v[k]))
    return best


def min_jerk(s: float) -> float:
    """The minimum-jerk blend 10s³ − 15s⁴ + 6s⁵ on [0, 1]: zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


SHAKE_WAYPOINTS = ((0.0, 0.0), (0.25, 1.0), (0.75, -1.0), (1.0, 0.0))  # (fraction of the period, value)


def shake_wave(s: float) -> float:
    """One shake period, s ∈ [0, 1]: minimum jerk through 0, +1, −1, 0 at s = 0, ¼, ¾, 1."""
    s = min(max(s, 0.0), 1.0)
    for (s0, v0), (s1, v1) in zip(SHAKE_WAYPOINTS[:-1], SHAKE_WAYPOINTS[1:]):
        if s <= s1:
            return v0 + (v1 - v0) * min_jerk((s - s0) / (s1 - s0))
    return 0.0


class Carrier:
    """The rigid motion shared by both grippers after closing: lift, then the shake sequence.

    `at(phase, tau)` is the (4, 4) motion applied to both grasp poses, tau seconds into the phase.
    """

    def __init__(self, cfg: SimConfig, pivot: NDArray[np.float64]) -> None:
        self.cfg = cfg
        self.pivot = pivot
        self.period = 1.0 / cfg.shake_frequency

    def at(self, phase: str, tau: float) -> NDArray[np.float64]:
        cfg = self.cfg
        M = np.eye(4)
        if phase == "lift":
            M[2, 3] = cfg.lift_height * min_jerk(tau / cfg.lift_time)
            return M
        M[2, 3] = cfg.lift_height
        if phase != "shake" or tau >= 6 * self.period:
            return M
        segment = min(int(tau / self.period), 5)
        wave = shake_wave((tau - segment * self.period) / self.period)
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
              gripper: GripperGeometry, cfg: SimConfig, record: bool = False, g: float = 9.81,
              contacts: NDArray[np.float64] | None = None, load_factor: float | None = None,
              patches: NDArray[np.float64] | None = None) -> TrialResult:
    """Simulate one pair. `grasps` holds the pair's two rows in the object frame; g in m/s².

    contacts: the pair's analytic contacts (4, 3) in the object frame (/pairs/contacts); the pads'
    contact distance is measured to them, and the slip of each gripper is that of its two contact
    points. Without them the jaw endpoints t ∓ (w/2)·y stand in for the slip and the distance is NaN.
    load_factor: the load k of the analytic check, for the support share (default `gravity_scale`).
    patches: the jaws' analytic contact patches (4, V, 3), object frame (/pairs/patches); the pads'
    contact centroids are also measured against them (`pad_patch_distance`: 0 inside the patch).

    MuJoCo's warning messages are captured for the trial (not printed or logged to a file) and
    become the error text of a sim error.
    """
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: messages.append(" ".join(str(text).split())))
    try:
        result = _run_trial(model, index, grasps, world_T_object, gripper, cfg, record, g, contacts,
                            cfg.gravity_scale if load_factor is None else load_factor, patches)
    finally:
        mujoco.set_mju_user_warning(previous)
    if result.outcome == SIM_ERROR and messages:
        result = replace(result, error=f"{result.error}: {messages[0]}")
    return result


def _run_trial(model: mujoco.MjModel, index: SceneIndex, grasps: Grasps, world_T_object: NDArray[np.float64],
               gripper: GripperGeometry, cfg: SimConfig, record: bool, g: float,
               contacts: NDArray[np.float64] | None, load_factor: float,
               patches: NDArray[np.float64] | None = None) -> TrialResult:
    data = mujoco.MjData(model)
    model.opt.gravity[:] = 0.0
    if index.table_geom >= 0:
        model.opt.gravity[:] = (0.0, 0.0, -g)
    qp = index.object_qpos
    data.qpos[qp : qp + 7] = _pose7(world_T_object)
    object_base = object_T_base(grasps, gripper)  # (2, 4, 4)
    centre_shift = np.zeros(2)
    if contacts is not None:  # each gripper closes centred on its two analytic contacts along its closing axis
        c = np.asarray(contacts, dtype=np.float64).reshape(2, 2, 3).mean(axis=1)
        centre_shift = np.einsum("kj,kj->k", c - grasps.translations, grasps.closing)
        object_base[:, :3, 3] += centre_shift[:, None] * grasps.closing
    world_T_base = world_T_object @ object_base
    approach = world_T_base[:, :3, 0]
    opening = opening_widths(grasps, gripper, cfg.opening_margin)  # (2,) q1 + q2 at the start
    start = world_T_base.copy()
    start[:, :3, 3] -= cfg.backoff * approach
    for k in range(2):
        pose = _pose7(start[k])
        data.qpos[index.base_qpos[k] : index.base_qpos[k] + 7] = pose
        data.mocap_pos[index.mocap[k]] = pose[:3]
        data.mocap_quat[index.mocap[k]] = pose[3:]
        data.qpos[index.finger_qpos[k]] = 0.5 * opening[k]
        data.ctrl[index.actuators[k]] = opening[k]
    mujoco.mj_forward(model, data)

    dt = model.opt.timestep
    record_every = max(1, int(round(1.0 / (cfg.record_rate * dt))))
    frames: dict[str, list] = {k: [] for k in ("time", "obj", "base", "fing", "cnt", "cpos", "cfrc", "part",
                                               "phase", "squeeze")}
    grasp_world = world_T_base.copy()
    pivot = 0.5 * (world_T_object[:3, :3] @ grasps.translations.T).T.sum(axis=0) + world_T_object[:3, 3]
    carrier = Carrier(cfg, pivot)
    obj_geoms = index.object_geoms
    gripper_geoms = index.gripper_geoms
    squeeze = float(model.actuator_forcerange[index.actuators[0], 1])  # F, N
    kp = float(model.actuator_gainprm[index.actuators[0], 0])
    mass = float(model.body_mass[index.object_body])
    load = load_factor * mass * g  # N, the analytic check's load
    # the analytic contact points (object frame) that measure each gripper's slip: 0, 1 left, 2, 3 right
    if contacts is not None:
        points = np.asarray(contacts, dtype=np.float64).reshape(4, 3)
    else:
        points = grasps.jaw_endpoints().reshape(4, 3)
    error = ""
    step = 0
    force_buf = np.zeros(6)

    # which body each geom belongs to: 1 object, 2 left gripper, 3 right gripper, 0 anything else
    owner = np.zeros(model.ngeom, dtype=np.int8)
    owner[obj_geoms] = 1
    owner[gripper_geoms[0]] = 2
    owner[gripper_geoms[1]] = 3
    pad_of = np.full(model.ngeom, -1, dtype=np.int8)  # geom -> pad 0..3 ([side, finger] row-major)
    pad_of[index.pad_geoms.reshape(-1)] = np.arange(4)
    # the neighbours: geom -> neighbour 0..n-1 (-1 for any other geom), their settled centres of mass and axes
    nb_bodies = index.neighbour_bodies
    n_nb = len(nb_bodies)
    neighbour_of = np.full(model.ngeom, -1, dtype=np.int64)
    for j, b in enumerate(nb_bodies):
        neighbour_of[model.geom_bodyid == b] = j
    nb_rest_com = data.xipos[nb_bodies].copy()  # (n, 3) world frame
    nb_rest_rot = data.xmat[nb_bodies].reshape(-1, 3, 3).copy()  # (n, 3, 3)
    nb_touched = np.zeros(n_nb, dtype=bool)
    knock = {"t": 0.0, "r": 0.0, "any": 0.0}

    def watch_touches() -> None:
        """Mark the neighbours that a gripper geom is in contact with now."""
        n = data.ncon
        if n == 0:
            return
        geom = data.contact.geom[:n]
        nb = neighbour_of[geom]
        o = owner[geom]
        for a, b in ((0, 1), (1, 0)):
            hit = (nb[:, a] >= 0) & (o[:, b] >= 2)
            if hit.any():
                nb_touched[nb[hit, a]] = True

    def watch_neighbours() -> None:
        """The neighbours' motion from their settled poses: the largest so far, of touched ones and of all."""
        shift = np.linalg.norm(data.xipos[nb_bodies] - nb_rest_com, axis=1)  # (n,)
        rel = np.einsum("nji,njk->nik", nb_rest_rot, data.xmat[nb_bodies].reshape(-1, 3, 3))
        turn = np.arccos(np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0))  # (n,)
        knock["any"] = max(knock["any"], float(shift.max()))
        if nb_touched.any():
            knock["t"] = max(knock["t"], float(shift[nb_touched].max()))
            knock["r"] = max(knock["r"], float(turn[nb_touched].max()))

    def object_pose() -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = data.xmat[index.object_body].reshape(3, 3)
        T[:3, 3] = data.xpos[index.object_body]
        return T

    def base_pose(k: int) -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = data.xmat[index.base_body[k]].reshape(3, 3)
        T[:3, 3] = data.xpos[index.base_body[k]]
        return T

    def object_in_bases() -> NDArray[np.float64]:
        """(2, 4, 4) base_T_object for the left and the right gripper."""
        T = object_pose()
        return np.stack([_rigid_inverse(base_pose(k)) @ T for k in range(2)])

    def slip_from(ref: NDArray[np.float64]) -> tuple[float, float]:
        """The slip relative to each gripper since `ref` (object_in_bases): the largest motion of a
        gripper's two analytic contact points in its own frame, and the largest rotation."""
        now = object_in_bases()
        worst_t, worst_r = 0.0, 0.0
        for k in range(2):
            p = points[2 * k : 2 * k + 2]
            moved = p @ now[k, :3, :3].T + now[k, :3, 3] - (p @ ref[k, :3, :3].T + ref[k, :3, 3])
            worst_t = max(worst_t, float(np.linalg.norm(moved, axis=1).max()))
            worst_r = max(worst_r, _angle(ref[k, :3, :3].T @ now[k, :3, :3]))
        return worst_t, worst_r

    def contact_table() -> tuple[NDArray[np.int64], NDArray[np.int8], NDArray[np.float64], NDArray[np.float64],
                                 NDArray[np.float64]]:
        """Object–gripper contacts: ids, part (0-3 pad, 4/5 support of left/right), force on the
        object (world), position (world), penetration depth."""
        n = data.ncon
        if n == 0:
            return (np.empty(0, np.int64), np.empty(0, np.int8), np.empty((0, 3)), np.empty((0, 3)), np.empty(0))
        geom = data.contact.geom[:n]
        o = owner[geom]
        a_obj = o[:, 0] == 1
        b_obj = o[:, 1] == 1
        sel = np.flatnonzero((a_obj & (o[:, 1] >= 2)) | (b_obj & (o[:, 0] >= 2)))
        if sel.size == 0:
            return (np.empty(0, np.int64), np.empty(0, np.int8), np.empty((0, 3)), np.empty((0, 3)), np.empty(0))
        frame = data.contact.frame[sel].reshape(-1, 3, 3)
        obj_is_b = b_obj[sel]
        other = np.where(obj_is_b, geom[sel, 0], geom[sel, 1])
        into_object = frame[:, 0, :] * np.where(obj_is_b, 1.0, -1.0)[:, None]  # normal, gripper -> object
        part = np.where(owner[other] == 2, 4, 5).astype(np.int8)
        pad = pad_of[other]
        for i in np.flatnonzero(pad >= 0):
            side, finger = divmod(int(pad[i]), 2)
            y = data.xmat[index.base_body[side]].reshape(3, 3)[:, 1]
            closing = y if finger == 0 else -y  # finger_1 sits at −y and closes along +y
            if float(into_object[i] @ closing) >= PAD_FACE_COS:
                part[i] = pad[i]
        force = np.empty((sel.size, 3))
        for j, c in enumerate(sel):
            mujoco.mj_contactForce(model, data, int(c), force_buf)
            f_world = frame[j].T @ force_buf[:3]  # on geom b, whose side the normal points to
            force[j] = f_world if obj_is_b[j] else -f_world
        return sel, part, force, data.contact.pos[sel].copy(), -data.contact.dist[sel]

    def pads_touching() -> NDArray[np.bool_]:
        """(4,) whether each pad touches the object with its jaw face."""
        _, part, _, _, _ = contact_table()
        out = np.zeros(4, dtype=bool)
        out[part[part < 4]] = True
        return out

    def deepest() -> float:
        n = data.ncon
        if n == 0:
            return 0.0
        o = owner[data.contact.geom[:n]]
        mask = ((o[:, 0] == 1) & (o[:, 1] >= 2)) | ((o[:, 1] == 1) & (o[:, 0] >= 2))
        return float(-data.contact.dist[:n][mask].min()) if mask.any() else 0.0

    peak = {"pen": 0.0}

    def advance(phase_id: int) -> bool:
        nonlocal step, error
        mujoco.mj_step(model, data)
        step += 1
        peak["pen"] = max(peak["pen"], deepest())
        if n_nb:
            watch_touches()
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
        if n_nb:
            watch_neighbours()
        return True

    def _record(phase_id: int) -> None:
        frames["time"].append(data.time)
        frames["obj"].append(np.concatenate([data.xpos[index.object_body], data.xquat[index.object_body]]))
        frames["base"].append([np.concatenate([data.xpos[b], data.xquat[b]]) for b in index.base_body])
        frames["fing"].append(data.qpos[index.finger_qpos].copy())
        frames["squeeze"].append(data.actuator_force[index.actuators].copy())
        _, part, force, pos, _ = contact_table()
        count = min(len(part), MAX_CONTACTS_RECORDED)
        p = np.zeros((MAX_CONTACTS_RECORDED, 3))
        f = np.zeros((MAX_CONTACTS_RECORDED, 3))
        k = np.full(MAX_CONTACTS_RECORDED, -1, dtype=np.int8)
        p[:count], f[:count], k[:count] = pos[:count], force[:count], part[:count]
        frames["cnt"].append(count)
        frames["cpos"].append(p)
        frames["cfrc"].append(f)
        frames["part"].append(k)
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
        s = min_jerk((i + 1) / n_approach)
        now = start.copy()
        now[:, :3, 3] = start[:, :3, 3] + s * (grasp_world[:, :3, 3] - start[:, :3, 3])
        set_mocap(now, rotate=False)
        if not (ok := advance(0)):
            break
    ref_close = object_pose()
    approach_motion = points_motion(world_T_object, ref_close, points)
    # 3. close at a limited speed, then squeeze at F
    t_close = data.time
    close_pen = 0.0
    if ok:
        target = opening.astype(np.float64).copy()
        touched_at = np.full(2, np.nan)  # time both pads of a gripper touched
        touched_opening = np.zeros(2)
        n_close = max(1, int(round(cfg.close_time / dt)))
        settle_steps = int(round(cfg.squeeze_settle / dt))
        settled_for = 0
        finger_dofs = index.finger_dofs.reshape(-1)
        pads = np.zeros(4, dtype=bool)
        for i in range(n_close):
            for k in range(2):
                if np.isnan(touched_at[k]):
                    target[k] = max(target[k] - 2.0 * cfg.close_speed * dt, -gripper.max_opening)
                else:
                    ramp = min(1.0, (data.time - touched_at[k]) / cfg.squeeze_time)
                    target[k] = touched_opening[k] - SQUEEZE_OVERSHOOT * squeeze / kp * ramp
                    if ramp >= 1.0:
                        target[k] = -gripper.max_opening  # deep in saturation: exactly F from here on
                data.ctrl[index.actuators[k]] = target[k]
            if not (ok := advance(1)):
                break
            if i % CHECK_EVERY:
                continue
            pads = pads_touching()
            for k in range(2):
                if np.isnan(touched_at[k]) and pads[2 * k] and pads[2 * k + 1]:
                    touched_at[k] = data.time
                    touched_opening[k] = float(data.qpos[index.finger_qpos[k]].sum())
            squeezing = np.abs(data.actuator_force[index.actuators]) >= SQUEEZE_SATURATED * squeeze
            still = np.abs(data.qvel[finger_dofs]).max() < 1e-3
            settled_for = settled_for + CHECK_EVERY if (pads.all() and squeezing.all() and still) else 0
            if settled_for >= settle_steps:
                break
        close_pen = peak["pen"]
    close_duration = data.time - t_close
    now_close = object_pose()
    slip_close = (points_motion(ref_close, now_close, points), _slip(ref_close, now_close)[1])
    # the pads' contacts once the squeeze has settled, against the analytic contacts
    pad_distance = np.full(4, np.nan)
    patch_distance = np.full(4, np.nan)
    pad_centroid = np.full((4, 3), np.nan)
    squeeze_pen = np.nan
    if ok:
        _, part, force, pos, depth = contact_table()
        on_pad = part < 4
        squeeze_pen = float(depth[on_pad].max()) if on_pad.any() else np.nan
        object_T_world = _rigid_inverse(object_pose())
        for pad in range(4):
            mine = part == pad
            if not mine.any():
                continue
            weight = np.maximum(np.linalg.norm(force[mine], axis=1), 1e-12)
            centroid = (weight[:, None] * pos[mine]).sum(axis=0) / weight.sum()
            pad_centroid[pad] = object_T_world[:3, :3] @ centroid + object_T_world[:3, 3]
            if contacts is not None:
                # in the jaw's plane: where on the jaw face the force acts (the contact's depth is the
                # penetration, measured apart); the analytic jaw normal is ±the closing axis
                flat = in_plane(grasps.closing[pad // 2])
                pad_distance[pad] = float(np.linalg.norm(flat(pad_centroid[pad] - points[pad])))
                patch = points[pad][None] if patches is None else np.asarray(patches)[pad]
                patch_distance[pad] = hull_distance(flat(pad_centroid[pad]), flat(patch))
    after_close = object_in_bases()
    peak["pen"] = 0.0
    # pushed: closing moved the object's contacts or turned it beyond the push limits, so the pads did not
    # close where the analytic contacts are: not a test of the label, whether or not both grippers grip
    # now (a gripper that never gripped an object left in place drops it)
    pushed = bool(ok and (slip_close[0] > cfg.push_translation or slip_close[1] > np.deg2rad(cfg.push_rotation_deg)))
    # 4.–7. load, lift, shake, hold
    slip_max = [0.0, 0.0]
    t_load = data.time
    lost = np.nan
    support_sum, support_n = 0.0, 0
    peak_acc = 0.0
    com_prev = data.xipos[index.object_body].copy()
    vel_prev: NDArray[np.float64] | None = None
    gripping = np.ones(2, dtype=bool)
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
                com = data.xipos[index.object_body].copy()
                vel = (com - com_prev) / (CHECK_EVERY * dt)
                if vel_prev is not None:
                    peak_acc = max(peak_acc, float(np.linalg.norm(vel - vel_prev)) / (CHECK_EVERY * dt))
                com_prev, vel_prev = com, vel
                tr, rot = slip_from(after_close)
                slip_max[0] = max(slip_max[0], tr)
                slip_max[1] = max(slip_max[1], rot)
                _, part, force, _, _ = contact_table()
                support_sum += float(np.linalg.norm(force[part >= 4].sum(axis=0))) / load if len(part) else 0.0
                support_n += 1
                touching = np.zeros(4, dtype=bool)
                touching[part[part < 4]] = True
                gripping = touching.reshape(2, 2).all(axis=1)
                if np.isnan(lost) and not gripping.all():
                    lost = data.time - t_load
                if not touching.any() and tr > 3.0 * cfg.slip_translation:
                    dropped = True  # free fall from here on: nothing more to learn
                    break
            if not ok or dropped:
                break
    final = slip_from(after_close) if ok else (np.nan, np.nan)
    if ok:
        gripping = pads_touching().reshape(2, 2).all(axis=1)
    support = support_sum / support_n if support_n else np.nan
    knocked = n_nb > 0 and (knock["t"] > cfg.knock_translation or knock["r"] > np.deg2rad(cfg.knock_rotation_deg))
    if not ok:
        outcome = SIM_ERROR
    elif knocked:
        outcome = KNOCKED
    elif pushed:
        outcome = PUSHED
    elif final[0] < cfg.slip_translation and final[1] < np.deg2rad(cfg.slip_rotation_deg) and gripping.all():
        outcome = SUPPORTED if support > cfg.support_fraction else HELD
    else:
        outcome = DROPPED
    trajectory = None
    if record and frames["time"]:
        trajectory = Trajectory(
            time=np.asarray(frames["time"]), object_pose=np.asarray(frames["obj"]),
            base_pose=np.asarray(frames["base"]), fingers=np.asarray(frames["fing"]),
            contact_count=np.asarray(frames["cnt"], dtype=np.int64), contact_pos=np.asarray(frames["cpos"]),
            contact_force=np.asarray(frames["cfrc"]), phase=np.asarray(frames["phase"], dtype=np.int8),
            contact_part=np.asarray(frames["part"], dtype=np.int8), squeeze_force=np.asarray(frames["squeeze"]))
    return TrialResult(
        outcome=outcome,
        slip_close_translation=slip_close[0], slip_close_rotation=slip_close[1],
        slip_shake_translation=slip_max[0], slip_shake_rotation=slip_max[1],
        final_slip_translation=float(final[0]), final_slip_rotation=float(final[1]),
        time_contact_lost=float(lost), peak_penetration=peak["pen"] if support_n else np.nan,
        sim_time=float(data.time), error=error, trajectory=trajectory,
        close_penetration=close_pen, squeeze_penetration=squeeze_pen, pad_contact_distance=pad_distance,
        peak_acceleration=peak_acc if support_n > 1 else np.nan, support_fraction=support,
        close_time=close_duration, approach_motion=approach_motion, pad_contact_centroid=pad_centroid,
        centre_shift=centre_shift, pad_patch_distance=patch_distance,
        knock_translation=knock["t"] if n_nb else np.nan, knock_rotation=knock["r"] if n_nb else np.nan,
        neighbour_motion=knock["any"] if n_nb else np.nan)
