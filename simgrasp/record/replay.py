"""`simgrasp replay PATH [--pair I]`: open a recording in rerun, or say what it holds and how to open it.

PATH is a `.rrd` or `.mcap` file, a recording directory (its index.json), or a dataset file (its
/pairs/sim attribute `record_dir` names the directory `sim --record` wrote). With a display and
the `rerun` viewer on PATH, a `.rrd` opens in the viewer; otherwise (or with `--print`) the file's
pair, outcome, duration and topics or entities are printed, with the commands that open it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py

from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.record.index import INDEX, find_pair, read_index

if TYPE_CHECKING:
    from rerun.chunk import RrdReader


def record_dir_of(h5_path: Path) -> Path:
    try:
        with h5py.File(h5_path, "r") as h5:
            value = h5[S.SIM.key].attrs.get("record_dir") if S.SIM.key in h5 else None
    except OSError as exc:
        raise InputError(h5_path, f"not an HDF5 dataset file ({exc})") from None
    if value is None:
        raise InputError(h5_path, "has no recordings: run `simgrasp sim FILE --record DIR` first")
    return Path(value if isinstance(value, str) else bytes(value).decode())


def resolve(path: str | Path, pair: int | None) -> tuple[list[Path], dict[str, Any]]:
    """The recording files to replay (rrd first) and what the index says of them."""
    path = Path(path)
    if path.suffix in (".rrd", ".mcap"):
        if not path.is_file():
            raise InputError(path, "recording not found")
        if pair is not None:
            raise InputError(path, "--pair goes with a recording directory or a dataset file, not a recording")
        return [path], {}
    if path.is_dir():
        index = path / INDEX
    elif path.is_file() and h5py.is_hdf5(path):
        index = record_dir_of(path) / INDEX
    elif not path.exists():
        raise InputError(path, "not found")
    else:
        raise InputError(path, "not a recording (.rrd, .mcap), a recording directory or a dataset file")
    if pair is None:
        data = read_index(index)
        pairs = [e.get("pair") for e in data["trials"] if isinstance(e, dict)]
        raise InputError(index, f"give --pair I; recorded pairs: {', '.join(map(str, pairs[:20])) or 'none'}"
                                + (" ..." if len(pairs) > 20 else ""))
    entry = find_pair(index, pair)
    files = [Path(entry["files"][k]) for k in ("rrd", "mcap") if k in entry["files"]]
    files += [Path(v) for k, v in entry["files"].items() if k not in ("rrd", "mcap")]
    for f in files:
        if not f.is_file():
            raise InputError(f, f"recording of pair {pair} listed in {index} is missing")
    return files, entry


def has_viewer() -> bool:
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform == "darwin"
    return bool(display) and shutil.which("rerun") is not None


def _unreadable(path: Path, kind: str, exc: Exception) -> InputError:
    why = str(exc).splitlines()[0] if str(exc) else ""
    return InputError(path, f"cannot read it as {kind} recording: damaged, truncated or another format "
                            f"({type(exc).__name__}{': ' + why if why else ''})")


def describe_mcap(path: Path) -> list[str]:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
    except Exception as exc:  # noqa: BLE001 - McapError, OSError, struct.error, UnicodeDecodeError ... on damage
        raise _unreadable(path, "an MCAP", exc) from None
    info = meta.get("simgrasp", {})
    lines = [f"{path}: {_headline(info)}"]
    if summary is not None and summary.statistics is not None:
        st = summary.statistics
        span = (st.message_end_time - st.message_start_time) / 1e9
        lines.append(f"  {f'duration {span:.3f} s' if span > 0 else 'a static scene'}, {st.message_count} messages")
        for cid, channel in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
            schema = summary.schemas.get(channel.schema_id)
            count = st.channel_message_counts.get(cid, 0)
            lines.append(f"  {channel.topic:<12} {schema.name if schema else '?':<26} {count} messages")
    return lines


def open_rrd(path: Path) -> RrdReader:
    """rerun's reader of `path`, its warnings silenced; InputError naming the file where rerun cannot
    read it, or where it has no footer (truncated: rerun would warn and read it up to the cut)."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = RrdReader(path)
        except Exception as exc:  # noqa: BLE001 - rerun raises RuntimeError, ValueError, OSError on damage
            raise _unreadable(path, "a rerun", exc) from None
    if any("no footer" in str(w.message) for w in caught):
        raise InputError(path, "this rerun recording has no footer: it was cut off while written (truncated), "
                               f"or not written by simgrasp; `rerun {path}` shows what it holds")
    return reader


