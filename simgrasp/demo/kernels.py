"""Numba's first compilation, made visible: one status line instead of a silent half minute.

The compiled kernels are cached on disk (numba `cache=True`), so only the first run after an
install or an upgrade compiles them. When a kernel the command calls is neither compiled in this
process nor in numba's cache, `compile_kernels_visibly` compiles it before the run, under the status
line "compiling kernels, once ..." when progress is shown: the analytic ones by running the analytic
pipeline once on a tiny box, the k* kernel meanwhile in a second process (most of the compile, and
numba compiles on one core), the simulation's check kernels on a box resting on a plane. The real
run, and its worker processes, then find them compiled. Each command compiles only its own: `sample`
the collision rules' and the contact search's, `pairs` and `graspnet` the analytic kernels, `sim` the
simulation's, `demo` both.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

from simgrasp.config import Config
from simgrasp.fileio import progress

# Each entry kernel's first compilation (with what it calls), in runs of the fixed Python loop LOOP
# (`scripts/bench_cold.py --kernels` measures both in one run): the status line announces the sum
# of those to compile at this machine's speed of the day (the larger of k* and the others' sum where
# k* compiles in its own process).
COMPILE_LOOPS = {
    "collision.sdf._boxes_below": 30,
    "collision.sdf._capsules_below": 65,
    "collision.sdf._boxes_touch": 10,
    "collision.pairs._pairs_collide": 65,
    "forceclosure.contacts._face_search": 22,
    "forceclosure.fast._quality_chunk": 900,
    "forceclosure.fast._decide_chunk": 40,
    "sim.check_kernels.object_gripper_contacts": 10,
    "sim.check_kernels.slip_since": 10,
}
K_STAR = "forceclosure.fast._quality_chunk"  # the k* kernel: most of the first compile, compiled apart
K_STAR_PROCESS = "from simgrasp.demo.kernels import _compile_k_star; _compile_k_star()"  # its process's program
DECIDE = "forceclosure.fast._decide_chunk"  # the first-order decision
ANALYTIC = ("collision.", "forceclosure.")  # the entry kernels of `pairs` and `graspnet`
SAMPLING = ("collision.sdf.", "forceclosure.contacts.")  # of `sample`: the per-grasp rules and the contacts
SIMULATION = ("sim.",)  # of `sim`; `demo` runs both
LOOP = "s = 0\nfor i in range(1_000_000):\n    s += i * i\n"  # a million multiply-adds in CPython

# entry kernel prefix: what a user calls it
STAGES = {"collision": "collision", "forceclosure.contacts": "contact search", "forceclosure.fast._quality": "k*",
          "forceclosure.fast._decide": "first-order decision", "sim.check_kernels": "simulation checks"}


def loop_seconds(repeats: int = 3) -> float:
    """The fixed Python loop's best time in this process (s): about 60 ms on a 2-core laptop-class CPU."""
    code = compile(LOOP, "<loop>", "exec")
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        exec(code, {})
        best = min(best, time.perf_counter() - start)
    return best


def compile_note(names: list[str]) -> str:
    """The status line for compiling the entry kernels `names`: what they serve and about how long."""
    stages = sorted({label for name in names for prefix, label in STAGES.items() if name.startswith(prefix)})
    what = f" ({', '.join(stages)})" if stages else ""
    if compiles_apart(names):  # the k* kernel in its own process, beside the others
        loops = max(COMPILE_LOOPS[K_STAR], sum(COMPILE_LOOPS[name] for name in names if name != K_STAR))
    else:
        loops = sum(COMPILE_LOOPS[name] for name in names)
    seconds = loops * loop_seconds()
    return f"compiling kernels{what}, once per install (numba, about {max(5, round(seconds, -1)):.0f} s)"


def entry_kernels() -> dict[str, Any]:
    """The compiled functions the pipeline calls from Python, by name (the others are compiled into these)."""
    from simgrasp.collision import pairs, sdf
    from simgrasp.forceclosure import contacts, fast
    from simgrasp.sim import check_kernels

    return {
        "collision.sdf._boxes_below": sdf._boxes_below,
        "collision.sdf._capsules_below": sdf._capsules_below,
        "collision.sdf._boxes_touch": sdf._boxes_touch,
        "collision.pairs._pairs_collide": pairs._pairs_collide,
        "forceclosure.contacts._face_search": contacts._face_search,
        "forceclosure.fast._quality_chunk": fast._quality_chunk,
        "forceclosure.fast._decide_chunk": fast._decide_chunk,
        "sim.check_kernels.object_gripper_contacts": check_kernels.object_gripper_contacts,
        "sim.check_kernels.slip_since": check_kernels.slip_since,
    }


def _ready(kernel: Any) -> bool:
    """Compiled in this process, or loadable from numba's on-disk cache (unknown: assume ready)."""
    if kernel.signatures:
        return True
    try:
        return bool(kernel._cache._cache_file._load_index())  # numba's index: empty when missing or stale
    except Exception:  # another numba layout: say nothing rather than something wrong
        return True


def kernels_to_compile(stages: tuple[str, ...] = ANALYTIC + SIMULATION) -> list[str]:
    """Names of the entry kernels of `stages` (name prefixes) that the next run would have to compile."""
    return [name for name, kernel in entry_kernels().items() if name.startswith(stages) and not _ready(kernel)]


