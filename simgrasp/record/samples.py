"""What a recording shows, computed once from the trial's samples, so that every sink shows the same.

Frames (names shared by both sinks): ``world`` (the simulation world: the object frame turned so
that the object's gravity is −z), ``object``, and for each side ``left``/``right``: ``<side>/base``
(the MuJoCo base body: the palm's back face, grasp axes) and ``<side>/finger_1``, ``<side>/finger_2``
(the base frame slid along ∓y by the finger's joint position q, so that a finger's box, placed as
`simgrasp.gripper.placement` places it for a closed gripper, sits where the simulator has it).
Poses are [x y z qw qx qy qz], as the trial's `Trajectory` stores them.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.fileio.schema import parse_code_table
from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.placement import (
    FINGER_1,
    FINGER_2,
    PALM,
    GripperParts,
    gripper_parts,
    object_T_base,
)
from simgrasp.sim.decomposition import ConvexParts
from simgrasp.sim.outcomes import PHASE_NAMES as TRIAL_PHASES
from simgrasp.sim.scene import SIDES
from simgrasp.sim.trial import TrialResult

# Trajectory.phase ids, as simgrasp.sim.trial numbers its phases; an id not listed is shown as "phase N"
PHASE_NAMES = dict(enumerate(TRIAL_PHASES))
FINGERS = ("finger_1", "finger_2")
OBJECT_COLOR = (0.85, 0.62, 0.32, 1.0)
HULL_COLOR = (0.3, 0.6, 0.9, 0.35)
FORCE_SCALE = 0.001  # m per N: force arrows are drawn 1 mm long per newton
NORMAL_LENGTH = 0.02  # m, analytic normals
GRIPPER_COLORS = {"left": (0.35, 0.38, 0.45, 1.0), "right": (0.45, 0.35, 0.38, 1.0)}


def phase_name(phase: int) -> str:
    return PHASE_NAMES.get(int(phase), f"phase {int(phase)}")


def parse_codes(table: str) -> dict[int, str]:
    """A code table as the dataset stores it ("-1 not run, 0 dropped, 1 held, 2 sim error") as {code: name}
    ({} where it cannot be read; simgrasp.fileio.schema.parse_code_table)."""
    return parse_code_table(table) or {}


def code_key(name: str) -> str:
    """An outcome name as a command-line word: "sim error" -> "sim_error"."""
    return re.sub(r"[\s\-]+", "_", name.strip().lower())


def outcome_name(codes: dict[int, str], code: int) -> str:
    return codes.get(int(code), f"outcome {int(code)}")


def frame_names() -> tuple[str, ...]:
    """Every moving frame of a trial, in the order of TrialSamples.poses."""
    return ("object",) + tuple(f"{side}/{part}" for side in SIDES for part in ("base",) + FINGERS)


@dataclass(frozen=True)
class Part:
    """A triangle mesh in a named frame: vertices (V, 3) in that frame, faces (F, 3), colour RGBA in [0, 1]."""

    frame: str
    name: str
    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    color: tuple[float, float, float, float]


def object_parts(mesh: trimesh.Trimesh, hulls: ConvexParts | None, frame: str = "object") -> list[Part]:
    """The object's mesh and, as a second entity, its CoACD hulls (what the simulator collides with)."""
    parts = [Part(frame, "mesh", np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64), OBJECT_COLOR)]
    if hulls is not None:
        for k, (v, f) in enumerate(zip(hulls.vertices, hulls.faces)):
            parts.append(Part(frame, f"hulls/hull_{k}", np.asarray(v, float), np.asarray(f, np.int64), HULL_COLOR))
    return parts


def _box(centre: NDArray[np.float64], rotation: NDArray[np.float64], half: NDArray[np.float64]) -> trimesh.Trimesh:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = centre
    return trimesh.creation.box(extents=2.0 * half, transform=T)


def _capsule(ends: NDArray[np.float64], radius: float) -> trimesh.Trimesh:
    axis = ends[1] - ends[0]
    length = float(np.linalg.norm(axis))
    capsule = trimesh.creation.capsule(height=length, radius=radius, count=[12, 12])  # along z, centred
    T = np.eye(4)
    if length > 0:
        T[:3, :3] = Rotation.align_vectors([axis / length], [[0.0, 0.0, 1.0]])[0].as_matrix()
    T[:3, 3] = 0.5 * (ends[0] + ends[1])
    return capsule.apply_transform(T)


