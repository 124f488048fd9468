"""The compiled half of a trial's check step: the object-gripper contacts, and the slip in each gripper.

A check step runs every few simulator steps, on MuJoCo's arrays as they stand; done in numpy it
costs as much as the steps between checks (dozens of small array operations on about 15 contacts),
so these two loops are compiled (numba, cached like the analytic kernels). `ContactReader.read` and
`_Trial.slip_from` are their callers and say what they mean.
"""

from __future__ import annotations

import mujoco
import numpy as np

from simgrasp.fileio.jit import njit

PAD_FACE_COS = 0.5  # a finger contact is a pad contact when its normal is within 60° of the closing direction
LEFT_SUPPORT, RIGHT_SUPPORT = 4, 5  # the part of a support contact of the left / right gripper
OBJECT, LEFT, RIGHT = 1, 2, 3  # a geom's owner: the object, the left or the right gripper (0: anything else)


@njit(cache=True, nogil=True)
def object_gripper_contacts(geom, frame, pos, dist, efc_address, dim, efc_force, xmat, base_bodies,
                            owner, pad_of, part, force, world_pos, depth):  # type: ignore[no-untyped-def]
    """The contacts (of MuJoCo's `ncon`) between the object and a gripper, written to the first C rows
    of the outputs; returns C.

    geom (n, 2), frame (n, 9), pos (n, 3), dist (n,), efc_address (n,), dim (n,): MuJoCo's contact
    arrays; efc_force (nefc,); xmat (nbody, 9); base_bodies (2,) the left and right base bodies;
    owner (ngeom,) OBJECT, LEFT, RIGHT or 0; pad_of (ngeom,) a finger box's pad 0-3 ([side, finger]
    row-major), else −1. Outputs, each at least n rows: part (int8) the pad 0-3 where the gripper geom
    is a pad box and the normal (gripper to object) is within 60° of that finger's closing direction
    (finger_1 sits at −y of its base and closes along +y), else the gripper's support part; force
    (3,) the contact's force on the object, world frame (the elliptic cone's normal and two tangential
    rows of efc_force through the contact frame; zero without rows); world_pos (3,); depth, the
    penetration (−dist)."""
    count = 0
    for c in range(geom.shape[0]):
        a_owner = owner[geom[c, 0]]
        b_owner = owner[geom[c, 1]]
        if a_owner == OBJECT and b_owner >= LEFT:
            other, sign = geom[c, 1], -1.0  # the normal points a -> b: out of the object
        elif b_owner == OBJECT and a_owner >= LEFT:
            other, sign = geom[c, 0], 1.0
        else:
            continue
        kind = LEFT_SUPPORT if owner[other] == LEFT else RIGHT_SUPPORT
        pad = pad_of[other]
        if pad >= 0:
            side = pad // 2
            along = 1.0 if pad % 2 == 0 else -1.0
            b = base_bodies[side]
            facing = 0.0
            for i in range(3):  # the normal into the object · the finger's closing direction (its base's ±y)
                facing += sign * frame[c, i] * along * xmat[b, 3 * i + 1]
            if facing >= PAD_FACE_COS:
                kind = pad
        part[count] = kind
        local0 = 0.0
        local1 = 0.0
        local2 = 0.0
        address = efc_address[c]
        if address >= 0:
            local0 = efc_force[address]
            if dim[c] > 1:
                local1 = efc_force[address + 1]
            if dim[c] > 2:
                local2 = efc_force[address + 2]
        for i in range(3):  # frameᵀ f: its rows are the normal and the two tangents
            force[count, i] = sign * (frame[c, i] * local0 + frame[c, 3 + i] * local1 + frame[c, 6 + i] * local2)
            world_pos[count, i] = pos[c, i]
        depth[count] = -dist[c]
        count += 1
    return count


@njit(cache=True, nogil=True)
def slip_since(xmat, xpos, base_bodies, object_body, points, ref):  # type: ignore[no-untyped-def]
    """(translation (2,), rotation): per gripper, the largest motion (m) of its points (2, P, 3) (object
    frame) in its own frame, and the largest rotation (rad) of the object in a gripper's frame, since
    `ref` (2, 4, 4) base_T_object; xmat (nbody, 9) and xpos (nbody, 3) MuJoCo's body poses."""
    worst_t = np.zeros(2)
    min_cos = 1.0
    o = object_body
    for k in range(2):
        b = base_bodies[k]
        R = np.empty((3, 3))  # base_R_object now: world_R_baseᵀ world_R_object
        t = np.empty(3)
        for i in range(3):
            t[i] = 0.0
            for j in range(3):
                s = 0.0
                for m in range(3):
                    s += xmat[b, 3 * m + i] * xmat[o, 3 * m + j]
                R[i, j] = s
                t[i] += xmat[b, 3 * j + i] * (xpos[o, j] - xpos[b, j])
        trace = 0.0
        for i in range(3):
            for j in range(3):
                trace += ref[k, i, j] * R[i, j]
        min_cos = min(min_cos, 0.5 * (trace - 1.0))
        for p in range(points.shape[1]):
            moved2 = 0.0
            for i in range(3):
                d = t[i] - ref[k, i, 3]
                for j in range(3):
                    d += (R[i, j] - ref[k, i, j]) * points[k, p, j]
                moved2 += d * d
            worst_t[k] = max(worst_t[k], moved2)
    return np.sqrt(worst_t), np.arccos(max(-1.0, min_cos))


WARM_UP_SCENE = """<mujoco><option cone="elliptic"/><worldbody><geom type="plane" size="1 1 0.1"/>
<body pos="0 0 0.049"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body></worldbody></mujoco>"""


def warm_up() -> None:
    """Compile both kernels for the argument types a trial gives them, on MuJoCo's own arrays of a box
    resting on a plane: its contact arrays are strided views, except with a single contact, which
    numpy flags contiguous (numba then compiles a second version of object_gripper_contacts)."""
    model = mujoco.MjModel.from_xml_string(WARM_UP_SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    c, bodies = data.contact, np.array([0, 1], dtype=np.int64)
    owner, pad_of = np.zeros(model.ngeom, dtype=np.int8), np.full(model.ngeom, -1, dtype=np.int8)
    for n in (data.ncon, 1):
        object_gripper_contacts(c.geom[:n], c.frame[:n], c.pos[:n], c.dist[:n], c.efc_address[:n], c.dim[:n],
                                data.efc_force, data.xmat, bodies, owner, pad_of, np.empty(n, np.int8),
                                np.empty((n, 3)), np.empty((n, 3)), np.empty(n))
    slip_since(data.xmat, data.xpos, bodies, 1, np.zeros((2, 3, 3)), np.zeros((2, 4, 4)))
