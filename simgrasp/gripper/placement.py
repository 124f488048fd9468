"""Where the gripper's parts are for a grasp row: one convention for collision checks, simulation and recordings.

All positions below are in the grasp frame (origin t, axes the columns of R: x approach, y closing,
z = x × y), for a grasp of depth d that the gripper will close from the opening
``w_o = min(width + opening_margin, max_opening)``:

| part | centre | half extents / segment |
|---|---|---|
| finger 1 (jaw 1, −y side) | (d − L_f/2, −(w_o/2 + T/2), 0) | (L_f/2, T/2, H_f/2) |
| finger 2 (jaw 2, +y side) | (d − L_f/2, +(w_o/2 + T/2), 0) | (L_f/2, T/2, H_f/2) |
| palm | (d − L_f − P_d/2, 0, 0) | (P_d/2, P_w/2, P_h/2) |
| wrist capsule, radius r | segment (d − L_f − P_d − r, 0, 0) → (d − L_f − P_d − L_w + r, 0, 0) | |
| closing region (between the fingers) | (d − L_f/2, 0, 0) | (L_f/2, w_o/2, H_f/2) |

with L_f, T, H_f the finger length, thickness and height, P_w, P_d, P_h the palm width, depth and
height, L_w the wrist proxy's overall length (caps included). So the fingertips lie in the plane
x = d, the finger inner faces at y = ±w_o/2, the palm's front face at x = d − L_f and the wrist
proxy fills x ∈ [d − L_f − P_d − L_w, d − L_f − P_d].

The MuJoCo model's ``base`` body sits at the palm's back face, (d − L_f − P_d, 0, 0), with the grasp
axes (`object_T_base`); each finger's slide joint is at q = w_o/2 (`finger_joint_positions`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import GripperGeometry

FINGER_1, FINGER_2, PALM = 0, 1, 2  # box order in GripperParts.boxes
PART_NAMES = ("finger_1", "finger_2", "palm", "wrist")  # parts in collision reports; wrist is the capsule


@dataclass(frozen=True)
class Boxes:
    """Oriented boxes. centre (..., 3), rotation (..., 3, 3) frame_R_box, half (..., 3) half extents."""

    centre: NDArray[np.float64]
    rotation: NDArray[np.float64]
    half: NDArray[np.float64]

    def take(self, rows: NDArray[np.int_]) -> "Boxes":
        """The boxes of the given leading-axis rows."""
        return Boxes(self.centre[rows], self.rotation[rows], self.half[rows])

    def reshape(self, *lead: int) -> "Boxes":
        return Boxes(self.centre.reshape(*lead, 3), self.rotation.reshape(*lead, 3, 3), self.half.reshape(*lead, 3))

    def transformed(self, a_T_b: NDArray[np.float64]) -> "Boxes":
        """Boxes given in frame b, in frame a. a_T_b (4, 4)."""
        rot = a_T_b[:3, :3]
        return Boxes(self.centre @ rot.T + a_T_b[:3, 3], np.einsum("ij,...jk->...ik", rot, self.rotation), self.half)

    def frame_T_box(self) -> NDArray[np.float64]:
        """(..., 4, 4) pose of each box."""
        out = np.zeros(self.centre.shape[:-1] + (4, 4))
        out[..., :3, :3] = self.rotation
        out[..., :3, 3] = self.centre
        out[..., 3, 3] = 1.0
        return out


@dataclass(frozen=True)
class Capsules:
    """Capsules: segment ends (..., 2, 3) and radius (...,)."""

    ends: NDArray[np.float64]
    radius: NDArray[np.float64]

    def take(self, rows: NDArray[np.int_]) -> "Capsules":
        return Capsules(self.ends[rows], self.radius[rows])

    def reshape(self, *lead: int) -> "Capsules":
        return Capsules(self.ends.reshape(*lead, 2, 3), self.radius.reshape(*lead))

    def transformed(self, a_T_b: NDArray[np.float64]) -> "Capsules":
        return Capsules(self.ends @ a_T_b[:3, :3].T + a_T_b[:3, 3], self.radius)


@dataclass(frozen=True)
class GripperParts:
    """The collision parts of N grippers in the object frame.

    boxes: (N, 3) boxes, in the order finger 1, finger 2, palm (FINGER_1, FINGER_2, PALM).
    wrist: (N,) capsules, the wrist/arm proxy.
    """

    boxes: Boxes
    wrist: Capsules

    def __len__(self) -> int:
        return int(self.boxes.centre.shape[0])

    def take(self, rows: NDArray[np.int_]) -> "GripperParts":
        """The grippers of the given grasp rows."""
        return GripperParts(self.boxes.take(rows), self.wrist.take(rows))

    def stacked(self, other: "GripperParts") -> "GripperParts":
        """These N grippers, then the other's K: rows 0..N-1 and N..N+K-1."""
        b, o = self.boxes, other.boxes
        return GripperParts(
            Boxes(np.concatenate([b.centre, o.centre]), np.concatenate([b.rotation, o.rotation]),
                  np.concatenate([b.half, o.half])),
            Capsules(np.concatenate([self.wrist.ends, other.wrist.ends]),
                     np.concatenate([self.wrist.radius, other.wrist.radius])))

    def object_T_boxes(self) -> NDArray[np.float64]:
        """(N, 3, 4, 4) poses of finger 1, finger 2 and the palm."""
        return self.boxes.frame_T_box()

    def backed_off(self, distance: float) -> "GripperParts":
        """The parts moved back along −x (each box's and the wrist's own approach axis) by `distance`."""
        x = self.boxes.rotation[:, :, :, 0]  # (N, 3, 3) approach axis per box
        boxes = Boxes(self.boxes.centre - distance * x, self.boxes.rotation, self.boxes.half)
        return GripperParts(boxes, Capsules(self.wrist.ends - distance * x[:, PALM, None], self.wrist.radius))

    def swept(self, distance: float) -> "GripperParts":
        """The volume the parts sweep while the gripper moves back along −x by `distance`.

        Each part translates along one of its own axes, so its swept volume is the same part
        stretched backward: a box grows by `distance` along −x, a capsule's back end moves back.
        This is the exact swept volume, not a sampling of it.
        """
        x = self.boxes.rotation[:, :, :, 0]  # (N, 3, 3) approach axis per box
        half = self.boxes.half.copy()
        half[:, :, 0] += 0.5 * distance
        boxes = Boxes(self.boxes.centre - 0.5 * distance * x, self.boxes.rotation, half)
        ends = self.wrist.ends.copy()
        ends[:, 1] -= distance * x[:, PALM]
        return GripperParts(boxes, Capsules(ends, self.wrist.radius))

    def eroded(self, depth: float) -> "GripperParts":
        """The parts shrunk by `depth` on every side (half extents and radius, floored at 0)."""
        boxes = Boxes(self.boxes.centre, self.boxes.rotation, np.maximum(self.boxes.half - depth, 0.0))
        return GripperParts(boxes, Capsules(self.wrist.ends, np.maximum(self.wrist.radius - depth, 0.0)))

    def transformed(self, a_T_object: NDArray[np.float64]) -> "GripperParts":
        """The same parts in another frame a. a_T_object (4, 4)."""
        return GripperParts(self.boxes.transformed(a_T_object), self.wrist.transformed(a_T_object))


