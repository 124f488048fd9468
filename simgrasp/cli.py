"""The `simgrasp` console script. Bad input exits 2 with one line; internal failures exit 1."""

from __future__ import annotations

import argparse
import gc
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from simgrasp import __version__
from simgrasp.config import Config, config_keys, load_config
from simgrasp.errors import InputError

if TYPE_CHECKING:
    from simgrasp.gripper.geometry import GripperGeometry
from simgrasp.fileio import progress
from simgrasp.fileio.atomic import atomic_output, check_output_dir, check_output_file

CONFIG_HELP = ("YAML config; keys it leaves out keep their built-in defaults, which configs/default.yaml "
               "lists and documents (here: {path})")


def _config_help() -> str:
    from simgrasp.fileio.models import default_config_path

    return CONFIG_HELP.format(path=default_config_path())


def _add_common(p: argparse.ArgumentParser, config_help: str | None = None) -> None:
    p.add_argument("--config", help=config_help or _config_help())
    p.add_argument("--no-progress", action="store_true",
                   help="no status lines or progress bars on stderr (they are off anyway when stderr is not a terminal)")


def _add_mass(p: argparse.ArgumentParser, note: str = "") -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument("--mass", type=float, help=f"object mass in kg{note}")
    group.add_argument("--density", type=float, help=f"density in kg/m^3 (mass = density × volume){note}")


