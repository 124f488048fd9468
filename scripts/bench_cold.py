#!/usr/bin/env python
"""A cold first run: `simgrasp pairs` then `simgrasp sim` on a new object, from empty caches.

    python scripts/bench_cold.py [--object mug] [--grasps 60] [--select 8] [--kernels]

The object is a shipped one moved by 1 µm, so that it is new to every cache and to the shipped
objects' collision hulls (`models/objects/<name>/hulls-*.npz`): CoACD decomposes it, as it would a
user's own mesh. Each command runs as a user would run it, in a subprocess with an empty home folder
(so no SDF or CoACD cache) and an empty NUMBA_CACHE_DIR (so every kernel compiles), then once more warm (the
caches it left). The unit is a fixed Python loop timed in the same run
(`simgrasp.demo.kernels.LOOP`, a million multiply-adds in CPython, the unit of the compile
estimate `simgrasp` shows), so that the figure survives the machine's swings: the cold first
`pairs` plus `sim` in loops, and what of it is one-time (cold less warm).

With --kernels it also compiles the entry kernels (`simgrasp.demo.kernels.compile_kernels`) into an
empty cache in a subprocess, listening to numba's compile events, and prints each top-level
kernel's compile time in seconds and in loops, the largest first.

The grasps are sampled beforehand with the shipped sampler's defaults, into the folder the timed
commands read them from; that sampling is not timed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import trimesh

from simgrasp.demo.kernels import loop_seconds

NEW_MESH_SHIFT = 1e-6  # m, the shipped mesh moved this far along x: a new object to every cache

KERNEL_TIMES = r"""
import json, time
from numba.core import event

starts, spans = {}, []
class Listener(event.Listener):
    def on_start(self, ev):
        starts[id(ev.data["dispatcher"]), str(ev.data["args"])] = (time.perf_counter(), len(starts))
    def on_end(self, ev):
        key = id(ev.data["dispatcher"]), str(ev.data["args"])
        t0, _ = starts.pop(key)
        d = ev.data["dispatcher"]
        spans.append((f"{d.py_func.__module__}.{d.py_func.__qualname__}", time.perf_counter() - t0, len(starts)))
event.register("numba:compile", Listener())
t0 = time.perf_counter()
from simgrasp.demo.kernels import compile_kernels
compile_kernels(apart=False)  # in this process, one after the other, so that each is timed
total = time.perf_counter() - t0
top = [(name, seconds) for name, seconds, depth in spans if depth == 0]
print(json.dumps({"total": total, "top": top, "count": len(spans)}))
"""


def run_timed(command: list[str], env: dict[str, str], cwd: Path) -> float:
    """Wall seconds of one command; its output is shown only where it fails."""
    t0 = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return seconds


def fresh_env(root: Path) -> dict[str, str]:
    """A user's environment with an empty home folder and an empty kernel cache under `root`."""
    for name in ("home", "numba"):
        shutil.rmtree(root / name, ignore_errors=True)
        (root / name).mkdir(parents=True)
    env = {key: value for key, value in os.environ.items() if not key.startswith(("NUMBA_", "XDG_"))}
    env.update(HOME=str(root / "home"), NUMBA_CACHE_DIR=str(root / "numba"))
    return env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="mug", help="a shipped object, moved 1 µm as a new mesh")
    parser.add_argument("--grasps", type=int, default=60)
    parser.add_argument("--select", type=int, default=8, help="trials `sim` runs")
    parser.add_argument("--kernels", action="store_true", help="also each entry kernel's compile time")
    args = parser.parse_args()
    from simgrasp.objects.shipped import load_shipped

    _, meta = load_shipped(args.object)
    simgrasp = [sys.executable, "-m", "simgrasp.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        work = root / "work"
        work.mkdir()
        mesh = work / f"{args.object}.stl"
        moved = trimesh.load(meta.mesh_path, force="mesh")
        moved.apply_translation([NEW_MESH_SHIFT, 0.0, 0.0])  # new to the caches and the shipped hulls
        moved.export(mesh)
        env = fresh_env(root)
        run_timed([*simgrasp, "sample", "--mesh", mesh.name, "--out", "grasps.npy", "--grasps", str(args.grasps)],
                  env, work)

        def pairs(out: str) -> list[str]:
            return [*simgrasp, "pairs", "--mesh", mesh.name, "--grasps", "grasps.npy", "--mass", str(meta.mass),
                    "--out", out]

        def sim(out: str) -> list[str]:
            return [*simgrasp, "sim", out, "--select", str(args.select)]

        loop_before = loop_seconds(7)
        env = fresh_env(root)
        cold = [run_timed(pairs("cold.h5"), env, work), run_timed(sim("cold.h5"), env, work)]
        warm = [run_timed(pairs("warm.h5"), env, work), run_timed(sim("warm.h5"), env, work)]
        loop = min(loop_before, loop_seconds(7))
        kernels = None
        if args.kernels:
            env = fresh_env(root)
            done = subprocess.run([sys.executable, "-c", KERNEL_TIMES], env=env, cwd=work, capture_output=True,
                                  text=True, check=True)
            kernels = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"the fixed Python loop: {loop * 1e3:.1f} ms (best of 14, before and after)")
    print(f"{args.object} moved {NEW_MESH_SHIFT * 1e6:.0f} µm as a new mesh, {args.grasps} grasps, "
          f"sim --select {args.select}")
    print("| run | pairs | sim | pairs + sim | in loops |")
    print("|---|---|---|---|---|")
    for name, (p, s) in (("cold (empty home, empty kernel cache)", cold), ("warm (caches kept)", warm)):
        print(f"| {name} | {p:.1f} s | {s:.1f} s | {p + s:.1f} s | {(p + s) / loop:.0f} |")
    once = sum(cold) - sum(warm)
    print(f"one-time cost (cold less warm): {once:.1f} s, {once / loop:.0f} loops")
    if kernels is not None:
        print(f"\ncompile_kernels into an empty cache: {kernels['total']:.1f} s ({kernels['total'] / loop:.0f} loops), "
              f"{kernels['count']} compilations")
        print("| entry kernel (with what it calls) | s | loops |")
        print("|---|---|---|")
        for name, seconds in sorted(kernels["top"], key=lambda item: -item[1]):
            print(f"| {name} | {seconds:.1f} | {seconds / loop:.0f} |")


if __name__ == "__main__":
    main()
