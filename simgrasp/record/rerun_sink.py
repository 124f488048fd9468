"""rerun .rrd files: the scene in 3D over the `sim_time` timeline, plots, a text log and a blueprint.

Entities of a trial:
- ``world/object/mesh`` and ``world/object/hulls/hull_k`` (Mesh3D, static) under the
  ``world/object`` Transform3D;
- ``world/<side>/base/{palm,wrist}`` and ``world/<side>/finger_k/pad`` (Mesh3D) under the
  Transform3Ds ``world/<side>/base`` and ``world/<side>/finger_k`` (each world → frame);
- ``world/contacts`` (Arrows3D, the contact forces on the object, 1 mm per N) and
  ``world/contacts/points`` (Points3D), per sample;
- ``world/object/analytic/{contacts,normals,forces}``: the analytic contacts (Points3D), inward
  normals and optimal forces (Arrows3D), static;
- ``plots/<figure>`` (Scalars): slip, finger openings, pad force, contact count, phase;
- ``log`` (TextLog): each phase as it starts, then the outcome; ``summary`` (TextDocument): pair,
  analytic verdict, outcome and figures.
A verdict holds the same static entities, without time. The blueprint opens a 3D view beside the
plots and the text.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray

from simgrasp.fileio.atomic import atomic_output
from simgrasp.record.samples import (
    FORCE_SCALE,
    NORMAL_LENGTH,
    Analytic,
    Part,
    TrialSamples,
    Verdict,
)

APP = "simgrasp"
TIMELINE = "sim_time"
CONTACT_COLOR = (240, 50, 50, 255)
NORMAL_COLOR = (50, 130, 255, 255)
FORCE_COLOR = (30, 200, 80, 255)


def _rgba(c: Sequence[float]) -> tuple[int, int, int, int]:
    return tuple(int(round(255 * v)) for v in c)  # type: ignore[return-value]


def entity(part: Part) -> str:
    return f"world/{part.frame}/{part.name}"


def _log_scene(rec: rr.RecordingStream, scene: Sequence[Part]) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for part in scene:
        rec.log(entity(part), rr.Mesh3D(vertex_positions=part.vertices.astype(np.float32),
                                        triangle_indices=part.faces.astype(np.uint32),
                                        albedo_factor=_rgba(part.color)), static=True)


def _log_analytic(rec: rr.RecordingStream, a: Analytic, root: str) -> None:
    rec.log(f"{root}/contacts", rr.Points3D(a.contacts, radii=0.003, colors=NORMAL_COLOR,
                                             labels=[f"c{i}" for i in range(len(a.contacts))]), static=True)
    rec.log(f"{root}/normals", rr.Arrows3D(origins=a.contacts, vectors=NORMAL_LENGTH * a.normals,
                                            colors=NORMAL_COLOR), static=True)
    rec.log(f"{root}/forces", rr.Arrows3D(origins=a.contacts, vectors=FORCE_SCALE * a.forces,
                                           colors=FORCE_COLOR), static=True)


def _summary(meta: dict[str, str]) -> rr.TextDocument:
    lines = [f"- **{k}**: {v}" for k, v in meta.items() if k != "config"]
    if "config" in meta:
        lines.append("\n```yaml\n" + meta["config"] + "\n```")
    return rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN)


def _save(path: Path, recording_id: str, blueprint: rrb.Blueprint, log) -> None:  # type: ignore[no-untyped-def]
    with atomic_output(path) as tmp:
        rec = rr.RecordingStream(APP, recording_id=recording_id, send_properties=False)
        rr.set_log_time_enabled(False, recording=rec)
        rr.set_log_tick_enabled(False, recording=rec)
        rec.save(tmp, default_blueprint=blueprint)
        try:
            log(rec)
        finally:
            rec.flush()
            rec.disconnect()


def trial_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="scene"),
            rrb.Vertical(rrb.TimeSeriesView(origin="plots", name="figures"),
                         rrb.TextLogView(origin="log", name="phases"),
                         rrb.TextDocumentView(origin="summary", name="summary"), row_shares=[3, 1, 1]),
            column_shares=[3, 2]),
        collapse_panels=True)


def verdict_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="world", name="verdict"),
                                        rrb.TextDocumentView(origin="summary", name="summary"),
                                        column_shares=[3, 1]), collapse_panels=True)


def _time(values: NDArray[np.float64]) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=values)]


class RerunSink:

    def trial(self, path: Path, samples: TrialSamples, scene: Sequence[Part]) -> None:
        s = samples

        def log(rec: rr.RecordingStream) -> None:
            _log_scene(rec, scene)
            rec.log("summary", _summary(s.meta), static=True)
            if s.analytic is not None:
                _log_analytic(rec, s.analytic, "world/object/analytic")
            for j, frame in enumerate(s.frames):
                p = s.poses[:, j]
                rec.send_columns(f"world/{frame}", indexes=_time(s.time),
                                 columns=rr.Transform3D.columns(translation=p[:, :3], quaternion=p[:, [4, 5, 6, 3]]))
            for name, values in s.figures.items():
                rec.send_columns(f"plots/{name}", indexes=_time(s.time), columns=rr.Scalars.columns(scalars=values))
            counts = s.contact_count.astype(np.int64)
            active = np.arange(s.contact_pos.shape[1])[None, :] < counts[:, None]  # (T, C)
            origins, forces = s.contact_pos[active], s.contact_force[active]  # sample-major, as partitioned
            rec.send_columns("world/contacts", indexes=_time(s.time),
                             columns=rr.Arrows3D.columns(origins=origins, vectors=FORCE_SCALE * forces).partition(counts))
            rec.send_columns("world/contacts/points", indexes=_time(s.time),
                             columns=rr.Points3D.columns(positions=origins).partition(counts))
            rec.log("world/contacts", rr.Arrows3D.from_fields(colors=CONTACT_COLOR), static=True)
            rec.log("world/contacts/points", rr.Points3D.from_fields(radii=0.002, colors=CONTACT_COLOR), static=True)
            for i, name in s.phase_changes():
                rec.set_time(TIMELINE, duration=float(s.time[i]))
                rec.log("log", rr.TextLog(f"phase: {name}", level=rr.TextLogLevel.INFO))
            if len(s.time):
                rec.set_time(TIMELINE, duration=float(s.time[-1]))
            rec.log("log", rr.TextLog(f"outcome: {s.outcome}", level=rr.TextLogLevel.INFO))

        _save(path, f"pair_{s.pair:06d}", trial_blueprint(), log)

    def verdict(self, path: Path, verdict: Verdict, scene: Sequence[Part]) -> None:
        def log(rec: rr.RecordingStream) -> None:
            _log_scene(rec, scene)
            T = verdict.world_T_object
            rec.log("world/object", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), static=True)
            _log_analytic(rec, verdict.analytic, "world/object/analytic")
            rec.log("summary", _summary(verdict.meta), static=True)
            rec.log("log", rr.TextLog(verdict.text(), level=rr.TextLogLevel.INFO), static=True)

        _save(path, f"verdict_{verdict.pair:06d}", verdict_blueprint(), log)
