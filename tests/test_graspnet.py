"""GraspNet-1B reader, CLI and fixture, against a literal decoding of graspnet-1b-format.md.

The reference below is written from the format document alone, one grasp at a time: explicit loops
over objects (list order) and p, v, a, d (C order), the views built per i in float32, the rotation
and quaternion formulas written out. The reader must match it row for row to < 1e-6.
"""

from __future__ import annotations

import math
import shutil
import struct
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
import trimesh
import yaml

import simgrasp.graspnet.reader as graspnet_module
from simgrasp.cli import main
from simgrasp.errors import InputError
from simgrasp.graspnet.fixture import write_fixture
from simgrasp.graspnet.input import fit_widths, graspnet_input
from simgrasp.graspnet.labels import approach_views
from simgrasp.graspnet.reader import in_object_frame, read_frame
from simgrasp.grasps.array import Grasps

SCENE = 0


@pytest.fixture(scope="module")
def fixture_tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("graspnet")
    return write_fixture(root, seed=7)


@pytest.fixture
def tree_copy(fixture_tree, tmp_path):
    """A private copy to break."""
    root = tmp_path / "gn"
    shutil.copytree(fixture_tree.root, root)
    return root


# ---------------------------------------------------------------------------------------------
# the literal reference decoding


def ref_views(float32: bool = True) -> list[tuple]:
    """The 300 views per the document, one i at a time."""
    views = []
    for i in range(300):
        if float32:
            f = np.float32
            fi = f(i)
            z = (f(2) * fi + f(1)) / f(300) - f(1)
            arg = f(2) * fi * f(math.pi) * f((math.sqrt(5) - 1) / 2)
            r = np.sqrt(f(1) - z * z)
            views.append((r * np.cos(arg), r * np.sin(arg), z))
        else:
            z = (2 * i + 1) / 300 - 1
            arg = 2 * i * math.pi * (math.sqrt(5) - 1) / 2
            r = math.sqrt(1 - z * z)
            views.append((r * math.cos(arg), r * math.sin(arg), z))
    return views


def ref_rotation(a, theta) -> np.ndarray:
    """R = [ax ay az] · Rx(θ), in float64, from the document."""
    a = [float(x) for x in a]
    n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    ax = [a[0] / n, a[1] / n, a[2] / n]
    ay = [-a[1], a[0], 0.0]
    m = math.sqrt(ay[0] ** 2 + ay[1] ** 2)
    ay = [0.0, 1.0, 0.0] if m == 0 else [ay[0] / m, ay[1] / m, 0.0]
    az = [ax[1] * ay[2] - ax[2] * ay[1], ax[2] * ay[0] - ax[0] * ay[2], ax[0] * ay[1] - ax[1] * ay[0]]
    frame = np.array([[ax[0], ay[0], az[0]], [ax[1], ay[1], az[1]], [ax[2], ay[2], az[2]]])
    c, s = math.cos(float(theta)), math.sin(float(theta))
    return frame @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ref_quaternion(w, x, y, z) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def ref_poses(root: Path, camera: str, ann: int) -> list[tuple[int, np.ndarray]]:
    """(object_id, camera_T_object) from the annotation XML, children by position."""
    xml = root / "scenes" / f"scene_{SCENE:04d}" / camera / "annotations" / f"{ann:04d}.xml"
    out = []
    for obj in ET.parse(xml).getroot():
        pos = [float(v) for v in obj[3].text.split()]
        w, x, y, z = (float(v) for v in obj[4].text.split())
        pose = np.eye(4)
        pose[:3, :3] = ref_quaternion(w, x, y, z)
        pose[:3, 3] = pos
        out.append((int(obj[0].text), pose))
    return out


def ref_table_T_camera(root: Path, camera: str, ann: int) -> np.ndarray:
    cam = root / "scenes" / f"scene_{SCENE:04d}" / camera
    return np.load(cam / "cam0_wrt_table.npy") @ np.load(cam / "camera_poses.npy")[ann]


