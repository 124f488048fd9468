"""DIR/index.json: which recording holds which pair.

    {"source": "<dataset file>", "trials": [{"pair": 12, "outcome": "held",
     "files": {"mcap": "pair_000012.mcap", "rrd": "pair_000012.rrd"}}, ...]}

`pair` is the row of /pairs; `sim --record` entries carry the sim `outcome`, `pairs --record`
entries the analytic `verdict` ("passed" or "failed") instead. File names are relative to DIR.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output

INDEX = "index.json"


def write_index(directory: Path, source: Path, trials: Sequence[dict[str, Any]]) -> Path:
    """Write DIR/index.json atomically, listing only files that exist."""
    path = Path(directory) / INDEX
    for entry in trials:
        missing = [f for f in entry["files"].values() if not (Path(directory) / f).is_file()]
        if missing:
            raise RuntimeError(f"index entry for pair {entry['pair']} names missing files {missing}")
    body = {"source": str(Path(source).resolve()), "trials": list(trials)}
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(body, indent=1) + "\n")
    return path


def read_index(path: Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no recording index here (sim --record or pairs --record writes one)")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(path, f"not a recording index ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("trials"), list):
        raise InputError(path, "not a recording index (no 'trials' list)")
    return data


def find_pair(path: Path, pair: int) -> dict[str, Any]:
    """The index entry of `pair`, its file names made absolute."""
    data = read_index(path)
    for entry in data["trials"]:
        if isinstance(entry, dict) and entry.get("pair") == pair:
            files = {k: str(Path(path).parent / v) for k, v in entry.get("files", {}).items()}
            return {**entry, "files": files}
    listed = sorted(e.get("pair") for e in data["trials"] if isinstance(e, dict))
    shown = ", ".join(map(str, listed[:10])) + (" ..." if len(listed) > 10 else "")
    raise InputError(path, f"pair {pair} has no recording (recorded pairs: {shown or 'none'})")
