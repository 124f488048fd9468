"""`simgrasp demo`: the embedded default, end to end, on the shipped objects with sampled grasps.

For each object: load it (models/objects), sample antipodal grasps (simgrasp.sampler), save them as
`<name>_grasps.npy`, run the analytic pipeline and write `<name>.h5`; at the end, the report of
these files (`simgrasp report`) goes to `report/` in the run directory. Each object's grasps come from
its own generator seeded by (config seed, object name), so they do not depend on which other
objects run. Each object uses its own friction coefficient from its metadata, unless the config
sets object.friction itself (`keep_friction`). With simulation, each object's summary has the
analytic-against-simulated table, and the last lines the table over every object.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.objects.shipped import load_shipped, objects_dir, shipped_config, shipped_objects
from simgrasp.pipeline import PairsResult

DEMO_GRASPS = 100  # per object: keeps the pair count, and so the force-closure time, modest
DEMO_SIM_TRIALS = 16  # per object: a seeded sample, half passing where possible, for the MuJoCo double check
REPORT_DIR = "report"  # in the run directory


@dataclass(frozen=True)
class DemoObject:
    name: str
    grasps_path: Path
    sampler_summary: str
    h5_path: Path | None  # None when no grasp was found
    result: PairsResult | None


def object_rng(seed: int, name: str) -> np.random.Generator:
    """The generator for one object's grasps: depends on the seed and the name only."""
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


def run_demo(run: Path, names: Sequence[str], cfg: Config, grasps: int = DEMO_GRASPS, progress: bool = False,
             report: Callable[[str], None] = print, sim_trials: int = DEMO_SIM_TRIALS,
             gripper: GripperGeometry | None = None, keep_friction: bool = False) -> list[DemoObject]:
    """The demo over `names`; `keep_friction`: the config's object.friction for every object."""
    from simgrasp.objects.model import make_object
    from simgrasp.pipeline import run_pairs
    from simgrasp.report.build import check_report_dir, write_report
    from simgrasp.sampler import sample_grasps
    from simgrasp.sim.run import Agreement, file_agreement, sim_summary_lines, simulate_file
    from simgrasp.store.dataset import write_dataset
    from simgrasp.summary import print_summary

    if grasps <= 0:
        raise InputError(None, f"--grasps must be > 0, got {grasps}")
    check_report_dir(run / REPORT_DIR)
    run.mkdir(parents=True, exist_ok=True)
    if keep_friction:
        report(f"object.friction {cfg.object.friction} from the config, for every object (not each object's own)")
    done: list[DemoObject] = []
    agreement: Agreement | None = None
    for name in names:
        mesh, meta = load_shipped(name)
        ocfg = shipped_config(cfg, meta, keep_friction)
        obj = make_object(mesh, ocfg, name=name, mesh_path=str(meta.mesh_path), mass=meta.mass)
        sampled = sample_grasps(obj, ocfg, object_rng(cfg.seed, name), count=grasps, gripper=gripper)
        grasps_path = run / f"{name}_grasps.npy"
        sampled.grasps.save(grasps_path)
        report(f"sampled {name}: {sampled.summary()}")
        if len(sampled.grasps) < 2:
            report(f"  {name}: fewer than 2 grasps, no pairs")
            done.append(DemoObject(name, grasps_path, sampled.summary(), None, None))
            continue
        result = run_pairs(obj, sampled.grasps, ocfg, progress=progress, gripper=gripper)
        out = write_dataset(run / f"{name}.h5", result, ocfg, source=f"demo:shipped:{name}")
        print_summary(result, out)
        if sim_trials > 0 and len(result.pairs):
            summary = simulate_file(out, ocfg, str(sim_trials), progress=progress, report=lambda s: report(f"  {s}"))
            for line in sim_summary_lines(out, summary):
                report(f"  {line}")
            agreement = file_agreement(out) if agreement is None else agreement + file_agreement(out)
        done.append(DemoObject(name, grasps_path, sampled.summary(), out, result))
    total = [d.result.stats for d in done if d.result is not None]
    report(f"demo: {len(done)} objects, {sum(s['fc_input'] for s in total)} pairs checked for force closure, "
           f"{sum(s['fc_passed'] for s in total)} passed; wrote {run}")
    if agreement is not None:
        report(f"demo: {agreement.trials} pairs simulated, analytic label against simulation over all objects:")
        for line in agreement.lines():
            report(f"  {line}")
    files = [d.h5_path for d in done if d.h5_path is not None]
    if files:
        written = write_report(files, run / REPORT_DIR, ("html", "md", "json"))
        for note in written.notes:
            report(f"  note: {note}")
        report(f"report: {written.index}")
    return done