def compile_kernels(names: list[str] | None = None, apart: bool = True) -> None:
    """Compile and cache the entry kernels `names` (all where None): for an analytic one, run the
    analytic pipeline once on a tiny box; for a simulation one, `sim.check_kernels.warm_up`.

    The k* kernel (`K_STAR`, about 80 % of the analytic compile) compiles in a second Python process, on a
    hand-made problem, while this one compiles the others (numba compiles on one core): both write
    numba's on-disk cache, from which the run loads them. Where that process cannot start or fails,
    or with `apart` false, this one compiles it after the others.

    The built-in defaults, whatever the run's config: the kernels' types do not depend on it, and
    every stage runs (distance pruning off, so pairs reach the gripper-gripper test and force closure)."""
    wanted = list(COMPILE_LOOPS) if names is None else list(names)
    analytic = [name for name in wanted if name.startswith(ANALYTIC)]
    apart = apart and compiles_apart(wanted)
    child = _start_k_star() if apart else None
    try:
        if any(name.startswith(SIMULATION) for name in wanted):
            from simgrasp.sim.check_kernels import warm_up

            warm_up()
        if analytic:
            _compile_pipeline(k_star=K_STAR in analytic and child is None, decide=DECIDE in analytic)
    except BaseException:  # an interrupt or a failure here: the second process goes with it
        if child is not None:
            child.kill()
            child.wait()
        raise
    if child is not None and child.wait() != 0:
        _compile_k_star()


def compiles_apart(names: list[str]) -> bool:
    """Whether compile_kernels(names) compiles the k* kernel in a second process: it is among them
    with other analytic kernels, on more than one core."""
    analytic = [name for name in names if name.startswith(ANALYTIC)]
    return K_STAR in analytic and len(analytic) > 1 and (os.cpu_count() or 1) >= 2


def _start_k_star() -> subprocess.Popen[bytes] | None:
    """`_compile_k_star` in a new interpreter on this one's module path (never a fork of a process
    whose numba threads may have started, nor a re-import of its main script, as multiprocessing's
    spawn would do), or None if none starts."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    try:
        return subprocess.Popen([sys.executable, "-c", K_STAR_PROCESS], env=env)
    except OSError:
        return None


def _compile_k_star() -> None:
    """The k* kernel on two antipodal jaw pairs across a 6 × 8 cm box, patches 1 cm square: the
    types the pipeline passes it (`solve_fast` makes every array contiguous float64)."""
    from simgrasp.forceclosure.fast import solve_fast
    from simgrasp.forceclosure.problem import make_problem

    inward = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])  # (4, 3)
    contacts = -inward * np.array([0.03, 0.03, 0.04, 0.04])[:, None]  # (4, 3) on the ±x and ±y faces
    square = np.array([[0, -1, -1], [0, 1, -1], [0, 1, 1], [0, -1, 1]], dtype=np.float64) * 0.005  # (4, 3)
    across = [np.eye(3), np.eye(3), np.eye(3)[[1, 0, 2]], np.eye(3)[[1, 0, 2]]]  # x across the face, for each jaw
    patches = np.stack([contacts[j] + square @ across[j] for j in range(4)])  # (4, 4, 3)
    problem = make_problem(contacts[None], inward[None], np.zeros(3), 0.1, np.array([0.0, 0.0, -1.0]), 0.5,
                           Config().force_closure, fmax=60.0, patches=patches[None])
    solve_fast(problem)


def _compile_pipeline(k_star: bool, decide: bool) -> None:
    """The analytic pipeline once on a tiny box (collision, contact search, force closure with the fast
    solver where `k_star`, else the reference one), then, where `decide`, the first-order decision,
    which a run reaches only for the pairs the k* bracket leaves open."""
    from simgrasp.demo.data import box_face_grasps, demo_box
    from simgrasp.forceclosure.fast import first_order_decisions
    from simgrasp.forceclosure.problem import make_problem
    from simgrasp.objects.model import make_object
    from simgrasp.objects.sdf import build_sdf
    from simgrasp.pipeline import run_pairs

    defaults = Config()
    fc = dataclasses.replace(defaults.force_closure, solver="fast" if k_star else "reference")
    cfg = dataclasses.replace(defaults, pairing=dataclasses.replace(defaults.pairing, distance_pruning=False),
                              force_closure=fc)
    extents = (0.06, 0.08, 0.14)
    mesh = demo_box(extents)
    obj = make_object(mesh, cfg, name="warm-up box", mass=0.1, sdf=build_sdf(mesh, 0.004, 0.02))
    result = run_pairs(obj, box_face_grasps(extents, 6, np.random.default_rng(0)), cfg)
    if not decide:
        return
    problem = make_problem(result.contacts, result.normals, obj.com, obj.mass, obj.gravity, obj.friction,
                           cfg.force_closure, fmax=result.fmax, patches=result.patches)
    first_order_decisions(problem)


def compile_kernels_visibly(stages: tuple[str, ...] = ANALYTIC + SIMULATION) -> None:
    """Compile what of `stages` (ANALYTIC, SIMULATION or both) is not compiled yet, before the run
    (so that the k* kernel compiles beside the others, and a run's worker processes find them all in
    the cache instead of each compiling the same), under one status line when progress is shown."""
    names = kernels_to_compile(stages)
    if not names:
        return
    if progress.enabled():
        with progress.status(compile_note(names)):
            compile_kernels(names)
    else:
        compile_kernels(names)
