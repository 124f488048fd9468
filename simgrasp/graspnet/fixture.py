"""Write a tiny, valid GraspNet-1B tree (graspnet-1b-format.md) for tests and for seeing the format.

What is written, under ROOT:

```
scenes/scene_0000/object_id_list.txt       the object ids, unsorted (default 12 then 5)
scenes/scene_0000/rs_wrt_kn.npy            kinect_T_realsense (4, 4)
scenes/scene_0000/{kinect,realsense}/
    camK.npy (3,3)  camera_poses.npy (256,4,4)  cam0_wrt_table.npy (4,4), a known rotation
    annotations/NNNN.xml  meta/NNNN.mat  rgb|depth|label/NNNN.png     for the frames `anns`
models/XXX/nontextured.ply  textured.obj  textured.sdf (SDFGen text)
grasp_label/XXX_labels.npz                 points, offsets, collision, scores
collision_label/scene_0000/collision_labels.npz   arr_i for the i-th listed object
```

Objects: 012 a 5 x 4 x 3 cm box standing on the table, 005 a cylinder (r 2 cm, 8 cm long) lying
on its side, so its gravity in the object frame is −y. The labels are format-valid, not
physically computed: at Np surface points, `per_point` (view, angle, depth) cells whose closing
axis lies within 12° of the surface normal get a μ from {0, 0.1, …, 1.0} and a width of twice the
chord along the normal plus 1 cm (at most 0.1 m), so the jaws straddle the object; every other
cell is −1. Scene collision labels, and the labels' own `collision`, are random.

Cameras: kinect frame K looks at the table origin from 0.6 m, tilted τ_K = tilt_deg +
frame_tilt_step_deg·(K mod 4) from the vertical and orbiting the table z axis by 15°·K; so its
table_R_camK = Rz(15°·K + yaw_deg) @ Rx(180° + τ_K) and gravity in that camera frame is
(0, sin τ_K, cos τ_K). The realsense sits on the same mount, kinect_T_realsense =
[Rx(rs_tilt_offset_deg) | (0.05, 0, 0)], so its τ is larger by rs_tilt_offset_deg.
Images are tiny (64 x 36 px, camK scaled to match): a grey RGB, the depth of the table plane in mm
and a label image marking each object's projected centre with object_id + 1; the reader needs none
of them. PNGs are written with zlib (no imaging library needed).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.io
import trimesh
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.graspnet.labels import (
    NUM_ANGLES,
    NUM_DEPTHS,
    NUM_VIEWS,
    approach_views,
    invert_rigid,
    rigid,
    template_rotations,
)
from simgrasp.objects.sdf import SDFGrid, build_sdf

CAMERAS = ("kinect", "realsense")
NUM_FRAMES = 256
IMAGE_SIZE = (64, 36)  # (width, height) px
FULL_SIZE = (1280, 720)
FULL_INTRINSICS = {  # GraspNet-like intrinsics at 1280 x 720, scaled to IMAGE_SIZE when written
    "kinect": np.array([[631.5, 0.0, 638.4], [0.0, 631.2, 366.5], [0.0, 0.0, 1.0]]),
    "realsense": np.array([[927.2, 0.0, 651.3], [0.0, 927.4, 349.6], [0.0, 0.0, 1.0]]),
}
DEPTHS = (0.01, 0.02, 0.03, 0.04)  # m, the 4 depth cells
MU_VALUES = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
MAX_WIDTH = 0.1
CAMERA_DISTANCE = 0.6  # m
ORBIT_STEP_DEG = 15.0
NORMAL_CONE_DEG = 12.0


@dataclass(frozen=True)
class FixtureInfo:
    """What write_fixture wrote, and the parameters a test needs to hand-derive expectations."""

    root: Path
    scene: int
    object_ids: tuple[int, ...]  # object_id_list.txt order
    anns: tuple[int, ...]  # frames with annotations, meta and images
    cameras: tuple[str, ...]
    num_points: tuple[int, ...]  # Np per object, list order
    table_T_object: dict[int, NDArray[np.float64]]  # (4, 4) true poses (the XML rounds them to 4 decimals)
    tilt_deg: float
    frame_tilt_step_deg: float
    rs_tilt_offset_deg: float
    yaw_deg: float

    def camera_tilt_deg(self, camera: str, ann: int) -> float:
        """τ of that camera in frame `ann`: its optical axis' angle from straight down."""
        return self.tilt_deg + self.frame_tilt_step_deg * (ann % 4) + (self.rs_tilt_offset_deg if camera == "realsense" else 0.0)


# ---------------------------------------------------------------------------------------------
# small writers