def _add_sample(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sample", help="antipodal single-arm grasps for a mesh, with the built-in sampler")
    p.add_argument("--mesh", required=True, help="object mesh, any format trimesh reads (m), closed")
    p.add_argument("--out", required=True, help="output .npy: (N, 17) GraspGroup array in the mesh frame")
    p.add_argument("--grasps", type=int, help="grasps to keep after NMS, the best by score (default: sampler.grasps)")
    p.add_argument("--seed", type=int, help="seed of the sampler's generator (default: the config's seed)")
    p.add_argument("--scale", type=float, default=1.0, help="mesh scale factor")
    _add_mass(p, " (the sampled grasps do not depend on it)")
    _add_common(p)


def _add_pairs(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("pairs", help="the analytic pipeline for one object")
    p.add_argument("--mesh", help="object mesh, any format trimesh reads (m)")
    p.add_argument("--grasps", help="(N, 17) GraspGroup .npy in the object frame (simgrasp sample writes one)")
    gn = p.add_argument_group("GraspNet-1B input (instead of --mesh/--grasps)")
    gn.add_argument("--graspnet", metavar="ROOT", help="GraspNet-1B root; needs --scene --ann --camera --object")
    gn.add_argument("--scene", type=int, help="scene id N (scenes/scene_NNNN)")
    gn.add_argument("--ann", type=int, help="annotation (frame) id K, 0..255")
    gn.add_argument("--camera", choices=["kinect", "realsense"], help="camera")
    gn.add_argument("--object", type=int,
                    help="GraspNet object id (models/XXX), one of the ids the scene's object_id_list.txt lists")
    gn.add_argument("--dataset-sdf", action="store_true", help="use models/XXX/textured.sdf instead of simgrasp's SDF")
    p.add_argument("--scale", type=float, default=1.0, help="mesh scale factor")
    _add_mass(p)
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--record", metavar="DIR", help="write the analytic verdicts of some pairs as recordings here")
    p.add_argument("--record-select", default="10", metavar="failed|passed|all|N",
                   help="which pairs --record writes (default 10: a seeded sample, half passing)")
    p.add_argument("--record-format", default="mcap,rrd", help="mcap (Foxglove), rrd (rerun) or both (default)")
    _add_common(p)


def _add_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the built-in default, end to end: a generate run of configs/demo.yaml")
    p.add_argument("--out", required=True, help="output run directory (run again: the done shards are kept)")
    p.add_argument("--grasps", type=int, help="sampled grasps per object, after NMS (configs/demo.yaml: 100)")
    p.add_argument("--objects", help="comma-separated shipped object names (default: every shipped object)")
    p.add_argument("--sim", type=int, help="MuJoCo trials per object, half passing where the object has that many "
                                           "failing pairs (0: no simulation; configs/demo.yaml: 16)")
    p.add_argument("--scenes", type=int, help="composed cluttered scenes, rendered (configs/demo.yaml: 2; "
                                              "0 when --objects is given)")
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    _add_common(p)


def _add_graspnet(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("graspnet", help="a GraspNet-1B scene frame as a GraspGroup array (loadGrasp, mu <= 0.4)")
    p.add_argument("root", help="GraspNet-1B root directory")
    p.add_argument("--scene", type=int, required=True, help="scene id N")
    p.add_argument("--ann", type=int, required=True, help="annotation (frame) id K")
    p.add_argument("--camera", choices=["kinect", "realsense"], required=True)
    p.add_argument("--out", required=True, help="output .npy: (N, 17) float32, camera frame")
    p.add_argument("--no-progress", action="store_true", help="no status lines or progress bars on stderr")


def _add_sim(sub: argparse._SubParsersAction) -> None:
    from simgrasp.fileio.schema import SIM
    from simgrasp.sim import DEFAULT_SELECT

    p = sub.add_parser("sim", help=f"the dynamic double check in MuJoCo; writes {SIM}/* into the file")
    p.add_argument("file", help="dataset file written by `simgrasp pairs` or `simgrasp demo`")
    p.add_argument("--select", default=DEFAULT_SELECT,
                   help=f"N (default {DEFAULT_SELECT}): a seeded sample of N pairs, half passing where possible, a "
                        "larger N keeping every pair of a smaller one; passing: every passing pair plus as many "
                        "failing; all: every pair")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the stored trials; without it, pairs already simulated with the same config are "
                        "kept and skipped, and stored trials of another config make the run refuse")
    p.add_argument("--record", metavar="DIR", help="write one recording per trial here, with index.json and "
                                                 "outcomes.mcap")
    p.add_argument("--record-format", default="mcap,rrd",
                   help="comma-separated: mcap (Foxglove), rrd (rerun), npz (raw samples); default mcap,rrd")
    p.add_argument("--record-select", default="all", metavar="all|dropped|held|disagree|N",
                   help="which trials --record writes: all (default), an outcome name, disagree (analytic and "
                        "dynamic labels differ) or N (a seeded sample)")
    _add_common(p, "YAML config, instead of the one stored in the file; it must agree with that on "
                   "gripper.model and force_closure.fmax")


def _add_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="a whole dataset from one run config (shards, manifest, resume)")
    p.add_argument("run_config", help="run config YAML (docs/generate.md)")
    p.add_argument("--out", required=True, help="run directory: manifest.json and shards/")
    p.add_argument("--executor", choices=["local", "ray"], help="where shards run (default: the config's, local)")
    p.add_argument("--workers", type=int, help="local processes (default: the config's; 0: one per core)")
    p.add_argument("--resume", action="store_true", help="keep the shards already done, redo the rest")
    p.add_argument("--force", action="store_true", help="with --resume: accept a changed config, recompute")
    _add_common(p, "pipeline config YAML, in place of the run config's `config` entry (a changed one is a changed "
                   "run: --resume refuses it without --force)")
def _add_report(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="analytic against dynamic: DIR/index.html with tables, plots and pictures")
    p.add_argument("paths", nargs="+", metavar="PATH", help="dataset files (.h5) or run directories")
    p.add_argument("--out", help="output directory (default: RUN/report for a run directory, else report/ beside "
                                 "the first file); an earlier report there is replaced")
    p.add_argument("--format", default="", help="also write md (report.md) and/or json (report.json): md,json")
    p.add_argument("--no-render", action="store_true", help="leave out the MuJoCo pictures of example pairs")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="simgrasp", description="Physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps.",
        epilog="Start with `simgrasp demo --out runs/demo`. Exit status: 0 success, 2 bad input (one line naming "
               "the file), 1 internal failure (SIMGRASP_DEBUG=1 shows the traceback).")
    parser.add_argument("--version", action="version", version=f"simgrasp {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", title="verbs (simgrasp VERB --help for each)")
    _add_sample(sub)
    _add_pairs(sub)
    _add_sim(sub)
    _add_graspnet(sub)
    _add_demo(sub)
    _add_generate(sub)
    _add_replay(sub)
    _add_report(sub)
    return parser


def _add_replay(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="play a recording back (.rrd or .mcap, or a pair of a run or file)")
    p.add_argument("path", help=".rrd or .mcap file, a recording directory, or a dataset file recorded by sim --record")
    p.add_argument("--pair", type=int, help="the /pairs row whose recording to open (directory or dataset file)")
    p.add_argument("--print", action="store_true", dest="force_print",
                   help="describe the recording instead of opening the viewer")


