"""`simgrasp report`: its numbers equal direct counts, the page parses and links only real files,
the pictures show the object, and a file with nothing simulated gives a report that says so."""

from __future__ import annotations

import json
import math
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import h5py
import matplotlib.image
import numpy as np
import pytest
import yaml
from conftest import critical_mass, grasp_row

from simgrasp.cli import main
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.report import metrics
from simgrasp.report.build import pick_examples, write_report
from simgrasp.report.collect import parse_outcome_codes, read_run_file
from simgrasp.store.dataset import write_dataset

OBJECTS = ("box", "mug")
Z = 1.959963984540054


def rendering_required() -> None:
    """Skip where MuJoCo cannot render offscreen, unless SIMGRASP_REQUIRE_RENDER is set (CI sets it)."""
    from simgrasp.report.render import rendering_problem

    problem = rendering_problem()
    if problem and not os.environ.get("SIMGRASP_REQUIRE_RENDER"):
        pytest.skip(problem)
    assert problem is None, problem


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory) -> Path:
    """A small demo run: box and mug, 20 grasps each, 4 trials each; the demo writes its report."""
    root = tmp_path_factory.mktemp("demo")
    config = root / "c.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(root / "sdf")}}))
    run = root / "run"
    assert main(["demo", "--out", str(run), "--config", str(config), "--objects", ",".join(OBJECTS),
                 "--grasps", "20", "--sim", "4", "--no-progress"]) == 0
    return run


def report_json(out: Path) -> dict:
    return json.loads((out / "report.json").read_text())


def not_held(outcome: np.ndarray) -> np.ndarray:
    """Trials that ran and did not hold: every code but held (1), sim error (2) and not run (-1)."""
    return (outcome != 1) & (outcome != 2) & (outcome != -1)


def direct_counts(path: Path) -> dict[str, int]:
    """The funnel and the confusion straight from a dataset file."""
    with h5py.File(path) as h5:
        s = dict(h5["stats"].attrs)
        passed = h5["pairs/fc/passed"][()]
        outcome = h5["pairs/sim/outcome"][()]
        counts = {
            "grasps in": int(s["grasps_in"]), "after NMS": int(s["grasps_after_nms"]),
            "pairs formed": int(s["pairs_formed"]), "after distance pruning": int(s["pairs_after_distance"]),
            "after collision pruning": int(s["pairs_after_collision"]),
            "contacts found": int(len(h5["pairs/index"])), "FC passed": int(passed.sum()),
            "simulated": int((outcome != -1).sum()), "held": int((outcome == 1).sum()),
            "tp": int((passed & (outcome == 1)).sum()), "fp": int((passed & not_held(outcome)).sum()),
            "fn": int((~passed & (outcome == 1)).sum()), "tn": int((~passed & not_held(outcome)).sum()),
        }
        rules = {k[len("pruned_collision_"):]: int(v) for k, v in s.items() if k.startswith("pruned_collision_")}
        assert counts["simulated"] == s["sim_run"] and counts["held"] == s["sim_held"]
    return counts | {f"rule {r}": v for r, v in rules.items()}


def reported_counts(entry: dict) -> dict[str, int]:
    counts = {st["name"]: st["count"] for st in entry["funnel"]}
    collision = next(st for st in entry["funnel"] if st["name"] == "after collision pruning")
    counts |= {f"rule {r}": v for r, v in collision["detail"].items()}
    counts |= {k: entry["confusion"][k] for k in ("tp", "fp", "fn", "tn")}
    return counts


