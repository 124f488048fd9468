"""The contacts of one check step, read once from MuJoCo and shared by every check of that step.

A contact between the object and a gripper is a *pad contact* when it lies on a finger's jaw box
and its normal is within 60° of that finger's closing direction (the jaw face), and a *support
contact* otherwise (palm, wrist, fingertips, the fingers' outer faces).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from simgrasp.sim.scene import SceneIndex

PAD_FACE_COS = 0.5  # a finger contact is a pad contact when its normal is within 60° of the closing direction
LEFT_SUPPORT, RIGHT_SUPPORT = 4, 5  # ContactTable.part of a support contact of the left / right gripper


@dataclass(frozen=True)
class ContactTable:
    """Object–gripper contacts at one instant; C rows.

    part (C,) int8: 0-3 the pads (left finger_1, left finger_2, right finger_1, right finger_2), 4 a
    support contact of the left gripper, 5 of the right; force (C, 3): the force on the object, world
    frame (N); pos (C, 3): world frame (m); depth (C,): penetration (m, > 0 inside);
    neighbours_touched (n,): whether a gripper geom touches each neighbour (scene trials)."""

    part: NDArray[np.int8]
    force: NDArray[np.float64]
    pos: NDArray[np.float64]
    depth: NDArray[np.float64]
    neighbours_touched: NDArray[np.bool_]

    @property
    def deepest(self) -> float:
        return float(self.depth.max()) if len(self.depth) else 0.0

    def pads_touching(self) -> NDArray[np.bool_]:
        """(4,) whether each pad touches the object with its jaw face."""
        out = np.zeros(4, dtype=bool)
        out[self.part[self.part < 4]] = True
        return out

    def support_force(self, up: NDArray[np.float64]) -> float:
        """N, how much of the load support contacts carry: their net force on the object along `up` (3,),
        the unit vector against the load (gravity), or 0 where they pull it down.

        Only the component against the load counts: a curved object squeezed into a jaw's edge presses
        on the finger's side with the squeeze force (tens of newtons, across the load), which carries
        none of the weight; a palm the object rests on carries it along `up`."""
        if not len(self.part):
            return 0.0
        return max(0.0, float(self.force[self.part >= LEFT_SUPPORT].sum(axis=0) @ up))

    def pad_centroid(self, pad: int) -> NDArray[np.float64] | None:
        """(3,) world frame: the force-weighted centroid of one pad's contacts; None without any."""
        mine = self.part == pad
        if not mine.any():
            return None
        weight = np.maximum(np.linalg.norm(self.force[mine], axis=1), 1e-12)
        return (weight[:, None] * self.pos[mine]).sum(axis=0) / weight.sum()


class ContactReader:
    """Reads ContactTables from one model's data: which geom belongs to the object, which gripper,
    which pad and which neighbour is worked out once, at construction."""

    def __init__(self, model: mujoco.MjModel, index: SceneIndex) -> None:
        self.model = model
        self.index = index
        # which body each geom belongs to: 1 object, 2 left gripper, 3 right gripper, 0 anything else
        self.owner = np.zeros(model.ngeom, dtype=np.int8)
        self.owner[index.object_geoms] = 1
        self.owner[index.gripper_geoms[0]] = 2
        self.owner[index.gripper_geoms[1]] = 3
        self.pad_of = np.full(model.ngeom, -1, dtype=np.int8)  # geom -> pad 0..3 ([side, finger] row-major)
        self.pad_of[index.pad_geoms.reshape(-1)] = np.arange(4)
        self.neighbour_of = np.full(model.ngeom, -1, dtype=np.int64)
        for j, b in enumerate(index.neighbour_bodies):
            self.neighbour_of[model.geom_bodyid == b] = j
        self.n_neighbours = len(index.neighbour_bodies)
        self.base_bodies = np.asarray(index.base_body)  # (2,) the left and right base bodies
        self._force = np.zeros(6)

    def empty(self) -> ContactTable:
        return ContactTable(np.empty(0, np.int8), np.empty((0, 3)), np.empty((0, 3)), np.empty(0),
                            np.zeros(self.n_neighbours, dtype=bool))

    def read(self, data: mujoco.MjData) -> ContactTable:
        n = data.ncon
        if n == 0:
            return self.empty()
        geom = data.contact.geom[:n]
        o = self.owner[geom]
        touched = self._neighbours_touched(geom, o)
        a_obj = o[:, 0] == 1
        b_obj = o[:, 1] == 1
        sel = np.flatnonzero((a_obj & (o[:, 1] >= 2)) | (b_obj & (o[:, 0] >= 2)))
        if sel.size == 0:
            return ContactTable(np.empty(0, np.int8), np.empty((0, 3)), np.empty((0, 3)), np.empty(0), touched)
        frame = data.contact.frame[sel].reshape(-1, 3, 3)
        obj_is_b = b_obj[sel]
        other = np.where(obj_is_b, geom[sel, 0], geom[sel, 1])
        into_object = frame[:, 0, :] * np.where(obj_is_b, 1.0, -1.0)[:, None]  # normal, gripper -> object
        part = np.where(self.owner[other] == 2, LEFT_SUPPORT, RIGHT_SUPPORT).astype(np.int8)
        pad = self.pad_of[other]
        on_pad = np.flatnonzero(pad >= 0)
        if on_pad.size:
            side, finger = np.divmod(pad[on_pad].astype(np.int64), 2)
            y = data.xmat[self.base_bodies].reshape(2, 3, 3)[:, :, 1][side]  # (P, 3) each base's +y
            closing = np.where((finger == 0)[:, None], y, -y)  # finger_1 sits at −y and closes along +y
            facing = np.einsum("ij,ij->i", into_object[on_pad], closing) >= PAD_FACE_COS
            part[on_pad[facing]] = pad[on_pad[facing]]
        local = self._contact_frame_forces(data, sel)  # (C, 3) in each contact's frame, on geom b
        force = np.einsum("cji,cj->ci", frame, local)  # frameᵀ f: world frame, on geom b (the normal's side)
        force[~obj_is_b] *= -1.0
        return ContactTable(part, force, data.contact.pos[sel].copy(), -data.contact.dist[sel], touched)

    def _contact_frame_forces(self, data: mujoco.MjData, sel: NDArray[np.int64]) -> NDArray[np.float64]:
        """(C, 3) the normal and two tangential forces of contacts `sel`, in their contact frames, as
        mj_contactForce gives them: with elliptic cones (the trial scene's) its rows of efc_force, read
        here at once; zero for a contact that has no constraint rows (excluded, or beyond its margin)."""
        if self.model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            out = np.empty((sel.size, 3))
            for j, c in enumerate(sel):
                mujoco.mj_contactForce(self.model, data, int(c), self._force)
                out[j] = self._force[:3]
            return out
        address = data.contact.efc_address[sel]
        dim = data.contact.dim[sel]
        k = np.arange(3)
        rows = (address >= 0)[:, None] & (k[None, :] < np.minimum(dim, 3)[:, None])
        out = np.zeros((sel.size, 3))
        out[rows] = data.efc_force[(address[:, None] + k[None, :])[rows]]
        return out

    def _neighbours_touched(self, geom: NDArray[np.int64], o: NDArray[np.int8]) -> NDArray[np.bool_]:
        touched = np.zeros(self.n_neighbours, dtype=bool)
        if not self.n_neighbours:
            return touched
        nb = self.neighbour_of[geom]
        for a, b in ((0, 1), (1, 0)):
            hit = (nb[:, a] >= 0) & (o[:, b] >= 2)
            if hit.any():
                touched[nb[hit, a]] = True
        return touched