def write_png(path: Path, image: NDArray) -> None:
    """Write a PNG: (H, W) uint8 or uint16 grey, or (H, W, 3) uint8 RGB. Filter 0 on every row."""
    img = np.asarray(image)
    if img.ndim == 2 and img.dtype == np.uint8:
        color, depth, raw = 0, 8, img
    elif img.ndim == 2 and img.dtype == np.uint16:
        color, depth, raw = 0, 16, img.astype(">u2")
    elif img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8:
        color, depth, raw = 2, 8, img
    else:
        raise ValueError(f"unsupported image {img.shape} {img.dtype}")
    height, width = img.shape[:2]
    rows = raw.reshape(height, -1).view(np.uint8).reshape(height, -1)
    data = np.concatenate([np.zeros((height, 1), np.uint8), rows], axis=1).tobytes()

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, depth, color, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(data))
                     + chunk(b"IEND", b""))


def write_sdfgen(path: Path, grid: SDFGrid) -> None:
    """SDFGen text: 'nx ny nz', the origin, the spacing, then the values with x varying fastest."""
    nx, ny, nz = grid.shape
    values = grid.values.transpose(2, 1, 0).ravel()
    lines = [f"{nx} {ny} {nz}", " ".join(f"{v:.6f}" for v in grid.origin), f"{grid.spacing:.6f}"]
    path.write_text("\n".join(lines) + "\n" + "\n".join(f"{v:.6f}" for v in values) + "\n")


def annotation_xml(entries: list[tuple[int, str, str, NDArray[np.float64]]], decimals: int = 4) -> str:
    """The annotation XML: per object obj_id, obj_name, obj_path, pos_in_world, ori_in_world (wxyz).

    GraspNet-1B writes 4 decimals; an export of exact poses asks for more."""
    parts = ["<scene>"]
    for object_id, name, obj_path, camera_T_object in entries:
        pos = camera_T_object[:3, 3]
        quat = Rotation.from_matrix(camera_T_object[:3, :3]).as_quat(scalar_first=True)
        parts.append("  <obj>")
        parts.append(f"    <obj_id>{object_id}</obj_id>")
        parts.append(f"    <obj_name>{name}</obj_name>")
        parts.append(f"    <obj_path>{obj_path}</obj_path>")
        parts.append(f"    <pos_in_world>{' '.join(f'{x:.{decimals}f}' for x in pos)}</pos_in_world>")
        parts.append(f"    <ori_in_world>{' '.join(f'{x:.{decimals}f}' for x in quat)}</ori_in_world>")
        parts.append("  </obj>")
    parts.append("</scene>")
    return "\n".join(parts) + "\n"


# ---------------------------------------------------------------------------------------------
# content


def fixture_objects() -> dict[str, tuple[trimesh.Trimesh, NDArray[np.float64]]]:
    """name -> (mesh in its model frame, table_T_object), in the default list order."""
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.03))
    box_pose = rigid(Rotation.from_euler("z", 25, degrees=True).as_matrix(), np.array([0.05, 0.03, 0.015]))
    cylinder = trimesh.creation.cylinder(radius=0.02, height=0.08, sections=32)
    lying = Rotation.from_euler("z", -40, degrees=True) * Rotation.from_euler("x", 90, degrees=True)
    cylinder_pose = rigid(lying.as_matrix(), np.array([-0.06, -0.02, 0.02]))
    return {"box_5x4x3cm": (box, box_pose), "cylinder_r2cm_8cm": (cylinder, cylinder_pose)}


def surface_samples(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[NDArray, NDArray]:
    """(count, 3) points, area-weighted on the surface, and their inward normals (count, 3)."""
    area = mesh.area_faces / mesh.area_faces.sum()
    faces = rng.choice(len(mesh.faces), size=count, p=area)
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    tri = mesh.triangles[faces]
    points = tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])
    return points, -mesh.face_normals[faces]


def chord_lengths(mesh: trimesh.Trimesh, points: NDArray, inward: NDArray) -> NDArray[np.float64]:
    """(P,) distance from each surface point to where its inward normal ray leaves the object."""
    origins = points + 1e-5 * inward
    locations, ray_index, _ = mesh.ray.intersects_location(origins, inward, multiple_hits=False)
    chords = np.full(len(points), MAX_WIDTH)
    chords[ray_index] = np.linalg.norm(locations - origins[ray_index], axis=1)
    return chords