def gripper_meshes(parts: GripperParts, k: int) -> dict[str, trimesh.Trimesh]:
    """Gripper k's parts (placement's boxes and wrist capsule) as triangle meshes, in parts' frame."""
    b = parts.boxes
    out = {name: _box(b.centre[k, i], b.rotation[k, i], b.half[k, i])
           for name, i in (("finger_1", FINGER_1), ("finger_2", FINGER_2), ("palm", PALM))}
    out["wrist"] = _capsule(parts.wrist.ends[k], float(parts.wrist.radius[k]))
    return out


def _mesh_part(frame: str, name: str, mesh: trimesh.Trimesh, color: tuple[float, float, float, float]) -> Part:
    return Part(frame, name, np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64), color)


def gripper_body_parts(gripper: GripperGeometry) -> list[Part]:
    """Both grippers' meshes in their moving frames (<side>/base for palm and wrist, <side>/finger_k).

    They are placement's parts for a gripper at its base frame with the fingers closed (opening 0):
    sliding finger k's frame by its joint position q then puts its box where placement (and the
    MJCF) put it for an opening of 2q.
    """
    row = np.zeros(17)
    row[3] = gripper.fingers.length + gripper.palm.depth  # depth that puts the base at the grasp origin
    row[4:13] = np.eye(3).reshape(9)
    grasp = Grasps(row[None])
    assert np.allclose(object_T_base(grasp, gripper)[0], np.eye(4))
    local = gripper_meshes(gripper_parts(grasp, gripper, 0.0), 0)
    out = []
    for side in SIDES:
        color = GRIPPER_COLORS[side]
        for name, mesh in local.items():
            frame = f"{side}/{name}" if name in FINGERS else f"{side}/base"
            out.append(_mesh_part(frame, name if name not in FINGERS else "pad", mesh, color))
    return out


def grasped_gripper_parts(grasps: Grasps, gripper: GripperGeometry, frame: str = "object") -> list[Part]:
    """Both grippers at their grasps, fingers at the grasp width (placement, margin 0), in the object frame."""
    parts = gripper_parts(grasps, gripper, 0.0)
    out = []
    for k, side in enumerate(SIDES):
        for name, mesh in gripper_meshes(parts, k).items():
            out.append(_mesh_part(frame, f"{side}/{name}", mesh, GRIPPER_COLORS[side]))
    return out


@dataclass(frozen=True)
class Analytic:
    """The pair's analytic verdict, object frame: contacts, inward normals, optimal forces (4, 3)."""

    contacts: NDArray[np.float64]
    normals: NDArray[np.float64]
    forces: NDArray[np.float64]
    loss: float
    passed: bool
    quality: float  # k*

    def meta(self) -> dict[str, str]:
        return {"analytic_loss": f"{self.loss:.6g}", "analytic_passed": str(bool(self.passed)).lower(),
                "analytic_k_star": f"{self.quality:.6g}"}


def _compose(world_T_a: NDArray[np.float64], a_offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses (T, 7) of frames at `a_offset` (T, 3) in frames world_T_a (T, 7), same rotation."""
    rot = Rotation.from_quat(world_T_a[:, [4, 5, 6, 3]])
    out = world_T_a.copy()
    out[:, :3] = world_T_a[:, :3] + rot.apply(a_offset)
    return out


def _slip(object_pose: NDArray[np.float64], base_pose: NDArray[np.float64], ref: int
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The object's motion relative to the grippers' mid-frame since sample `ref`, as the trial measures
    it (mean base position, turned by the mean of the bases' rotations since the reference)."""
    n = len(object_pose)
    obj_R = Rotation.from_quat(object_pose[:, [4, 5, 6, 3]])
    delta = np.zeros((n, 4))
    for k in range(2):
        Rk = Rotation.from_quat(base_pose[:, k][:, [4, 5, 6, 3]])
        q = (Rk * Rk[ref].inv()).as_quat()
        if k:
            q[np.sum(q * delta, axis=1) < 0] *= -1
        delta += q
    mid_R = Rotation.from_quat(delta)
    mid_p = 0.5 * (base_pose[:, 0, :3] + base_pose[:, 1, :3])
    rel_p = mid_R.inv().apply(object_pose[:, :3] - mid_p)
    rel_R = mid_R.inv() * obj_R
    translation = np.linalg.norm(rel_p - rel_p[ref], axis=1)
    rotation = (rel_R[ref].inv() * rel_R).magnitude()
    translation[:ref] = 0.0
    rotation[:ref] = 0.0
    return translation, rotation


@dataclass(frozen=True)
class TrialSamples:
    """One trial as both sinks write it. T samples; C the padded contact slots.

    time (T,) s; poses (T, F, 7) world_T_frame for `frames`; phase (T,); contact_count (T,),
    contact_pos and contact_force (T, C, 3) world frame (force on the object); figures: per-sample
    scalars (T,) by name; meta: strings for the files' metadata; raw: the Trajectory's own arrays.
    """

    pair: int
    outcome: str
    time: NDArray[np.float64]
    frames: tuple[str, ...]
    poses: NDArray[np.float64]
    phase: NDArray[np.int64]
    contact_count: NDArray[np.int64]
    contact_pos: NDArray[np.float64]
    contact_force: NDArray[np.float64]
    figures: dict[str, NDArray[np.float64]]
    analytic: Analytic | None
    meta: dict[str, str] = field(default_factory=dict)
    raw: dict[str, NDArray] = field(default_factory=dict)  # every Trajectory field, as sampled

    def pose(self, frame: str) -> NDArray[np.float64]:
        """(T, 7) world_T_frame."""
        return self.poses[:, self.frames.index(frame)]

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0]) if len(self.time) else 0.0

    def phase_changes(self) -> list[tuple[int, str]]:
        """(sample, phase name) where each phase starts."""
        starts = np.flatnonzero(np.r_[True, self.phase[1:] != self.phase[:-1]]) if len(self.phase) else []
        return [(int(i), phase_name(self.phase[i])) for i in starts]