def configured_gripper(cfg: Config, config_path: str | None) -> GripperGeometry:
    """The configured gripper, resolved once before any work; errors name the config file."""
    from simgrasp.gripper.geometry import gripper_for

    return gripper_for(cfg.gripper.model, cfg.gripper.max_width, source=config_path or "default config")
def check_mass_args(args: argparse.Namespace) -> None:
    """--mass and --density within their limits (simgrasp.config MAX_MASS, MAX_DENSITY), before any work."""
    from simgrasp.objects.model import check_mass_density

    check_mass_density(args.mass, args.density, None, ("--mass", "--density"))


def cmd_sample(args: argparse.Namespace) -> int:
    from simgrasp.objects.model import load_solid, make_object
    from simgrasp.sampler import sample_grasps

    if args.seed is not None and args.seed < 0:
        raise InputError(None, f"--seed must be a non-negative integer, got {args.seed}")
    check_mass_args(args)
    cfg = load_config(args.config)
    check_output_file(args.out)
    if args.grasps is not None and args.grasps <= 0:
        raise InputError(None, f"--grasps must be > 0, got {args.grasps}")
    solid = load_solid(args.mesh, args.scale, cfg.object.repair, cfg.sdf.cache_dir)
    obj = make_object(solid, cfg, name=Path(args.mesh).stem, mesh_path=str(Path(args.mesh).resolve()),
                      scale=args.scale, mass=args.mass, density=args.density)
    _compile_kernels(sampling=True)
    seed = cfg.seed if args.seed is None else args.seed
    sampled = sample_grasps(obj, cfg, np.random.default_rng(seed), count=args.grasps)
    if len(sampled.grasps) == 0:
        raise InputError(args.mesh, "the sampler found no collision-free antipodal grasp for the gripper")
    out = write_npy_atomic(args.out, sampled.grasps.array)
    print(f"sampled {obj.name} (seed {seed}): {sampled.summary()}")
    print(f"wrote {out}")
    return 0


def cmd_pairs(args: argparse.Namespace) -> int:
    from simgrasp.grasps.array import load_grasps
    from simgrasp.objects.model import load_solid, make_object
    from simgrasp.pipeline import run_pairs
    from simgrasp.store.dataset import write_dataset
    from simgrasp.summary import print_summary

    check_mass_args(args)
    cfg = load_config(args.config)
    gripper = configured_gripper(cfg, args.config)
    check_output_file(args.out)
    _check_verdict_record(args)
    if args.graspnet is not None or args.mesh is None or args.grasps is None:
        return _pairs_from_graspnet(args, cfg, gripper)
    grasps = load_grasps(args.grasps, cfg.gripper.max_width)
    ids = np.unique(grasps.object_ids)
    if ids.size > 1:
        raise InputError(args.grasps, f"grasps of {ids.size} objects (ids {', '.join(map(str, ids[:5]))}); "
                                      "--mesh takes one object's grasps in its frame (a scene: --graspnet)")
    solid = load_solid(args.mesh, args.scale, cfg.object.repair, cfg.sdf.cache_dir)
    obj = make_object(solid, cfg, name=Path(args.mesh).stem, mesh_path=str(Path(args.mesh).resolve()),
                      scale=args.scale, mass=args.mass, density=args.density)
    _compile_kernels()
    result = run_pairs(obj, grasps, cfg, progress=progress.enabled(), gripper=gripper)
    out = write_dataset(args.out, result, cfg, source=f"mesh:{args.mesh} grasps:{args.grasps}")
    print_summary(result, out)
    _record_verdicts(args, out, cfg)
    return 0


def _check_verdict_record(args: argparse.Namespace) -> None:
    """Refuse bad --record options before the pipeline runs."""
    if args.record is None:
        return
    from simgrasp.record.sink import parse_formats
    from simgrasp.record.verdict import check_verdict_select

    check_output_dir(args.record)
    parse_formats(args.record_format, ("mcap", "rrd"))
    check_verdict_select(args.record_select)


