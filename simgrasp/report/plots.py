"""The report's plots, PNG files drawn with matplotlib's Agg canvas (no pyplot, no display, no global state).

Each function draws one figure from the numbers it is given and returns the path it wrote, or
None where there is nothing to draw (the page then says why).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, NullLocator
from numpy.typing import NDArray

from simgrasp.report.collect import DROPPED, HELD, NOT_RUN, RunFile
from simgrasp.report.metrics import KBin, Stage
from simgrasp.sim.outcomes import SIM_ERROR

HELD_COLOUR, DROPPED_COLOUR, PASS_COLOUR = "#2a9d4b", "#d1495b", "#3465a4"
DPI = 100


def not_held(outcome: NDArray[np.integer]) -> NDArray[np.bool_]:
    """Trials that ran and did not hold: every outcome but held, sim error and not run (the agreement's)."""
    outcome = np.asarray(outcome)
    return (outcome != HELD) & (outcome != SIM_ERROR) & (outcome != NOT_RUN)


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def funnel_chart(funnels: Sequence[tuple[str, Sequence[Stage]]], path: Path) -> Path | None:
    """One horizontal bar chart per funnel (the run's first, then each object's), log count axis,
    in rows of five sharing the stage axis."""
    funnels = [(name, list(stages)) for name, stages in funnels if stages]
    if not funnels:
        return None
    ncols = min(5, len(funnels))
    nrows = -(-len(funnels) // ncols)
    stages = funnels[0][1]
    fig = Figure(figsize=(1.6 + 2.3 * ncols, (0.22 * len(stages) + 0.6) * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True).ravel()
    labels = [s.name for s in stages][::-1]
    colours = [HELD_COLOUR if s.name == "held" else PASS_COLOUR if s.name == "FC passed" else "#8a8f98"
               for s in stages][::-1]
    for ax, (name, st) in zip(axes, funnels):
        counts = [s.count or 0 for s in st][::-1]
        ax.barh(labels, [max(c, 0.8) for c in counts], color=colours)
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(numticks=4))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlim(0.8, max(max(counts), 1) * 12)
        for y, c in enumerate(counts):
            ax.text(max(c, 0.8) * 1.15, y, f"{c:,}", va="center", fontsize=7)
        ax.set_title(name, fontsize=9, fontweight="bold" if name == "run" else "normal")
        ax.tick_params(labelsize=7)
    for ax in axes[len(funnels):]:
        ax.set_visible(False)
    return _save(fig, path)


def calibration_chart(bins: Sequence[KBin], k: float, path: Path) -> Path | None:
    """The hold rate per k* bin with its 95 % Wilson interval; the analytic threshold k marked."""
    if not bins:
        return None
    fig = Figure(figsize=(7.5, 4.0), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(bins))
    value = np.array([b.hold.value for b in bins], dtype=float)
    low = np.array([b.hold.low for b in bins], dtype=float)
    high = np.array([b.hold.high for b in bins], dtype=float)
    colours = [PASS_COLOUR if b.low >= k else DROPPED_COLOUR for b in bins]
    ax.errorbar(x, value, yerr=[value - low, high - value], fmt="none", ecolor="#555", capsize=4, lw=1)
    ax.scatter(x, value, c=colours, s=40, zorder=3)
    for xi, b in zip(x, bins):
        ax.annotate(f"{b.hold.k}/{b.hold.n}", (xi, b.hold.high or 0), textcoords="offset points", xytext=(0, 5),
                    ha="center", fontsize=8)
    boundary = [i for i, b in enumerate(bins) if b.low >= k]
    if boundary:
        ax.axvline(boundary[0] - 0.5, color="#999", ls="--", lw=1)
        ax.text(boundary[0] - 0.45, 0.03, f"k* ≥ k = {k:g}: analytic pass", fontsize=8, color="#555")
    ax.set_xticks(x, [b.label for b in bins], fontsize=8)
    ax.set_xlabel("k* (the object's weights the four contacts hold), bin")
    ax.set_ylabel("hold rate in simulation")
    ax.set_ylim(-0.02, 1.12)
    ax.set_title("Calibration: hold rate per k* bin, 95 % Wilson intervals", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)


def _unit(name: str) -> tuple[float, str]:
    """Display scale and unit of a /pairs/sim figure, from its name (m -> mm, rad -> deg)."""
    if name.endswith("rotation"):
        return 180.0 / np.pi, "deg"
    if name.endswith("translation") or "penetration" in name:
        return 1000.0, "mm"
    if name.startswith("time") or name.endswith("time"):
        return 1.0, "s"
    return 1.0, ""


def _held_dropped(files: Sequence[RunFile], values_of) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # type: ignore[no-untyped-def]
    held, dropped = [], []
    for f in files:
        v = values_of(f)
        if v is None:
            continue
        held.append(v[f.outcome == HELD])
        dropped.append(v[f.outcome == DROPPED])
    h = np.concatenate(held) if held else np.empty(0)
    d = np.concatenate(dropped) if dropped else np.empty(0)
    return h[np.isfinite(h)], d[np.isfinite(d)]


def _histograms(ax, held: NDArray[np.float64], dropped: NDArray[np.float64], xlabel: str) -> None:  # type: ignore[no-untyped-def]
    """Step histograms of held and dropped values on shared bins; logarithmic bins where the values
    span more than two decades (values at or below the lowest edge are counted in the first bin)."""
    both = np.concatenate([held, dropped])
    positive = both[both > 0]
    log = positive.size > 0 and positive.max() / np.percentile(positive, 5) > 100
    if log:
        lo = float(np.percentile(positive, 5)) / 2
        edges = np.geomspace(lo, float(positive.max()) * 1.01, 25)
        held, dropped = np.maximum(held, lo), np.maximum(dropped, lo)
        ax.set_xscale("log")
    else:
        lo, hi = (float(both.min()), float(both.max())) if both.size else (0.0, 1.0)
        edges = np.linspace(lo, hi if hi > lo else lo + 1.0, 21)
    for values, colour, label in ((held, HELD_COLOUR, "held"), (dropped, DROPPED_COLOUR, "dropped")):
        if values.size:
            ax.hist(values, bins=edges, histtype="stepfilled", alpha=0.3, color=colour)
            ax.hist(values, bins=edges, histtype="step", color=colour, lw=1.5, label=f"{label} ({values.size})")
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel("pairs", fontsize=8)
    ax.tick_params(labelsize=8)
    ax.legend(fontsize=7)


PHASES = ("close", "shake", "final")


def _slip_order(name: str) -> tuple[int, int, str]:
    """Translations, then rotations; within each, closing, under load, at the end."""
    kind = 0 if "translation" in name else 1 if "rotation" in name else 2
    phase = next((i for i, p in enumerate(PHASES) if p in name), len(PHASES))
    return kind, phase, name


def slip_chart(files: Sequence[RunFile], path: Path, thresholds: dict[str, float] | None = None) -> Path | None:
    """Histograms of every slip figure the files store (held against dropped); `thresholds`
    (same names, stored units) draws the "held" limits."""
    names = sorted({n for f in files for n in f.figures if "slip" in n}, key=_slip_order)
    panels = []
    for name in names:
        held, dropped = _held_dropped(files, lambda f, n=name: f.figures.get(n))
        if held.size or dropped.size:
            panels.append((name, held, dropped))
    if not panels:
        return None
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.0 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, (name, held, dropped) in zip(axes, panels):
        scale, unit = _unit(name)
        _histograms(ax, held * scale, dropped * scale, f"{name.replace('_', ' ')} ({unit})" if unit else name)
        if thresholds and name in thresholds:
            ax.axvline(thresholds[name] * scale, color="#555", ls="--", lw=1)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    fig.suptitle("Slip of the object relative to the grippers, held against dropped pairs", fontsize=10)
    return _save(fig, path)


def d_c2c_chart(files: Sequence[RunFile], path: Path, threshold: float | None = None) -> Path | None:
    held, dropped = _held_dropped(files, lambda f: f.d_c2c)
    if not (held.size or dropped.size):
        return None
    fig = Figure(figsize=(6.0, 3.4), layout="constrained")
    ax = fig.subplots()
    _histograms(ax, held * 100, dropped * 100, "d_c2c (cm): grasp-centre distance + α·axis term")
    if threshold is not None:
        ax.axvline(threshold * 100, color="#555", ls="--", lw=1)
    ax.set_title("d_c2c of held and dropped pairs", fontsize=10)
    return _save(fig, path)


def kstar_chart(files: Sequence[tuple[str, RunFile]], k: float | None, path: Path) -> Path | None:
    """k* of every stored pair per object (box plot), the simulated pairs on top, coloured held or not
    held (sim errors left out)."""
    rows = [(label, f) for label, f in files if np.isfinite(f.quality).any()]
    if not rows:
        return None
    fig = Figure(figsize=(max(5.0, 1.0 * len(rows) + 2.5), 4.2), layout="constrained")
    ax = fig.subplots()
    data = [f.quality[np.isfinite(f.quality)] for _, f in rows]
    ax.boxplot(data, whis=(5, 95), showfliers=False, widths=0.55,
               medianprops={"color": "#333"}, boxprops={"color": "#777"}, whiskerprops={"color": "#777"},
               capprops={"color": "#777"})
    rng = np.random.default_rng(0)
    for i, (_, f) in enumerate(rows, start=1):
        for sel, colour, label in ((f.outcome == HELD, HELD_COLOUR, "held"),
                                   (not_held(f.outcome), DROPPED_COLOUR, "not held")):
            q = f.quality[sel & np.isfinite(f.quality)]
            ax.scatter(i + rng.uniform(-0.18, 0.18, q.size), q, s=14, color=colour, alpha=0.8, zorder=3,
                       label=label if i == 1 else None)
    if k is not None:
        ax.axhline(k, color="#555", ls="--", lw=1, label=f"k = {k:g}")
    ax.set_yscale("symlog", linthresh=1.0)
    top = max(float(np.max(d)) for d in data if d.size) if any(d.size for d in data) else 1.0
    ax.set_ylim(0.0, max(top, k or 0.0, 1.0) * 1.6)
    ax.set_xticks(range(1, len(rows) + 1), [label for label, _ in rows], fontsize=8, rotation=20)
    ax.set_ylabel("k* (weights held)")
    ax.set_title("k* per object: every pair (box: quartiles, whiskers 5–95 %), simulated pairs as dots",
                 fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, fontsize=8, loc="outside right upper")
    return _save(fig, path)


def k_sim_chart(label: str, quality: NDArray[np.float64], k_sim: NDArray[np.float64] | None,
                outcome: NDArray[np.integer], k: float | None, path: Path,
                ramp_max: float | None = None) -> Path | None:
    """One object's analytic k* (x) against its dynamic load k_sim (y), both in weights, on symmetric
    log axes (linear below 1, so k = 0 shows): the trials where both are finite, held green, not held
    red; y = x, the threshold k on both axes, and the ramp's end (k_sim there: never let go) dotted.
    None where the file has no k_sim or no trial with both."""
    if k_sim is None:
        return None
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    ks = np.asarray(k_sim, dtype=np.float64).reshape(-1)
    if ks.shape != q.shape:
        return None
    both = np.isfinite(q) & np.isfinite(ks)
    if not both.any():
        return None
    outcome = np.asarray(outcome).reshape(-1)
    fig = Figure(figsize=(5.2, 4.6), layout="constrained")
    ax = fig.subplots()
    top = max(float(np.max(q[both])), float(np.max(ks[both])), k or 0.0, ramp_max or 0.0, 1.0) * 1.6
    ax.plot([0.0, top], [0.0, top], color="#999", lw=1, label="k_sim = k*", zorder=1)
    if k is not None:
        ax.axvline(k, color="#555", ls="--", lw=1, label=f"k = {k:g}")
        ax.axhline(k, color="#555", ls="--", lw=1)
    if ramp_max is not None:
        ax.axhline(ramp_max, color="#777", ls=":", lw=1, label=f"ramp end {ramp_max:g}: never let go")
    groups = ((both & (outcome == HELD), HELD_COLOUR, "held"), (both & not_held(outcome), DROPPED_COLOUR, "not held"),
              (both & ~(outcome == HELD) & ~not_held(outcome), "#8a8f98", "other"))
    for sel, colour, name in groups:
        if sel.any():
            ax.scatter(q[sel], ks[sel], s=16, color=colour, alpha=0.8, zorder=3, label=f"{name} ({int(sel.sum())})")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlim(0.0, top)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("k* (analytic, weights)")
    ax.set_ylabel("k_sim (simulated load ramp, weights)")
    ax.set_title(f"{label}: k* against k_sim ({int(both.sum())} trials)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path)


VIEWS = (("top (x, y)", 0, 1, 2), ("front (x, z)", 0, 2, 1), ("side (y, z)", 1, 2, 0))


def contact_map(f: RunFile, vertices: NDArray[np.float64], faces: NDArray[np.int64],
                world_R_object: NDArray[np.float64], path: Path) -> Path | None:
    """The object's mesh in three projections (gravity down) with the contacts of the simulated
    pairs: held green, not held (dropped, supported, pushed, ...) red; dots where the analytic label
    agrees, crosses where it does not. Sim errors are left out."""
    held, dropped = f.outcome == HELD, not_held(f.outcome)
    if not (held.any() or dropped.any()):
        return None
    v = vertices @ world_R_object.T
    contacts = f.contacts @ world_R_object.T  # (M, 4, 3)
    tri = v[faces]  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-15)
    fig = Figure(figsize=(12.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    groups = ((held & f.passed, HELD_COLOUR, "o", "held, analytic pass"),
              (dropped & ~f.passed, DROPPED_COLOUR, "o", "not held, analytic fail"),
              (held & ~f.passed, HELD_COLOUR, "X", "held, analytic FAIL"),
              (dropped & f.passed, DROPPED_COLOUR, "X", "not held, analytic PASS"))
    for ax, (title, a, b, depth) in zip(axes, VIEWS):
        # painter's algorithm: far faces first; shade by the normal's angle to the viewer
        towards = np.zeros(3)
        towards[depth] = 1.0
        order = np.argsort(tri[:, :, depth].mean(axis=1))
        shade = 0.55 + 0.4 * np.abs(normals[order] @ towards)
        polys = tri[order][:, :, [a, b]] * 100
        ax.add_collection(PolyCollection(polys, facecolors=np.outer(shade, [0.86, 0.87, 0.9]), edgecolors="none"))
        for sel, colour, marker, label in groups:
            if sel.any():
                pts = contacts[sel].reshape(-1, 3) * 100
                big = marker == "X"
                ax.scatter(pts[:, a], pts[:, b], s=60 if big else 14, marker=marker, color=colour,
                           edgecolors="black" if big else "none", linewidths=0.6, alpha=0.95 if big else 0.7,
                           label=f"{label} ({int(sel.sum())})", zorder=3 + big)
        ax.set_xlim(polys[..., 0].min() - 1, polys[..., 0].max() + 1)
        ax.set_ylim(polys[..., 1].min() - 1, polys[..., 1].max() + 1)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("cm", fontsize=8)
        ax.tick_params(labelsize=7)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(f"{f.name}: the four contacts of each simulated pair (gravity down, z up)", fontsize=10)
    return _save(fig, path)