def trial_samples(pair: int, result: TrialResult, outcome: str, analytic: Analytic | None,
                  meta: dict[str, str] | None = None) -> TrialSamples:
    """The samples of a recorded trial (result.trajectory), with the figures derived from them."""
    tr = result.trajectory
    if tr is None:
        raise ValueError(f"pair {pair}: the trial kept no trajectory")
    obj = np.asarray(tr.object_pose, float)
    base = np.asarray(tr.base_pose, float)  # (T, 2, 7)
    fingers = np.asarray(tr.fingers, float)  # (T, 2, 2) joint positions [side, finger]
    phase = np.asarray(tr.phase, np.int64)
    n = len(obj)
    poses = [obj]
    for k in range(len(SIDES)):
        poses.append(base[:, k])
        for f, sign in ((0, -1.0), (1, 1.0)):  # finger_1 slides along −y, finger_2 along +y
            offset = np.zeros((n, 3))
            offset[:, 1] = sign * fingers[:, k, f]
            poses.append(_compose(base[:, k], offset))
    loaded = np.flatnonzero(phase >= 2)  # the reference: the first sample after closing, as the trial's
    ref = int(loaded[0]) if loaded.size else n - 1
    slip_t, slip_r = _slip(obj, base, ref)
    count = np.asarray(tr.contact_count, np.int64)
    force = np.asarray(tr.contact_force, float)
    figures = {
        "phase": phase.astype(float),
        "slip_translation": slip_t,
        "slip_rotation": slip_r,
        "finger_opening_left": fingers[:, 0].sum(axis=1),
        "finger_opening_right": fingers[:, 1].sum(axis=1),
        "pad_force": np.linalg.norm(force, axis=2).sum(axis=1),
        "lift_force": force[:, :, 2].sum(axis=1),
        "contact_count": count.astype(float),
    }
    if tr.load is not None:
        figures["load"] = np.asarray(tr.load, float)  # weights: 1 in the load phase, then the ramp
    info = {"pair": str(pair), "outcome": outcome, "outcome_code": str(int(result.outcome))}
    if analytic is not None:
        info.update(analytic.meta())
    for name, value in vars(result).items():
        if isinstance(value, (int, float)) and not isinstance(value, bool) and name != "outcome":
            info[name] = f"{float(value):.6g}"
    if result.error:
        info["error"] = result.error
    info.update(meta or {})
    return TrialSamples(pair, outcome, np.asarray(tr.time, float), frame_names(), np.stack(poses, axis=1), phase,
                        count, np.asarray(tr.contact_pos, float), force, figures, analytic, info,
                        {f.name: np.asarray(getattr(tr, f.name)) for f in dataclasses.fields(tr)})


@dataclass(frozen=True)
class Verdict:
    """The analytic verdict of one pair as a static scene, in the object frame, placed in the world
    by world_T_object (4, 4), gravity along world −z as in the simulator."""

    pair: int
    analytic: Analytic
    meta: dict[str, str]
    world_T_object: NDArray[np.float64]

    @property
    def label(self) -> str:
        return "passed" if self.analytic.passed else "failed"

    def text(self) -> str:
        a = self.analytic
        return f"pair {self.pair}: {self.label}, loss {a.loss:.3g}, k* {a.quality:.3g}"
