"""One dynamic trial: two grippers approach, close, lift the object, ramp its load, shake and hold it.

The trial runs as named phases (all durations, speeds and amplitudes in `SimConfig`):
1. **approach**: both grippers spawn open (width + margin), backed off along −approach by `backoff`,
   and move in along the approach axis in `approach_time` (minimum jerk);
2. **close**: without impact. Each gripper's opening target falls at 2·`close_speed` (each jaw at
   `close_speed`), so the fingers arrive at that speed; once both of its pads touch the object, the
   target runs past the contact in `squeeze_time`, so the squeeze force rises smoothly to F (the
   actuator's force limit, the analytic force limit) and stays there. Closing ends when all four
   pads touch, both actuators squeeze at F and the fingers have stopped (or after `close_time`);
3. **load**: gravity becomes 1 g along world −z (the object's gravity direction); after
   `settle_time` both grippers lift `lift_height` along +z in `lift_time` (minimum jerk);
4. **ramp**: the load (gravity, in weights) rises geometrically from 1 to `ramp_max` in `ramp_time`,
   pausing at the label's load k for `dwell_time` on the way (the ramp outruns a slide that begins
   just below k; the pause lets it show). The first instant the grasp has let go ends the ramp: the
   object slipped past `slip_translation` relative to both grippers (at one of each gripper's
   analytic contact points or at the centre of mass, in that gripper's frame; `slip_grippers`
   either: relative to one), or turned past `slip_rotation_deg` relative to a gripper, or a gripper
   lost all pad contact. The load then is
   **k_sim**, the dynamic counterpart of k\\* (`ramp_max` where the grasp never let go, k where it let
   go in the pause, 0 where it let go under its bare weight, before the ramp);
5. **shake**: a grasp that held the label's load k through the pause (k_sim > k) is brought back to k
   weights, and both grippers move rigidly together: one period per axis, x, then y, then z, of
   `shake_translation` along it and at the same time `shake_rotation_deg` about it, through the
   midpoint of the two grasp centres lifted with them (minimum jerk through 0, +A, −A, 0, so the
   commanded position, velocity and acceleration are continuous);
6. **hold**: for `hold_time`. `shake_held` says whether the grasp came through the shake and hold
   without slipping past the slip limits (measured from the start of the shake) or losing a gripper.
   A trial that the closing already decided (pushed or displaced: the pads hold another grasp than the
   one labelled) skips both where it has no neighbours to knock (`shake_held` NaN).

The outcome is `simgrasp.sim.classify.classify` of the trial's measures: held means held at the
label's load in the quasi-static ramp; the shake is a robustness figure apart. Slip, contacts and
the simulator's health are checked every CHECK_EVERY steps, each check on one ContactTable.

In its scene (`sim.scene_context: neighbours`) the trial also watches the neighbours: a gripper
*touches* a neighbour when any of its collision geoms is in contact with one of the neighbour's
hulls; a neighbour's motion is its centre of mass's distance from, and its rotation relative to,
its settled pose (the scene composer's), through the whole trial. A neighbour that a gripper touched
and that moved past the knock limits makes the trial *knocked*; one that only the target (or another
neighbour) moved is not counted: its motion shows in `neighbour_motion` only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from numpy.typing import NDArray

from simgrasp.config import SimConfig
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.placement import centre_shift, centred, object_T_base, opening_widths
from simgrasp.sim.check_kernels import slip_since
from simgrasp.sim.classify import TrialMeasures, classify, is_displaced, is_pushed, let_go
from simgrasp.sim.contact_table import ContactReader, ContactTable
from simgrasp.sim.motion import Carrier, min_jerk, ramp_multiple, shake_wave
from simgrasp.sim.outcomes import (
    APPROACH,
    CLOSE,
    DISPLACED,
    DROPPED,
    HELD,
    HOLD,
    KNOCKED,
    LOAD,
    PUSHED,
    RAMP,
    SHAKE,
    SIM_ERROR,
    SUPPORTED,
)
from simgrasp.sim.poses import (direction_turn, hull_distance, in_plane, points_motion, pose7, quat, relative_motion,
                                rigid_inverse)
from simgrasp.sim.scene import SceneIndex

__all__ = ["DISPLACED", "DROPPED", "HELD", "KNOCKED", "PUSHED", "SIM_ERROR", "SUPPORTED", "Carrier", "Trajectory",
           "TrialResult", "hull_distance", "in_plane", "min_jerk", "points_motion", "run_trial", "shake_wave"]

MAX_SPEED = 50.0  # m/s; faster than this is divergence
MAX_CONTACTS_RECORDED = 32
CHECK_EVERY = 5  # steps between slip, contact and health checks (10 ms at 2 ms)
SQUEEZE_SATURATED = 0.995  # an actuator squeezes at F when its force is within 0.5 % of it
SQUEEZE_OVERSHOOT = 1.25  # the squeeze ramp ends this many F/kp past the contact opening
UNLOAD_TIME = 0.1  # s, from k_sim back down to k weights before the shake
UP = np.array([0.0, 0.0, 1.0])  # world frame: against the load (gravity is −z)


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
    phase: NDArray[np.int8]  # (T,) simgrasp.sim.outcomes.PHASE_NAMES ids: approach, close, load, ramp, shake, hold
    # (T, C) which gripper part each contact touches: 0-3 the pads (left finger_1, left finger_2,
    # right finger_1, right finger_2), 4 a support contact of the left gripper, 5 of the right; -1 padding
    contact_part: NDArray[np.int8] | None = None
    squeeze_force: NDArray[np.float64] | None = None  # (T, 2) each gripper's actuator force (N, < 0 squeezes)
    load: NDArray[np.float64] | None = None  # (T,) the load on the object, in weights (0 before the load phase)


@dataclass(frozen=True)
class TrialResult:
    """One trial: its outcome (simgrasp.fileio.schema.Outcome), the error of a SIM_ERROR, the sampled
    trajectory when recorded, and the trial's figures. Each other field is the figure of its name,
    /pairs/sim/<name>: its unit, shape per pair and meaning are simgrasp.fileio.schema.FIGURE[name]'s
    (the page docs/dataset.md lists them); NaN where not measured."""

    outcome: int
    slip_close_translation: float
    slip_close_rotation: float
    slip_shake_translation: float
    slip_shake_rotation: float
    final_slip_translation: float
    final_slip_rotation: float
    time_contact_lost: float
    peak_penetration: float
    sim_time: float
    error: str  # "" unless outcome is SIM_ERROR
    trajectory: Trajectory | None
    close_penetration: float = np.nan
    squeeze_penetration: float = np.nan
    pad_contact_distance: NDArray[np.float64] = field(default_factory=lambda: np.full(4, np.nan))  # (4,)
    peak_acceleration: float = np.nan
    support_fraction: float = np.nan
    close_time: float = np.nan
    approach_motion: float = np.nan
    centre_shift: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))  # (2,)
    pad_contact_centroid: NDArray[np.float64] = field(default_factory=lambda: np.full((4, 3), np.nan))  # (4, 3)
    pad_patch_distance: NDArray[np.float64] = field(default_factory=lambda: np.full(4, np.nan))  # (4,)
    knock_translation: float = np.nan
    knock_rotation: float = np.nan
    neighbour_motion: float = np.nan
    k_sim: float = np.nan
    shake_held: float = np.nan
    close_load_turn: float = np.nan


@dataclass
class _Watch:
    """What the checks accumulate over the trial."""

    peak_penetration: float = 0.0
    knock_translation: float = 0.0
    knock_rotation: float = 0.0
    neighbour_motion: float = 0.0
    time_contact_lost: float = np.nan
    support_sum: float = 0.0
    support_n: int = 0
    peak_acceleration: float = 0.0
    accelerations: int = 0


class _Trial:
    """The state of one trial: the model's data, the poses it is commanded to, and its checks."""

    def __init__(self, model: mujoco.MjModel, index: SceneIndex, grasps: Grasps, world_T_object: NDArray[np.float64],
                 gripper: GripperGeometry, cfg: SimConfig, record: bool, g: float,
                 contacts: NDArray[np.float64] | None, load_factor: float,
                 patches: NDArray[np.float64] | None, opening_margin: float) -> None:
        self.model, self.index, self.grasps, self.gripper, self.cfg = model, index, grasps, gripper, cfg
        self.g, self.load_factor, self.patches, self.has_contacts = g, load_factor, patches, contacts is not None
        self.world_T_object = world_T_object
        self.data = mujoco.MjData(model)
        model.opt.gravity[:] = (0.0, 0.0, -g) if index.table_geom >= 0 else 0.0
        self.gravity = model.opt.gravity  # (3,) a view: set_load writes its z
        self.multiple = 1.0 if index.table_geom >= 0 else 0.0  # the load, in weights
        qp = index.object_qpos
        self.data.qpos[qp : qp + 7] = pose7(world_T_object)
        self.centre_shift = np.zeros(2)
        if contacts is not None:  # each gripper closes centred on its two analytic contacts along its closing axis
            self.centre_shift = centre_shift(grasps, np.asarray(contacts, dtype=np.float64).reshape(2, 2, 3))
        # (2, 4, 4) world_T_base at the grasps
        self.grasp_world = world_T_object @ object_T_base(centred(grasps, self.centre_shift), gripper)
        self.opening = opening_widths(grasps, gripper, opening_margin)  # (2,) q1 + q2 at the start
        self.start = self.grasp_world.copy()
        self.start[:, :3, 3] -= cfg.backoff * self.grasp_world[:, :3, 0]
        for k in range(2):
            pose = pose7(self.start[k])
            self.data.qpos[index.base_qpos[k] : index.base_qpos[k] + 7] = pose
            self.data.mocap_pos[index.mocap[k]] = pose[:3]
            self.data.mocap_quat[index.mocap[k]] = pose[3:]
            self.data.qpos[index.finger_qpos[k]] = 0.5 * self.opening[k]
            self.data.ctrl[index.actuators[k]] = self.opening[k]
        mujoco.mj_forward(model, self.data)
        self.dt = model.opt.timestep
        self.record = record
        self.bases = np.asarray(index.base_body)  # (2,) the left and right base bodies
        self.mocap = np.asarray(index.mocap)  # (2,) the left and right grippers' mocap bodies
        self.grasp_quat = np.array([quat(self.grasp_world[k, :3, :3]) for k in range(2)])  # (2, 4)
        self.record_every = max(1, int(round(1.0 / (cfg.record_rate * self.dt))))
        self.frames: dict[str, list] = {k: [] for k in ("time", "obj", "base", "fing", "cnt", "cpos", "cfrc", "part",
                                                        "phase", "squeeze", "load")}
        pivot = 0.5 * (world_T_object[:3, :3] @ grasps.translations.T).T.sum(axis=0) + world_T_object[:3, 3]
        self.carrier = Carrier(cfg, pivot)
        self.squeeze = float(model.actuator_forcerange[index.actuators[0], 1])  # F, N
        self.kp = float(model.actuator_gainprm[index.actuators[0], 0])
        self.weight = float(model.body_mass[index.object_body]) * g  # N
        # the analytic contact points (object frame) that measure each gripper's slip: 0, 1 left, 2, 3 right
        self.points = (np.asarray(contacts, dtype=np.float64).reshape(4, 3) if contacts is not None
                       else grasps.jaw_endpoints().reshape(4, 3))
        self.com = model.body_ipos[index.object_body].copy()  # (3,) object frame
        # (2, 3, 3) where each gripper's slip is measured: its two analytic contacts and the centre of mass
        self.slip_points = np.stack([np.vstack([self.points[2 * k : 2 * k + 2], self.com]) for k in range(2)])
        self.reader = ContactReader(model, index)
        nb = index.neighbour_bodies
        self.nb_rest_com = self.data.xipos[nb].copy()  # (n, 3) world frame
        self.nb_rest_rot = self.data.xmat[nb].reshape(-1, 3, 3).copy()  # (n, 3, 3)
        self.nb_touched = np.zeros(len(nb), dtype=bool)
        self.watch = _Watch()
        self.error = ""
        self.step_count = 0
        self.table: ContactTable | None = None  # the contacts of the latest check step

    # --- stepping and the checks of every check step ----------------------------------------------

    def step(self, phase: int) -> bool:
        """One mj_step; on a check step (every CHECK_EVERY steps) read the contacts and check the
        simulator's health. False once the trial is a sim error."""
        mujoco.mj_step(self.model, self.data)
        self.step_count += 1
        checking = self.step_count % CHECK_EVERY == 0
        self.table = self.reader.read(self.data) if checking else None
        if self.record and self.step_count % self.record_every == 0:
            self._record(phase, self.table if checking else self.reader.read(self.data))
        if not checking:
            return True
        if not self._healthy():
            return False
        assert self.table is not None
        self.watch.peak_penetration = max(self.watch.peak_penetration, self.table.deepest)
        if self.reader.n_neighbours:
            self._watch_neighbours(self.table)
        return True

    def _healthy(self) -> bool:
        d, index = self.data, self.index
        # NaN, divergence and MuJoCo's warning counters persist, so checking every few steps suffices;
        # a sum is finite only if every term is
        if not np.isfinite(d.qpos.sum() + d.qvel.sum()):
            self.error = "NaN in the state"
        elif np.abs(d.qvel[index.object_dof : index.object_dof + 3]).max() > MAX_SPEED:
            self.error = "object speed diverged"
        elif d.warning.number.any():
            self.error = "MuJoCo warning: " + ", ".join(mujoco.mjtWarning(w).name
                                                        for w in np.flatnonzero(d.warning.number))
        return not self.error

    def _watch_neighbours(self, table: ContactTable) -> None:
        """The neighbours' motion from their settled poses: the largest so far, of touched ones and of all."""
        nb = self.index.neighbour_bodies
        self.nb_touched |= table.neighbours_touched
        shift = np.linalg.norm(self.data.xipos[nb] - self.nb_rest_com, axis=1)  # (n,)
        rel = np.einsum("nji,njk->nik", self.nb_rest_rot, self.data.xmat[nb].reshape(-1, 3, 3))
        turn = np.arccos(np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0))  # (n,)
        w = self.watch
        w.neighbour_motion = max(w.neighbour_motion, float(shift.max()))
        if self.nb_touched.any():
            w.knock_translation = max(w.knock_translation, float(shift[self.nb_touched].max()))
            w.knock_rotation = max(w.knock_rotation, float(turn[self.nb_touched].max()))

    def _record(self, phase: int, table: ContactTable) -> None:
        d, index, f = self.data, self.index, self.frames
        f["time"].append(d.time)
        f["obj"].append(np.concatenate([d.xpos[index.object_body], d.xquat[index.object_body]]))
        f["base"].append([np.concatenate([d.xpos[b], d.xquat[b]]) for b in index.base_body])
        f["fing"].append(d.qpos[index.finger_qpos].copy())
        f["squeeze"].append(d.actuator_force[index.actuators].copy())
        f["load"].append(self.multiple)
        count = min(len(table.part), MAX_CONTACTS_RECORDED)
        p = np.zeros((MAX_CONTACTS_RECORDED, 3))
        c = np.zeros((MAX_CONTACTS_RECORDED, 3))
        k = np.full(MAX_CONTACTS_RECORDED, -1, dtype=np.int8)
        p[:count], c[:count], k[:count] = table.pos[:count], table.force[:count], table.part[:count]
        f["cnt"].append(count)
        f["cpos"].append(p)
        f["cfrc"].append(c)
        f["part"].append(k)
        f["phase"].append(phase)

    # --- poses ------------------------------------------------------------------------------------

    def object_pose(self) -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self.index.object_body].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self.index.object_body]
        return T

    def object_in_bases(self) -> NDArray[np.float64]:
        """(2, 4, 4) base_T_object for the left and the right gripper."""
        d, ob = self.data, self.index.object_body
        world_R_base = d.xmat[self.bases].reshape(2, 3, 3)
        out = np.zeros((2, 4, 4))
        out[:, :3, :3] = world_R_base.transpose(0, 2, 1) @ d.xmat[ob].reshape(3, 3)
        out[:, :3, 3] = np.einsum("kji,kj->ki", world_R_base, d.xpos[ob] - d.xpos[self.bases])
        out[:, 3, 3] = 1.0
        return out

    def gripper_slips(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        """The slip relative to each gripper since `ref` (object_in_bases): per gripper (2,), the largest
        motion, in that gripper's own frame, of its two analytic contact points and of the object's
        centre of mass; and the largest rotation (rad). The centre of mass catches an object swinging
        about the jaws' axis, which leaves the contacts in place; an angle alone would call a 1 mm creep
        at a 1 cm patch a 6° turn."""
        d = self.data
        return slip_since(d.xmat, d.xpos, self.bases, self.index.object_body, self.slip_points, ref)

    def slip_from(self, ref: NDArray[np.float64]) -> tuple[float, float]:
        """(translation, rotation): the larger of the two grippers' slips since `ref`, the figures stored."""
        translation, rotation = self.gripper_slips(ref)
        return float(translation.max()), rotation

    def hold_at(self, world_T_base: NDArray[np.float64]) -> None:
        """Both grippers' mocap targets at the positions of world_T_base (2, 4, 4), unturned."""
        self.data.mocap_pos[self.mocap] = world_T_base[:, :3, 3]

    def carried(self, phase: str, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Both grippers carried by the Carrier through the phase's n steps: their mocap positions
        (n, 2, 3) and orientations (n, 2, 4) (w, x, y, z), world frame."""
        motion = self.carrier.motions(phase, (np.arange(n) + 1) * self.dt)  # (n, 4, 4)
        world_T_base = motion[:, None] @ self.grasp_world[None]  # (n, 2, 4, 4)
        orientation = np.broadcast_to(self.grasp_quat, (n, 2, 4)).copy()  # unturned: the grasps' own
        for i in np.flatnonzero(np.any(motion[:, :3, :3] != np.eye(3), axis=(1, 2))):
            orientation[i] = [quat(world_T_base[i, k, :3, :3]) for k in range(2)]
        return world_T_base[:, :, :3, 3], orientation

    def set_load(self, multiple: float) -> None:
        """The load on the object, in weights: gravity multiple·g along world −z."""
        self.multiple = multiple
        self.gravity[2] = -self.g * multiple

    def slipped(self, ref: NDArray[np.float64], table: ContactTable, t_load: float) -> bool:
        """On a check step: whether the grasp has let go since `ref` — slipped past the slip limits, or a
        gripper touching the object with no pad. Also notes when a gripper first stopped gripping."""
        translation, rotation = self.gripper_slips(ref)
        pads = table.pads_touching().reshape(2, 2)
        if np.isnan(self.watch.time_contact_lost) and not pads.all():
            self.watch.time_contact_lost = self.data.time - t_load
        return let_go(translation, rotation, pads, self.cfg)

    # --- the phases ---------------------------------------------------------------------------------

    def approach(self) -> bool:
        n = max(1, int(round(self.cfg.approach_time / self.dt)))
        s = min_jerk((np.arange(n) + 1.0) / n)[:, None, None]  # (n, 1, 1)
        start = self.start[:, :3, 3]
        position = start + s * (self.grasp_world[:, :3, 3] - start)  # (n, 2, 3)
        for i in range(n):
            self.data.mocap_pos[self.mocap] = position[i]
            if not self.step(APPROACH):
                return False
        return True

    def close(self) -> bool:
        """Close each gripper at close_speed until both its pads touch, then ramp its squeeze to F; done
        once all four pads press at F and the fingers have been still for squeeze_settle."""
        cfg, index, data = self.cfg, self.index, self.data
        target = self.opening.astype(np.float64).copy()
        touched_at = np.full(2, np.nan)  # time both pads of a gripper touched
        touched_opening = np.zeros(2)
        settle_steps = int(round(cfg.squeeze_settle / self.dt))
        settled_for = 0
        finger_dofs = index.finger_dofs.reshape(-1)
        for _ in range(max(1, int(round(cfg.close_time / self.dt)))):
            for k in range(2):
                if np.isnan(touched_at[k]):
                    target[k] = max(target[k] - 2.0 * cfg.close_speed * self.dt, -self.gripper.max_opening)
                else:
                    ramp = min(1.0, (data.time - touched_at[k]) / cfg.squeeze_time)
                    target[k] = touched_opening[k] - SQUEEZE_OVERSHOOT * self.squeeze / self.kp * ramp
                    if ramp >= 1.0:
                        target[k] = -self.gripper.max_opening  # deep in saturation: exactly F from here on
                data.ctrl[index.actuators[k]] = target[k]
            if not self.step(CLOSE):
                return False
            if self.table is None:
                continue
            pads = self.table.pads_touching()
            for k in range(2):
                if np.isnan(touched_at[k]) and pads[2 * k] and pads[2 * k + 1]:
                    touched_at[k] = data.time
                    touched_opening[k] = float(data.qpos[index.finger_qpos[k]].sum())
            squeezing = np.abs(data.actuator_force[index.actuators]) >= SQUEEZE_SATURATED * self.squeeze
            still = np.abs(data.qvel[finger_dofs]).max() < 1e-3
            settled_for = settled_for + CHECK_EVERY if (pads.all() and squeezing.all() and still) else 0
            if settled_for >= settle_steps:
                break
        return True

    def squeezed_contacts(self) -> dict[str, NDArray[np.float64] | float]:
        """Where the pads press once the squeeze has settled, against the analytic contacts and patches."""
        table = self.reader.read(self.data)
        on_pad = table.part < 4
        centroid = np.full((4, 3), np.nan)
        to_contact = np.full(4, np.nan)
        to_patch = np.full(4, np.nan)
        object_T_world = rigid_inverse(self.object_pose())
        for pad in range(4):
            world = table.pad_centroid(pad)
            if world is None:
                continue
            centroid[pad] = object_T_world[:3, :3] @ world + object_T_world[:3, 3]
            if self.has_contacts:
                # in the jaw's plane: where on the jaw face the force acts (the contact's depth is the
                # penetration, measured apart); the analytic jaw normal is ±the closing axis
                flat = in_plane(self.grasps.closing[pad // 2])
                to_contact[pad] = float(np.linalg.norm(flat(centroid[pad] - self.points[pad])))
                patch = self.points[pad][None] if self.patches is None else np.asarray(self.patches)[pad]
                to_patch[pad] = hull_distance(flat(centroid[pad]), flat(patch))
        return {"pad_contact_centroid": centroid, "pad_contact_distance": to_contact, "pad_patch_distance": to_patch,
                "squeeze_penetration": float(table.depth[on_pad].max()) if on_pad.any() else np.nan}

    def load(self, after_close: NDArray[np.float64]) -> bool | None:
        """Gravity at 1 g, settle, then lift. True: still holding; False: a sim error; None: let go."""
        self.set_load(1.0)
        t_load = self.data.time
        for phase, duration in (("settle", self.cfg.settle_time), ("lift", self.cfg.lift_time)):
            n = max(1, int(round(duration / self.dt)))
            position = (self.carried(phase, n)[0] if phase == "lift"
                        else np.broadcast_to(self.grasp_world[:, :3, 3], (n, 2, 3)))
            for i in range(n):
                self.data.mocap_pos[self.mocap] = position[i]
                if not self.step(LOAD):
                    return False
                if self.table is not None:
                    self._note_support(self.table)
                    if self.slipped(after_close, self.table, t_load):
                        return None
        return True

    def ramp(self, after_close: NDArray[np.float64], t_load: float) -> float | None:
        """The slow load ramp from 1 to ramp_max weights, held at the label's load k for dwell_time on the
        way; k_sim, the load when the grasp let go (k: while held at k; ramp_max: never), or None on a
        sim error."""
        cfg = self.cfg
        self.hold_at(self.carrier.at("hold", 0.0) @ self.grasp_world)  # at the top of the lift
        n_dwell = int(round(cfg.dwell_time / self.dt))
        loads = [ramp_multiple((i + 1) * self.dt, cfg.ramp_time, cfg.ramp_max)
                 for i in range(max(1, int(round(cfg.ramp_time / self.dt))))]
        at_k = next((i for i, load in enumerate(loads) if load >= self.load_factor), None)
        if at_k is not None:  # the pause at k, before the ramp passes it (none where the ramp stops short of k)
            loads[at_k:at_k] = [self.load_factor] * n_dwell
        for load in loads:
            self.set_load(load)
            if not self.step(RAMP):
                return None
            if self.table is None:
                continue
            if self.multiple <= self.load_factor:
                self._note_support(self.table)
            if self.slipped(after_close, self.table, t_load):
                return self.multiple
        return float(cfg.ramp_max)

    def shake_and_hold(self) -> tuple[bool, float, float, bool]:
        """Back to the label's load, then the shake and the hold: (no sim error, the largest slip
        translation and rotation since the shake began, came through without letting go)."""
        cfg = self.cfg
        self.hold_at(self.carrier.at("hold", 0.0) @ self.grasp_world)  # at the top of the lift
        start = self.multiple
        n_unload = max(1, int(round(UNLOAD_TIME / self.dt)))
        for i in range(n_unload):
            self.set_load(start * (self.load_factor / start) ** ((i + 1) / n_unload))
            if not self.step(SHAKE):
                return False, np.nan, np.nan, False
        ref = self.object_in_bases()
        worst = [0.0, 0.0]
        through = True
        com_prev = self.data.xipos[self.index.object_body].copy()
        vel_prev: NDArray[np.float64] | None = None
        schedule = (("shake", self.carrier.shake_duration, SHAKE), ("hold", cfg.hold_time, HOLD))
        for phase, duration, phase_id in schedule:
            n = max(1, int(round(duration / self.dt)))
            position, turned = self.carried(phase, n)
            orientation = turned if phase == "shake" else None
            for i in range(n):
                self.data.mocap_pos[self.mocap] = position[i]
                if orientation is not None:
                    self.data.mocap_quat[self.mocap] = orientation[i]
                if not self.step(phase_id):
                    return False, np.nan, np.nan, False
                if self.table is None:
                    continue
                com = self.data.xipos[self.index.object_body].copy()
                vel = (com - com_prev) / (CHECK_EVERY * self.dt)
                if vel_prev is not None:
                    acc = float(np.linalg.norm(vel - vel_prev)) / (CHECK_EVERY * self.dt)
                    self.watch.peak_acceleration = max(self.watch.peak_acceleration, acc)
                    self.watch.accelerations += 1
                com_prev, vel_prev = com, vel
                translation, rotation = self.gripper_slips(ref)
                worst = [max(worst[0], float(translation.max())), max(worst[1], rotation)]
                if let_go(translation, rotation, self.table.pads_touching().reshape(2, 2), cfg):
                    through = False
                    break  # let go in the shake: nothing more to learn
            if not through:
                break
        return True, worst[0], worst[1], through

    def _note_support(self, table: ContactTable) -> None:
        """The share of the current load that support contacts carry, averaged up to the label's load."""
        if self.multiple > 0:
            self.watch.support_sum += table.support_force(UP) / (self.multiple * self.weight)
            self.watch.support_n += 1

    def trajectory(self) -> Trajectory | None:
        f = self.frames
        if not (self.record and f["time"]):
            return None
        return Trajectory(
            time=np.asarray(f["time"]), object_pose=np.asarray(f["obj"]), base_pose=np.asarray(f["base"]),
            fingers=np.asarray(f["fing"]), contact_count=np.asarray(f["cnt"], dtype=np.int64),
            contact_pos=np.asarray(f["cpos"]), contact_force=np.asarray(f["cfrc"]),
            phase=np.asarray(f["phase"], dtype=np.int8), contact_part=np.asarray(f["part"], dtype=np.int8),
            squeeze_force=np.asarray(f["squeeze"]), load=np.asarray(f["load"], dtype=np.float64))


def run_trial(model: mujoco.MjModel, index: SceneIndex, grasps: Grasps, world_T_object: NDArray[np.float64],
              gripper: GripperGeometry, cfg: SimConfig, record: bool = False, g: float = 9.81,
              contacts: NDArray[np.float64] | None = None, load_factor: float | None = None,
              patches: NDArray[np.float64] | None = None, *, opening_margin: float) -> TrialResult:
    """Simulate one pair: grasps (2, 17) in the object frame; the object starts at world_T_object,
    each gripper open at width + opening_margin (gripper.opening_margin).

    The model must come from `build_scene` with the same gripper. `load_factor` is the label's load
    k in weights (default `cfg.gravity_scale`), `g` gravity's magnitude. `contacts` (4, 3): the
    pair's analytic contact points in the object frame (`/pairs/contacts` order), where slip is
    measured and about which each gripper closes centred; without them the jaw endpoints stand in.
    `patches` (4, V, 3): the jaws' analytic contact patches, for pad_patch_distance.

    MuJoCo's warning messages are captured for the trial (not printed or logged to a file) and
    become the error text of a sim error.
    """
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: messages.append(" ".join(str(text).split())))
    try:
        trial = _Trial(model, index, grasps, world_T_object, gripper, cfg, record, g, contacts,
                       cfg.gravity_scale if load_factor is None else load_factor, patches, opening_margin)
        result = _run_phases(trial)
    finally:
        mujoco.set_mju_user_warning(previous)
        model.opt.gravity[:] = 0.0
    if result.outcome == SIM_ERROR and messages:
        result = replace(result, error=f"{result.error}: {messages[0]}")
    return result


