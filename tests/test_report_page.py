"""`simgrasp report` on a small run of box files, as a run's shards name them: the contact map of a scene object
(whose mesh only the file stores), the analytic contacts visible in the pictures at the grasps, readable labels,
one funnel heading, a short provenance, and the page in a real headless browser: every picture loads and nothing
is wider than a 1,400-pixel window."""

from __future__ import annotations

import dataclasses
import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import h5py
import matplotlib.image
import numpy as np
import pytest
import trimesh
import yaml
from conftest import critical_mass, grasp_row

from simgrasp.config import Config, SDFConfig, flatten
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs
from simgrasp.report.build import _labels, write_report
from simgrasp.report.collect import read_run_file
from simgrasp.sim.run import simulate_file
from simgrasp.store.dataset import write_dataset

WINDOW = 1400  # px
COPIES = 11  # not simulated copies of the scene object, one column each: 13 objects, a 15-column funnel table


def rendering_required() -> None:
    """Skip where MuJoCo cannot render offscreen, unless SIMGRASP_REQUIRE_RENDER is set (CI sets it)."""
    from simgrasp.report.render import rendering_problem

    problem = rendering_problem()
    if problem and not os.environ.get("SIMGRASP_REQUIRE_RENDER"):
        pytest.skip(problem)
    assert problem is None, problem


def magenta(image: np.ndarray) -> np.ndarray:
    """(H, W) pixels of the contact markers' colour (simgrasp.report.render.CONTACT_RGBA, lit or shaded)."""
    im = np.asarray(image)[..., :3].astype(np.int64)
    if im.max() <= 1:  # matplotlib reads PNGs as floats in [0, 1]
        im = (255 * np.asarray(image)[..., :3]).astype(np.int64)
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    return (r > 120) & (g < 90) & (b > 60) & (r - g > 80) & (b - g > 30)


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> SimpleNamespace:
    """A run's shards of one small box: scene__scene_0000__obj_box.h5, whose /object mesh_path is the bare
    name 'box' (as a composed scene's object stores it; the mesh is only in the file), 2 trials simulated;
    shipped__box.h5, the same; and COPIES copies of it with nothing simulated and each its own seed."""
    root = tmp_path_factory.mktemp("page")
    cfg = dataclasses.replace(Config(), sdf=SDFConfig(spacing=0.002, padding=0.02, cache_dir=str(root / "sdf")))
    cfg = dataclasses.replace(cfg, object=dataclasses.replace(cfg.object, friction=0.5))  # the default is 0.35
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.20))
    rows = [grasp_row([0, 0, z], x=[0, 1, 0], y=[1, 0, 0], width=0.07) for z in (0.06, 0.02)]
    rows += [grasp_row([0, 0, z], x=[1, 0, 0], y=[0, 1, 0], width=0.07) for z in (-0.02, -0.06)]
    obj = make_object(box, cfg, name="box", mesh_path="box", mass=0.5 * critical_mass())
    shards = root / "run" / "shards"
    shards.mkdir(parents=True)
    scene = write_dataset(shards / "scene__scene_0000__obj_box.h5", run_pairs(obj, Grasps(np.stack(rows)), cfg), cfg,
                          source="generate:scene/scene_0000/obj_box")
    simulate_file(scene, cfg, "2", progress=False)
    shutil.copyfile(scene, shards / "shipped__box.h5")
    copies = []
    for i in range(1, COPIES + 1):
        copy = shards / f"scene__scene_{i:04d}__obj_box.h5"
        shutil.copyfile(scene, copy)
        with h5py.File(copy, "r+") as h5:
            del h5["pairs/sim"]
            config = yaml.safe_load(h5.attrs["config"])
            config["seed"] = 1000 + i
            h5.attrs["config"] = yaml.safe_dump(config, sort_keys=False)
        copies.append(copy)
    return SimpleNamespace(root=root, scene=scene, shipped=shards / "shipped__box.h5", copies=copies,
                           shards=shards, cfg=cfg)


@pytest.fixture(scope="module")
def page(run) -> Path:
    """The report of the whole small run (rendered where MuJoCo can render)."""
    out = run.root / "report"
    write_report([run.shards], out, ("md", "json"))
    return out


def test_a_scene_object_gets_its_contact_map_from_the_mesh_its_file_stores(run, tmp_path):
    assert read_run_file(run.scene).mesh_path == "box" and not Path("box").exists()  # names no mesh file
    out = tmp_path / "report"
    write_report([run.scene], out, ("json",), render=False)
    entry = json.loads((out / "report.json").read_text())["objects"][0]
    assert not [n for n in entry["notes"] if "contact map" in n], entry["notes"]
    assert entry["contact_map"] and (out / entry["contact_map"]).is_file()
    image = matplotlib.image.imread(out / entry["contact_map"])[..., :3]
    assert (image.max(axis=2) - image.min(axis=2) > 0.2).sum() > 100  # coloured contacts drawn on the grey mesh
    assert "no contact map" not in (out / "index.html").read_text()


def test_the_analytic_contacts_show_in_the_picture_at_the_grasps(run):
    rendering_required()
    from simgrasp.report.render import PairRenderer

    f = read_run_file(run.scene)
    pair = int(np.flatnonzero(f.simulated)[0])
    with PairRenderer(f) as r:
        frame = r.at_grasp(pair, r.choose_view(pair))
    # the 4 contacts lie between the closed pads and the box: drawn over both, each a disc of many pixels
    assert magenta(frame.image).sum() > 4 * 20, magenta(frame.image).sum()
    assert frame.object_mask.sum() > 1000