def ref_decode(root: Path, camera: str, ann: int, views=None, swap_collision: bool = False) -> np.ndarray:
    """loadGrasp per the document, one grasp at a time."""
    views = ref_views() if views is None else views
    listed = [int(line) for line in (root / "scenes" / f"scene_{SCENE:04d}" / "object_id_list.txt").read_text().split()]
    poses = ref_poses(root, camera, ann)
    assert [i for i, _ in poses] == listed
    collision_npz = np.load(root / "collision_label" / f"scene_{SCENE:04d}" / "collision_labels.npz")
    parts = []
    for i, (object_id, pose) in enumerate(poses):
        j = (len(poses) - 1 - i) if swap_collision else i
        labels = np.load(root / "grasp_label" / f"{object_id:03d}_labels.npz")
        points = labels["points"].tolist()
        offsets = labels["offsets"].tolist()
        scores = labels["scores"].tolist()
        collision = collision_npz[f"arr_{j}"].tolist()
        rows = []
        for p in range(len(points)):
            for v in range(300):
                for a in range(12):
                    for d in range(4):
                        mu = scores[p][v][a][d]
                        if not (mu <= 0.4 and mu > 0 and not collision[p][v][a][d]):
                            continue
                        angle, depth, width = offsets[p][v][a][d]
                        approach = [-views[v][0], -views[v][1], -views[v][2]]
                        rot = pose[:3, :3] @ ref_rotation(approach, np.float32(angle))
                        t = pose[:3, :3] @ np.array(points[p]) + pose[:3, 3]
                        rows.append([1.1 - mu, width, 0.02, depth, *rot.reshape(9), *t, object_id])
        parts.append(np.array(rows, dtype=np.float32).reshape(-1, 17))
    return np.concatenate(parts)


# ---------------------------------------------------------------------------------------------
# the reader


@pytest.mark.parametrize("camera", ["kinect", "realsense"])
@pytest.mark.parametrize("ann", [0, 1, 2])
def test_reader_matches_the_literal_reference_row_for_row(fixture_tree, camera, ann):
    frame = read_frame(fixture_tree.root, SCENE, ann, camera)
    expected = ref_decode(fixture_tree.root, camera, ann)
    assert frame.grasp_array.dtype == np.float32 and frame.grasp_array.shape == expected.shape
    assert len(expected) > 20
    assert np.abs(frame.grasp_array.astype(np.float64) - expected).max() < 1e-6
    # rows come object by object in list order (12 before 5: not sorted)
    ids = frame.grasp_array[:, 16]
    assert list(dict.fromkeys(ids.tolist())) == [12.0, 5.0]
    assert frame.object_ids == (12, 5)


def test_fixture_makes_order_and_precision_mistakes_visible(fixture_tree):
    root = fixture_tree.root
    frame = read_frame(root, SCENE, 1, "kinect")
    # collision labels taken in the wrong order give other rows
    swapped = ref_decode(root, "kinect", 1, swap_collision=True)
    assert swapped.shape != frame.grasp_array.shape or np.abs(swapped - frame.grasp_array).max() > 1e-3
    # float64 views move grasps by more than the tolerance
    views64 = ref_views(float32=False)
    assert max(abs(a - float(b)) for v64, v32 in zip(views64, ref_views()) for a, b in zip(v64, v32)) > 1e-5
    decoded64 = ref_decode(root, "kinect", 1, views=views64)
    assert np.abs(decoded64.astype(np.float64) - frame.grasp_array).max() > 1e-6
    # the labels' own 'collision' differs from the scene's on the selectable cells, so it must be ignored
    labels = np.load(root / "grasp_label" / "012_labels.npz")
    scene_collision = np.load(root / "collision_label" / "scene_0000" / "collision_labels.npz")["arr_0"]
    valid = (labels["scores"] > 0) & (labels["scores"] <= 0.4)
    assert np.any(labels["collision"][valid] != scene_collision[valid])
    # both sides of 0.4, invalid −1 and μ = 0 cells are all present
    mu = labels["scores"]
    assert np.any(mu == -1) and np.any(mu == 0) and np.any(mu == 0.4) and np.any(mu == 0.5)