def _record_verdicts(args: argparse.Namespace, out: Path, cfg: Config) -> None:
    if args.record is None:
        return
    from simgrasp.record.sink import parse_formats
    from simgrasp.record.verdict import record_verdicts

    formats = parse_formats(args.record_format, ("mcap", "rrd"))
    entries = record_verdicts(out, args.record, args.record_select, cfg, formats)
    print(f"recorded {len(entries)} analytic verdicts in {Path(args.record) / 'index.json'}")


def _pairs_from_graspnet(args: argparse.Namespace, cfg: Config, gripper: GripperGeometry) -> int:
    from simgrasp.graspnet.input import graspnet_input
    from simgrasp.pipeline import run_pairs
    from simgrasp.store.dataset import write_dataset
    from simgrasp.summary import print_summary

    if args.graspnet is None:
        raise InputError(None, "pairs needs --mesh and --grasps, or --graspnet ROOT --scene --ann --camera --object")
    if args.mesh is not None or args.grasps is not None:
        raise InputError(None, "give --graspnet or --mesh/--grasps, not both")
    missing = [f"--{k}" for k in ("scene", "ann", "camera", "object") if getattr(args, k) is None]
    if missing:
        raise InputError(None, f"--graspnet needs {' '.join(missing)}")
    if args.scale != 1.0:
        raise InputError(None, "--scale does not apply to GraspNet-1B input (meshes and labels are in metres)")
    gn = graspnet_input(args.graspnet, args.scene, args.ann, args.camera, args.object, cfg,
                        mass=args.mass, density=args.density, dataset_sdf=args.dataset_sdf)
    if gn.dropped_too_wide:
        print(f"left out {gn.dropped_too_wide} grasps wider than gripper.max_width {cfg.gripper.max_width} m")
    _compile_kernels()
    result = run_pairs(gn.obj, gn.grasps, cfg, progress=progress.enabled(), scene=gn.scene, gripper=gripper)
    out = write_dataset(args.out, result, cfg, source=gn.source)
    print_summary(result, out)
    _record_verdicts(args, out, cfg)
    return 0


def cmd_graspnet(args: argparse.Namespace) -> int:
    from simgrasp.graspnet.reader import read_frame

    check_output_file(args.out)
    frame = read_frame(args.root, args.scene, args.ann, args.camera)
    out = write_npy_atomic(args.out, frame.grasp_array)
    per_object = ", ".join(f"{i}: {int(np.count_nonzero(frame.grasp_array[:, 16] == i))}" for i in frame.object_ids)
    print(f"scene {args.scene} annotation {args.ann} ({args.camera}): {len(frame.grasp_array)} grasps ({per_object})")
    print(f"wrote {out}")
    return 0


def write_npy_atomic(path: str | Path, array: np.ndarray) -> Path:
    """np.save to exactly `path` (no '.npy' appended), through a temp file and a rename."""
    path = Path(path)
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.save(fh, array)
    return path


def _compile_kernels(simulation: bool = False, analytic: bool = True, sampling: bool = False) -> None:
    """numba's first compilation of the command's kernels, before the run, under a status line when
    progress is shown (simgrasp.demo.kernels): the analytic pipeline's (the sampler's alone where
    `sampling`), the simulation's, or both."""
    from simgrasp.demo.kernels import ANALYTIC, SAMPLING, SIMULATION, compile_kernels_visibly

    compile_kernels_visibly((SAMPLING if sampling else ANALYTIC if analytic else ())
                            + (SIMULATION if simulation else ()))


def cmd_demo(args: argparse.Namespace) -> int:
    from simgrasp.demo.run import demo_names, run_demo

    cfg: Config = load_config(args.config)
    configured_gripper(cfg, args.config)  # a gripper the config cannot have is refused before any work
    for name in ("sim", "scenes", "workers"):
        if getattr(args, name) is not None and getattr(args, name) < 0:
            raise InputError(None, f"--{name} must be >= 0, got {getattr(args, name)}")
    check_output_dir(args.out)
    names = demo_names(args.objects)
    _compile_kernels(simulation=args.sim != 0)
    scenes = args.scenes if args.scenes is not None else (0 if args.objects else None)
    run_demo(Path(args.out), names, cfg, args.grasps, progress=progress.enabled(), sim_trials=args.sim,
             scenes=scenes, keep_friction="object.friction" in config_keys(args.config), workers=args.workers)
    return 0