def _run_phases(trial: _Trial) -> TrialResult:
    """approach, close, load, ramp, shake and hold, then the measures and their outcome."""
    ok = trial.approach()
    ref_close = trial.object_pose()
    approach_motion = points_motion(trial.world_T_object, ref_close, trial.points)
    t_close = trial.data.time
    ok = ok and trial.close()
    close_penetration = trial.watch.peak_penetration
    close_duration = trial.data.time - t_close
    now_close = trial.object_pose()
    slip_close = (points_motion(ref_close, now_close, trial.points), relative_motion(ref_close, now_close)[1])
    close_load_turn = direction_turn(ref_close, now_close, -UP)  # the load's direction, in the object frame
    squeezed = trial.squeezed_contacts() if ok else {}
    pad_patch_distance = np.asarray(squeezed.get("pad_patch_distance", np.full(4, np.nan)))
    closing = TrialMeasures(load_multiple=trial.load_factor, k_sim=np.nan, slip_close_translation=slip_close[0],
                            slip_close_rotation=slip_close[1], close_load_turn=close_load_turn,
                            pad_patch_distance=pad_patch_distance)
    # pushed or displaced: the closing decided the outcome, and the pads hold another grasp than the one
    # labelled; without neighbours to knock, the shake would decide nothing and measure that other grasp
    n_nb = trial.reader.n_neighbours
    shake_decides = bool(n_nb) or not (is_pushed(closing, trial.cfg) or is_displaced(closing, trial.cfg))
    after_close = trial.object_in_bases()
    trial.watch.peak_penetration = 0.0
    k_sim = np.nan
    shake = (np.nan, np.nan, np.nan)  # slip translation, rotation, shake_held
    t_load = trial.data.time
    if ok:
        loaded = trial.load(after_close)
        ok = loaded is not False
        if loaded is None:
            k_sim = 0.0  # let go under its bare weight, before the ramp
        elif ok:
            ramp = trial.ramp(after_close, t_load)
            ok = ramp is not None
            k_sim = np.nan if ramp is None else ramp
    if ok and k_sim > trial.load_factor and shake_decides:  # held k through the dwell
        ok, slip_t, slip_r, through = trial.shake_and_hold()
        shake = (slip_t, slip_r, float(through)) if ok else shake
    final = trial.slip_from(after_close) if ok else (np.nan, np.nan)
    w = trial.watch
    support = w.support_sum / w.support_n if w.support_n else np.nan
    measures = replace(
        closing, k_sim=k_sim if ok else np.nan, error=trial.error if not ok else "", support_fraction=support,
        knock_translation=w.knock_translation if n_nb else np.nan, knock_rotation=w.knock_rotation if n_nb else np.nan)
    if not ok and not measures.error:
        measures = replace(measures, error="the trial stopped")
    return TrialResult(
        outcome=classify(measures, trial.cfg),
        slip_close_translation=slip_close[0], slip_close_rotation=slip_close[1],
        slip_shake_translation=shake[0], slip_shake_rotation=shake[1],
        final_slip_translation=float(final[0]), final_slip_rotation=float(final[1]),
        time_contact_lost=float(w.time_contact_lost), peak_penetration=w.peak_penetration if ok else np.nan,
        sim_time=float(trial.data.time), error=measures.error, trajectory=trial.trajectory(),
        close_penetration=close_penetration,
        squeeze_penetration=float(squeezed.get("squeeze_penetration", np.nan)),
        pad_contact_distance=np.asarray(squeezed.get("pad_contact_distance", np.full(4, np.nan))),
        peak_acceleration=w.peak_acceleration if w.accelerations else np.nan, support_fraction=support,
        close_time=close_duration, approach_motion=approach_motion,
        pad_contact_centroid=np.asarray(squeezed.get("pad_contact_centroid", np.full((4, 3), np.nan))),
        centre_shift=trial.centre_shift, pad_patch_distance=measures.pad_patch_distance,
        knock_translation=measures.knock_translation, knock_rotation=measures.knock_rotation,
        neighbour_motion=w.neighbour_motion if n_nb else np.nan, k_sim=measures.k_sim, shake_held=shake[2],
        close_load_turn=close_load_turn)
