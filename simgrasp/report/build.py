"""`simgrasp report PATH... [--out DIR]`: read the files, count, plot, render, write the pages.

The report is assembled in a hidden directory beside DIR and renamed into place at the end, so DIR
never holds half a report: a failure leaves the previous one as it was. DIR may be new, empty, or
hold an earlier report (it is replaced); anything else is refused before any work.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import platform
import re
import shutil
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from simgrasp import __version__
from simgrasp.config import Config
from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.fileio.atomic import check_can_write, environment_fault
from simgrasp.report import metrics, plots
from simgrasp.report.collect import HELD, NOT_RUN, RunFile, collect, stored_mesh
from simgrasp.sim.outcomes import SIM_ERROR
from simgrasp.report.page import write_pages

FORMATS = ("html", "md", "json")
GENERATOR = "simgrasp report"
IMAGES = "img"
PACKAGES = ("numpy", "scipy", "h5py", "trimesh", "mujoco", "coacd", "numba", "cvxpy", "clarabel", "matplotlib",
            "jinja2")
EXAMPLES = (
    ("best_held", "Best held", "the held pair with the highest k* (analytically passing where one is)"),
    ("pass_not_held", "Analytic pass, not held",
     "the analytically passing pair with the highest k* that was not held (dropped, supported, pushed, ...)"),
    ("fail_held", "Analytic fail, held", "the analytically failing pair with the lowest k* that held"),
)


@dataclass(frozen=True)
class ReportResult:
    out: Path
    index: Path
    written: tuple[Path, ...]
    notes: tuple[str, ...]


def parse_formats(text: str | Iterable[str] | None) -> tuple[str, ...]:
    """'md,json' -> ('html', 'md', 'json'): the page is always written, the others on request."""
    items = [] if text is None else (text.split(",") if isinstance(text, str) else list(text))
    wanted = {s.strip().lower() for s in items if s.strip()}
    unknown = sorted(wanted - set(FORMATS))
    if unknown:
        raise InputError(None, f"--format: unknown format '{unknown[0]}' (known: {', '.join(FORMATS)})")
    return tuple(f for f in FORMATS if f == "html" or f in wanted)


def default_out(paths: Sequence[str | Path]) -> Path:
    """RUN/report for a run directory, else report/ beside the first file."""
    first = Path(paths[0])
    return first / "report" if first.is_dir() else first.parent / "report"


def check_report_dir(out: Path) -> None:
    """Refuse, before any work, an output that is a file or a non-empty directory holding no report."""
    if out.exists() and not out.is_dir():
        raise InputError(out, "output directory exists as a file")
    if out.is_dir() and any(out.iterdir()) and not _is_report(out):
        raise InputError(out, "exists and holds something other than a simgrasp report; give another --out")


def _is_report(out: Path) -> bool:
    index = out / "index.html"
    try:
        return index.is_file() and f'content="{GENERATOR}' in index.read_text(errors="replace")[:2000]
    except OSError:
        return False


def write_report(paths: Sequence[str | Path], out: str | Path | None = None, formats: Iterable[str] = ("html",),
                 render: bool = True) -> ReportResult:
    """Write the report of the given files and run directories into `out` (default: `default_out`)."""
    if not paths:
        raise InputError(None, "report needs at least one dataset file or run directory")
    formats = parse_formats(formats)
    out = Path(out) if out is not None else default_out(paths)
    check_report_dir(out)
    check_can_write(out)  # a read-only folder: refused before anything is read, plotted or rendered
    files = collect(paths)  # bad input fails here, before anything is written
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        context = build_context(files, stage, render=render)
        written = write_pages(context, stage, formats)
        os.chmod(stage, 0o777 & ~_umask())
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".old"))
            os.replace(out, old)  # a directory may replace an empty one
            os.replace(stage, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(stage, out)
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        fault = environment_fault(exc)
        if fault is not None and not isinstance(exc, InputError):  # a disk that filled while writing, ...
            raise InputError(out, f"cannot write it: {fault}") from None
        raise
    return ReportResult(out, out / "index.html", tuple(out / p.relative_to(stage) for p in written),
                        tuple(context["notes"]))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _labels(files: Sequence[RunFile]) -> list[str]:
    """Each file's object name; where two files hold objects of one name, with where each comes from, read
    off the file's name: 'box (shipped)', 'box (scene 0)' for a run's shipped__box.h5 and
    scene__scene_0000__obj_box.h5 (else the file's stem, else the path as given)."""
    names = [f.name for f in files]
    labels = [f.name for f in files]
    for name in set(n for n in names if names.count(n) > 1):
        group = [i for i, n in enumerate(names) if n == name]
        for tell in (lambda f: _origin(f.path.stem, f.name), lambda f: f.path.stem, lambda f: f.given):
            tags = [tell(files[i]) for i in group]
            if all(tags) and len(set(tags)) == len(tags):
                break
        for i, tag in zip(group, tags):
            labels[i] = f"{names[i]} ({tag})"
    return labels


_NUMBERED = re.compile(r"^([A-Za-z]+)_(\d+)$")


def _origin(stem: str, name: str) -> str:
    """Where a run's shard file comes from, from its stem (simgrasp.generate.shards.ShardSpec.file_name, the
    shard id with '/' as '__') less the object's name: 'shipped__box' -> 'shipped', 'scene__scene_0000__obj_box'
    -> 'scene 0', 'mesh__003_box' -> 'mesh 3', 'graspnet__scene_0001__kinect__0002__obj_005' ->
    'graspnet scene 1 kinect 2'."""
    words: list[str] = []
    for part in stem.split("__"):
        if part in (name, f"obj_{name}"):
            continue
        if part.endswith(f"_{name}"):
            part = part[: -len(name) - 1]
        m = _NUMBERED.match(part)
        word = f"{m.group(1)} {int(m.group(2))}" if m else str(int(part)) if part.isdigit() else part
        if word:
            words.append(word)
    if len(words) >= 2 and words[0] == "scene" and words[1].startswith("scene "):
        words = words[1:]  # scene__scene_0000: 'scene 0', not 'scene scene 0'
    if len(words) >= 2 and words[0] == "mesh" and words[1].isdigit():
        words = [f"mesh {words[1]}", *words[2:]]
    return " ".join(words)


def _unique(slugs: list[str]) -> list[str]:
    """The slugs, a number added to the second and later of one spelling (they name the pictures)."""
    seen: dict[str, int] = {}
    out = []
    for slug in slugs:
        seen[slug] = seen.get(slug, 0) + 1
        out.append(slug if seen[slug] == 1 else f"{slug}_{seen[slug]}")
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", text).strip("_") or "object"


DEFAULTS = Config()  # what a file that stores no config (or not the key) was run with


def _k(f: RunFile) -> float:
    return float(f.setting("force_closure", "k", default=DEFAULTS.force_closure.k))


def _num(x: Any) -> Any:
    """A JSON-safe number: NaN and infinities become None."""
    if isinstance(x, (float, np.floating)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def stages_dict(stages: Sequence[metrics.Stage]) -> list[dict[str, Any]]:
    return [{"name": s.name, "count": s.count, "detail": dict(s.detail)} for s in stages]


def build_context(files: Sequence[RunFile], out: Path, render: bool = True) -> dict[str, Any]:
    """Every number, picture and note of the report, as plain data (the templates' and JSON's input);
    writes the plots and pictures under `out`/img."""
    notes: list[str] = []
    labels = _labels(files)
    slugs = _unique([_slug(label) for label in labels])
    img = out / IMAGES
    funnels = [metrics.funnel(f) for f in files]
    run_funnel = metrics.sum_funnels(funnels)
    confusions = [metrics.file_confusion(f) for f in files]
    run_confusion = sum(confusions[1:], confusions[0]) if confusions else metrics.Confusion()
    for label, f in zip(labels, files):
        notes += [f"{label}: {n}" for n in f.notes]
    simulated = run_confusion.simulated
    if simulated == 0:
        notes.append("No pair in these files has been simulated, so there is no dynamic label to compare the "
                     "analytic one with: run `simgrasp sim FILE` first. The funnel and the k* distribution are "
                     "the analytic results alone.")
    ks = {_k(f) for f in files}
    k = ks.pop() if len(ks) == 1 else None
    if k is not None:
        run_bins = metrics.hold_by_k(np.concatenate([f.quality for f in files]),
                                     np.concatenate([f.outcome for f in files]), k)
    else:  # files with different k: bin k*/k, in multiples of each file's own k
        run_bins = metrics.hold_by_k(np.concatenate([f.quality / _k(f) for f in files]),
                                     np.concatenate([f.outcome for f in files]), 1.0)
        notes.append("the files use different force_closure.k; k* bins are in multiples of each file's k")

    def rel(p: Path | None) -> str | None:
        return None if p is None else p.relative_to(out).as_posix()

    figures: list[dict[str, Any]] = []

    def figure(key: str, title: str, path: Path | None, caption: str, missing: str) -> None:
        figures.append({"key": key, "title": title, "src": rel(path), "caption": caption,
                        "missing": None if path is not None else missing})

    figure("funnel", "The funnel", plots.funnel_chart([("run", run_funnel), *zip(labels, funnels)],
                                                      img / "funnel.png"),
           "Pairs (grasps for the first two stages) left after each stage, for the run and per object (log scale).",
           "no stage counts in these files")
    figure("calibration", "Calibration: hold rate per k* bin",
           plots.calibration_chart(run_bins, k if k is not None else 1.0, img / "calibration.png"),
           "Of the simulated pairs (every trial that ran, less sim errors), the share held per k* bin, with "
           "its 95 % Wilson interval and k/n above it; every other outcome (dropped, supported, pushed, ...) "
           "counts as not held. k* is the largest multiple of the object's weight the four analytic "
           "contacts hold; the analytic check passes at k* ≥ k.",
           "no simulated pair with k* (sim errors left out)")
    first = files[0] if files else None
    slip_limits = {}
    if first is not None:
        translation = first.setting("sim", "slip_translation", default=DEFAULTS.sim.slip_translation)
        rotation_deg = first.setting("sim", "slip_rotation_deg", default=DEFAULTS.sim.slip_rotation_deg)
        slip_limits = {"final_slip_translation": float(translation),
                       "final_slip_rotation": math.radians(float(rotation_deg))}
    figure("slip", "Slip, held against dropped", plots.slip_chart(files, img / "slip.png", slip_limits),
           "The object's motion relative to the grippers' mid-frame: while closing, the largest under load, and "
           "at the end (which decides held; the dashed line is the limit).",
           "no slip figures for held or dropped pairs in these files")
    figure("d_c2c", "d_c2c, held against dropped",
           plots.d_c2c_chart(files, img / "d_c2c.png",
                             None if first is None else first.setting("pairing", "d_c2c_min")),
           "The pair distance d_c2c = ‖t1 − t2‖ + α·(2/π)·arccos|y1·y2| of held and dropped pairs "
           "(dashed: the pruning threshold d_c2c_min).", "no held or dropped pair")
    figure("kstar", "k* per object", plots.kstar_chart(list(zip(labels, files)), k, img / "kstar.png"),
           "k* of every stored pair per object, and of the simulated pairs (green held, red not held: "
           "dropped, supported, pushed, ...; sim errors left out); "
           "dashed: the analytic threshold k.", "no k* in these files")

    render_problem = None
    if render and simulated:
        from simgrasp.report.render import rendering_problem

        render_problem = rendering_problem()
        if render_problem:
            notes.append(f"Pictures of example pairs are missing: {render_problem}.")
    elif not render:
        render_problem = "not rendered (--no-render)"
        notes.append("Pictures of example pairs were not rendered (--no-render).")

    objects = []
    for label, slug, f, stages, conf in zip(labels, slugs, files, funnels, confusions):
        obj_notes: list[str] = []
        contact_png = None
        if conf.tp + conf.fp + conf.fn + conf.tn:
            try:
                contact_png = _contact_map(f, img / f"contacts_{slug}.png")
            except InputError as exc:
                obj_notes.append(f"no contact map: {exc.one_line()}")
        k_sim_png = plots.k_sim_chart(label, f.quality, f.k_sim, f.outcome, _k(f), img / f"k_sim_{slug}.png",
                                      _ramp_max(f))
        examples = pick_examples(f)
        if any(e["pair"] is not None for e in examples):
            if render_problem is None:
                try:
                    _render_examples(f, slug, examples, img, out)
                except Exception as exc:  # a missing mesh, a GL failure on this scene: the report goes on
                    obj_notes.append(f"pictures missing: {_one_line(exc)}")
            else:
                obj_notes.append(f"pictures missing: {render_problem}")
        for e in examples:  # links to the recordings, .rrd first
            recorded = sorted(f.recordings.get(e["pair"], {}).items(), key=lambda kv: (kv[0] != "rrd", kv[0]))
            e["recordings"] = [{"format": fmt, "href": os.path.relpath(p, out).replace(os.sep, "/")}
                               for fmt, p in recorded]
        objects.append({
            "label": label, "slug": slug, "file": f.given, "simulated": conf.simulated,
            "funnel": stages_dict(stages), "confusion": conf.as_dict(), "outcomes": metrics.outcome_counts(f),
            "calibration": [b.as_dict() for b in metrics.hold_by_k(f.quality, f.outcome, _k(f))],
            "k": _k(f), "contact_map": rel(contact_png), "examples": examples, "notes": obj_notes,
            "k_sim": metrics.k_sim_agreement(f.quality, f.k_sim, _ramp_max(f)), "k_sim_plot": rel(k_sim_png)})
    return {
        "generator": GENERATOR,
        "simgrasp_version": __version__,
        "created": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "k": k,
        "run": {"funnel": stages_dict(run_funnel), "confusion": run_confusion.as_dict(),
                "outcomes": _sum_counts(metrics.outcome_counts(f) for f in files),
                "calibration": [b.as_dict() for b in run_bins], "simulated": simulated, "objects": len(files),
                "k_sim": _run_k_sim(files)},
        "objects": objects,
        "figures": figures,
        "provenance": provenance(files, labels),
        "notes": notes,
    }


def _ramp_max(f: RunFile) -> float | None:
    """The end of the trial's load ramp (weights): k_sim there means the grasp never let go."""
    value = f.setting("sim", "ramp_max")
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def _run_k_sim(files: Sequence[RunFile]) -> dict[str, Any]:
    """k_sim against k* over every file that stores k_sim (metrics.k_sim_agreement)."""
    with_k = [f for f in files if f.k_sim is not None]
    if not with_k:
        return metrics.k_sim_agreement(np.empty(0), None)
    ends = {_ramp_max(f) for f in with_k}
    return metrics.k_sim_agreement(np.concatenate([f.quality for f in with_k]),
                                   np.concatenate([np.asarray(f.k_sim, dtype=np.float64) for f in with_k]),
                                   ends.pop() if len(ends) == 1 else None)


def _sum_counts(counts: Iterable[dict[str, int]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in counts:
        for k, v in c.items():
            out[k] = out.get(k, 0) + v
    return out


def pick_examples(f: RunFile) -> list[dict[str, Any]]:
    """The three example pairs of a file (EXAMPLES); pair None where the file has no such pair. Not
    held: every outcome of a trial that ran but held and sim error, as in the agreement."""
    held = f.outcome == HELD
    not_held = (f.outcome != HELD) & (f.outcome != NOT_RUN) & (f.outcome != SIM_ERROR)
    q = np.where(np.isfinite(f.quality), f.quality, -np.inf)
    best_pool = held & f.passed if np.any(held & f.passed) else held
    choices = {
        "best_held": (best_pool, np.argmax),
        "pass_not_held": (f.passed & not_held, np.argmax),
        "fail_held": (~f.passed & held, np.argmin),
    }
    out = []
    for kind, title, rule in EXAMPLES:
        pool, pick = choices[kind]
        pair = None
        if pool.any():
            candidates = np.flatnonzero(pool)
            pair = int(candidates[pick(q[candidates])])
        entry: dict[str, Any] = {"kind": kind, "title": title, "rule": rule, "pair": pair}
        if pair is not None:
            entry.update({
                "grasps": [int(i) for i in f.index[pair]],
                "k_star": _num(f.quality[pair]),
                "analytic": "pass" if f.passed[pair] else "fail",
                "outcome": f.code_name(int(f.outcome[pair])),
                "figures": {name: _num(v[pair]) for name, v in sorted(f.figures.items())},
                "d_c2c": _num(f.d_c2c[pair]),
            })
        out.append(entry)
    return out


def _render_examples(f: RunFile, slug: str, examples: list[dict[str, Any]], img: Path, out: Path) -> None:
    """Both pictures of every example pair (keys at_grasp, under_load); a pair whose pictures fail gets
    `missing` with the reason, and the others go on."""
    from simgrasp.report.render import PairRenderer, save_png

    def png(name: str, image: np.ndarray) -> str:
        return save_png(img / f"{slug}_{name}.png", image).relative_to(out).as_posix()

    with PairRenderer(f) as r:
        for e in examples:
            pair = e["pair"]
            if pair is None:
                continue
            try:
                view = r.choose_view(pair)
                e["at_grasp"] = png(f"{e['kind']}_grasp", r.at_grasp(pair, view).image)
                result = r.trial(pair)
                e["replayed"] = f.code_name(result.outcome)
                if result.trajectory is None or not len(result.trajectory.time):
                    e["missing"] = f"the replayed trial recorded no frame ({result.error or 'no trajectory'})"
                    continue
                load = r.under_load(result.trajectory, view)
                e["under_load"] = png(f"{e['kind']}_load", load.image)
                e["load_time"], e["load_phase"] = load.time, load.phase
            except Exception as exc:  # a simulator or GL failure on one pair: the other pictures go on
                e["missing"] = f"no picture: {_one_line(exc)}"


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())[:300]


def _contact_map(f: RunFile, path: Path) -> Path | None:
    from simgrasp.objects.model import load_mesh
    from simgrasp.sim.run import gravity_aligned

    mesh = stored_mesh(f)  # the mesh the pipeline used, where the file stores it (scene objects name no file)
    if mesh is None:
        if not f.mesh_path:
            raise InputError(f.path, f"the file stores no mesh and names no mesh file ({S.OBJECT} mesh_path)")
        mesh = load_mesh(f.mesh_path, f.scale, bool(f.setting("object", "repair", default=DEFAULTS.object.repair)))
    R = f.world_T_object[:3, :3] if f.world_T_object is not None else gravity_aligned(f.gravity)[:3, :3]
    return plots.contact_map(f, np.asarray(mesh.vertices), np.asarray(mesh.faces), R, path)


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def provenance(files: Sequence[RunFile], labels: Sequence[str] | None = None) -> dict[str, Any]:
    configs: dict[str, list[str]] = {}
    for f in files:
        configs.setdefault(f.config_text, []).append(f.given)
    return {
        "inputs": [{"file": f.given, "path": str(f.path), "sha256": f.sha256, "size": f.size, "object": f.name,
                    **f.attrs} for f in files],
        "configs": [{"files": names, "text": text} for text, names in configs.items()],
        "config_changes": config_changes(files, labels if labels is not None else _labels(files)),
        "software": {"simgrasp": __version__, "python": platform.python_version(),
                     **{p: _version(p) for p in PACKAGES}},
        "platform": platform.platform(),
        "mujoco_gl": os.environ.get("MUJOCO_GL", "unset"),
    }


_UNSET = object()  # a key a config does not hold


def _show(value: Any) -> str:
    """A config value as the YAML would spell it, on one line."""
    if value is _UNSET:
        return "(not set)"
    if isinstance(value, str):
        return value
    return json.dumps(value, default=str)


def config_changes(files: Sequence[RunFile], labels: Sequence[str]) -> dict[str, Any]:
    """The stored configs as what they change: the run's keys that differ from simgrasp's built-in defaults
    (a key's run value: the one more than half of the files hold), and per file the keys where it differs
    from the run's value (or the run has none). Values as strings, by dotted key ('object.friction')."""
    from simgrasp.config import flatten

    defaults = flatten(DEFAULTS.to_dict())
    flat = [flatten(f.config) for f in files]
    voters = [c for c in flat if c]  # a file that stores no config has no say in the run's
    keys = sorted(set(defaults).union(*flat))
    run: dict[str, Any] = {}
    for key in keys:
        values = [c.get(key, _UNSET) for c in voters]
        for value in values:
            if 2 * sum(v == value for v in values) > len(values):
                run[key] = value
                break
    changed = [{"key": k, "value": _show(v), "default": _show(defaults.get(k, _UNSET))}
               for k, v in run.items() if v is not _UNSET and v != defaults.get(k, _UNSET)]
    per_file = []
    for label, f, c in zip(labels, files, flat):
        diff = [{"key": k, "value": _show(c.get(k, _UNSET)), "run": _show(run[k]) if k in run else "(varies)",
                 "default": _show(defaults.get(k, _UNSET))}
                for k in keys if c and c.get(k, _UNSET) != run.get(k, _UNSET)]
        per_file.append({"file": f.given, "label": label, "keys": diff, "stores_config": bool(c)})
    varying = sorted({d["key"] for entry in per_file for d in entry["keys"]})
    return {"run": changed, "files": per_file, "varying": varying}