def test_labels_say_where_each_object_of_one_name_comes_from():
    def file(stem: str, name: str = "box") -> SimpleNamespace:
        return SimpleNamespace(name=name, path=Path(f"/run/shards/{stem}.h5"), given=f"run/shards/{stem}.h5")

    files = [file("shipped__box"), file("scene__scene_0000__obj_box"), file("scene__scene_0012__obj_box"),
             file("shipped__mug", "mug"), file("mesh__003_box"),
             file("graspnet__scene_0001__kinect__0002__obj_005", "005"),
             file("graspnet__scene_0001__kinect__0003__obj_005", "005")]
    assert _labels(files) == ["box (shipped)", "box (scene 0)", "box (scene 12)", "mug", "box (mesh 3)",
                              "005 (graspnet scene 1 kinect 2)", "005 (graspnet scene 1 kinect 3)"]
    # files whose names tell nothing apart: their stems, else the paths as given
    assert _labels([file("a"), file("b")]) == ["box (a)", "box (b)"]
    same = [SimpleNamespace(name="box", path=Path(f"/{d}/box.h5"), given=f"{d}/box.h5") for d in ("x", "y")]
    assert _labels(same) == ["box (x/box.h5)", "box (y/box.h5)"]


def test_the_page_has_readable_labels_one_funnel_heading_and_a_short_provenance(run, page):
    text = (page / "index.html").read_text()
    assert "<th>box (scene 0)</th>" in text and "<th>box (shipped)</th>" in text and "<th>box (scene 11)</th>" in text
    assert "scene__scene_0000__obj_box)" not in text  # no file stem in a label
    assert len(re.findall(r"<h[1-6][^>]*>The funnel</h[1-6]>", text)) == 1
    provenance = text[text.index('<h2 id="provenance">'):]
    assert "<pre>" not in provenance  # no config dumps
    # the run's changes from the built-in defaults, once: the test's friction and SDF cache
    changed = {k for k, v in flatten(run.cfg.to_dict()).items() if v != flatten(Config().to_dict())[k]}
    assert {"object.friction", "sdf.cache_dir"} <= changed
    for key in changed:
        assert provenance.count(f"<code>{key}</code>") == 1, key
    assert "<code>force_closure.k</code>" not in provenance  # a default, unchanged
    # and per file only what differs from the run's: the copies' seeds
    for i in range(1, COPIES + 1):
        assert f"<td>box (scene {i})</td><td><code>seed</code> = {1000 + i}</td>" in provenance
    assert "<td>box (scene 0)</td><td><code>seed</code> = 0</td>" in provenance  # no seed is the run's
    assert len(provenance) < 12000, len(provenance)
    data = json.loads((page / "report.json").read_text())["provenance"]["config_changes"]
    assert {d["key"] for d in data["run"]} == changed
    assert {"key": "object.friction", "value": "0.5", "default": str(Config().object.friction)} in data["run"]
    assert data["varying"] == ["seed"]


def chromium() -> str:
    """The headless browser; skip where there is none, unless SIMGRASP_REQUIRE_BROWSER=1 (CI sets it)."""
    found = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
    if found is None:
        if os.environ.get("SIMGRASP_REQUIRE_BROWSER") == "1":
            pytest.fail("SIMGRASP_REQUIRE_BROWSER=1 but no chromium is installed (apt-get install chromium)")
        pytest.skip("no chromium installed (apt-get install chromium)")
    return found


# Run in the page once everything has loaded: every picture's natural width, the page's scroll width and what
# reaches past the window, written into an attribute of <html> (which changes no layout) for --dump-dom.
CHECK = """<script>
(function () {
  function check() {
    var images = Array.prototype.slice.call(document.images);
    var width = window.innerWidth;
    var wide = Array.prototype.slice.call(document.querySelectorAll("body *")).filter(function (e) {
      return e.getBoundingClientRect().right > width + 0.5;
    }).slice(0, 20).map(function (e) {
      return e.tagName + " " + Math.round(e.getBoundingClientRect().right) + " " +
        (e.textContent || "").replace(/\\s+/g, " ").slice(0, 80);
    });
    document.documentElement.setAttribute("data-check", JSON.stringify({
      images: images.length,
      broken: images.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                    .map(function (i) { return i.getAttribute("src"); }),
      scrollWidth: document.documentElement.scrollWidth,
      innerWidth: width,
      wide: wide
    }));
  }
  if (document.readyState === "complete") { check(); } else { window.addEventListener("load", check); }
})();
</script>
"""


def browser_check(browser: str, index: Path, tmp_path: Path) -> dict:
    """Open a copy of the page (beside it, so its pictures resolve) with CHECK injected in headless chromium,
    at a 1,400 x 1,000 window; the check's results."""
    probe = index.with_name("_browser_check.html")
    probe.write_text(index.read_text(encoding="utf-8").replace("</body>", CHECK + "</body>"), encoding="utf-8")
    try:
        done = subprocess.run(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
             f"--user-data-dir={tmp_path / 'chromium-profile'}", f"--window-size={WINDOW},1000",
             "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
            capture_output=True, text=True, timeout=120)
    finally:
        probe.unlink()
    found = re.search(r'<html[^>]*\sdata-check="([^"]*)"', done.stdout)
    assert found, f"the check did not run (exit {done.returncode}): {done.stderr[-2000:]}"
    return json.loads(html.unescape(found.group(1)))


def test_the_page_in_a_browser_loads_every_picture_and_fits_a_1400_pixel_window(run, page, tmp_path):
    browser = chromium()
    check = browser_check(browser, page / "index.html", tmp_path)
    refs = re.findall(r'<img [^>]*src="([^"]+)"', (page / "index.html").read_text())
    assert check["images"] == len(refs) > 0, check
    assert check["broken"] == [], check
    assert check["innerWidth"] == WINDOW, check
    assert check["scrollWidth"] <= WINDOW, check