def test_views_are_float32_as_documented():
    views = approach_views()
    assert views.dtype == np.float32 and views.shape == (300, 3)
    assert np.abs(views - np.array(ref_views(), dtype=np.float64)).max() < 1e-6
    assert np.allclose(np.linalg.norm(views, axis=1), 1, atol=1e-6)


def test_mu_is_compared_in_float32_like_graspnetapi(fixture_tree, tree_copy):
    """graspnetAPI casts scores to float32 first: float32(0.4) stored as float64 passes, the next float32 does not."""
    path = tree_copy / "grasp_label" / "005_labels.npz"
    labels = dict(np.load(path))
    collision = np.load(tree_copy / "collision_label" / "scene_0000" / "collision_labels.npz")["arr_1"]
    free = np.argwhere(~collision & (labels["scores"] == -1))
    at_threshold, above = tuple(free[0]), tuple(free[1])
    labels["scores"][at_threshold] = float(np.float32(0.4))  # 0.4000000059604645 > 0.4 in float64
    labels["scores"][above] = float(np.nextafter(np.float32(0.4), np.float32(1.0)))
    np.savez(path, **labels)
    before = read_frame(fixture_tree.root, SCENE, 0, "kinect", object_ids=[5]).grasp_array
    after = read_frame(tree_copy, SCENE, 0, "kinect", object_ids=[5]).grasp_array
    assert len(after) == len(before) + 1


def test_gravity_from_a_known_table_rotation(fixture_tree):
    root = fixture_tree.root
    # cam0_wrt_table of the kinect is Rz(20°)·Rx(180° + 30°), written by hand here
    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    c, s = math.cos(math.radians(210)), math.sin(math.radians(210))
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    table = np.load(root / "scenes" / "scene_0000" / "kinect" / "cam0_wrt_table.npy")
    assert np.allclose(table[:3, :3], rz @ rx, atol=1e-12)
    # gravity in camera 0: −(row 2 of Rz·Rx) = −(0, sin 210°, cos 210°) = (0, 1/2, √3/2)
    frame = read_frame(root, SCENE, 0, "kinect", object_ids=[])
    assert np.allclose(frame.gravity_camera, [0.0, 0.5, math.sqrt(3) / 2], atol=1e-12)
    # every frame tilts by 5°·(K mod 4) more, and the realsense by 4° more: gravity (0, sin τ, cos τ)
    for camera in ("kinect", "realsense"):
        for ann in fixture_tree.anns:
            tau = math.radians(30 + 5 * (ann % 4) + (4 if camera == "realsense" else 0))
            frame = read_frame(root, SCENE, ann, camera, object_ids=[])
            assert np.allclose(frame.gravity_camera, [0.0, math.sin(tau), math.cos(tau)], atol=1e-9)
            assert np.allclose(frame.table_T_camera, ref_table_T_camera(root, camera, ann), atol=1e-12)


def test_object_poses_in_camera_and_table_frames(fixture_tree):
    root = fixture_tree.root
    for camera in ("kinect", "realsense"):
        for ann in fixture_tree.anns:
            frame = read_frame(root, SCENE, ann, camera, object_ids=[])
            for (object_id, pose), obj in zip(ref_poses(root, camera, ann), frame.objects):
                assert obj.object_id == object_id
                assert np.allclose(obj.camera_T_object, pose, atol=1e-12)
                assert np.allclose(obj.table_T_object, ref_table_T_camera(root, camera, ann) @ pose, atol=1e-12)
                # every camera and frame sees the same table pose, up to the XML's 4 decimals
                assert np.allclose(obj.table_T_object, fixture_tree.table_T_object[object_id], atol=1e-3)
                assert obj.mesh_path == root / "models" / f"{object_id:03d}" / "nontextured.ply"
                assert obj.sdf_path == root / "models" / f"{object_id:03d}" / "textured.sdf"