def object_labels(mesh: trimesh.Trimesh, num_points: int, per_point: int, rng: np.random.Generator) -> dict[str, NDArray]:
    """The arrays of one XXX_labels.npz; shapes as in the format document."""
    points, inward = surface_samples(mesh, num_points, rng)
    chords = chord_lengths(mesh, points, inward)
    views = approach_views()
    angle_cells = (np.arange(NUM_ANGLES) * np.pi / NUM_ANGLES).astype(np.float32)
    v_idx, a_idx = np.meshgrid(np.arange(NUM_VIEWS), np.arange(NUM_ANGLES), indexing="ij")
    closing = template_rotations(-views[v_idx.ravel()], angle_cells[a_idx.ravel()])[:, :, 1]  # (3600, 3)
    closing = closing.reshape(NUM_VIEWS, NUM_ANGLES, 3).astype(np.float64)

    grid = (num_points, NUM_VIEWS, NUM_ANGLES, NUM_DEPTHS)
    scores = np.full(grid, -1.0)
    offsets = np.zeros((*grid, 3), dtype=np.float32)
    offsets[..., 0] = angle_cells[None, None, :, None]
    offsets[..., 1] = np.asarray(DEPTHS, dtype=np.float32)[None, None, None, :]
    cos_cone = np.cos(np.radians(NORMAL_CONE_DEG))
    for p in range(num_points):
        offsets[p, ..., 2] = min(MAX_WIDTH, 2 * chords[p] + 0.01)
        v_ok, a_ok = np.nonzero(np.abs(closing @ inward[p]) >= cos_cone)
        cells = [(v, a, d) for v, a in zip(v_ok, a_ok) for d in range(NUM_DEPTHS)]
        if not cells:
            continue
        chosen = rng.choice(len(cells), size=min(per_point, len(cells)), replace=False)
        for c in chosen:
            scores[(p, *cells[c])] = MU_VALUES[rng.integers(len(MU_VALUES))]
    return {
        "points": points.astype(np.float64),
        "offsets": offsets,
        "collision": rng.random(grid) < 0.3,
        "scores": scores,
    }


def camera_rigs(tilt_deg: float, step_deg: float, rs_offset_deg: float, yaw_deg: float
                ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.float64]]:
    """camera -> table_T_camK (256, 4, 4), and kinect_T_realsense (4, 4)."""
    kinect = np.empty((NUM_FRAMES, 4, 4))
    for k in range(NUM_FRAMES):
        tau = tilt_deg + step_deg * (k % 4)
        rot = (Rotation.from_euler("z", ORBIT_STEP_DEG * k + yaw_deg, degrees=True)
               * Rotation.from_euler("x", 180.0 + tau, degrees=True)).as_matrix()
        kinect[k] = rigid(rot, -CAMERA_DISTANCE * rot[:, 2])  # optical axis through the table origin
    kinect_T_rs = rigid(Rotation.from_euler("x", rs_offset_deg, degrees=True).as_matrix(), np.array([0.05, 0.0, 0.0]))
    return {"kinect": kinect, "realsense": kinect @ kinect_T_rs}, kinect_T_rs


