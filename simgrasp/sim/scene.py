"""The MuJoCo scene for the dynamic double check, built with mujoco.MjSpec.

One model per object: a free body made of the object's CoACD hulls, carrying the object's real
mass, centre of mass and inertia (not the hulls' default density), and two instances of the
gripper MJCF attached as `left/` and `right/`. Each gripper base has a free joint welded to a
mocap body, so the trial moves the mocap bodies and the grippers follow; the grippers are
gravity-compensated, so only the object carries the (10 g) load.

Each gripper has coupled fingers (q2 = q1) and one squeeze actuator on the opening, whose force
range is ±F, the same F as the analytic force limit (`simgrasp.gripper.geometry.squeeze_force`).
Every gripper geom that can touch the object (pads, palm, wrist) has the object's friction μ and
the gripper's pad priority, so MuJoCo's contact mixing gives μ at every contact; cones are
elliptic and contacts use condim 3, the point-contact-with-friction model of the analytic check.
The same compiled model serves every pair of the object: a trial only sets the mocap poses and
the initial joint positions.

A composed scene's object may be simulated in its scene (`sim.scene_context: neighbours`): the
other objects of the scene are then free bodies of their own CoACD hulls, mass properties and μ,
placed at their settled poses (`Neighbour.world_T_object`; their free joints' qpos0), on the
table plane, the scene's table top.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import SimConfig
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.gripper.mjcf import mjcf_path
from simgrasp.sim.decomposition import ConvexParts

SIDES = ("left", "right")
CONDIM_POINT_CONTACT = 3


@dataclass(frozen=True)
class SimObject:
    """The object in its own frame: hulls, mass (kg), com (3,), inertia (3, 3) about the com, μ."""

    parts: ConvexParts
    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]
    friction: float


@dataclass(frozen=True)
class Neighbour:
    """Another object of the target's scene, at rest where the scene composer left it."""

    name: str
    obj: SimObject
    world_T_object: NDArray[np.float64]  # (4, 4) its settled pose in the trial's world frame


@dataclass(frozen=True)
class SceneContext:
    """The composed scene a target object belongs to (a scene object file's /scene group).

    table_T_object (k, 4, 4) maps each object's points into the table frame (z up, the top at z = 0);
    neighbours holds the k − 1 objects other than `target`, in scene order."""

    names: tuple[str, ...]
    target: int
    table_T_object: NDArray[np.float64]
    neighbours: tuple[SimObject, ...]

    def placed(self, world_T_target: NDArray[np.float64]) -> tuple[NDArray[np.float64], tuple[Neighbour, ...]]:
        """world_T_table (4, 4) and the neighbours at their poses in the world frame, for the target at
        world_T_target (its table_T_object moved to the trial's world)."""
        table_T_target = self.table_T_object[self.target]
        target_T_table = np.eye(4)
        target_T_table[:3, :3] = table_T_target[:3, :3].T
        target_T_table[:3, 3] = -table_T_target[:3, :3].T @ table_T_target[:3, 3]
        world_T_table = world_T_target @ target_T_table
        others = [i for i in range(len(self.names)) if i != self.target]
        return world_T_table, tuple(Neighbour(self.names[i], obj, world_T_table @ self.table_T_object[i])
                                    for i, obj in zip(others, self.neighbours))


@dataclass(frozen=True)
class SceneIndex:
    """Ids into the compiled model that a trial needs."""

    object_body: int
    object_qpos: int  # start of the object's free-joint qpos (7)
    object_dof: int  # start of its 6 dofs
    object_geoms: NDArray[np.int64]
    base_body: tuple[int, int]
    base_qpos: tuple[int, int]
    mocap: tuple[int, int]  # mocap indices (model.body_mocapid)
    finger_qpos: NDArray[np.int64]  # (2, 2): [side, finger]
    finger_dofs: NDArray[np.int64]  # (2, 2): [side, finger]
    actuators: NDArray[np.int64]  # (2,): each gripper's squeeze actuator
    gripper_geoms: tuple[NDArray[np.int64], NDArray[np.int64]]  # collision geoms of each gripper
    pad_geoms: NDArray[np.int64]  # (2, 2): [side, finger], the finger boxes whose inner faces are the jaws
    table_geom: int  # -1 without a table
    neighbour_bodies: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))  # (n,)
    neighbour_qpos: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))  # (n,) free-joint qpos