def test_object_frame_grasps_and_gravity(fixture_tree):
    root = fixture_tree.root
    frame = read_frame(root, SCENE, 2, "realsense")
    view = in_object_frame(frame, 5)
    # the cylinder lies on its side (table_R_object = Rz(−40°)·Rx(90°)): its −y axis points down
    assert np.allclose(view.gravity, [0.0, -1.0, 0.0], atol=1e-3)
    obj = frame.object(5)
    assert np.allclose(view.gravity, obj.camera_T_object[:3, :3].T @ frame.gravity_camera, atol=1e-9)
    assert np.array_equal(view.world_T_object, obj.table_T_object)
    # in the model frame the pose cancels: t is a label point and R the template rotation
    labels = np.load(root / "grasp_label" / "005_labels.npz")
    t = view.grasps.translations
    gaps = np.linalg.norm(t[:, None, :] - labels["points"][None], axis=2).min(axis=1)
    assert len(view.grasps) > 5 and gaps.max() < 1e-6
    assert np.all(view.grasps.object_ids == 5)
    rot = view.grasps.rotations
    assert np.abs(np.einsum("nji,njk->nik", rot, rot) - np.eye(3)).max() < 1e-5


def test_reads_labels_lazily_object_by_object(fixture_tree, monkeypatch):
    events: list[tuple[str, ...]] = []
    real_load = np.load

    class Recorder:
        def __init__(self, npz, name):
            self._npz, self._name = npz, name

        @property
        def files(self):
            return self._npz.files

        def __getitem__(self, key):
            events.append(("get", self._name, key))
            return self._npz[key]

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.close()

        def close(self):
            events.append(("close", self._name))
            self._npz.close()

    def recording_load(path, *args, **kwargs):
        out = real_load(path, *args, **kwargs)
        if isinstance(out, np.lib.npyio.NpzFile):
            events.append(("open", Path(path).name))
            return Recorder(out, Path(path).name)
        return out

    monkeypatch.setattr(np, "load", recording_load)
    read_frame(fixture_tree.root, SCENE, 0, "kinect")
    order = [e for e in events if e[0] != "get" or e[1] == "collision_labels.npz"]
    assert order == [
        ("open", "collision_labels.npz"),
        ("open", "012_labels.npz"), ("close", "012_labels.npz"), ("get", "collision_labels.npz", "arr_0"),
        ("open", "005_labels.npz"), ("close", "005_labels.npz"), ("get", "collision_labels.npz", "arr_1"),
        ("close", "collision_labels.npz"),
    ]
    assert {e[2] for e in events if e[0] == "get" and e[1] == "012_labels.npz"} == {"points", "offsets", "scores"}
    # one object only: the other's labels are never opened
    events.clear()
    frame = read_frame(fixture_tree.root, SCENE, 0, "kinect", object_ids=[5])
    assert ("open", "012_labels.npz") not in events and ("get", "collision_labels.npz", "arr_0") not in events
    assert set(frame.grasp_array[:, 16].tolist()) == {5.0} and frame.decoded_ids == (5,)


# ---------------------------------------------------------------------------------------------
# the fixture itself