def frame_images(camK: NDArray, table_T_camera: NDArray, centres_table: list[tuple[int, NDArray]]
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """rgb (H, W, 3) uint8, depth (H, W) uint16 mm of the table plane z = 0, label (H, W) uint8."""
    width, height = IMAGE_SIZE
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    rays = np.stack([(u - camK[0, 2]) / camK[0, 0], (v - camK[1, 2]) / camK[1, 1], np.ones_like(u)], axis=-1)
    rot, origin = table_T_camera[:3, :3], table_T_camera[:3, 3]
    down = rays @ rot.T  # ray directions in the table frame, camera z = 1
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -origin[2] / down[..., 2]
    depth = np.where((s > 0) & np.isfinite(s), np.round(1000 * s), 0).clip(0, 65535).astype(np.uint16)
    label = np.zeros((height, width), np.uint8)
    camera_T_table = invert_rigid(table_T_camera)
    for object_id, centre in centres_table:
        c = camera_T_table[:3, :3] @ centre + camera_T_table[:3, 3]
        if c[2] <= 0:
            continue
        px, py = camK[0, 0] * c[0] / c[2] + camK[0, 2], camK[1, 1] * c[1] / c[2] + camK[1, 2]
        x0, y0 = int(np.floor(px)), int(np.floor(py))
        label[max(y0 - 1, 0):max(y0 + 2, 0), max(x0 - 1, 0):max(x0 + 2, 0)] = object_id + 1
    rgb = np.full((height, width, 3), 128, np.uint8)
    return rgb, depth, label


# ---------------------------------------------------------------------------------------------
# the tree


def write_fixture(root: str | Path, seed: int = 0, *, object_ids: tuple[int, int] = (12, 5),
                  num_points: tuple[int, int] = (8, 8), per_point: int = 12, anns: tuple[int, ...] = (0, 1, 2),
                  scene: int = 0, tilt_deg: float = 30.0, frame_tilt_step_deg: float = 5.0,
                  rs_tilt_offset_deg: float = 4.0, yaw_deg: float = 20.0) -> FixtureInfo:
    """Write the tree under `root` (created if needed); deterministic for a seed."""
    rng = np.random.default_rng(seed)
    root = Path(root)
    scene_dir = root / "scenes" / f"scene_{scene:04d}"
    scene_dir.mkdir(parents=True, exist_ok=True)
    objects = list(fixture_objects().items())
    ids = tuple(int(i) for i in object_ids)
    if len(ids) != len(objects) or len(set(ids)) != len(ids):
        raise ValueError(f"need {len(objects)} distinct object ids, got {object_ids}")

    table_T_object: dict[int, NDArray[np.float64]] = {}
    collision: dict[str, NDArray[np.bool_]] = {}
    for i, (object_id, (name, (mesh, pose))) in enumerate(zip(ids, objects)):
        model_dir = root / "models" / f"{object_id:03d}"
        model_dir.mkdir(parents=True, exist_ok=True)
        mesh.export(model_dir / "nontextured.ply")
        mesh.export(model_dir / "textured.obj")
        write_sdfgen(model_dir / "textured.sdf", build_sdf(mesh, spacing=0.003, padding=0.01))
        labels = object_labels(mesh, num_points[i], per_point, rng)
        (root / "grasp_label").mkdir(exist_ok=True)
        np.savez_compressed(root / "grasp_label" / f"{object_id:03d}_labels.npz", **labels)
        collision[f"arr_{i}"] = rng.random(labels["scores"].shape) < 0.35
        table_T_object[object_id] = pose
    collision_dir = root / "collision_label" / f"scene_{scene:04d}"
    collision_dir.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(collision_dir / "collision_labels.npz", **collision)
    (scene_dir / "object_id_list.txt").write_text("".join(f"{i}\n" for i in ids))

    rigs, kinect_T_rs = camera_rigs(tilt_deg, frame_tilt_step_deg, rs_tilt_offset_deg, yaw_deg)
    np.save(scene_dir / "rs_wrt_kn.npy", kinect_T_rs)
    scale = IMAGE_SIZE[0] / FULL_SIZE[0]
    for camera in CAMERAS:
        cam_dir = scene_dir / camera
        for sub in ("annotations", "meta", "rgb", "depth", "label"):
            (cam_dir / sub).mkdir(parents=True, exist_ok=True)
        camK = FULL_INTRINSICS[camera] * np.array([[scale], [scale], [1.0]])
        table_T_cam = rigs[camera]
        np.save(cam_dir / "camK.npy", camK)
        np.save(cam_dir / "cam0_wrt_table.npy", table_T_cam[0])
        np.save(cam_dir / "camera_poses.npy", np.einsum("ij,kjl->kil", invert_rigid(table_T_cam[0]), table_T_cam))
        for ann in anns:
            camera_T_table = invert_rigid(table_T_cam[ann])
            poses = [camera_T_table @ table_T_object[i] for i in ids]
            entries = [(i, name, f"models/{i:03d}/nontextured.ply", pose)
                       for i, (name, _), pose in zip(ids, objects, poses)]
            (cam_dir / "annotations" / f"{ann:04d}.xml").write_text(annotation_xml(entries))
            scipy.io.savemat(cam_dir / "meta" / f"{ann:04d}.mat", {
                "poses": np.stack([p[:3, :] for p in poses], axis=2).astype(np.float32),
                "cls_indexes": np.array([[i + 1 for i in ids]], dtype=np.float64),
                "intrinsic_matrix": camK,
                "factor_depth": np.array([[1000.0]]),
            })
            rgb, depth, label = frame_images(camK, table_T_cam[ann], [(i, table_T_object[i][:3, 3]) for i in ids])
            write_png(cam_dir / "rgb" / f"{ann:04d}.png", rgb)
            write_png(cam_dir / "depth" / f"{ann:04d}.png", depth)
            write_png(cam_dir / "label" / f"{ann:04d}.png", label)
    return FixtureInfo(root=root, scene=scene, object_ids=ids, anns=tuple(anns), cameras=CAMERAS,
                       num_points=tuple(num_points), table_T_object=table_T_object, tilt_deg=tilt_deg,
                       frame_tilt_step_deg=frame_tilt_step_deg, rs_tilt_offset_deg=rs_tilt_offset_deg,
                       yaw_deg=yaw_deg)