def test_the_demo_writes_its_report_and_the_counts_equal_the_files(demo_run):
    out = demo_run / "report"
    assert (out / "index.html").is_file() and (out / "report.md").is_file()
    data = report_json(out)
    assert [o["label"] for o in data["objects"]] == list(OBJECTS)
    total: dict[str, int] = {}
    for name, entry in zip(OBJECTS, data["objects"]):
        direct = direct_counts(demo_run / "shards" / f"shipped__{name}.h5")
        assert reported_counts(entry) == direct, name
        assert direct["simulated"] == 4
        assert entry["confusion"]["n"] == direct["tp"] + direct["fp"] + direct["fn"] + direct["tn"]
        with h5py.File(demo_run / "shards" / f"shipped__{name}.h5") as h5:  # k_sim against k*, where stored
            q = h5["pairs/fc/quality"][()]
            ks = h5["pairs/sim/k_sim"][()] if "pairs/sim/k_sim" in h5 else np.full(len(q), np.nan)
        both = np.isfinite(q) & np.isfinite(ks)
        assert entry["k_sim"]["n"] == int(both.sum())
        assert (entry["k_sim_plot"] is None) == (not both.any())
        if entry["k_sim"]["spearman"] is not None:
            from scipy.stats import spearmanr

            assert entry["k_sim"]["spearman"] == pytest.approx(spearmanr(q[both], ks[both]).statistic)
        for k, v in direct.items():
            total[k] = total.get(k, 0) + v
    assert reported_counts(data["run"]) == total
    assert data["run"]["simulated"] == total["simulated"]
    # the page shows the same numbers: the run's FC passed row
    html = (out / "index.html").read_text()
    row = f"<tr><td>FC passed</td><td>{total['FC passed']:,}</td>"
    assert row in html


