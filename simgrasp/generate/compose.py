"""Composed cluttered scenes: k shipped objects dropped onto a table in MuJoCo, settled, seeded.

The table frame is GraspNet-1B's: z up, the table top at z = 0. Objects are free bodies made of
their CoACD hulls with their real mass, centre of mass and inertia. Placements are drawn so that no
two objects' bounding spheres overlap before the drop; the scene then runs until every object is
at rest. A scene where an object falls off the table or does not settle in time is drawn again.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.sim.decomposition import ConvexParts, convex_parts
from simgrasp.sim.scene import SimObject, add_hull_body


@dataclass(frozen=True)
class SceneSettings:
    """How scenes are composed (lengths in m, times in s)."""

    objects: int = 4  # objects per scene
    table_half: float = 0.30  # the table top is a 0.6 m square
    drop_half: float = 0.12  # objects are dropped over a 0.24 m square around the table centre
    drop_clearance: float = 0.01  # gap between bounding spheres, and above the table, at the drop
    timestep: float = 0.002
    settle_max: float = 4.0  # a scene not at rest after this long is drawn again
    rest_motion: float = 1e-4  # m: at rest once no object point moved more than this ...
    rest_hold: float = 0.25  # ... over this long
    attempts: int = 20  # draws before giving up


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene: its mesh (object frame), hulls, mass properties and friction."""

    name: str
    mesh: trimesh.Trimesh
    parts: ConvexParts
    mass: float
    com: NDArray[np.float64]  # (3,) object frame
    inertia: NDArray[np.float64]  # (3, 3) about the com
    friction: float

    @property
    def radius(self) -> float:
        """Bounding-sphere radius about the object-frame origin's centroid of vertices."""
        return float(np.max(np.linalg.norm(self.mesh.vertices - self.mesh.bounding_sphere.center, axis=1)))


@dataclass(frozen=True)
class ComposedScene:
    """k objects at rest on the table. table_T_object (k, 4, 4) maps object-frame points to the table frame."""

    names: tuple[str, ...]
    table_T_object: NDArray[np.float64]
    seed: int
    attempts: int  # draws it took
    settle_time: float  # s simulated until at rest


def scene_object(name: str, cfg: Config) -> SceneObject:
    from simgrasp.objects.shipped import load_shipped

    mesh, meta = load_shipped(name)
    props = mesh.mass_properties
    inertia = np.asarray(props["inertia"], np.float64) * (meta.mass / float(props["mass"]))
    return SceneObject(name, mesh, convex_parts(mesh, cfg.coacd, name=str(meta.mesh_path)), meta.mass,
                       np.asarray(props["center_mass"], np.float64), inertia, meta.friction)


def build_drop_model(objects: list[SceneObject], settings: SceneSettings) -> mujoco.MjModel:
    """The table (a box whose top is z = 0) and one free body per object, made of its hulls."""
    spec = mujoco.MjSpec()
    spec.modelname = "simgrasp_compose"
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    h = settings.table_half
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[h, h, 0.02], pos=[0, 0, -0.02],
                            friction=[0.5, 0.005, 0.0001], rgba=[0.55, 0.5, 0.45, 1])
    for i, obj in enumerate(objects):
        add_hull_body(spec, f"object_{i}", SimObject(obj.parts, obj.mass, obj.com, obj.inertia, obj.friction),
                      prefix=f"o{i}_")
    return spec.compile()


def draw_placements(objects: list[SceneObject], settings: SceneSettings,
                    rng: np.random.Generator) -> NDArray[np.float64] | None:
    """(k, 4, 4) table_T_object drop poses with no two bounding spheres overlapping, or None."""
    poses = np.zeros((len(objects), 4, 4))
    centres: list[NDArray[np.float64]] = []
    radii: list[float] = []
    for i, obj in enumerate(objects):
        r = obj.radius
        local_centre = obj.mesh.bounding_sphere.center
        for _ in range(200):
            rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
            z_lo = r + settings.drop_clearance
            centre = np.array([rng.uniform(-settings.drop_half, settings.drop_half),
                               rng.uniform(-settings.drop_half, settings.drop_half),
                               rng.uniform(z_lo, z_lo + 0.25)])
            if all(np.linalg.norm(centre - c) >= r + rc + settings.drop_clearance for c, rc in zip(centres, radii)):
                break
        else:
            return None
        centres.append(centre)
        radii.append(r)
        poses[i, :3, :3] = rot
        poses[i, :3, 3] = centre - rot @ local_centre
        poses[i, 3, 3] = 1.0
    return poses


