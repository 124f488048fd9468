"""The documentation stays whole: every page the mkdocs nav names exists (and every page is named),
README stays a short user's page, and the dataset page names every HDF5 path a file holds."""

from __future__ import annotations

import re
from pathlib import Path

import h5py
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README_MAX_LINES = 300
# words of a lab notebook, not of a user's page
NOTEBOOK_WORDS = ("spell", "earlier session", "this session", "quietest", "tried, not kept", "previous version",
                  "before/after", "timing series", "per clone")


def nav_pages(entries: list) -> list[str]:
    """The page files an mkdocs nav names, depth first."""
    pages: list[str] = []
    for entry in entries:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        if isinstance(value, list):
            pages += nav_pages(value)
        elif isinstance(value, str) and not value.startswith(("http://", "https://")):
            pages.append(value)
    return pages


def test_every_nav_page_exists_and_every_page_is_in_the_nav():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    pages = nav_pages(config["nav"])
    assert pages and len(pages) == len(set(pages))
    assert [p for p in pages if not (DOCS / p).is_file()] == []
    assert sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")) == sorted(pages)


def test_readme_is_a_short_users_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= README_MAX_LINES
    lowered = readme.lower()
    assert [word for word in NOTEBOOK_WORDS if word in lowered] == []
    assert "DESIGN.md" not in readme


def test_dataset_page_names_every_dataset_of_a_simulated_file(six_pair_file):
    from simgrasp.sim.run import simulate_file

    path, cfg = six_pair_file
    simulate_file(path, cfg, select="2", progress=False)
    datasets: list[str] = []
    with h5py.File(path) as h5:
        h5.visititems(lambda name, item: datasets.append(name) if isinstance(item, h5py.Dataset) else None)
    assert "pairs/sim/k_sim" in datasets and "pairs/fc/quality" in datasets
    page = (DOCS / "dataset.md").read_text()
    assert [name for name in datasets if not re.search(rf"/{re.escape(name)}(?![\w/])", page)] == []