def read_png(path: Path) -> np.ndarray:
    """Grey 8/16-bit or RGB 8-bit, filter 0 (what the writer produces)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0] == zlib.crc32(kind + body)
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, color = header[:4]
    channels = 3 if color == 2 else 1
    dtype = ">u2" if depth == 16 else np.uint8
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, -1)
    assert np.all(rows[:, 0] == 0)
    return np.frombuffer(rows[:, 1:].tobytes(), dtype).reshape(height, width, channels).squeeze()


def test_fixture_has_the_documented_layout(fixture_tree):
    root = fixture_tree.root
    scene = root / "scenes" / "scene_0000"
    assert (scene / "object_id_list.txt").read_text() == "12\n5\n"
    assert np.load(scene / "rs_wrt_kn.npy").shape == (4, 4)
    for camera in ("kinect", "realsense"):
        cam = scene / camera
        assert np.load(cam / "camera_poses.npy").shape == (256, 4, 4)
        assert np.load(cam / "cam0_wrt_table.npy").shape == (4, 4)
        camK = np.load(cam / "camK.npy")
        assert camK.shape == (3, 3)
        for ann in fixture_tree.anns:
            meta = scipy.io.loadmat(cam / "meta" / f"{ann:04d}.mat")
            assert meta["poses"].shape == (3, 4, 2) and meta["poses"].dtype == np.float32
            assert meta["cls_indexes"].tolist() == [[13, 6]]
            for k, (_, pose) in enumerate(ref_poses(root, camera, ann)):
                assert np.allclose(meta["poses"][:, :, k], pose[:3], atol=1e-3)
            depth = read_png(cam / "depth" / f"{ann:04d}.png")
            assert depth.dtype == np.dtype(">u2") and depth.shape == (36, 64)
            cx, cy = int(camK[0, 2]), int(camK[1, 2])
            # the kinect sits 0.6·cos τ_kinect above the table, so its optical axis meets it after that / cos τ
            tau_kinect, tau = (math.radians(fixture_tree.camera_tilt_deg(c, ann)) for c in ("kinect", camera))
            assert abs(int(depth[cy, cx]) - 600 * math.cos(tau_kinect) / math.cos(tau)) < 10
            assert set(np.unique(read_png(cam / "label" / f"{ann:04d}.png")).tolist()) <= {0, 13, 6}
            assert read_png(cam / "rgb" / f"{ann:04d}.png").shape == (36, 64, 3)
    for object_id in (12, 5):
        model = root / "models" / f"{object_id:03d}"
        mesh = trimesh.load(model / "nontextured.ply", force="mesh")
        assert mesh.is_watertight and np.allclose(trimesh.load(model / "textured.obj", force="mesh").volume, mesh.volume)
        labels = np.load(root / "grasp_label" / f"{object_id:03d}_labels.npz")
        assert labels["points"].shape == (8, 3) and labels["offsets"].shape == (8, 300, 12, 4, 3)
        assert labels["collision"].dtype == bool and labels["scores"].shape == (8, 300, 12, 4)
    collision = np.load(root / "collision_label" / "scene_0000" / "collision_labels.npz")
    assert sorted(collision.files) == ["arr_0", "arr_1"] and collision["arr_0"].dtype == bool


def test_fixture_sdf_reads_back_with_the_right_sign(fixture_tree, tmp_path):
    from simgrasp.objects.sdf import read_sdfgen

    grid = read_sdfgen(fixture_tree.root / "models" / "005" / "textured.sdf")
    phi, _ = grid.query(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.039], [0.03, 0.0, 0.0]]))
    assert phi[0] == pytest.approx(-0.02, abs=2e-3) and phi[1] < 0 < phi[2]


def test_fixture_is_deterministic_for_a_seed(fixture_tree, tmp_path):
    again = write_fixture(tmp_path / "again", seed=7)
    for name in ("012_labels.npz", "005_labels.npz"):
        a, b = np.load(fixture_tree.root / "grasp_label" / name), np.load(again.root / "grasp_label" / name)
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    assert np.array_equal(read_frame(again.root, SCENE, 1, "kinect").grasp_array,
                          read_frame(fixture_tree.root, SCENE, 1, "kinect").grasp_array)


# ---------------------------------------------------------------------------------------------
# the CLI


@pytest.fixture
def config_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}}))
    return path


def test_graspnet_verb_writes_the_graspgroup_array(fixture_tree, tmp_path, capsys):
    out = tmp_path / "frame_grasps"  # no .npy suffix: written exactly there
    assert main(["graspnet", str(fixture_tree.root), "--scene", "0", "--ann", "2", "--camera", "realsense",
                 "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    array = np.load(out)
    assert array.dtype == np.float32 and array.shape[1] == 17
    expected = ref_decode(fixture_tree.root, "realsense", 2)
    assert array.shape == expected.shape and np.abs(array.astype(np.float64) - expected).max() < 1e-6


def test_pairs_on_a_graspnet_frame_end_to_end(fixture_tree, tmp_path, capsys):
    root = fixture_tree.root
    out = tmp_path / "o5.h5"
    # the fixture's labels are synthetic (valid in format, not collision-checked): every one of
    # object 5's grasps hits the object or the table, so the collision stage is off here for pairs to
    # reach force closure (the frame's table and neighbours: test_scene_neighbours_and_table_for_collision)
    config_file = tmp_path / "c.yaml"
    config_file.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "cache")}, "collision": {"enabled": False}}))
    code = main(["pairs", "--graspnet", str(root), "--scene", "0", "--ann", "1", "--camera", "kinect",
                 "--object", "5", "--density", "800", "--config", str(config_file), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    # the object-frame gravity, derived here from the files: R_object←table @ (0, 0, −1)
    pose = dict(ref_poses(root, "kinect", 1))[5]
    table_T_object = ref_table_T_camera(root, "kinect", 1) @ pose
    expected_gravity = table_T_object[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    with h5py.File(out) as h5:
        assert h5["object/world_T_object"].shape == (4, 4)
        assert np.allclose(h5["object/world_T_object"][()], table_T_object, atol=1e-12)
        assert np.allclose(h5["object/gravity"][()], expected_gravity, atol=1e-9)
        assert np.allclose(h5["object/gravity"][()], [0.0, -1.0, 0.0], atol=1e-3)  # lying on its side
        mesh = trimesh.load(root / "models" / "005" / "nontextured.ply", force="mesh")
        assert h5["object/mass"][()] == pytest.approx(800 * mesh.volume, rel=1e-6)
        assert h5.attrs["source"].startswith("graspnet:")
        grasps = Grasps(h5["grasps"][()])
        assert h5["stats"].attrs["grasps_in"] == int(np.count_nonzero(ref_decode(root, "kinect", 1)[:, 16] == 5))
        assert h5["stats"].attrs["fc_input"] > 0
    points = np.load(root / "grasp_label" / "005_labels.npz")["points"]
    gaps = np.linalg.norm(grasps.translations[:, None, :] - points[None], axis=2).min(axis=1)
    assert gaps.max() < 1e-6  # /grasps are in the object (model) frame


def test_dataset_sdf_is_used_on_request(fixture_tree, cfg):
    gn = graspnet_input(fixture_tree.root, SCENE, 0, "kinect", 12, cfg, mass=0.1, dataset_sdf=True)
    assert gn.obj.sdf.spacing == pytest.approx(0.003) and gn.obj.mass == pytest.approx(0.1)
    assert gn.obj.sdf.query(np.zeros((1, 3)))[0][0] < 0
    assert np.allclose(gn.obj.gravity, [0, 0, -1], atol=1e-3)  # the box stands upright


def test_float32_widths_at_the_gripper_opening_are_kept():
    rows = np.zeros((3, 17))
    rows[:, 4:13] = np.eye(3).reshape(9)
    rows[:, 1] = [np.float32(0.1), 0.08, 0.12]
    fitted, dropped = fit_widths(Grasps(rows), 0.1)
    assert dropped == 1 and fitted.widths.tolist() == [0.1, 0.08]


def break_tree(root: Path, kind: str) -> str:
    """Damage the copy; return the text the error line must contain."""
    scene = root / "scenes" / "scene_0000"
    collision = root / "collision_label" / "scene_0000" / "collision_labels.npz"
    if kind == "blank_line":
        (scene / "object_id_list.txt").write_text("12\n\n5\n")
        return "object_id_list.txt: line 2 is blank"
    if kind == "collision_count":
        arrays = dict(np.load(collision))
        np.savez(collision, **arrays, arr_2=arrays["arr_0"])
        return "collision_labels.npz: holds 3 collision labels but object_id_list.txt lists 2 objects"
    if kind == "missing_xml":
        (scene / "kinect" / "annotations" / "0000.xml").unlink()
        return "0000.xml: annotation XML not found"
    if kind == "missing_labels":
        (root / "grasp_label" / "005_labels.npz").unlink()
        return "005_labels.npz: grasp labels not found"
    if kind == "label_shape":
        path = root / "grasp_label" / "012_labels.npz"
        labels = dict(np.load(path))
        labels["offsets"] = labels["offsets"][:, :, :, :3]
        np.savez(path, **labels)
        return "012_labels.npz: 'offsets' must have shape (8, 300, 12, 4, 3)"
    if kind == "xml_order":
        (scene / "object_id_list.txt").write_text("5\n12\n")
        return "0000.xml: object 0 is 12, but object_id_list.txt has 5 there"
    if kind == "collision_shape":
        arrays = dict(np.load(collision))
        arrays["arr_1"] = arrays["arr_1"][:5]
        np.savez(collision, **arrays)
        return "collision_labels.npz: arr_1 (object 5) has shape (5, 300, 12, 4)"
    if kind == "camera_poses":
        np.save(scene / "kinect" / "camera_poses.npy", np.zeros((256, 4, 4)))
        return "camera_poses.npy: camera_poses[0] is not a rigid transform"
    raise AssertionError(kind)


BAD = ["blank_line", "collision_count", "missing_xml", "missing_labels", "label_shape", "xml_order",
       "collision_shape", "camera_poses"]


@pytest.mark.parametrize("kind", BAD)
def test_bad_graspnet_input_exits_2_naming_the_file(tree_copy, tmp_path, kind, capsys):
    expect = break_tree(tree_copy, kind)
    out = tmp_path / "g.npy"
    code = main(["graspnet", str(tree_copy), "--scene", "0", "--ann", "0", "--camera", "kinect", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and expect in err and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".g.npy*"))


@pytest.mark.parametrize("kind", ["blank_line", "collision_count", "missing_labels"])
def test_bad_graspnet_input_to_pairs_exits_2_without_output(tree_copy, tmp_path, config_file, kind, capsys):
    expect = break_tree(tree_copy, kind)
    out = tmp_path / "o.h5"
    code = main(["pairs", "--graspnet", str(tree_copy), "--scene", "0", "--ann", "0", "--camera", "kinect",
                 "--object", "5", "--config", str(config_file), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expect in err
    assert not out.exists() and not list(tmp_path.glob(".o.h5*"))


@pytest.mark.parametrize("argv,expect", [
    (["--object", "7"], "object 7 is not in scene 0"),
    (["--mesh", "m.stl"], "not both"),
    ([], "--graspnet needs --object"),
])
def test_pairs_graspnet_argument_errors(fixture_tree, tmp_path, argv, expect, capsys):
    base = ["pairs", "--graspnet", str(fixture_tree.root), "--scene", "0", "--ann", "0", "--camera", "kinect"]
    out = tmp_path / "o.h5"
    assert main([*base, *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expect in err and not out.exists()


def test_reader_errors_are_input_errors(fixture_tree):
    with pytest.raises(InputError, match="camera must be one of"):
        read_frame(fixture_tree.root, SCENE, 0, "zed")
    with pytest.raises(InputError, match="scene_0003: scene directory not found"):
        read_frame(fixture_tree.root, 3, 0, "kinect")
    with pytest.raises(InputError, match="0005.xml: annotation XML not found"):
        read_frame(fixture_tree.root, SCENE, 5, "kinect")
    assert graspnet_module.FRIC_COEF_THRESH == 0.4


def test_scene_neighbours_and_table_for_collision(fixture_tree, cfg):
    from simgrasp.graspnet.input import graspnet_input

    target, other = fixture_tree.object_ids
    gn = graspnet_input(fixture_tree.root, fixture_tree.scene, 0, "kinect", target, cfg, mass=0.2)
    assert len(gn.scene.obstacles) == 1
    # the neighbour's pose through the camera frame, from the XML directly: camK_T_target⁻¹ camK_T_other
    poses = dict(ref_poses(fixture_tree.root, "kinect", 0))
    expected = np.linalg.inv(poses[target]) @ poses[other]
    assert np.allclose(gn.scene.obstacles[0].object_T_obstacle, expected, atol=1e-6)
    # the table is z-up in the table frame: its normal is against gravity, and nothing lies below it
    table = gn.scene.table
    assert np.allclose(table.normal, -gn.obj.gravity, atol=1e-9)
    heights = (gn.obj.mesh.vertices - table.point) @ table.normal
    assert heights.min() >= -1e-9
