"""Read one GraspNet-1B scene frame: the grasps graspnetAPI's ``loadGrasp`` returns, poses, gravity.

The on-disk format is ``graspnet-1b-format.md`` (beside DESIGN.md). For frame K of scene N and a
camera, object i of ``object_id_list.txt`` (the annotation XML and ``collision_labels.npz`` use
the same order) with camera-frame pose P gives the rows

    mask    = (μ <= 0.4) & (μ > 0) & ~collision_labels[arr_i]     μ = scores, (Np, 300, 12, 4)
    p,v,a,d = nonzero(mask)                                        C order: the row order
    R       = P_R @ rot(−views[v], offsets[p,v,a,d,0]);  t = P_R @ points[p] + P_t
    row     = [1.1 − μ, width, 0.02, depth, R (9), t (3), object_id]   → float32

concatenated object by object: ``loadGrasp(N, K, format='6d', camera, fric_coef_thresh=0.4)``.
As graspnetAPI does, the labels are cast to float32 before the mask is taken (so μ is compared
with float32(0.4)), the views and template rotations are float32, and P is the XML pose rounded
to float32 (graspnetAPI stores it in a float32 matrix). ``GraspNetObject.camera_T_object`` is the
exact float64 pose.

Labels are large (about 600 MB per object), so they are read lazily: one object's
``XXX_labels.npz`` at a time, and only ``arr_i`` of the scene's collision labels while object i
is decoded; nothing is kept after the object's rows are made. Every file is checked before any
label is decoded, and every problem is an :class:`InputError` naming the file.

Frames: ``camera_poses[K]`` is cam0_T_camK and ``cam0_wrt_table`` is table_T_cam0, so
table_T_camK = cam0_wrt_table @ camera_poses[K]; the table frame is z-up, gravity is −z there.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np
from numpy.lib.npyio import NpzFile
from numpy.typing import NDArray

from simgrasp.errors import InputError
from simgrasp.graspnet.labels import (
    NUM_ANGLES,
    NUM_DEPTHS,
    NUM_VIEWS,
    approach_views,
    invert_rigid,
    quaternion_wxyz_to_matrix,
    rigid,
    rigid_error,
    table_gravity_in,
    template_rotations,
)
from simgrasp.grasps.array import GRASP_COLUMNS, Grasps

CAMERAS = ("kinect", "realsense")
FRIC_COEF_THRESH = 0.4  # graspnetAPI loadGrasp's default, and the one its evaluation uses
GRASP_HEIGHT = 0.02  # m, graspnetAPI's constant gripper height
RIGID_TOLERANCE = 1e-4  # camera poses are stored in float32 in places
LABEL_GRID = (NUM_VIEWS, NUM_ANGLES, NUM_DEPTHS)


@dataclass(frozen=True)
class SceneLayout:
    """Paths of one scene and camera under a GraspNet-1B root (nothing is read here)."""

    root: Path
    scene: int
    camera: str

    @property
    def scene_dir(self) -> Path:
        return self.root / "scenes" / f"scene_{self.scene:04d}"

    @property
    def camera_dir(self) -> Path:
        return self.scene_dir / self.camera

    @property
    def object_list(self) -> Path:
        return self.scene_dir / "object_id_list.txt"

    def annotation(self, ann: int) -> Path:
        return self.camera_dir / "annotations" / f"{ann:04d}.xml"

    @property
    def camera_poses(self) -> Path:
        return self.camera_dir / "camera_poses.npy"

    @property
    def cam0_wrt_table(self) -> Path:
        return self.camera_dir / "cam0_wrt_table.npy"

    @property
    def collision_labels(self) -> Path:
        return self.root / "collision_label" / f"scene_{self.scene:04d}" / "collision_labels.npz"

    def grasp_label(self, object_id: int) -> Path:
        return self.root / "grasp_label" / f"{object_id:03d}_labels.npz"

    def model_dir(self, object_id: int) -> Path:
        return self.root / "models" / f"{object_id:03d}"


@dataclass(frozen=True)
class GraspNetObject:
    """One object of a scene frame. `index` is its position in object_id_list.txt (= XML = arr_i)."""

    object_id: int
    index: int
    name: str  # obj_name from the annotation XML
    camera_T_object: NDArray[np.float64]  # (4, 4) from the XML: [R(quaternion) | pos]
    table_T_object: NDArray[np.float64]  # (4, 4) cam0_wrt_table @ camera_poses[K] @ camera_T_object
    label_path: Path  # grasp_label/XXX_labels.npz
    mesh_path: Path | None  # models/XXX/nontextured.ply, else textured.obj, else None
    sdf_path: Path | None  # models/XXX/textured.sdf when present


@dataclass(frozen=True)
class GraspNetFrame:
    """Frame `ann` of `scene` seen by `camera`, in that camera's frame."""

    root: Path
    scene: int
    ann: int
    camera: str
    grasp_array: NDArray[np.float32]  # (N, 17) float32, loadGrasp's GraspGroup array, camera frame
    objects: tuple[GraspNetObject, ...]  # in object_id_list.txt order
    decoded_ids: tuple[int, ...]  # the objects whose grasps are in grasp_array (all, unless filtered)
    table_T_camera: NDArray[np.float64]  # (4, 4) cam0_wrt_table @ camera_poses[ann]
    gravity_camera: NDArray[np.float64]  # (3,) unit, −(table_R_camera)[2, :]

    @property
    def grasps(self) -> Grasps:
        """All decoded grasps, camera frame, as float64 Grasps."""
        return Grasps(self.grasp_array.astype(np.float64))

    @property
    def object_ids(self) -> tuple[int, ...]:
        return tuple(o.object_id for o in self.objects)

    def object(self, object_id: int) -> GraspNetObject:
        for obj in self.objects:
            if obj.object_id == object_id:
                return obj
        raise InputError(SceneLayout(self.root, self.scene, self.camera).object_list,
                         f"object {object_id} is not in scene {self.scene} (it lists {list(self.object_ids)})")