def wilson_direct(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = p + Z * Z / (2 * n)
    spread = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return (centre - spread) / (1 + Z * Z / n), (centre + spread) / (1 + Z * Z / n)


@pytest.mark.parametrize("k, n", [(0, 1), (0, 10), (3, 10), (5, 10), (10, 10), (1, 1), (0, 250), (250, 250),
                                  (87, 96)])
def test_wilson_interval_equals_the_formula_and_stays_proper(k, n):
    low, high = metrics.wilson(k, n)
    lo, hi = wilson_direct(k, n)
    assert low == pytest.approx(max(lo, 0.0), abs=1e-12) and high == pytest.approx(min(hi, 1.0), abs=1e-12)
    assert 0.0 <= low <= k / n <= high <= 1.0 and low < high
    if k == 0:
        assert low == 0.0 and high == pytest.approx(Z * Z / (n + Z * Z))
    if k == n:
        assert high == 1.0 and low == pytest.approx(n / (n + Z * Z))


def test_wilson_known_values_and_empty_rates():
    assert metrics.wilson(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert metrics.wilson(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    assert metrics.wilson(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    empty = metrics.rate(0, 0)
    assert empty.value is None and empty.low is None and empty.high is None
    with pytest.raises(ValueError):
        metrics.wilson(3, 2)


def test_confusion_and_rates_equal_a_direct_computation():
    rng = np.random.default_rng(3)
    codes = {-1: "not run", 0: "dropped", 1: "held", 2: "sim error", 3: "supported", 4: "pushed"}
    outcome = rng.choice([-1, 0, 1, 1, 2, 3, 4], size=400)
    passed = rng.random(400) < 0.6
    c = metrics.confusion(passed, outcome, codes)
    tp = int(np.sum(passed & (outcome == 1)))
    fp = int(np.sum(passed & not_held(outcome)))  # dropped, supported and pushed all count as not held
    fn = int(np.sum(~passed & (outcome == 1)))
    tn = int(np.sum(~passed & not_held(outcome)))
    assert (c.tp, c.fp, c.fn, c.tn) == (tp, fp, fn, tn)
    # the table: every outcome a column by its name; sim errors apart, in no rate
    for code in (0, 1, 3, 4):
        sel = outcome == code
        assert c.table_dict[codes[code]] == (int(np.sum(sel & passed)), int(np.sum(sel & ~passed)))
    assert list(c.table_dict) == ["held", "dropped", "supported", "pushed"]
    assert c.sim_error == (int(np.sum((outcome == 2) & passed)), int(np.sum((outcome == 2) & ~passed)))
    assert c.not_run == int(np.sum(outcome == -1)) and c.simulated == int(np.sum(outcome != -1))
    assert c.n == int(np.sum((outcome != -1) & (outcome != 2))) == tp + fp + fn + tn
    r = c.rates()
    for name, k, n in (("precision", tp, tp + fp), ("recall", tp, tp + fn), ("agreement", tp + tn, c.n)):
        assert (r[name].k, r[name].n) == (k, n)
        assert r[name].value == pytest.approx(k / n)
        assert (r[name].low, r[name].high) == pytest.approx(wilson_direct(k, n), abs=1e-12)
    f1 = 2 * tp / (2 * tp + fp + fn)
    j_lo, j_hi = wilson_direct(tp, tp + fp + fn)
    assert r["f1"].value == pytest.approx(f1)
    assert (r["f1"].low, r["f1"].high) == pytest.approx((2 * j_lo / (1 + j_lo), 2 * j_hi / (1 + j_hi)), abs=1e-12)
    assert r["f1"].low < f1 < r["f1"].high


def test_all_agreeing_and_all_disagreeing_give_proper_intervals():
    codes = {0: "dropped", 1: "held"}
    perfect = metrics.confusion(np.array([True] * 6 + [False] * 4), np.array([1] * 6 + [0] * 4), codes)
    for r in perfect.rates().values():
        assert r.value == 1.0 and r.high == 1.0 and 0.0 < r.low < 1.0
    wrong = metrics.confusion(np.array([True] * 6 + [False] * 4), np.array([0] * 6 + [1] * 4), codes)
    assert wrong.precision().value == 0.0 and wrong.precision().low == 0.0 and 0 < wrong.precision().high < 1
    assert wrong.agreement().value == 0.0 and wrong.f1().value == 0.0 and wrong.f1().low == 0.0
    assert wrong.f1().high > 0.0


def test_hold_rate_per_k_bin_equals_a_direct_count():
    quality = np.array([0.0, 1.0, 9.9, 10.0, 14.9, 15.0, 60.0, np.nan, 12.0])
    outcome = np.array([0, 1, 1, 1, 0, 1, 1, 1, -1])
    bins = metrics.hold_by_k(quality, outcome, 10.0)
    assert [(b.low, b.high) for b in bins] == [(0.0, 2.5), (7.5, 10.0), (10.0, 15.0), (15.0, 20.0), (50.0, math.inf)]
    assert [(b.hold.k, b.hold.n) for b in bins] == [(1, 2), (1, 1), (1, 2), (1, 1), (1, 1)]
    # every trial of a bin counts but sim errors: supported and pushed are not held
    bins = metrics.hold_by_k(np.array([12.0, 12.5, 13.0, 14.0, 14.5]), np.array([1, 3, 2, 0, 4]), 10.0)
    assert [(b.low, b.high, b.hold.k, b.hold.n) for b in bins] == [(10.0, 15.0, 1, 4)]  # was 1 of 2


def test_k_sim_against_k_star_equals_a_hand_computation():
    quality = np.array([1.0, 2.0, 3.0, 4.0, 0.0, np.nan, 5.0])
    k_sim = np.array([2.0, 1.0, 6.0, 8.0, 5.0, 3.0, np.nan])
    # both finite: the first five; ranks 2 3 4 5 1 against 2 1 4 5 3, sum d² = 8: rho = 1 - 6·8/(5·24) = 0.6;
    # k_sim/k* over k* > 0: 2, 0.5, 2, 2, median 2
    got = metrics.k_sim_agreement(quality, k_sim)
    assert got["n"] == 5 and got["spearman"] == pytest.approx(0.6) and got["median_ratio"] == pytest.approx(2.0)
    assert metrics.k_sim_agreement(quality, None) == {"spearman": None, "median_ratio": None, "n": 0}
    nothing = metrics.k_sim_agreement(quality, np.full(7, np.nan))
    assert nothing == {"spearman": None, "median_ratio": None, "n": 0}
    flat = metrics.k_sim_agreement(np.array([1.0, 2.0]), np.array([60.0, 60.0]))  # constant: no rank correlation
    assert flat == {"spearman": None, "median_ratio": pytest.approx(45.0), "n": 2}


def test_k_sim_against_k_star_censors_k_star_at_the_ramp_end():
    # k_sim stops at the ramp's end (60): the last three never let go. Their k* (80, 200, 120) have
    # an order the simulator cannot see; ranked as they are they count as discordant pairs.
    quality = np.array([5.0, 10.0, 30.0, 80.0, 200.0, 120.0])
    k_sim = np.array([6.0, 9.0, 33.0, 60.0, 60.0, 60.0])
    raw = metrics.k_sim_agreement(quality, k_sim)
    censored = metrics.k_sim_agreement(quality, k_sim, ramp_max=60.0)
    # censored k* = 5 10 30 60 60 60 ranks like k_sim exactly
    assert censored["spearman"] == pytest.approx(1.0) and raw["spearman"] < 0.95
    # the median ratio over 0 < k* < 60 only: 1.2, 0.9, 1.1
    assert censored["median_ratio"] == pytest.approx(1.1) and censored["n"] == 6


@pytest.mark.parametrize("text, expected", [
    ("-1 not run, 0 dropped, 1 held, 2 sim error", {-1: "not run", 0: "dropped", 1: "held", 2: "sim error"}),
    ("-1: not run; 0: dropped; 1: held; 3: supported", {-1: "not run", 0: "dropped", 1: "held", 3: "supported"}),
    ('{"-1": "not run", "0": "dropped", "1": "held", "4": "pushed"}',
     {-1: "not run", 0: "dropped", 1: "held", 4: "pushed"}),
    ('{"held": 1, "dropped": 0}', {1: "held", 0: "dropped"}),
    (b"0 dropped, 1 held", {0: "dropped", 1: "held"}),
    ("held=1\ndropped=0", {1: "held", 0: "dropped"}),
    ("nonsense", None),
])
def test_outcome_code_tables(text, expected):
    assert parse_outcome_codes(text) == expected


class StrictParser(HTMLParser):
    """Collects src/href and fails on an end tag that does not close the innermost open element."""

    VOID = {"meta", "img", "br", "hr", "link", "input", "source", "wbr"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.refs: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.refs += [v for k, v in attrs if k in ("src", "href") and v is not None]
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes <{self.stack[-1] if self.stack else None}>"
        self.stack.pop()


def parse_page(path: Path) -> list[str]:
    parser = StrictParser()
    parser.feed(path.read_text(encoding="utf-8"))
    parser.close()
    assert parser.stack == [], parser.stack
    return parser.refs


def assert_local_files(out: Path, refs: list[str]) -> None:
    assert refs
    for ref in refs:
        assert "://" not in ref and not ref.startswith("//"), f"network reference {ref}"
        assert (out / ref).is_file(), ref


def test_html_parses_and_references_only_existing_files(demo_run):
    out = demo_run / "report"
    refs = parse_page(out / "index.html")
    assert_local_files(out, refs)
    assert any(r.endswith("calibration.png") for r in refs) and any(r.endswith("funnel.png") for r in refs)
    md_refs = [line.split("](", 1)[1].split(")", 1)[0] for line in (out / "report.md").read_text().splitlines()
               if "](" in line]
    assert_local_files(out, md_refs)
    data = report_json(out)
    assert {p["sha256"] for p in data["provenance"]["inputs"]} == {read_run_file(demo_run / "shards" / f"shipped__{n}.h5").sha256
                                                                 for n in OBJECTS}
    configs = data["provenance"]["configs"]
    assert sorted(f for c in configs for f in c["files"]) == sorted(str(demo_run / "shards" / f"shipped__{n}.h5") for n in OBJECTS)
    assert all("force_closure:" in c["text"] for c in configs)


def background_gradient(height: int, width: int) -> np.ndarray:
    from simgrasp.report.render import BACKGROUND

    t = np.linspace(0.0, 1.0, height)[:, None, None]
    return np.broadcast_to((1 - t) * BACKGROUND[0] + t * BACKGROUND[1], (height, width, 3))


def test_rendered_pictures_show_the_object(demo_run):
    rendering_required()
    from simgrasp.report.render import PairRenderer

    f = read_run_file(demo_run / "shards" / "shipped__mug.h5")
    pair = int(np.flatnonzero(f.simulated)[0])
    with PairRenderer(f) as r:
        view = r.choose_view(pair)
        grasp = r.at_grasp(pair, view)
        trial = r.trial(pair)
        assert trial.outcome == f.outcome[pair]  # the replayed trial is the stored one
        load = r.under_load(trial.trajectory, view)
    for frame in (grasp, load):
        assert frame.object_mask.sum() > 1000  # the object covers more than 1000 of the 480 x 360 pixels
        assert frame.background.sum() > 0.2 * frame.background.size
        obj = frame.image[frame.object_mask].astype(float).mean(axis=0)
        bg = frame.image[frame.background].astype(float).mean(axis=0)
        assert np.abs(obj - bg).max() > 40, (obj, bg)  # the object's colour stands out from the background
    assert load.phase in ("settle", "lift", "shake", "hold")
    # and the report's own pictures: far from blank, every example pair has both
    out = demo_run / "report"
    examples = [e for o in report_json(out)["objects"] for e in o["examples"] if e["pair"] is not None]
    assert examples
    for e in examples:
        for key in ("at_grasp", "under_load"):
            image = matplotlib.image.imread(out / e[key])[..., :3].astype(float)
            differs = np.abs(image - background_gradient(*image.shape[:2])).max(axis=2) > 0.1
            assert differs.mean() > 0.05, e[key]


def test_a_picture_links_to_its_recording_and_new_outcomes_are_counted_apart(demo_run, tmp_path):
    path = tmp_path / "mug.h5"
    shutil.copyfile(demo_run / "shards" / "shipped__mug.h5", path)
    with h5py.File(path, "r+") as h5:
        outcome = h5["pairs/sim/outcome"][()]
        passed = h5["pairs/fc/passed"][()]
        not_run = np.flatnonzero(outcome == -1)
        outcome[not_run[:3]] = [3, 3, 4]  # outcomes a newer simulator stores
        dropped, held_one = [int(p) for p in not_run[3:] if passed[p]][:2]
        outcome[dropped] = 0  # an analytic pass the simulator dropped: a second example, with a pair
        outcome[held_one] = 1  # and a held one, whatever the small demo's own trials ended as
        h5["pairs/sim/outcome"][...] = outcome
        h5["pairs/sim/outcome"].attrs["outcome_codes"] = \
            "-1 not run, 0 dropped, 1 held, 2 sim error, 3 supported, 4 pushed"
        del h5["pairs/sim/slip_close_rotation"]  # a figure the file lacks is skipped
        rec = tmp_path / "rec"
        h5["pairs/sim"].attrs["record_dir"] = str(rec)
    held = pick_examples(read_run_file(path))[0]["pair"]  # the best held pair, an example
    assert held is not None and outcome[held] == 1
    rec.mkdir()
    (rec / f"pair_{held:06d}.rrd").write_bytes(b"rrd")
    (rec / f"pair_{held:06d}.mcap").write_bytes(b"mcap")
    files = {"mcap": f"pair_{held:06d}.mcap", "rrd": f"pair_{held:06d}.rrd"}
    trials = [{"pair": held, "outcome": "held", "files": files}]
    trials += [{"pair": int(p), "outcome": "x", "files": {"rrd": "missing.rrd"}} for p in np.flatnonzero(outcome >= 0)]
    (rec / "index.json").write_text(json.dumps({"source": str(path), "trials": trials}))
    out = tmp_path / "report"
    write_report([path], out, ("json",), render=False)
    data = report_json(out)
    c = data["run"]["confusion"]
    def apart(code: int) -> dict[str, int]:  # the file's own trials of that outcome and the injected ones
        return {"analytic_pass": int(np.count_nonzero((outcome == code) & passed)),
                "analytic_fail": int(np.count_nonzero((outcome == code) & ~passed))}

    assert c["table"]["supported"] == apart(3) and c["table"]["pushed"] == apart(4)
    assert list(c["table"])[:2] == ["held", "dropped"] and c["sim_error"] == apart(2)
    assert c["table"]["supported"]["analytic_pass"] + c["table"]["supported"]["analytic_fail"] >= 2
    # the new outcomes count: n is every trial that ran less sim errors
    assert c["simulated"] == int((outcome != -1).sum()) and c["n"] == int(((outcome != -1) & (outcome != 2)).sum())
    assert c["rates"]["agreement"]["n"] == c["n"]
    assert c["rates"]["agreement"]["k"] == int((passed & (outcome == 1)).sum() + (~passed & not_held(outcome)).sum())
    links = {e["pair"]: e["recordings"] for e in data["objects"][0]["examples"] if e["pair"] is not None}
    assert [r["format"] for r in links.pop(held)] == ["rrd", "mcap"]
    assert links and all(r == [] for r in links.values())  # listed, but the file does not exist: no link
    refs = parse_page(out / "index.html")
    assert any(r.endswith(f"pair_{held:06d}.rrd") for r in refs)
    assert_local_files(out, refs)


def test_a_file_without_simulated_pairs_gives_a_report_that_says_so(tmp_path, tall_box, perpendicular_pair, cfg,
                                                                    capsys):
    mesh_path = tmp_path / "box.stl"
    tall_box.export(mesh_path)
    grasps = Grasps(np.vstack([perpendicular_pair.array, grasp_row([0, 0, 0.0], x=[0, 1, 0], y=[1, 0, 0], width=0.07)]))
    obj = make_object(tall_box, cfg, mesh_path=str(mesh_path), mass=0.5 * critical_mass())
    path = write_dataset(tmp_path / "box.h5", run_pairs(obj, grasps, cfg), cfg, source="test")
    out = tmp_path / "report"
    assert main(["report", str(path), "--out", str(out), "--format", "md,json"]) == 0
    printed = capsys.readouterr().out
    assert "has been simulated" in printed and "index.html" in printed
    data = report_json(out)
    assert data["run"]["simulated"] == 0
    assert all(r["value"] is None for r in data["run"]["confusion"]["rates"].values())
    assert data["run"]["k_sim"] == {"spearman": None, "median_ratio": None, "n": 0}  # no k_sim: nulls, no plot
    assert data["objects"][0]["k_sim_plot"] is None
    html = (out / "index.html").read_text()
    assert "No pair in these files has been simulated" in html
    assert_local_files(out, parse_page(out / "index.html"))
    # an older file with no /pairs/sim group at all, and a re-run over the earlier report
    with h5py.File(path, "r+") as h5:
        del h5["pairs/sim"]
    assert main(["report", str(path), "--out", str(out)]) == 0
    assert "No pair in these files has been simulated" in (out / "index.html").read_text()


def test_missing_pictures_are_explained_and_everything_else_written(demo_run, tmp_path, monkeypatch):
    from simgrasp.report import render

    monkeypatch.setattr(render, "rendering_problem", lambda: "MuJoCo cannot render offscreen here (test)")
    out = tmp_path / "report"
    result = write_report([demo_run], out, ("md", "json"))
    assert any("cannot render offscreen here (test)" in n for n in result.notes)
    html = (out / "index.html").read_text()
    assert "cannot render offscreen here (test)" in html and "calibration.png" in html
    assert not list((out / "img").glob("*_grasp.png"))
    assert_local_files(out, parse_page(out / "index.html"))


def test_report_verb_refuses_bad_input(demo_run, tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing.h5")]) == 2
    assert "missing.h5: no such file or directory" in capsys.readouterr().err
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    assert main(["report", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "bad.h5: not a simgrasp dataset file" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["report", str(empty)]) == 2
    assert "no .h5 dataset file" in capsys.readouterr().err
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "thesis.tex").write_text("keep me")
    assert main(["report", str(demo_run / "box.h5"), "--out", str(busy), "--no-render"]) == 2
    assert "holds something other than a simgrasp report" in capsys.readouterr().err
    assert (busy / "thesis.tex").read_text() == "keep me"
    assert main(["report", str(demo_run / "box.h5"), "--out", str(tmp_path / "r"), "--format", "pdf"]) == 2
    assert "unknown format 'pdf'" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def minimal_run_file(path: Path, passed, outcome, quality, k_sim=None,
                     codes: str = "-1 not run, 0 dropped, 1 held, 2 sim error, 3 supported, 4 pushed") -> Path:
    """A dataset file with only what the report reads: pairs, labels, k*, outcomes (and k_sim)."""
    m = len(passed)
    with h5py.File(path, "w") as h5:
        h5.create_group("object").attrs["name"] = path.stem
        pairs = h5.create_group("pairs")
        pairs["index"] = np.stack([np.arange(m), np.arange(m) + 1], axis=1)
        pairs["d_c2c"] = np.full(m, 0.1)
        pairs["contacts"] = np.zeros((m, 4, 3))
        pairs["fc/passed"] = np.asarray(passed, dtype=bool)
        pairs["fc/quality"] = np.asarray(quality, dtype=np.float64)
        pairs.create_dataset("sim/outcome", data=np.asarray(outcome, dtype=np.int8)).attrs["outcome_codes"] = codes
        if k_sim is not None:
            pairs["sim/k_sim"] = np.asarray(k_sim, dtype=np.float64)
    return path


def test_every_trial_counts_in_the_reported_agreement_and_k_sim_follows_k_star(tmp_path):
    # pass & held, pass & supported, fail & pushed, fail & dropped, pass & sim error
    path = minimal_run_file(tmp_path / "five.h5", [True, True, False, False, True], [1, 3, 4, 0, 2],
                            [20.0, 15.0, 3.0, 1.0, 30.0], k_sim=[25.0, 60.0, 2.0, 0.5, np.nan])
    older = minimal_run_file(tmp_path / "older.h5", [True, False], [1, 0], [12.0, 4.0])  # no k_sim at all
    out = tmp_path / "report"
    write_report([path, older], out, ("md", "json"), render=False)
    data = report_json(out)
    c = data["objects"][0]["confusion"]
    # passed & held (1) + failed & not held (2) of the 4 trials less the sim error; held or dropped alone: 2 of 2
    assert c["n"] == 4 and c["simulated"] == 5 and (c["tp"], c["fp"], c["fn"], c["tn"]) == (1, 1, 0, 2)
    assert (c["rates"]["agreement"]["k"], c["rates"]["agreement"]["n"]) == (3, 4)
    assert c["rates"]["agreement"]["value"] == pytest.approx(0.75)
    assert (c["rates"]["precision"]["k"], c["rates"]["precision"]["n"]) == (1, 2)  # held among passing
    assert (c["rates"]["recall"]["k"], c["rates"]["recall"]["n"]) == (1, 1)  # passing among held
    assert c["held_or_dropped_only"]["agreement"]["k"] == 2 == c["held_or_dropped_only"]["agreement"]["n"]
    assert c["sim_error"] == {"analytic_pass": 1, "analytic_fail": 0}
    assert c["table"] == {"held": {"analytic_pass": 1, "analytic_fail": 0},
                          "dropped": {"analytic_pass": 0, "analytic_fail": 1},
                          "supported": {"analytic_pass": 1, "analytic_fail": 0},
                          "pushed": {"analytic_pass": 0, "analytic_fail": 1}}
    run = data["run"]["confusion"]
    assert (run["n"], run["rates"]["agreement"]["k"], run["rates"]["agreement"]["n"]) == (6, 5, 6)
    # hold rate per k* bin: every trial of the bin less sim errors
    bins = {(b["low"], b["high"]): (b["hold_rate"]["k"], b["hold_rate"]["n"]) for b in data["objects"][0]["calibration"]}
    assert bins == {(0.0, 2.5): (0, 1), (2.5, 5.0): (0, 1), (15.0, 20.0): (0, 1), (20.0, 30.0): (1, 1)}
    # k_sim against k*: the four trials with both finite; ranks 4 3 2 1 against 3 4 2 1
    # k_sim/k*: 1.25, 4, 2/3, 0.5, median (2/3 + 1.25) / 2
    expected = {"spearman": pytest.approx(0.8), "median_ratio": pytest.approx((2 / 3 + 1.25) / 2), "n": 4}
    assert data["objects"][0]["k_sim"] == expected and data["run"]["k_sim"] == expected
    assert data["objects"][1]["k_sim"] == {"spearman": None, "median_ratio": None, "n": 0}
    plot = data["objects"][0]["k_sim_plot"]
    assert plot and (out / plot).is_file() and data["objects"][1]["k_sim_plot"] is None
    # the pages say the same
    md = (out / "report.md").read_text()
    assert "**Agreement 83.3 % [" in md and "(5/6)** over 6 trials (every trial that ran, less 1 sim error" in md
    assert "| object | analytic | held | dropped | supported | pushed | sim error (apart) |" in md
    assert "| five | pass | 1 | 0 | 1 | 0 | 1 |" in md and "|  | fail | 0 | 1 | 0 | 1 | 0 |" in md
    assert "| five | 4 | 0.8 | 0.958 |" in md
    html = (out / "index.html").read_text()
    assert "Analytic and dynamic labels agree on <b>83.3 % [" in html and "(5/6)</b>" in html
    assert "<th>supported</th><th>pushed</th><th>sim error (apart)</th>" in html
    refs = parse_page(out / "index.html")
    assert plot in refs
    assert_local_files(out, refs)