def principal_inertia(inertia: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Diagonal inertia (3,) and the quaternion (w, x, y, z) of its principal axes in the body frame."""
    values, vectors = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] *= -1
    xyzw = Rotation.from_matrix(vectors).as_quat()
    return np.maximum(values, 1e-12), np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])


def add_hull_body(spec: mujoco.MjSpec, name: str, obj: SimObject, prefix: str = "",
                  solref: tuple[float, float] | None = None,
                  rgba: tuple[float, float, float, float] | None = None) -> mujoco.MjsBody:
    """A free body `name` made of the object's convex hulls (geoms `<prefix>hull_K`), with the object's
    real mass, centre of mass and inertia set explicitly (not the hulls' density) and its μ, condim 3."""
    body = spec.worldbody.add_body(name=name)
    body.add_freejoint(name=name)
    body.explicitinertial = True
    body.mass = obj.mass
    body.ipos = obj.com
    body.inertia, body.iquat = principal_inertia(obj.inertia)
    for k, (v, f) in enumerate(zip(obj.parts.vertices, obj.parts.faces)):
        spec.add_mesh(name=f"{prefix}hull_{k}", uservert=v.reshape(-1).tolist(), userface=f.reshape(-1).tolist())
        geom = body.add_geom(name=f"{prefix}hull_{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{prefix}hull_{k}",
                             friction=[obj.friction, 0.005, 0.0001], condim=CONDIM_POINT_CONTACT)
        if solref is not None:
            geom.solref = list(solref)
        if rgba is not None:
            geom.rgba = list(rgba)
    return body


def build_scene(obj: SimObject, gripper: GripperGeometry, cfg: SimConfig, squeeze_force: float,
                table_height: float | None = None,
                neighbours: tuple[Neighbour, ...] = ()) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the two-gripper scene for one object (object frame = world frame at the start).

    Each squeeze actuator's force range is ±squeeze_force, the analytic check's force limit F
    (`simgrasp.gripper.geometry.squeeze_force`: the gripper's own unless the config overrides it),
    so that both checks test the same claim. `neighbours` (which need the table, at `table_height`)
    become free bodies `neighbour_J` (geoms `nJ_hull_K`) at their world_T_object.
    """
    if neighbours and table_height is None:
        raise ValueError("neighbours rest on a table: give its height")
    spec = mujoco.MjSpec()
    spec.modelname = "simgrasp_trial"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    opt = spec.option
    opt.timestep = cfg.timestep
    opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{cfg.integrator.upper()}")
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = cfg.impratio
    opt.iterations = cfg.iterations
    opt.gravity = [0.0, 0.0, 0.0]

    add_hull_body(spec, "object", obj, solref=cfg.contact_solref, rgba=(0.8, 0.6, 0.3, 1.0))
    if table_height is not None:
        spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.01],
                                pos=[0, 0, table_height], friction=[obj.friction, 0.005, 0.0001],
                                condim=CONDIM_POINT_CONTACT, solref=list(cfg.contact_solref))
    for j, n in enumerate(neighbours):
        body = add_hull_body(spec, f"neighbour_{j}", n.obj, prefix=f"n{j}_", solref=cfg.contact_solref,
                             rgba=(0.5, 0.55, 0.6, 1.0))
        body.pos = n.world_T_object[:3, 3]
        xyzw = Rotation.from_matrix(n.world_T_object[:3, :3]).as_quat()
        body.quat = [xyzw[3], xyzw[0], xyzw[1], xyzw[2]]
    for side in SIDES:
        child = mujoco.MjSpec.from_file(str(mjcf_path(gripper)))
        frame = spec.worldbody.add_frame()
        base = frame.attach_body(child.body("base"), f"{side}/", "")
        base.add_freejoint(name=f"{side}/base")
        spec.worldbody.add_body(name=f"{side}/mocap", mocap=True)
        weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1=f"{side}/mocap", name2=f"{side}/base",
                                 objtype=mujoco.mjtObj.mjOBJ_BODY, solref=[0.005, 1.0])
        # anchor 0, relative pose identity (the base sits exactly on its mocap body), torquescale 1
        data = np.zeros(len(weld.data))
        data[6] = 1.0
        data[10] = 1.0
        weld.data = data
    for b in spec.bodies:
        if b.name.startswith(SIDES):
            b.gravcomp = 1.0
    for actuator in spec.actuators:
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-squeeze_force, squeeze_force]
    for g in spec.geoms:
        # every gripper geom that collides (pads, palm, wrist): the object's μ, not MuJoCo's default 1
        if g.name.startswith(SIDES) and (g.contype or g.conaffinity):
            g.condim = CONDIM_POINT_CONTACT
            g.friction = [obj.friction, 0.005, 0.0001]
            g.priority = gripper.pads.priority
            g.solref = list(cfg.contact_solref)
    model = spec.compile()
    return model, _index(model, table_height is not None, len(neighbours))


def _index(model: mujoco.MjModel, has_table: bool, n_neighbours: int = 0) -> SceneIndex:
    obj_body = model.body("object").id
    obj_joint = model.joint("object")
    geom_body = model.geom_bodyid
    collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)

    def subtree_geoms(root: int) -> NDArray[np.int64]:
        bodies = [b for b in range(model.nbody) if _has_ancestor(model, b, root)]
        return np.flatnonzero(np.isin(geom_body, bodies) & collidable)

    bases = tuple(model.body(f"{s}/base").id for s in SIDES)
    return SceneIndex(
        object_body=obj_body,
        object_qpos=int(obj_joint.qposadr[0]),
        object_dof=int(obj_joint.dofadr[0]),
        object_geoms=np.flatnonzero(geom_body == obj_body),
        base_body=bases,  # type: ignore[arg-type]
        base_qpos=tuple(int(model.joint(f"{s}/base").qposadr[0]) for s in SIDES),  # type: ignore[arg-type]
        mocap=tuple(int(model.body_mocapid[model.body(f"{s}/mocap").id]) for s in SIDES),  # type: ignore[arg-type]
        finger_qpos=np.array([[model.joint(f"{s}/finger_{k}").qposadr[0] for k in (1, 2)] for s in SIDES]),
        finger_dofs=np.array([[model.joint(f"{s}/finger_{k}").dofadr[0] for k in (1, 2)] for s in SIDES]),
        actuators=np.array([model.actuator(f"{s}/squeeze").id for s in SIDES]),
        gripper_geoms=(subtree_geoms(bases[0]), subtree_geoms(bases[1])),
        pad_geoms=np.array([[model.geom(f"{s}/finger_{k}_pad").id for k in (1, 2)] for s in SIDES]),
        table_geom=model.geom("table").id if has_table else -1,
        neighbour_bodies=np.array([model.body(f"neighbour_{j}").id for j in range(n_neighbours)], dtype=np.int64),
        neighbour_qpos=np.array([model.joint(f"neighbour_{j}").qposadr[0] for j in range(n_neighbours)],
                                dtype=np.int64),
    )


def _has_ancestor(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body != 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return root == 0