def _set_poses(model: mujoco.MjModel, data: mujoco.MjData, poses: NDArray[np.float64]) -> None:
    for i, pose in enumerate(poses):
        adr = model.joint(f"object_{i}").qposadr[0]
        xyzw = Rotation.from_matrix(pose[:3, :3]).as_quat()
        data.qpos[adr:adr + 7] = [*pose[:3, 3], xyzw[3], xyzw[0], xyzw[1], xyzw[2]]
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)


def read_poses(model: mujoco.MjModel, data: mujoco.MjData, k: int) -> NDArray[np.float64]:
    """(k, 4, 4) table_T_object from the objects' free joints."""
    out = np.zeros((k, 4, 4))
    for i in range(k):
        adr = model.joint(f"object_{i}").qposadr[0]
        q = data.qpos[adr:adr + 7]
        out[i, :3, :3] = Rotation.from_quat([q[4], q[5], q[6], q[3]]).as_matrix()
        out[i, :3, 3] = q[:3]
        out[i, 3, 3] = 1.0
    return out


def settle(model: mujoco.MjModel, data: mujoco.MjData, objects: list[SceneObject],
           settings: SceneSettings) -> float | None:
    """Step until no point of any object moves more than `rest_motion` over `rest_hold`; the time it
    took, or None if the scene is not at rest within `settle_max`."""
    k = len(objects)
    radii = np.array([o.radius for o in objects])
    window = max(1, int(round(settings.rest_hold / model.opt.timestep)))
    before = read_poses(model, data, k)
    while data.time < settings.settle_max:
        for _ in range(window):
            mujoco.mj_step(model, data)
        now = read_poses(model, data, k)
        shift = np.linalg.norm(now[:, :3, 3] - before[:, :3, 3], axis=1)
        turn = Rotation.from_matrix(np.einsum("kji,kjl->kil", before[:, :3, :3], now[:, :3, :3])).magnitude()
        if np.all(shift + 2 * radii * np.sin(0.5 * turn) < settings.rest_motion):
            return float(data.time)
        before = now
    return None


def on_table(objects: list[SceneObject], poses: NDArray[np.float64], settings: SceneSettings) -> bool:
    """Every object's centre of mass over the table top, and no vertex below it by more than 2 mm."""
    for obj, pose in zip(objects, poses):
        com = pose[:3, :3] @ obj.com + pose[:3, 3]
        lowest = float(np.min(obj.mesh.vertices @ pose[:3, :3].T[:, 2] + pose[2, 3]))
        if np.any(np.abs(com[:2]) > settings.table_half) or lowest < -0.002:
            return False
    return True


def compose_scene(names: list[str], cfg: Config, seed: int, settings: SceneSettings = SceneSettings()) -> ComposedScene:
    """Drop the named shipped objects (in this order) and let them settle; seeded, deterministic."""
    if not names:
        raise InputError(None, "a composed scene needs at least one object")
    objects = [scene_object(n, cfg) for n in names]
    model = build_drop_model(objects, settings)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    for attempt in range(1, settings.attempts + 1):
        poses = draw_placements(objects, settings, rng)
        if poses is None:
            continue
        mujoco.mj_resetData(model, data)
        _set_poses(model, data, poses)
        took = settle(model, data, objects, settings)
        final = read_poses(model, data, len(objects))
        if took is not None and on_table(objects, final, settings):
            return ComposedScene(tuple(names), final, seed, attempt, took)
    raise InputError(None, f"could not compose a scene of {', '.join(names)} in {settings.attempts} draws "
                     "(objects kept falling off or never settled)")