@dataclass(frozen=True)
class ObjectFrameGrasps:
    """One object's grasps and gravity in its own model frame; world = the table frame."""

    object: GraspNetObject
    grasps: Grasps  # (N, 17) float64, object (model) frame
    gravity: NDArray[np.float64]  # (3,) unit, object frame: object_R_table @ [0, 0, −1]
    world_T_object: NDArray[np.float64]  # (4, 4) = table_T_object


# ---------------------------------------------------------------------------------------------
# reading the small files


def read_object_list(path: Path) -> tuple[int, ...]:
    """0-based object ids, one per line, in file order (no sorting)."""
    if not path.is_file():
        raise InputError(path, "object list not found")
    ids: list[int] = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        text = line.strip()
        if not text:
            raise InputError(path, f"line {number} is blank (expected one object id per line)")
        try:
            value = int(text)
        except ValueError:
            raise InputError(path, f"line {number}: {text!r} is not an integer object id") from None
        if value < 0:
            raise InputError(path, f"line {number}: object id {value} is negative")
        if value in ids:
            raise InputError(path, f"line {number}: object id {value} is listed twice")
        ids.append(value)
    if not ids:
        raise InputError(path, "object list is empty")
    return tuple(ids)


@dataclass(frozen=True)
class AnnotatedObject:
    object_id: int
    name: str
    camera_T_object: NDArray[np.float64]  # (4, 4)


def _numbers(element: ET.Element, count: int, path: Path, where: str) -> NDArray[np.float64]:
    try:
        values = np.array([float(v) for v in (element.text or "").split()])
    except ValueError:
        raise InputError(path, f"{where}: <{element.tag}> is not a list of numbers") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise InputError(path, f"{where}: <{element.tag}> must hold {count} finite numbers, "
                               f"got {(element.text or '').strip()!r}")
    return values


