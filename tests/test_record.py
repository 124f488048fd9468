"""Recordings: trial .mcap and .rrd read back through their own libraries, verdict scenes, index.json, replay."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import trimesh
from conftest import critical_mass, grasp_row
from mcap.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from simgrasp.cli import main
from simgrasp.config import CoACDConfig, Config, SDFConfig, SimConfig
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.record.trials import SimRecorder
from simgrasp.sim.run import simulate_file
from simgrasp.sim.trial import HELD, SIM_ERROR
from simgrasp.store.dataset import write_dataset

TRIAL_TOPICS = {"/scene", "/tf", "/contacts", "/analytic", "/figures", "/events"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 6 x 6 x 20 cm box with two pairs, both simulated and recorded as mcap, rrd and npz (the raw samples)."""
    tmp = tmp_path_factory.mktemp("record")
    cfg = dataclasses.replace(Config(), sdf=SDFConfig(cache_dir=str(tmp / "sdf")),
                              coacd=CoACDConfig(cache_dir=str(tmp / "coacd")), sim=SimConfig(workers=1))
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.20))
    box.export(tmp / "box.stl")
    grasps = Grasps(np.stack([grasp_row([0, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.07, score=0.9),
                              grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07, score=0.8),
                              grasp_row([0, 0, -0.085], x=[0, 1, 0], y=[1, 0, 0], width=0.07, score=0.7)]))
    obj = make_object(box, cfg, mesh_path=str(tmp / "box.stl"), mass=0.5 * critical_mass())
    h5 = write_dataset(tmp / "box.h5", run_pairs(obj, grasps, cfg), cfg, source="test")
    rec = tmp / "rec"
    summary = simulate_file(h5, cfg, "all", SimRecorder(rec, "mcap,rrd,npz"), progress=False)
    assert len(summary.selected) == 2
    return {"h5": h5, "dir": rec, "cfg": cfg, "summary": summary, "tmp": tmp}


