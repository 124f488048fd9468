"""Offscreen pictures of example pairs, rendered with MuJoCo's renderer in the simulator's own scene.

For a pair, two pictures of the scene `simgrasp.sim.scene.build_scene` compiles for the file
(the object's CoACD hulls, both grippers), both from the same camera:
- **at the grasp**: the object in its simulation pose, each gripper's base where
  `simgrasp.gripper.placement.object_T_base` puts it for its grasp (as a trial places it), and each
  finger closed onto its analytic contact (`/pairs/contacts`), which are drawn as magenta spheres with a dark
  rim on top of everything (a second pass of the markers alone, composited over the picture: the closed pads
  would hide them otherwise);
- **under load**: one frame of the pair's own trial, re-run here with `simgrasp.sim.trial.run_trial`
  and the file's config (deterministic, so it replays the stored outcome): of the frames under the
  10 g load while a gripper still touches the object, the one where the object has slipped farthest
  relative to the grippers — the moment a dropped pair lets go, or a held pair's worst moment.

The camera frames the object, the palms and the fingers from the view (15° steps of azimuth, four
elevations) in which the two grippers stand farthest apart on the image and neither approaches along
the line of sight. Offscreen rendering needs an OpenGL library:
this module picks MUJOCO_GL=egl (else osmesa) before it imports mujoco when the user has not set it
(`simgrasp.fileio.mujoco_gl`; where mujoco was imported first, set MUJOCO_GL yourself); `rendering_problem()` says why rendering does not work where it does not.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from simgrasp.fileio.mujoco_gl import choose_mujoco_gl

choose_mujoco_gl()  # before mujoco is imported: it reads MUJOCO_GL then

import mujoco  # noqa: E402
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial.transform import Rotation

from simgrasp.grasps.array import Grasps
from simgrasp.gripper.geometry import gripper_for
from simgrasp.gripper.placement import object_T_base
from simgrasp.report.collect import RunFile
from simgrasp.sim.outcomes import HOLD, LOAD, RAMP, SHAKE
from simgrasp.sim.outcomes import PHASE_NAMES as TRIAL_PHASES
from simgrasp.sim.run import pair_trial, read_sim_input, stored_config, trial_scene
from simgrasp.sim.trial import Trajectory, TrialResult

WIDTH, HEIGHT = 480, 360
LOAD_PHASES = (LOAD, RAMP, SHAKE, HOLD)  # simgrasp.sim.trial.Trajectory.phase ids under load
PHASE_NAMES = dict(enumerate(TRIAL_PHASES))
GRIPPER_RGBA = ((0.22, 0.38, 0.70, 1.0), (0.20, 0.55, 0.42, 1.0))  # left, right
CONTACT_RGBA = (0.90, 0.10, 0.55, 1.0)
CONTACT_RADIUS = 0.004  # m, at least; 2.5 % of the framed radius where that is more (a large object's view)
CONTACT_RIM = (40, 0, 25)  # the markers' outline, so they stand out on the pads and on the object
BACKGROUND = (np.array([0.95, 0.96, 0.98]), np.array([0.80, 0.83, 0.87]))  # top, bottom of the image
SYSTEM_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 libopengl0"


def gl_backend() -> str:
    return os.environ.get("MUJOCO_GL", "") or "unset"


@lru_cache(maxsize=1)
def rendering_problem() -> str | None:
    """None where MuJoCo can render offscreen in this process, else why it cannot (one line)."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        with mujoco.Renderer(model, 8, 8) as renderer:
            renderer.update_scene(data)
            renderer.render()
    except Exception as exc:  # the GL stack fails in many ways: missing library, no device, no context
        text = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
        return (f"MuJoCo cannot render offscreen here (MUJOCO_GL={gl_backend()}: {text}); "
                f"install Mesa's EGL ({SYSTEM_PACKAGES}) or OSMesa (libosmesa6 with MUJOCO_GL=osmesa)")
    return None


@dataclass(frozen=True)
class Frame:
    """A rendered picture and what it shows."""

    image: NDArray[np.uint8]  # (H, W, 3)
    object_mask: NDArray[np.bool_]  # (H, W) pixels of the object's hulls
    background: NDArray[np.bool_]  # (H, W) pixels showing nothing
    time: float | None  # s into the trial (under load only)
    phase: str | None


@dataclass(frozen=True)
class View:
    azimuth: float
    elevation: float


def _pose7(T: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).reshape(9))
    return np.concatenate([T[:3, 3], q])