def read_annotation(path: Path) -> tuple[AnnotatedObject, ...]:
    """Objects of an annotation XML, in file order. Children are taken by position, as graspnetAPI does:
    obj_id, obj_name, obj_path, pos_in_world (x y z), ori_in_world (w x y z)."""
    if not path.is_file():
        raise InputError(path, "annotation XML not found")
    try:
        top = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(path, f"not valid XML ({exc})") from None
    objects = []
    for i, entry in enumerate(top):
        where = f"object {i}"
        if len(entry) < 5:
            raise InputError(path, f"{where}: expected 5 children (obj_id, obj_name, obj_path, pos_in_world, "
                                   f"ori_in_world), got {len(entry)}")
        try:
            object_id = int((entry[0].text or "").strip())
        except ValueError:
            raise InputError(path, f"{where}: obj_id {entry[0].text!r} is not an integer") from None
        pos = _numbers(entry[3], 3, path, where)
        quat = _numbers(entry[4], 4, path, where)
        try:
            rot = quaternion_wxyz_to_matrix(quat)
        except ValueError as exc:
            raise InputError(path, f"{where}: {exc}") from None
        objects.append(AnnotatedObject(object_id, (entry[1].text or "").strip(), rigid(rot, pos)))
    return tuple(objects)


def _load_npy(path: Path, what: str) -> NDArray:
    if not path.is_file():
        raise InputError(path, f"{what} not found")
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(path, f"cannot read {what} ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    if not isinstance(array, np.ndarray) or not np.issubdtype(array.dtype, np.number):
        raise InputError(path, f"{what} must be a numeric .npy array")
    return array


def _checked_rigid(matrix: NDArray, path: Path, what: str) -> NDArray[np.float64]:
    m = np.asarray(matrix, dtype=np.float64)
    if not np.all(np.isfinite(m)) or rigid_error(m) > RIGID_TOLERANCE:
        raise InputError(path, f"{what} is not a rigid transform (tolerance {RIGID_TOLERANCE})")
    return m


def read_table_T_camera(layout: SceneLayout, ann: int) -> NDArray[np.float64]:
    """(4, 4) table_T_camK = cam0_wrt_table @ camera_poses[K]."""
    poses = _load_npy(layout.camera_poses, "camera poses")
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise InputError(layout.camera_poses, f"camera poses must have shape (256, 4, 4), got {poses.shape}")
    if not 0 <= ann < poses.shape[0]:
        raise InputError(layout.camera_poses, f"has {poses.shape[0]} poses, no pose for annotation {ann}")
    cam0_T_camera = _checked_rigid(poses[ann], layout.camera_poses, f"camera_poses[{ann}]")
    table = _load_npy(layout.cam0_wrt_table, "cam0_wrt_table")
    if table.shape != (4, 4):
        raise InputError(layout.cam0_wrt_table, f"must have shape (4, 4), got {table.shape}")
    table_T_cam0 = _checked_rigid(table, layout.cam0_wrt_table, "cam0_wrt_table")
    return table_T_cam0 @ cam0_T_camera


def model_files(model_dir: Path) -> tuple[Path | None, Path | None]:
    """(mesh, sdf): nontextured.ply, else textured.obj; textured.sdf; each None when absent."""
    mesh = next((model_dir / n for n in ("nontextured.ply", "textured.obj") if (model_dir / n).is_file()), None)
    sdf = model_dir / "textured.sdf"
    return mesh, (sdf if sdf.is_file() else None)


# ---------------------------------------------------------------------------------------------
# the labels, one object at a time


def _open_npz(path: Path, what: str) -> NpzFile:
    if not path.is_file():
        raise InputError(path, f"{what} not found")
    try:
        npz = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(path, f"cannot read {what} ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    if isinstance(npz, np.ndarray):
        raise InputError(path, f"{what} must be an .npz archive, got a single .npy array")
    return npz


def _member(npz: NpzFile, key: str, path: Path) -> NDArray:
    if key not in npz.files:
        raise InputError(path, f"missing array '{key}' (has {sorted(npz.files)})")
    try:
        return npz[key]
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(path, f"cannot read array '{key}' ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None


def _collision_keys(npz: NpzFile, path: Path, count: int, list_path: Path) -> None:
    expected = {f"arr_{i}" for i in range(count)}
    if len(npz.files) != count:
        raise InputError(path, f"holds {len(npz.files)} collision labels but {list_path.name} lists {count} objects")
    if set(npz.files) != expected:
        raise InputError(path, f"keys must be arr_0 ... arr_{count - 1}, got {sorted(npz.files)}")


@dataclass(frozen=True)
class ObjectLabels:
    """One object's labels, cast to float32 as graspnetAPI's loadGraspLabels does."""

    points: NDArray[np.float32]  # (Np, 3) model frame
    offsets: NDArray[np.float32]  # (Np, 300, 12, 4, 3): [angle (rad), depth, width]
    scores: NDArray[np.float32]  # (Np, 300, 12, 4) μ_min, −1 invalid


def read_object_labels(path: Path) -> ObjectLabels:
    """Read and shape-check one XXX_labels.npz; the archive is closed before returning."""
    with _open_npz(path, "grasp labels") as npz:
        points = _member(npz, "points", path)
        offsets = _member(npz, "offsets", path)
        scores = _member(npz, "scores", path)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(path, f"'points' must have shape (Np, 3), got {points.shape}")
    n = points.shape[0]
    if scores.shape != (n, *LABEL_GRID):
        raise InputError(path, f"'scores' must have shape ({n}, 300, 12, 4), got {scores.shape}")
    if offsets.shape != (n, *LABEL_GRID, 3):
        raise InputError(path, f"'offsets' must have shape ({n}, 300, 12, 4, 3), got {offsets.shape}")
    for key, arr in (("points", points), ("offsets", offsets), ("scores", scores)):
        if not np.issubdtype(arr.dtype, np.number):
            raise InputError(path, f"'{key}' must be numeric, got dtype {arr.dtype}")
    return ObjectLabels(points.astype(np.float32, copy=False), offsets.astype(np.float32, copy=False),
                        scores.astype(np.float32, copy=False))


def decode_object(labels: ObjectLabels, collision: NDArray[np.bool_], camera_T_object: NDArray[np.float64],
                  object_id: int, views: NDArray[np.float32], label_path: Path) -> NDArray[np.float32]:
    """(M, 17) float32 rows of one object in the camera frame, in C order of (p, v, a, d)."""
    mu = labels.scores
    mask = (mu <= np.float32(FRIC_COEF_THRESH)) & (mu > np.float32(0)) & ~collision
    p, v, a, d = np.nonzero(mask)
    del mask
    picked = labels.offsets[p, v, a, d]  # (M, 3): angle, depth, width
    if not np.all(np.isfinite(picked)):
        raise InputError(label_path, "'offsets' holds non-finite values at selected grasps")
    template = template_rotations(-views[v], picked[:, 0])  # (M, 3, 3) float32
    pose = camera_T_object.astype(np.float32).astype(np.float64)  # graspnetAPI's float32 pose matrix
    rot = np.einsum("ij,mjk->mik", pose[:3, :3], template.astype(np.float64))
    t = labels.points[p].astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
    rows = np.empty((len(p), GRASP_COLUMNS), dtype=np.float64)
    rows[:, 0] = np.float32(1.1) - mu[p, v, a, d]  # float32 arithmetic, as graspnetAPI
    rows[:, 1] = picked[:, 2]
    rows[:, 2] = GRASP_HEIGHT
    rows[:, 3] = picked[:, 1]
    rows[:, 4:13] = rot.reshape(-1, 9)
    rows[:, 13:16] = t
    rows[:, 16] = object_id
    return rows.astype(np.float32)


def _iter_decoded(layout: SceneLayout, objects: Iterable[GraspNetObject], count: int,
                  selected: set[int]) -> Iterator[NDArray[np.float32]]:
    views = approach_views()
    with _open_npz(layout.collision_labels, "collision labels") as collision_npz:
        _collision_keys(collision_npz, layout.collision_labels, count, layout.object_list)
        for obj in objects:
            if obj.object_id not in selected:
                continue
            labels = read_object_labels(obj.label_path)
            collision = _member(collision_npz, f"arr_{obj.index}", layout.collision_labels)
            if collision.dtype != np.bool_:
                raise InputError(layout.collision_labels, f"arr_{obj.index} must be bool, got {collision.dtype}")
            if collision.shape != labels.scores.shape:
                raise InputError(layout.collision_labels,
                                 f"arr_{obj.index} (object {obj.object_id}) has shape {collision.shape}, "
                                 f"but {obj.label_path.name} has {labels.scores.shape}")
            yield decode_object(labels, collision, obj.camera_T_object, obj.object_id, views, obj.label_path)
            del labels, collision


# ---------------------------------------------------------------------------------------------
# the frame


def scene_objects(layout: SceneLayout, ann: int, table_T_camera: NDArray[np.float64]) -> tuple[GraspNetObject, ...]:
    """The objects of the list, with poses from the annotation XML; list and XML must agree in order."""
    ids = read_object_list(layout.object_list)
    xml_path = layout.annotation(ann)
    annotated = read_annotation(xml_path)
    xml_ids = [a.object_id for a in annotated]
    if len(xml_ids) != len(ids):
        raise InputError(xml_path, f"lists {len(xml_ids)} objects but {layout.object_list.name} lists {len(ids)}")
    for i, (listed, entry) in enumerate(zip(ids, xml_ids)):
        if listed != entry:
            raise InputError(xml_path, f"object {i} is {entry}, but {layout.object_list.name} has {listed} there "
                                       f"(the XML must list objects in the same order: {list(ids)})")
    objects = []
    for i, entry in enumerate(annotated):
        mesh, sdf = model_files(layout.model_dir(entry.object_id))
        objects.append(GraspNetObject(
            object_id=entry.object_id, index=i, name=entry.name,
            camera_T_object=entry.camera_T_object,
            table_T_object=table_T_camera @ entry.camera_T_object,
            label_path=layout.grasp_label(entry.object_id), mesh_path=mesh, sdf_path=sdf,
        ))
    return tuple(objects)


def read_frame(root: str | Path, scene: int, ann: int, camera: str,
               object_ids: Iterable[int] | None = None) -> GraspNetFrame:
    """Read frame `ann` of `scene` for `camera` ('kinect' or 'realsense').

    With `object_ids`, only those objects' labels are read and decoded (rows keep list order);
    the poses of all objects are returned either way.
    """
    root = Path(root)
    if camera not in CAMERAS:
        raise InputError(None, f"camera must be one of {list(CAMERAS)}, got {camera!r}")
    if scene < 0 or ann < 0:
        raise InputError(None, f"scene and annotation ids must be >= 0, got scene {scene}, annotation {ann}")
    if not root.is_dir():
        raise InputError(root, "GraspNet-1B root directory not found")
    layout = SceneLayout(root, scene, camera)
    if not layout.scene_dir.is_dir():
        raise InputError(layout.scene_dir, "scene directory not found")
    table_T_camera = read_table_T_camera(layout, ann)
    objects = scene_objects(layout, ann, table_T_camera)
    all_ids = tuple(o.object_id for o in objects)
    selected = set(all_ids) if object_ids is None else set(int(i) for i in object_ids)
    missing = sorted(selected - set(all_ids))
    if missing:
        raise InputError(layout.object_list, f"object {missing[0]} is not in scene {scene} (it lists {list(all_ids)})")
    for obj in objects:  # every file is there before any label is decoded
        if obj.object_id in selected and not obj.label_path.is_file():
            raise InputError(obj.label_path, "grasp labels not found")
    if not layout.collision_labels.is_file():
        raise InputError(layout.collision_labels, "collision labels not found")
    parts = list(_iter_decoded(layout, objects, len(objects), selected))
    array = np.concatenate(parts, axis=0) if parts else np.zeros((0, GRASP_COLUMNS), dtype=np.float32)
    return GraspNetFrame(
        root=root, scene=scene, ann=ann, camera=camera, grasp_array=array, objects=objects,
        decoded_ids=tuple(i for i in all_ids if i in selected),
        table_T_camera=table_T_camera, gravity_camera=table_gravity_in(table_T_camera[:3, :3]),
    )


def in_object_frame(frame: GraspNetFrame, object_id: int) -> ObjectFrameGrasps:
    """Object `object_id`'s grasps in its model frame (camera_T_object⁻¹ applied) and its gravity."""
    obj = frame.object(object_id)
    if object_id not in frame.decoded_ids:
        raise ValueError(f"object {object_id}'s grasps were not decoded in this frame")
    rows = frame.grasp_array[frame.grasp_array[:, 16] == object_id].astype(np.float64)
    grasps = Grasps(rows).transformed(invert_rigid(obj.camera_T_object))
    gravity = obj.table_T_object[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    return ObjectFrameGrasps(obj, grasps, gravity / np.linalg.norm(gravity), obj.table_T_object.copy())
