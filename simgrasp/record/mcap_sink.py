"""MCAP for Foxglove: the well-known foxglove.* protobuf schemas, chunked, zstd-compressed, with the
summary section and message index written so that Foxglove seeks.

Topics of a trial (log time = simulation time; the static topics at t = 0):
- ``/scene`` foxglove.SceneUpdate, once: the object's mesh (``object``), its CoACD hulls
  (``object/hulls``), each gripper part in its moving frame (frame-locked);
- ``/tf`` foxglove.FrameTransforms, one per sample: world → object, world → <side>/base,
  world → <side>/finger_k;
- ``/contacts`` foxglove.SceneUpdate, one per sample: the forces on the object at the
  object–gripper contacts, as arrows from the contact points (1 mm per N), world frame;
- ``/analytic`` foxglove.SceneUpdate, once: the four analytic contacts, inward normals (2 cm) and
  optimal forces (1 mm per N), object frame;
- ``/figures`` JSON (schema ``simgrasp.TrialFigures``), one per sample: phase, slip, finger
  openings, pad force, contact count, for Foxglove's plot panel;
- ``/events`` foxglove.Log: each phase as it starts, then the outcome.
Metadata records: ``simgrasp`` (pair, analytic loss, pass and k*, outcome, the trial's figures) and
``config`` (the resolved YAML).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.fileio.atomic import atomic_output
from simgrasp.record.samples import (
    FORCE_SCALE,
    NORMAL_LENGTH,
    Part,
    TrialSamples,
    Verdict,
    phase_name,
)

CHUNK_SIZE = 256 * 1024
LIBRARY = "simgrasp"
CONTACT_COLOR = (0.95, 0.2, 0.2, 1.0)
NORMAL_COLOR = (0.2, 0.5, 1.0, 1.0)
ANALYTIC_FORCE_COLOR = (0.1, 0.8, 0.3, 1.0)


def ns(t: float) -> int:
    return int(round(float(t) * 1e9))


class McapFile:
    """A thin writer over mcap's: protobuf and JSON channels by topic, metadata, one finish."""

    def __init__(self, fh: BinaryIO) -> None:
        self.writer = Writer(fh, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self.writer.start(profile="", library=LIBRARY)
        self.channels: dict[str, int] = {}

    def proto(self, topic: str, message: Any, t_ns: int) -> None:
        if topic not in self.channels:
            schema = register_schema(self.writer, type(message))
            self.channels[topic] = self.writer.register_channel(topic=topic, message_encoding="protobuf",
                                                                schema_id=schema)
        self.writer.add_message(self.channels[topic], log_time=t_ns, publish_time=t_ns,
                                data=message.SerializeToString())

    def json(self, topic: str, schema_name: str, schema: dict[str, Any], record: dict[str, Any], t_ns: int) -> None:
        if topic not in self.channels:
            sid = self.writer.register_schema(name=schema_name, encoding="jsonschema",
                                              data=json.dumps(schema).encode())
            self.channels[topic] = self.writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        self.writer.add_message(self.channels[topic], log_time=t_ns, publish_time=t_ns,
                                data=json.dumps(record, allow_nan=False).encode())

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self.writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def finish(self) -> None:
        self.writer.finish()


def clean(value: float) -> float | None:
    """JSON has no NaN: a NaN figure is null."""
    return float(value) if np.isfinite(value) else None


def _color(c: Sequence[float]) -> Color:
    return Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _pose(p: Sequence[float] = (0, 0, 0), q_wxyz: Sequence[float] = (1, 0, 0, 0)) -> Pose:
    return Pose(position=Vector3(x=p[0], y=p[1], z=p[2]),
                orientation=Quaternion(w=q_wxyz[0], x=q_wxyz[1], y=q_wxyz[2], z=q_wxyz[3]))


def _x_to(directions: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 4) quaternions (w, x, y, z) turning +x onto each direction (N, 3)."""
    d = directions / np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-300)
    q = np.zeros((len(d), 4))
    q[:, 0] = 1.0 + d[:, 0]
    q[:, 1:] = np.cross([1.0, 0.0, 0.0], d)
    opposite = q[:, 0] < 1e-9
    q[opposite] = [0.0, 0.0, 0.0, 1.0]  # half a turn about z
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def add_arrows(entity: SceneEntity, origins: NDArray[np.float64], vectors: NDArray[np.float64],
               color: Sequence[float]) -> None:
    """Arrows from each origin (N, 3) along each vector (N, 3); zero vectors are left out.

    Fields are set in place (`add()`): building the nested messages by keyword costs several times more."""
    lengths = np.linalg.norm(vectors, axis=1)
    keep = lengths > 1e-6
    rgba = _color(color)
    for (ox, oy, oz), L, (qw, qx, qy, qz) in zip(origins[keep].tolist(), lengths[keep].tolist(),
                                                 _x_to(vectors[keep]).tolist()):
        a = entity.arrows.add()
        a.pose.position.x, a.pose.position.y, a.pose.position.z = ox, oy, oz
        o = a.pose.orientation
        o.w, o.x, o.y, o.z = qw, qx, qy, qz
        a.shaft_length, a.head_length, a.shaft_diameter, a.head_diameter = 0.8 * L, 0.2 * L, 0.0015, 0.004
        a.color.CopyFrom(rgba)


def add_spheres(entity: SceneEntity, points: NDArray[np.float64], size: float, color: Sequence[float]) -> None:
    rgba = _color(color)
    for x, y, z in points.tolist():
        sphere = entity.spheres.add()
        sphere.pose.position.x, sphere.pose.position.y, sphere.pose.position.z = x, y, z
        sphere.pose.orientation.w = 1.0
        sphere.size.x = sphere.size.y = sphere.size.z = size
        sphere.color.CopyFrom(rgba)


def triangles(part: Part) -> TriangleListPrimitive:
    t = TriangleListPrimitive(pose=_pose(), color=_color(part.color), indices=part.faces.reshape(-1).tolist())
    for x, y, z in part.vertices.tolist():
        point = t.points.add()
        point.x, point.y, point.z = x, y, z
    return t


def scene_update(parts: Sequence[Part], t_ns: int) -> SceneUpdate:
    """One entity per frame and name folder: ``object`` (the mesh), ``object/hulls``, ``left/base``
    (palm and wrist), ``left/finger_1``, ...; a verdict's grippers are ``object/left`` and ``object/right``."""
    entities: dict[str, SceneEntity] = {}
    for part in parts:
        folder = part.name.rpartition("/")[0]
        ident = f"{part.frame}/{folder}" if folder else part.frame
        if ident not in entities:
            entities[ident] = SceneEntity(frame_id=part.frame, id=ident, frame_locked=True)
            entities[ident].timestamp.FromNanoseconds(t_ns)
        entities[ident].triangles.append(triangles(part))
    return SceneUpdate(entities=list(entities.values()))


def analytic_entity(contacts: NDArray[np.float64], normals: NDArray[np.float64], forces: NDArray[np.float64],
                    frame: str, text: str, t_ns: int) -> SceneEntity:
    e = SceneEntity(frame_id=frame, id="analytic_contacts", frame_locked=True)
    e.timestamp.FromNanoseconds(t_ns)
    add_spheres(e, contacts, 0.006, NORMAL_COLOR)
    add_arrows(e, contacts, NORMAL_LENGTH * normals, NORMAL_COLOR)
    add_arrows(e, contacts, FORCE_SCALE * forces, ANALYTIC_FORCE_COLOR)
    top = contacts.mean(axis=0) + np.array([0.0, 0.0, 0.05])
    e.texts.append(TextPrimitive(pose=_pose(top), billboard=True, font_size=14, scale_invariant=True,
                                 color=_color((1, 1, 1, 1)), text=text))
    return e


def _metadata(out: McapFile, meta: dict[str, str]) -> None:
    info = {k: v for k, v in meta.items() if k != "config"}
    out.metadata("simgrasp", info)
    if "config" in meta:
        out.metadata("config", {"yaml": meta["config"]})


FIGURES_SCHEMA_NAME = "simgrasp.TrialFigures"


def _figures_schema(names: Sequence[str]) -> dict[str, Any]:
    props: dict[str, Any] = {"time": {"type": "number"}, "phase_name": {"type": "string"}}
    props.update({n: {"type": ["number", "null"]} for n in names})
    return {"type": "object", "title": FIGURES_SCHEMA_NAME, "properties": props}


class McapSink:

    def trial(self, path: Path, samples: TrialSamples, scene: Sequence[Part]) -> None:
        s = samples
        with atomic_output(path) as tmp, open(tmp, "wb") as fh:
            out = McapFile(fh)
            _metadata(out, s.meta)
            out.proto("/scene", scene_update(scene, 0), 0)
            if s.analytic is not None:
                a = s.analytic
                text = f"analytic: {'passed' if a.passed else 'failed'}, loss {a.loss:.3g}, k* {a.quality:.3g}"
                out.proto("/analytic", SceneUpdate(entities=[
                    analytic_entity(a.contacts, a.normals, a.forces, "object", text, 0)]), 0)
            schema = _figures_schema(list(s.figures))
            changes = dict(s.phase_changes())
            for i, t in enumerate(s.time):
                t_ns = ns(t)
                out.proto("/tf", FrameTransforms(transforms=[_transform(frame, s.poses[i, j], t_ns)
                                                             for j, frame in enumerate(s.frames)]), t_ns)
                c = int(s.contact_count[i])
                e = SceneEntity(frame_id="world", id="sim_contacts")
                e.timestamp.FromNanoseconds(t_ns)
                add_arrows(e, s.contact_pos[i, :c], FORCE_SCALE * s.contact_force[i, :c], CONTACT_COLOR)
                out.proto("/contacts", SceneUpdate(entities=[e]), t_ns)
                record: dict[str, Any] = {"time": float(t), "phase_name": phase_name(s.phase[i])}
                record.update({n: clean(v[i]) for n, v in s.figures.items()})
                out.json("/figures", FIGURES_SCHEMA_NAME, schema, record, t_ns)
                if i in changes:
                    out.proto("/events", _log(f"phase: {changes[i]}", t_ns), t_ns)
            end = ns(s.time[-1]) if len(s.time) else 0
            out.proto("/events", _log(f"outcome: {s.outcome}", end), end)
            out.finish()

    def verdict(self, path: Path, verdict: Verdict, scene: Sequence[Part]) -> None:
        a = verdict.analytic
        with atomic_output(path) as tmp, open(tmp, "wb") as fh:
            out = McapFile(fh)
            _metadata(out, verdict.meta)
            out.proto("/tf", FrameTransforms(transforms=[_transform("object", _pose7(verdict.world_T_object), 0)]), 0)
            out.proto("/scene", scene_update(scene, 0), 0)
            out.proto("/analytic", SceneUpdate(entities=[
                analytic_entity(a.contacts, a.normals, a.forces, "object", verdict.text(), 0)]), 0)
            out.proto("/events", _log(verdict.text(), 0), 0)
            out.finish()


def _transform(frame: str, p: NDArray[np.float64], t_ns: int) -> FrameTransform:
    """world → frame, from a pose [x y z qw qx qy qz]."""
    f = FrameTransform(parent_frame_id="world", child_frame_id=frame)
    f.timestamp.FromNanoseconds(t_ns)
    x, y, z, qw, qx, qy, qz = p.tolist()
    f.translation.x, f.translation.y, f.translation.z = x, y, z
    f.rotation.w, f.rotation.x, f.rotation.y, f.rotation.z = qw, qx, qy, qz
    return f


def _pose7(T: NDArray[np.float64]) -> NDArray[np.float64]:
    xyzw = Rotation.from_matrix(T[:3, :3]).as_quat()
    return np.concatenate([T[:3, 3], xyzw[[3, 0, 1, 2]]])


def _log(text: str, t_ns: int) -> Log:
    m = Log(level=Log.INFO, message=text, name="simgrasp")
    m.timestamp.FromNanoseconds(t_ns)
    return m


OUTCOMES_SCHEMA_NAME = "simgrasp.TrialOutcome"


def write_outcomes(path: Path, rows: Sequence[dict[str, Any]], meta: dict[str, str]) -> None:
    """One message per trial on ``/outcomes`` (JSON), log time = the trial's rank in the run (s)."""
    names = sorted({k for r in rows for k in r})
    types = {k: ("string" if any(isinstance(r.get(k), str) for r in rows) else ["number", "boolean", "null"])
             for k in names}
    schema = {"type": "object", "title": OUTCOMES_SCHEMA_NAME,
              "properties": {k: {"type": t} for k, t in types.items()}}
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        out = McapFile(fh)
        _metadata(out, meta)
        for k, row in enumerate(rows):
            out.json("/outcomes", OUTCOMES_SCHEMA_NAME, schema, row, ns(k))
        out.finish()
