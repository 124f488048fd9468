"""The report's pages: `index.html` (and `report.md`) from Jinja2 templates, `report.json` the numbers.

The templates are package data (simgrasp/report/templates/); the HTML one autoescapes everything it
is given. Every picture is a file under the report directory, referenced by a relative path, so the
page needs no network and no server.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

import jinja2

TEMPLATES = {"html": ("index.html.j2", "index.html"), "md": ("report.md.j2", "report.md")}
JSON_NAME = "report.json"


def fmt_rate(r: dict[str, Any] | None, digits: int = 1) -> str:
    """'72.0 % [55.1, 85.3] (18/25)', or 'n/a (n = 0)'."""
    if not r or r.get("value") is None:
        return "n/a (n = 0)"
    v, lo, hi = (100 * r[k] for k in ("value", "low", "high"))
    return f"{v:.{digits}f} % [{lo:.{digits}f}, {hi:.{digits}f}] ({r['k']}/{r['n']})"


def fmt_count(c: Any) -> str:
    return "—" if c is None else f"{int(c):,}"


def fmt_num(x: Any, digits: int = 3) -> str:
    if x is None:
        return "—"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def fmt_figure(name: str, value: Any) -> str:
    """A /pairs/sim figure for a caption, in mm or degrees where the name says m or rad."""
    if value is None:
        return "—"
    if name.endswith("rotation"):
        return f"{value * 57.29577951308232:.1f}°"
    if name.endswith("translation") or "penetration" in name:
        return f"{value * 1000:.1f} mm"
    if name.startswith("time") or name.endswith("time"):
        return f"{value:.2f} s"
    return fmt_num(value)


def environment(autoescape: bool) -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("simgrasp.report", "templates"),
                             autoescape=autoescape, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters.update(rate=fmt_rate, count=fmt_count, num=fmt_num, figure=fmt_figure)
    return env


def write_pages(context: dict[str, Any], out: Path, formats: Iterable[str]) -> list[Path]:
    """Write the requested formats into `out` (the staging directory `build.write_report` moves into
    place whole); returns the paths written."""
    written = []
    for fmt in formats:
        if fmt == "json":
            path = out / JSON_NAME
            text = json.dumps(context, indent=2, allow_nan=False, default=str) + "\n"
        else:
            template, name = TEMPLATES[fmt]
            path = out / name
            text = environment(autoescape=fmt == "html").get_template(template).render(**context)
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