def print_sim_summary(path: Path, summary) -> None:  # type: ignore[no-untyped-def]
    from simgrasp.sim.run import sim_summary_lines

    for line in sim_summary_lines(path, summary):
        print(line)


def cmd_sim(args: argparse.Namespace) -> int:
    from simgrasp.sim.run import simulate_file

    cfg = None if args.config is None else load_config(args.config)
    recorder = None
    if args.record is not None:
        from simgrasp.record.trials import SimRecorder

        check_output_dir(args.record)
        recorder = SimRecorder(args.record, args.record_format, args.record_select)
    _compile_kernels(simulation=True, analytic=False)
    summary = simulate_file(args.file, cfg, args.select, recorder, progress=progress.enabled(),
                            overwrite=args.overwrite, report=print)
    print_sim_summary(Path(args.file), summary)
    if recorder is not None:
        print(recordings_line(Path(args.record), len(summary.simulated_now)))
    return 0


def recordings_line(record_dir: Path, simulated_now: int) -> str:
    """What `sim --record` wrote: the index and the outcomes recording, only when this run simulated a
    trial and the files are there; never a file that is not."""
    written = [p for p in (record_dir / "index.json", record_dir / "outcomes.mcap") if p.is_file()]
    if simulated_now and written:
        return "recordings: " + ", ".join(str(p) for p in written)
    return ("nothing recorded: every selected pair is simulated already (`--overwrite` runs them again, "
            "recorded)")


def cmd_generate(args: argparse.Namespace) -> int:
    from simgrasp.generate.run import generate, summary_lines

    summary = generate(args.run_config, args.out, args.executor, args.workers, args.resume, args.force,
                       progress=not args.no_progress, pipeline_config=args.config)
    for line in summary_lines(summary):
        print(line)
    if summary.failed:
        print(f"simgrasp: {len(summary.failed)} shards failed (see {summary.run_dir / 'manifest.json'})",
              file=sys.stderr)
        return 1
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from simgrasp.record.replay import replay

    for line in replay(args.path, args.pair, args.force_print):
        print(line)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from simgrasp.report.build import write_report

    result = write_report(args.paths, args.out, args.format, render=not args.no_render)
    for note in result.notes:
        print(f"note: {note}")
    print(f"wrote {result.index}" + "".join(f", {p.name}" for p in result.written if p != result.index))
    return 0


COMMANDS = {"sample": cmd_sample, "pairs": cmd_pairs, "graspnet": cmd_graspnet, "sim": cmd_sim, "demo": cmd_demo, "generate": cmd_generate,
            "replay": cmd_replay, "report": cmd_report}


def main(argv: Sequence[str] | None = None) -> int:
    from simgrasp.fileio.numba_cache import cache_note
    from simgrasp.fileio.mujoco_gl import choose_mujoco_gl

    choose_mujoco_gl()  # before any verb imports mujoco
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verb is None:  # no verb: say which there are
        parser.print_help(sys.stderr)
        return 2
    progress.set_enabled(not getattr(args, "no_progress", False))
    note = cache_note()
    if note:
        print(f"simgrasp: {note}", file=sys.stderr)
    try:
        return COMMANDS[args.verb](args)
    except InputError as exc:
        print(f"simgrasp: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("simgrasp: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # internal failure: one line, traceback only on request
        if os.environ.get("SIMGRASP_DEBUG"):
            raise
        print(f"simgrasp: internal error: {type(exc).__name__}: {exc} (set SIMGRASP_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1


# The collector's thresholds for the console script: CPython 3.13's young-generation threshold (2,000
# allocations; 700 before it), the others as they are. The imports and numba's set-up leave about 125,000
# long-lived objects; with 700, a `simgrasp pairs` run spent about 0.13 s collecting (two full
# collections among them), with 2,000 about 0.05 s.
CONSOLE_GC_THRESHOLD = (2000, 10, 10)


def run() -> None:
    """The console script `simgrasp` and `python -m simgrasp.cli`: main() in a process that ends after it.

    The garbage collector is tuned for that process only (main() called from Python leaves it as it is):
    the thresholds above, and gc.freeze() once main() returns. At exit the interpreter runs full
    collections that traverse every object still alive, numba's many among them; frozen, they are
    skipped. A frozen object is never collected, which costs nothing here: the process ends right after."""
    gc.set_threshold(*CONSOLE_GC_THRESHOLD)
    try:
        code = main()
    finally:
        gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