def _matrix(pose7: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(4)
    w, x, y, z = pose7[3:]
    T[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
    T[:3, 3] = pose7[:3]
    return T


def finger_positions(grasps: Grasps, contacts: NDArray[np.float64], max_opening: float) -> NDArray[np.float64]:
    """(2, 2) slide-joint positions [gripper, finger] that put each jaw face on its contact:
    finger 1 (jaw 1, −y) on contact 2g, finger 2 (+y) on contact 2g + 1 of grasp g."""
    q = np.empty((2, 2))
    for g in range(2):
        t, y = grasps.translations[g], grasps.closing[g]
        q[g, 0] = -(contacts[2 * g] - t) @ y
        q[g, 1] = (contacts[2 * g + 1] - t) @ y
    return np.clip(q, 0.0, 0.5 * max_opening)


def load_frame(trajectory: Trajectory) -> int:
    """The frame under load, while a gripper still touches the object, where the object has slipped
    farthest relative to the left gripper's base since the load began (translation, plus 5 cm per rad)."""
    frames = np.flatnonzero(np.isin(trajectory.phase, LOAD_PHASES))
    if frames.size == 0:
        return len(trajectory.time) - 1
    touching = frames[trajectory.contact_count[frames] > 0]
    candidates = touching if touching.size else frames

    def relative(i: int) -> NDArray[np.float64]:
        return np.linalg.inv(_matrix(trajectory.base_pose[i, 0])) @ _matrix(trajectory.object_pose[i])

    ref = relative(int(frames[0]))
    best, score = int(candidates[0]), -1.0
    for i in candidates:
        rel = relative(int(i))
        cos = 0.5 * (float(np.trace(ref[:3, :3].T @ rel[:3, :3])) - 1.0)
        s = float(np.linalg.norm(rel[:3, 3] - ref[:3, 3])) + 0.05 * math.acos(min(1.0, max(-1.0, cos)))
        if s > score:
            best, score = int(i), s
    return best


class PairRenderer:
    """The scene of one dataset file, ready to render its pairs (a context manager; close() frees GL)."""

    def __init__(self, f: RunFile, width: int = WIDTH, height: int = HEIGHT) -> None:
        self.file = f
        self.cfg = stored_config(f.path)
        self.inp = read_sim_input(f.path, self.cfg)
        self.gripper = gripper_for(self.cfg.gripper.model, self.cfg.gripper.max_width, str(f.path))
        self.model, self.index = trial_scene(self.inp, self.gripper, self.cfg)
        self._style(width, height)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height, width)

    def __enter__(self) -> "PairRenderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.renderer.close()

    def _style(self, width: int, height: int) -> None:
        m = self.model
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.65
        m.vis.headlight.specular[:] = 0.15
        visual = self._visual_geoms()
        for k, geoms in enumerate(visual):
            m.geom_rgba[geoms] = GRIPPER_RGBA[k]
        # the camera frames the object, the palms and the fingers; the wrist proxies may run out of the picture
        hand = [g for g in np.concatenate(visual) if not (m.geom(int(g)).name or "").endswith("wrist_visual")]
        self._framed = np.concatenate([self.index.object_geoms, np.asarray(hand, dtype=np.int64)])

    def _visual_geoms(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The drawn (group 2) geoms of the left and the right gripper: those on the bodies of its
        collision geoms (`SceneIndex.gripper_geoms`)."""
        m = self.model
        left, right = (np.flatnonzero(np.isin(m.geom_bodyid, np.unique(m.geom_bodyid[geoms])) & (m.geom_group == 2))
                       for geoms in self.index.gripper_geoms)
        return left, right

    def grasps(self, pair: int) -> Grasps:
        return Grasps(self.inp.grasps.array[self.inp.index[pair]])

    # --- state ----------------------------------------------------------------------------

    def pose_at_grasp(self, pair: int) -> NDArray[np.float64]:
        """Put the scene at the pair's grasps; returns the contacts (4, 3) in the world frame."""
        d, ix, world = self.data, self.index, self.inp.world_T_object
        rows = self.grasps(pair)
        mujoco.mj_resetData(self.model, d)
        d.qpos[ix.object_qpos : ix.object_qpos + 7] = _pose7(world)
        world_T_base = world @ object_T_base(rows, self.gripper)
        q = finger_positions(rows, self.file.contacts[pair], self.gripper.max_opening)
        for k in range(2):
            d.qpos[ix.base_qpos[k] : ix.base_qpos[k] + 7] = _pose7(world_T_base[k])
            d.qpos[ix.finger_qpos[k]] = q[k]
        mujoco.mj_forward(self.model, d)
        return self.file.contacts[pair] @ world[:3, :3].T + world[:3, 3]

    def pose_from(self, trajectory: Trajectory, i: int) -> None:
        d, ix = self.data, self.index
        d.qpos[ix.object_qpos : ix.object_qpos + 7] = trajectory.object_pose[i]
        for k in range(2):
            d.qpos[ix.base_qpos[k] : ix.base_qpos[k] + 7] = trajectory.base_pose[i, k]
            d.qpos[ix.finger_qpos[k]] = trajectory.fingers[i, k]
        mujoco.mj_forward(self.model, d)

    def trial(self, pair: int) -> TrialResult:
        """The pair's trial with its trajectory, as `simgrasp sim` runs it (the file's config)."""
        return pair_trial(self.model, self.index, self.inp, pair, self.gripper, self.cfg, record=True)

    # --- camera and pictures --------------------------------------------------------------

    def choose_view(self, pair: int) -> View:
        """Of the candidate views, the one where the grasp centres and gripper bases spread most on
        the image, with less weight where a gripper approaches along the line of sight (hiding the object)."""
        self.pose_at_grasp(pair)
        world, rows = self.inp.world_T_object, self.grasps(pair)
        points = np.vstack([rows.translations @ world[:3, :3].T + world[:3, 3],
                            self.data.xpos[list(self.index.base_body)]])
        approach = world[:3, :3] @ rows.approach.T  # (3, 2) world approach axes
        diffs = (points[:, None] - points[None]).reshape(-1, 3)
        best, best_score = View(45.0, -30.0), -1.0
        for el in (-15.0, -30.0, -45.0, -60.0):
            for az in np.arange(0.0, 360.0, 15.0):
                f = _forward(az, el)
                spread = np.linalg.norm(diffs - np.outer(diffs @ f, f), axis=1).sum()
                # a gripper approaching along the line of sight stands in front of the object
                hidden = np.prod(1.0 - 0.8 * np.maximum(0.0, f @ approach) ** 2)
                score = spread * hidden * (1.0 - 0.002 * abs(el + 30.0))  # a slight preference for 30° down
                if score > best_score + 1e-9:
                    best, best_score = View(float(az), el), score
        return best

    def render(self, view: View, markers: NDArray[np.float64] | None = None) -> tuple[NDArray[np.uint8],
                                                                                    NDArray[np.bool_],
                                                                                    NDArray[np.bool_]]:
        """The current state from `view`, framing the object, the palms and the fingers;
        (image (H, W, 3), object mask (H, W), background mask (H, W))."""
        m, d = self.model, self.data
        centres, radii = d.geom_xpos[self._framed], m.geom_rbound[self._framed]
        lo, hi = (centres - radii[:, None]).min(axis=0), (centres + radii[:, None]).max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = float(np.max(np.linalg.norm(centres - centre, axis=1) + radii))
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = centre
        cam.azimuth, cam.elevation = view.azimuth, view.elevation
        cam.distance = 0.92 * radius / math.sin(math.radians(0.5 * m.vis.global_.fovy))
        r = self.renderer
        r.update_scene(d, camera=cam)
        rgb, seg = self._rgb_and_segments()
        background = seg[..., 1] == -1
        obj = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(seg[..., 0], self.index.object_geoms)
        t = np.linspace(0.0, 1.0, rgb.shape[0])[:, None, None]
        fill = (255 * ((1 - t) * BACKGROUND[0] + t * BACKGROUND[1])).astype(np.uint8)
        rgb = np.where(background[..., None], np.broadcast_to(fill, rgb.shape), rgb)
        if markers is not None and len(markers):
            # the contacts lie between the closed pads and the object, hidden in a depth-tested picture: render
            # the markers alone from the same camera and paint them, with a dark rim, over the picture
            r.scene.ngeom = 0
            _add_spheres(r.scene, markers, max(CONTACT_RADIUS, 0.025 * radius))
            marker_rgb, marker_seg = self._rgb_and_segments()
            drawn = marker_seg[..., 1] != -1
            rim = ndimage.binary_dilation(drawn, iterations=2) & ~drawn
            rgb[rim] = CONTACT_RIM
            rgb[drawn] = marker_rgb[drawn]
            obj &= ~(drawn | rim)
            background &= ~(drawn | rim)
        return rgb, obj, background

    def _rgb_and_segments(self) -> tuple[NDArray[np.uint8], NDArray[np.int32]]:
        """The colour picture and the segmentation ((H, W, 2): object id, type; -1 for none) of the scene as
        it was last updated."""
        r = self.renderer
        rgb = r.render().copy()
        r.enable_segmentation_rendering()
        try:
            seg = r.render().copy()
        finally:
            r.disable_segmentation_rendering()
        return rgb, seg

    def at_grasp(self, pair: int, view: View) -> Frame:
        contacts = self.pose_at_grasp(pair)
        image, obj, bg = self.render(view, contacts)
        return Frame(image, obj, bg, None, None)

    def under_load(self, trajectory: Trajectory, view: View) -> Frame:
        i = load_frame(trajectory)
        self.pose_from(trajectory, i)
        image, obj, bg = self.render(view)
        return Frame(image, obj, bg, float(trajectory.time[i]), PHASE_NAMES.get(int(trajectory.phase[i]), "?"))


def _forward(azimuth: float, elevation: float) -> NDArray[np.float64]:
    """MuJoCo's free-camera viewing direction for azimuth and elevation in degrees."""
    a, e = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _add_spheres(scene: mujoco.MjvScene, points: NDArray[np.float64], radius: float = CONTACT_RADIUS) -> None:
    for p in points:
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, int(mujoco.mjtGeom.mjGEOM_SPHERE), np.array([radius, 0.0, 0.0]),
                            np.asarray(p, dtype=np.float64), np.eye(3).reshape(9), np.array(CONTACT_RGBA, np.float32))
        g.segid = scene.ngeom
        scene.ngeom += 1


def save_png(path: Path, image: NDArray[np.uint8]) -> Path:
    import matplotlib.image

    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, image)
    return path
