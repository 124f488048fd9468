"""The contacts of one check step, read once from MuJoCo and shared by every check of that step.

A contact between the object and a gripper is a *pad contact* when it lies on a finger's jaw box
and its normal is within 60° of that finger's closing direction (the jaw face), and a *support
contact* otherwise (palm, wrist, fingertips, the fingers' outer faces). The loop over MuJoCo's
contacts is `simgrasp.sim.check_kernels.object_gripper_contacts` (compiled: in numpy it cost as much
as the steps between two checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from simgrasp.sim.check_kernels import LEFT, LEFT_SUPPORT, OBJECT, RIGHT, object_gripper_contacts
from simgrasp.sim.scene import SceneIndex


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
        # which body each geom belongs to: OBJECT, LEFT or RIGHT gripper, 0 anything else
        self.owner = np.zeros(model.ngeom, dtype=np.int8)
        self.owner[index.object_geoms] = OBJECT
        self.owner[index.gripper_geoms[0]] = LEFT
        self.owner[index.gripper_geoms[1]] = RIGHT
        self.pad_of = np.full(model.ngeom, -1, dtype=np.int8)  # geom -> pad 0..3 ([side, finger] row-major)
        self.pad_of[index.pad_geoms.reshape(-1)] = np.arange(4)
        self.neighbour_of = np.full(model.ngeom, -1, dtype=np.int64)
        for j, b in enumerate(index.neighbour_bodies):
            self.neighbour_of[model.geom_bodyid == b] = j
        self.n_neighbours = len(index.neighbour_bodies)
        self.base_bodies = np.asarray(index.base_body)  # (2,) the left and right base bodies
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:  # the forces are read as an elliptic cone's rows
            raise ValueError("ContactReader reads elliptic-cone contact forces; the model's cone is pyramidal")

    def empty(self) -> ContactTable:
        return ContactTable(np.empty(0, np.int8), np.empty((0, 3)), np.empty((0, 3)), np.empty(0),
                            np.zeros(self.n_neighbours, dtype=bool))

    def read(self, data: mujoco.MjData) -> ContactTable:
        n = data.ncon
        if n == 0:
            return self.empty()
        contact = data.contact
        part = np.empty(n, dtype=np.int8)
        force = np.empty((n, 3))
        pos = np.empty((n, 3))
        depth = np.empty(n)
        count = object_gripper_contacts(contact.geom, contact.frame, contact.pos, contact.dist, contact.efc_address,
                                        contact.dim, data.efc_force, data.xmat, self.base_bodies, self.owner,
                                        self.pad_of, part, force, pos, depth)
        touched = self._neighbours_touched(contact.geom)
        return ContactTable(part[:count], force[:count], pos[:count], depth[:count], touched)

    def _neighbours_touched(self, geom: NDArray[np.int32]) -> NDArray[np.bool_]:
        """(n,) whether a gripper geom touches each neighbour, from the contacts' geom pairs (ncon, 2)."""
        touched = np.zeros(self.n_neighbours, dtype=bool)
        if not self.n_neighbours:
            return touched
        o = self.owner[geom]
        nb = self.neighbour_of[geom]
        for a, b in ((0, 1), (1, 0)):
            hit = (nb[:, a] >= 0) & (o[:, b] >= LEFT)  # a neighbour against a gripper geom
            if hit.any():
                touched[nb[hit, a]] = True
        return touched