class JsonDecoder(DecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def read_mcap(path: Path) -> tuple[dict[str, str], dict[str, list], dict[str, dict[str, str]]]:
    """(topic -> schema name, topic -> [(log_time, decoded)], metadata records), through mcap's reader."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoder

    schemas: dict[str, str] = {}
    messages: dict[str, list] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[ProtobufDecoder(), JsonDecoder()])
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "no summary section or chunk index"
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            schemas[channel.topic] = schema.name
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return schemas, messages, meta


def raw(recorded, pair: int) -> dict[str, np.ndarray]:
    with np.load(recorded["dir"] / f"pair_{pair:06d}.npz") as data:
        return {k: data[k] for k in data.files}


def test_trial_mcap_reads_back_with_the_trajectory(recorded):
    pair = int(recorded["summary"].selected[0])
    samples = raw(recorded, pair)
    schemas, messages, meta = read_mcap(recorded["dir"] / f"pair_{pair:06d}.mcap")
    assert TRIAL_TOPICS <= set(schemas)
    assert schemas["/scene"] == schemas["/contacts"] == schemas["/analytic"] == "foxglove.SceneUpdate"
    assert schemas["/tf"] == "foxglove.FrameTransforms"
    n = len(samples["time"])
    assert n > 50
    for topic in ("/tf", "/contacts", "/figures"):
        assert len(messages[topic]) == n, topic
        times = np.array([t for t, _ in messages[topic]])
        assert np.all(np.diff(times) > 0), topic
        assert np.allclose(times / 1e9, samples["time"], atol=1e-9)
    last = {t.child_frame_id: t for t in messages["/tf"][-1][1].transforms}
    assert set(last) >= {"object", "left/base", "left/finger_1", "right/finger_2"}
    obj = last["object"]
    pose = [obj.translation.x, obj.translation.y, obj.translation.z,
            obj.rotation.w, obj.rotation.x, obj.rotation.y, obj.rotation.z]
    assert np.allclose(pose, samples["object_pose"][-1], atol=1e-12)
    assert [len(m.entities[0].arrows) for _, m in messages["/contacts"]] == samples["contact_count"].tolist()
    scene = {e.id: e for e in messages["/scene"][0][1].entities}
    assert {"object", "object/hulls", "left/base", "left/finger_1", "right/finger_2"} <= set(scene)
    assert scene["object"].frame_id == "object" and len(scene["object"].triangles[0].indices) == 36  # 12 triangles
    info = meta["simgrasp"]
    outcome = int(recorded["summary"].outcome[pair])
    assert info["pair"] == str(pair) and info["outcome_code"] == str(outcome)
    assert info["outcome"] == ("held" if outcome == HELD else info["outcome"])
    assert {"analytic_loss", "analytic_passed", "analytic_k_star"} <= set(info) and "yaml" in meta["config"]
    assert [m.message for _, m in messages["/events"]][-1] == f"outcome: {info['outcome']}"


def test_recorded_pads_touch_the_object_where_the_simulator_held_it(recorded):
    """The file's own geometry (scene triangles in their frames, moved by the last transforms) puts the
    four pads on the box's faces and the palms clear of it: one convention with the simulator."""
    pair = int(recorded["summary"].selected[0])
    assert recorded["summary"].outcome[pair] == HELD
    _, messages, _ = read_mcap(recorded["dir"] / f"pair_{pair:06d}.mcap")
    tf = {t.child_frame_id: t for t in messages["/tf"][-1][1].transforms}

    def world_T(frame: str) -> np.ndarray:
        t = tf[frame]
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]).as_matrix()
        T[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
        return T

    box = trimesh.creation.box(extents=(0.06, 0.06, 0.20)).apply_transform(world_T("object"))
    for entity in messages["/scene"][0][1].entities:
        if entity.frame_id == "object":
            continue
        T = world_T(entity.frame_id)
        points = np.array([[p.x, p.y, p.z] for p in entity.triangles[0].points]) @ T[:3, :3].T + T[:3, 3]
        deepest = trimesh.proximity.signed_distance(box, points).max()  # > 0 inside the box
        if "finger" in entity.frame_id:
            assert -1e-3 < deepest < 3e-3, entity.id
        else:
            assert deepest < -0.02, entity.id


def test_trial_rrd_loads_back_through_rerun(recorded):
    from rerun.chunk import RrdReader

    pair = int(recorded["summary"].selected[-1])
    samples = raw(recorded, pair)
    chunks = list(RrdReader(recorded["dir"] / f"pair_{pair:06d}.rrd").stream().to_chunks())
    entities = {c.entity_path for c in chunks}
    assert {"/world/object", "/world/object/mesh", "/world/left/base", "/world/left/finger_1",
            "/world/right/finger_2/pad", "/world/contacts", "/world/object/analytic/contacts",
            "/plots/slip_translation", "/plots/finger_opening_left", "/plots/pad_force", "/log"} <= entities
    rows = []
    for c in chunks:
        if c.entity_path == "/world/object" and "sim_time" in c.timeline_names:
            batch = c.to_record_batch()
            t = batch.column("sim_time").cast("int64").to_numpy()
            tr = np.array(batch.column("Transform3D:translation").to_pylist(), dtype=float).reshape(len(t), 3)
            q = np.array(batch.column("Transform3D:quaternion").to_pylist(), dtype=float).reshape(len(t), 4)
            rows += list(zip(t, tr, q))
    rows.sort(key=lambda r: r[0])
    assert len(rows) == len(samples["time"])
    assert rows[-1][0] == pytest.approx(samples["time"][-1] * 1e9, abs=1)
    assert np.allclose(rows[-1][1], samples["object_pose"][-1, :3], atol=1e-9)
    assert np.allclose(rows[-1][2], samples["object_pose"][-1, [4, 5, 6, 3]], atol=1e-6)  # xyzw, float32


def test_verdict_recording_holds_the_four_contacts_of_the_file(recorded, tmp_path):
    from rerun.chunk import RrdReader

    from simgrasp.record.verdict import record_verdicts

    entries = record_verdicts(recorded["h5"], tmp_path / "verdicts", "passed", recorded["cfg"])
    with h5py.File(recorded["h5"]) as h5:
        contacts = h5["pairs/contacts"][()]
        normals = h5["pairs/normals"][()]
        passed = h5["pairs/fc/passed"][()]
    assert [e["pair"] for e in entries] == np.flatnonzero(passed).tolist() and entries
    for e in entries:
        assert e["verdict"] == "passed"
        _, messages, meta = read_mcap(tmp_path / "verdicts" / e["files"]["mcap"])
        entity = messages["/analytic"][0][1].entities[0]
        assert entity.frame_id == "object"
        got = np.array([[s.pose.position.x, s.pose.position.y, s.pose.position.z] for s in entity.spheres])
        assert np.allclose(got, contacts[e["pair"]], atol=1e-12)
        assert len(entity.arrows) == 8  # four normals and four optimal forces
        assert meta["simgrasp"]["verdict"] == "passed" and "loss" in entity.texts[0].text
        tip = np.array([[a.pose.position.x, a.pose.position.y, a.pose.position.z] for a in entity.arrows[:4]])
        assert np.allclose(tip, contacts[e["pair"]]) and normals.shape[1] == 4
        points = [c for c in RrdReader(tmp_path / "verdicts" / e["files"]["rrd"]).stream().to_chunks()
                  if c.entity_path == "/world/object/analytic/contacts"]
        xyz = np.array(points[0].to_record_batch().column("Points3D:positions").to_pylist()[0], dtype=float)
        assert np.allclose(xyz, contacts[e["pair"]], atol=1e-6)
    index = json.loads((tmp_path / "verdicts" / "index.json").read_text())
    assert index["source"] == str(Path(recorded["h5"]).resolve())
    assert all((tmp_path / "verdicts" / f).is_file() for e in index["trials"] for f in e["files"].values())


def test_index_names_existing_files_and_replay_finds_the_pair(recorded, capsys):
    rec = recorded["dir"]
    index = json.loads((rec / "index.json").read_text())
    assert index["source"] == str(Path(recorded["h5"]).resolve())
    assert [e["pair"] for e in index["trials"]] == recorded["summary"].selected.tolist()
    for e in index["trials"]:
        assert set(e["files"]) == {"mcap", "rrd", "npz"} and e["outcome"] in ("held", "dropped", "sim error")
        assert all((rec / f).is_file() for f in e["files"].values())
    with h5py.File(recorded["h5"]) as h5:
        assert h5["pairs/sim"].attrs["record_dir"] == str(rec.resolve())
    pair = index["trials"][-1]["pair"]
    for where in (recorded["h5"], rec):
        assert main(["replay", str(where), "--pair", str(pair), "--print"]) == 0
        out = capsys.readouterr().out
        assert f"pair_{pair:06d}.rrd: pair {pair}, sim outcome" in out
        assert f"pair_{pair:06d}.mcap: pair {pair}" in out and "/tf" in out and "foxglove.FrameTransforms" in out
        assert f"rerun {rec / f'pair_{pair:06d}.rrd'}" in out
    assert main(["replay", str(rec), "--pair", "99", "--print"]) == 2
    assert "pair 99 has no recording" in capsys.readouterr().err


def test_outcomes_mcap_has_one_message_per_trial(recorded):
    _, messages, _ = read_mcap(recorded["dir"] / "outcomes.mcap")
    rows = [m for _, m in messages["/outcomes"]]
    s = recorded["summary"]
    assert [r["pair"] for r in rows] == s.selected.tolist()
    assert [r["outcome_code"] for r in rows] == s.outcome[s.selected].tolist()
    assert all(set(s.figures) <= set(r) and "analytic_passed" in r for r in rows)


def test_record_select_keeps_outcomes_by_name_and_disagreements(recorded):
    r = SimRecorder(recorded["tmp"] / "unused", "mcap", "held")
    r.wanted, r.passed = frozenset({1, 2}), {1: True, 2: False}
    assert r.keeps(1, HELD) and not r.keeps(1, 0) and not r.keeps(3, HELD)
    d = SimRecorder(recorded["tmp"] / "unused", "mcap", "disagree")
    d.wanted, d.passed = r.wanted, r.passed
    assert [d.keeps(1, HELD), d.keeps(1, 0), d.keeps(2, HELD), d.keeps(2, 0), d.keeps(1, SIM_ERROR)] == \
        [False, True, True, False, False]
    assert SimRecorder(recorded["tmp"] / "unused", "rrd", "sim error").select == "sim_error"


@pytest.mark.parametrize("args,message", [
    (["--record-select", "sideways"], "--record-select must be all, disagree, an outcome (dropped, held"),
    (["--record-format", "mcap,gif"], "--record-format takes a comma-separated list of mcap, rrd, npz"),
])
def test_bad_record_options_are_bad_input(recorded, tmp_path, args, message, capsys):
    before = Path(recorded["h5"]).read_bytes()
    assert main(["sim", str(recorded["h5"]), "--record", str(tmp_path / "r"), *args, "--no-progress"]) == 2
    assert message in capsys.readouterr().err
    assert Path(recorded["h5"]).read_bytes() == before and not (tmp_path / "r").exists()


def test_a_run_without_record_writes_no_recording_and_imports_no_recorder(recorded, tmp_path):
    work = tmp_path / "plain"
    work.mkdir()
    h5 = work / "box.h5"
    h5.write_bytes(Path(recorded["h5"]).read_bytes())
    code = ("import sys; from simgrasp.cli import main; rc = main(['sim', sys.argv[1], '--select', '1', "
            "'--overwrite', '--no-progress']); loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'mcap', "
            "'mcap_protobuf', 'foxglove_schemas_protobuf') or m.startswith('simgrasp.record')); "
            "print(rc, loaded)")
    out = subprocess.run([sys.executable, "-c", code, str(h5)], capture_output=True, text=True, cwd=work, check=True)
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout + out.stderr
    assert sorted(p.name for p in work.iterdir()) == ["box.h5"]
    with h5py.File(h5) as f:
        assert "record_dir" not in f["pairs/sim"].attrs and int((f["pairs/sim/outcome"][()] >= 0).sum()) == 1


def test_sim_record_with_nothing_new_to_simulate_names_no_recording(recorded, tmp_path, capsys):
    # every pair of the file is simulated already: the run records nothing and must not say it did
    out_dir = tmp_path / "again"
    assert main(["sim", str(recorded["h5"]), "--select", "all", "--record", str(out_dir), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "nothing recorded" in printed and "recordings:" not in printed
    assert not (out_dir / "index.json").exists() and not (out_dir / "outcomes.mcap").exists()