def rrd_batches(path: Path) -> list[tuple[str, Any]]:
    """(entity path, Arrow record batch) of every chunk of the file's recording."""
    reader = open_rrd(path)
    try:
        return [(c.entity_path, c.to_record_batch()) for c in reader.stream().to_chunks()]
    except Exception as exc:  # noqa: BLE001 - as in open_rrd
        raise _unreadable(path, "a rerun", exc) from None


def describe_rrd(path: Path) -> list[str]:
    chunks = rrd_batches(path)
    entities = sorted({entity for entity, _ in chunks})
    lo, hi = None, None
    info: dict[str, str] = {}
    for entity, batch in chunks:
        if "sim_time" in batch.schema.names:
            times = batch.column("sim_time").cast("int64").to_pylist()
            lo = min([t for t in times if t is not None] + ([lo] if lo is not None else []))
            hi = max([t for t in times if t is not None] + ([hi] if hi is not None else []))
        if entity == "/summary" and "TextDocument:text" in batch.schema.names:
            text = batch.column("TextDocument:text").to_pylist()[-1]
            for line in str(text[0] if isinstance(text, list) else text).splitlines():
                if line.startswith("- **") and "**: " in line:
                    key, value = line[4:].split("**: ", 1)
                    info[key] = value
    lines = [f"{path}: {_headline(info)}"]
    if lo is not None and hi is not None:
        lines.append(f"  sim_time {lo / 1e9:.3f} .. {hi / 1e9:.3f} s")
    lines.append(f"  {len(entities)} entities: " + ", ".join(entities[:12]) + (" ..." if len(entities) > 12 else ""))
    return lines


def _headline(info: dict[str, str]) -> str:
    if "pair" not in info and "trials" in info:
        return f"the outcomes of {info['trials']} trials of {info.get('source', '?')}"
    parts = [f"pair {info.get('pair', '?')}"]
    if "outcome" in info:
        parts.append(f"sim outcome {info['outcome']}")
    if "analytic_passed" in info:
        parts.append("analytic " + ("passed" if info["analytic_passed"] == "true" else "failed")
                     + f" (loss {info.get('analytic_loss', '?')}, k* {info.get('analytic_k_star', '?')})")
    return ", ".join(parts)


def open_commands(files: list[Path]) -> list[str]:
    out = []
    for f in files:
        if f.suffix == ".rrd":
            out.append(f"open in rerun:    rerun {f}")
        elif f.suffix == ".mcap":
            out.append(f"open in Foxglove: foxglove-studio {f}  (or app.foxglove.dev: Open local file)")
    return out


def replay(path: str | Path, pair: int | None = None, force_print: bool = False) -> list[str]:
    """Open the pair's .rrd in the rerun viewer when possible; otherwise return the description lines."""
    files, _ = resolve(path, pair)
    rrd = next((f for f in files if f.suffix == ".rrd"), None)
    if rrd is not None and not force_print and has_viewer():
        open_rrd(rrd)  # a damaged or truncated file is refused here, not in the viewer
        subprocess.Popen(["rerun", str(rrd)])  # the viewer runs on by itself
        return [f"opened {rrd} in the rerun viewer"]
    lines: list[str] = []
    for f in files:
        if f.suffix == ".mcap":
            lines += describe_mcap(f)
        elif f.suffix == ".rrd":
            lines += describe_rrd(f)
    return lines + open_commands(files)
