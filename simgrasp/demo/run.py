"""`simgrasp demo`: the embedded default, a built-in `simgrasp generate` run, end to end.

The run config is `configs/demo.yaml`: every shipped object (or `--objects`) as a shard with
sampled grasps, the analytic pipeline and a seeded sample of MuJoCo trials, plus composed
cluttered scenes, rendered. The demo then prints each object's funnel and its table of analytic
labels against simulated outcomes with its agreement (simgrasp.sim.agreement: every trial counts,
sim errors apart), the same summed over every object, and writes the report of the run
to `report/` in the run directory. Running it again into the same directory keeps the shards that
are done (the run is resumed), and recomputes them all if the settings changed.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import h5py
import numpy as np

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.objects.shipped import objects_dir, shipped_objects

if TYPE_CHECKING:
    from simgrasp.sim.agreement import Agreement

REPORT_DIR = "report"  # in the run directory


def _demo_defaults() -> dict[str, Any]:
    from simgrasp.fileio.models import demo_config_path
    from simgrasp.fileio.yaml_mapping import read_yaml_mapping

    return read_yaml_mapping(demo_config_path(), "demo run config", "demo run config not found")


@dataclass(frozen=True)
class DemoObject:
    name: str
    h5_path: Path
    stats: dict[str, int]


def object_rng(seed: int, name: str) -> np.random.Generator:
    """A generator from a seed and an object's name only (the benchmarks' sampling)."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def demo_names(objects: str | None) -> list[str]:
    """The comma-separated names (or every shipped object), checked against the shipped set."""
    shipped = shipped_objects()
    if not shipped:
        raise InputError(objects_dir(), "no shipped objects found (set SIMGRASP_MODELS to the models folder)")
    if objects is None:
        return shipped
    names = [n.strip() for n in objects.split(",") if n.strip()]
    if not names:
        raise InputError(None, "--objects: give at least one object name")
    unknown = [n for n in names if n not in shipped]
    if unknown:
        raise InputError(None, f"--objects: unknown object '{unknown[0]}' (shipped: {', '.join(shipped)})")
    return names


def demo_run_config(names: Sequence[str], cfg: Config, grasps: int | None, sim_trials: int | None,
                    scenes: int | None, keep_friction: bool) -> dict[str, Any]:
    """configs/demo.yaml with the demo's options: its objects, the pipeline config, the counts."""
    data = _demo_defaults()
    data["config"] = cfg.to_dict()
    given = {"friction": cfg.object.friction} if keep_friction else {}  # else each object's own
    data["objects"] = [{"shipped": n, **given} for n in names]
    if grasps is not None:
        data.setdefault("grasps", {})["count"] = grasps
    if sim_trials is not None:
        data.setdefault("simulate", {})["trials"] = sim_trials
    if scenes is not None:
        data.setdefault("scenes", {})["count"] = scenes
    return data


def _object_lines(shard: DemoObject, agreement: Agreement | None) -> list[str]:
    from simgrasp.summary import funnel_lines

    s = shard.stats
    lines = [f"object {shard.name}: grasps in {s['grasps_in']} -> after NMS {s['grasps_after_nms']}"]
    lines += [f"  {line}" for line in funnel_lines(s)]
    lines.append(f"  force closure: {s['fc_input']} pairs, {s['fc_passed']} passed")
    if agreement is not None:
        lines += [f"  {line}" for line in agreement.lines()]
    return lines


def run_demo(run: Path, names: Sequence[str], cfg: Config, grasps: int | None = None, progress: bool = False,
             report: Callable[[str], None] = print, sim_trials: int | None = None, scenes: int | None = None,
             keep_friction: bool = False, workers: int | None = None) -> list[DemoObject]:
    """The demo over `names` (composed scenes: `scenes`, default configs/demo.yaml's)."""
    from simgrasp.generate.run import generate, summary_lines
    from simgrasp.generate.spec import run_from_mapping
    from simgrasp.report.build import check_report_dir, write_report
    from simgrasp.sim.run import file_agreement

    if grasps is not None and grasps <= 0:
        raise InputError(None, f"--grasps must be > 0, got {grasps}")
    check_report_dir(run / REPORT_DIR)
    if keep_friction:
        report(f"object.friction {cfg.object.friction} from the config, for every object (not each object's own)")
    from simgrasp.fileio.models import demo_config_path

    loaded = run_from_mapping(demo_run_config(names, cfg, grasps, sim_trials, scenes, keep_friction),
                              demo_config_path())
    summary = generate(loaded, run, workers=workers, resume=True, force=True, progress=progress)
    for line in summary_lines(summary):
        report(line)
    done: list[DemoObject] = []
    total: Agreement | None = None  # the objects' Agreements summed: one table, one agreement
    for sid, state in summary.manifest.shards.items():
        if state.status != "done" or not state.file.endswith(".h5"):
            continue
        path = run / state.file
        with h5py.File(path, "r") as h5:
            stats = {k: int(v) for k, v in h5[S.STATS.key].attrs.items()}
            name = str(h5[S.OBJECT.key].attrs["name"])
        shard = DemoObject(f"{name} ({sid})" if sid.startswith("scene/") else name, path, stats)
        agreement = file_agreement(path) if stats.get("sim_run", 0) else None
        if agreement is not None:
            total = agreement if total is None else total + agreement
        for line in _object_lines(shard, agreement):
            report(line)
        done.append(shard)
    report(f"demo: {len(done)} objects, {sum(d.stats['fc_input'] for d in done)} pairs checked for force closure, "
           f"{sum(d.stats['fc_passed'] for d in done)} passed; wrote {run}")
    if total is not None:
        report(f"demo: {total.trials} pairs simulated, analytic label against simulation over all objects "
               "(every trial counts, sim errors apart):")
        for line in total.lines():
            report(f"  {line}")
    if done:
        written = write_report([d.h5_path for d in done], run / REPORT_DIR, ("html", "md", "json"))
        for note in written.notes:
            report(f"  note: {note}")
        report(f"report: {written.index}")
    if summary.failed:
        raise RuntimeError(f"{len(summary.failed)} demo shards failed: {', '.join(summary.failed)} "
                           f"(see {run / 'manifest.json'})")
    return done