def opening_widths(grasps: Grasps, gripper: GripperGeometry, margin: float) -> NDArray[np.float64]:
    """(N,) the opening each grasp closes from: width + margin, capped at the maximum opening."""
    return np.minimum(grasps.widths + margin, gripper.max_opening)


def _in_object(grasps: Grasps, local: NDArray[np.float64]) -> NDArray[np.float64]:
    """Grasp-frame points (N, K, 3) in the object frame."""
    return np.einsum("nij,nkj->nki", grasps.rotations, local) + grasps.translations[:, None, :]


def gripper_parts(grasps: Grasps, gripper: GripperGeometry, margin: float,
                  opening: NDArray[np.float64] | None = None) -> GripperParts:
    """Fingers, palm and wrist proxy of each grasp's gripper, opened to `opening_widths`.

    opening (N,): the finger gap to place them at instead, e.g. closed on the contacts.
    """
    n = len(grasps)
    f, p, w = gripper.fingers, gripper.palm, gripper.wrist
    d = grasps.depths
    half_open = 0.5 * (opening_widths(grasps, gripper, margin) if opening is None else np.asarray(opening))
    finger_x = d - 0.5 * f.length
    palm_back = d - f.length - p.depth
    local = np.zeros((n, 5, 3))
    local[:, 0] = np.stack([finger_x, -(half_open + 0.5 * f.thickness), np.zeros(n)], axis=1)
    local[:, 1] = np.stack([finger_x, half_open + 0.5 * f.thickness, np.zeros(n)], axis=1)
    local[:, 2, 0] = d - f.length - 0.5 * p.depth
    local[:, 3, 0] = palm_back - w.radius
    local[:, 4, 0] = palm_back - w.length + w.radius
    world = _in_object(grasps, local)
    half = np.empty((n, 3, 3))
    half[:, :2] = [0.5 * f.length, 0.5 * f.thickness, 0.5 * f.height]
    half[:, 2] = [0.5 * p.depth, 0.5 * p.width, 0.5 * p.height]
    rotation = np.repeat(grasps.rotations[:, None], 3, axis=1)
    boxes = Boxes(world[:, :3], rotation, half)
    wrist = Capsules(world[:, 3:5], np.full(n, w.radius))
    return GripperParts(boxes, wrist)


def closing_regions(grasps: Grasps, gripper: GripperGeometry, margin: float) -> Boxes:
    """(N,) boxes between the finger inner faces, over the fingers' length and height."""
    n = len(grasps)
    f = gripper.fingers
    local = np.zeros((n, 1, 3))
    local[:, 0, 0] = grasps.depths - 0.5 * f.length
    centre = _in_object(grasps, local)[:, 0]
    half = np.stack([np.full(n, 0.5 * f.length), 0.5 * opening_widths(grasps, gripper, margin),
                     np.full(n, 0.5 * f.height)], axis=1)
    return Boxes(centre, grasps.rotations.copy(), half)


def centre_shift(grasps: Grasps, jaw_points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) m: how far each gripper moves along its closing axis to close centred on its two jaw
    contacts jaw_points (N, 2, 3), object frame. Coupled fingers close symmetrically about the grasp
    centre, so a gripper centred on its contacts brings both jaws to the object together instead of
    one pushing it first; the simulated gripper closes from there (simgrasp.sim.trial), and so the
    collision checks test it there."""
    return np.einsum("ni,ni->n", np.asarray(jaw_points).mean(axis=1) - grasps.translations, grasps.closing)


def centred(grasps: Grasps, shift: NDArray[np.float64]) -> Grasps:
    """The grasps moved by shift (N,) m along their closing axes (`centre_shift`)."""
    rows = grasps.array.copy()
    rows[:, 13:16] += np.asarray(shift, dtype=np.float64)[:, None] * grasps.closing
    return Grasps(rows)


def object_T_base(grasps: Grasps, gripper: GripperGeometry) -> NDArray[np.float64]:
    """(N, 4, 4) pose of the MuJoCo model's base body (the palm's back face) for each grasp."""
    local = np.zeros((len(grasps), 1, 3))
    local[:, 0, 0] = grasps.depths - gripper.fingers.length - gripper.palm.depth
    out = np.zeros((len(grasps), 4, 4))
    out[:, :3, :3] = grasps.rotations
    out[:, :3, 3] = _in_object(grasps, local)[:, 0]
    out[:, 3, 3] = 1.0
    return out


def finger_joint_positions(grasps: Grasps, gripper: GripperGeometry, margin: float) -> NDArray[np.float64]:
    """(N,) each finger's slide-joint position in the MuJoCo model: half the opening."""
    return 0.5 * opening_widths(grasps, gripper, margin)
