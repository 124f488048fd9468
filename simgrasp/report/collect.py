"""What a report reads: dataset files (given, or found under run directories) and their recordings.

Everything is read once, here, into `RunFile`s; the other modules of the report never open a file
themselves, except the mesh (plots, render): the one the file stores (/object/vertices and /object/faces,
`stored_mesh`), else the mesh file `RunFile.mesh_path` names.

Outcome codes come from the file: the `outcome_codes` attribute of `/pairs/sim/outcome` (or of
`/pairs/sim`), a table such as "-1 not run, 0 dropped, 1 held, 2 sim error". Codes 0-2 keep their
meaning whatever else the table holds (0 dropped, 1 held, 2 sim error); every other code is an
outcome of its own name, and like dropped one that did not hold (simgrasp.sim.agreement).

`/pairs/sim/k_sim` (M,), where a file has it, is the dynamic load: the largest multiple of the weight
the simulated grasp held in the trial's slow ramp (`sim.ramp_max` where it never let go, NaN where
not run or not reached), the counterpart of the analytic k* (`/pairs/fc/quality`). Older files lack it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

import h5py
import numpy as np
from numpy.typing import NDArray

from simgrasp.errors import InputError
from simgrasp.fileio import schema as S
from simgrasp.fileio.digest import file_sha256
from simgrasp.fileio.schema import parse_code_table

if TYPE_CHECKING:
    import trimesh

NOT_RUN, DROPPED, HELD = S.Outcome.NOT_RUN, S.Outcome.DROPPED, S.Outcome.HELD
DEFAULT_CODES = dict(S.STABLE_CODES)  # what a file without a readable table is taken to hold: codes -1 to 2
RECORD_INDEX = "index.json"


@dataclass(frozen=True)
class RunFile:
    """One dataset file, as the report needs it (M pairs)."""

    path: Path  # absolute
    given: str  # the path as the user gave it (or as found under a run directory)
    sha256: str
    size: int  # bytes
    name: str  # the object's name
    attrs: dict[str, str]  # root attributes: schema_version, simgrasp_version, created, source
    config_text: str  # the resolved YAML stored in the file
    config: dict[str, Any]  # the same, parsed ({} where it is not a mapping)
    stats: dict[str, int]  # /stats attributes
    index: NDArray[np.int64]  # (M, 2)
    d_c2c: NDArray[np.float64]  # (M,)
    contacts: NDArray[np.float64]  # (M, 4, 3) object frame
    passed: NDArray[np.bool_]  # (M,)
    quality: NDArray[np.float64]  # (M,) k*, NaN where the file has none
    outcome: NDArray[np.int64]  # (M,) sim codes, NOT_RUN where not simulated
    codes: dict[int, str]  # the outcome table
    figures: dict[str, NDArray[np.float64]]  # every other (M,) dataset under /pairs/sim
    mesh_path: str
    scale: float
    gravity: NDArray[np.float64]  # (3,) object frame
    world_T_object: NDArray[np.float64] | None
    recordings: dict[int, dict[str, Path]] = field(default_factory=dict)  # pair -> format -> existing file
    notes: tuple[str, ...] = ()  # what the reader had to assume or could not use

    @property
    def simulated(self) -> NDArray[np.bool_]:
        return self.outcome != NOT_RUN

    @property
    def k_sim(self) -> NDArray[np.float64] | None:
        """`/pairs/sim/k_sim` (M,), weights; None where the file has none (older files)."""
        return self.figures.get("k_sim")

    def code_name(self, code: int) -> str:
        return self.codes.get(int(code), f"code {int(code)}")

    def setting(self, *keys: str, default: Any = None) -> Any:
        """A value of the stored config, e.g. setting('force_closure', 'k')."""
        node: Any = self.config
        for k in keys:
            if not isinstance(node, dict) or k not in node:
                return default
            node = node[k]
        return node


def parse_outcome_codes(value: Any) -> dict[int, str] | None:
    """The code table of an `outcome_codes` attribute, or None when it cannot be read
    (simgrasp.fileio.schema.parse_code_table: "-1 not run, 0 dropped", "CODE: NAME", "NAME=CODE", JSON)."""
    return parse_code_table(value)


def expand_paths(paths: Iterable[str | Path]) -> list[tuple[str, Path]]:
    """(as given, absolute path) of every dataset file: the files given, and the .h5 files under
    each directory given (recursively, sorted). A path that does not exist, a directory with no
    .h5 file and a file given twice are bad input."""
    found: list[tuple[str, Path]] = []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            files = sorted(f for f in path.rglob("*.h5") if f.is_file())
            if not files:
                raise InputError(path, "no .h5 dataset file in this directory")
            found += [(str(f), f.resolve()) for f in files]
        elif path.is_file():
            found.append((str(path), path.resolve()))
        else:
            raise InputError(path, "no such file or directory")
    seen: set[Path] = set()
    for given, resolved in found:
        if resolved in seen:
            raise InputError(given, "given twice")
        seen.add(resolved)
    return found


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return str(value)


def read_run_file(path: Path, given: str | None = None) -> RunFile:
    """Read one dataset file; a file that is not a simgrasp dataset is bad input naming it."""
    notes: list[str] = []
    try:
        with h5py.File(path, "r") as h5:
            attrs = {k: _text(h5.attrs[k]) for k in ("schema_version", "simgrasp_version", "created", "source")
                     if k in h5.attrs}
            config_text = _text(h5.attrs.get("config", ""))
            obj = h5[S.OBJECT.key]
            name = _text(obj.attrs.get("name", path.stem))
            mesh_path = _text(obj.attrs.get("mesh_path", ""))
            scale = float(obj.attrs.get("scale", 1.0))
            gravity = _read(h5, S.OBJECT_GRAVITY).reshape(3) if S.OBJECT_GRAVITY.key in h5 \
                else np.array([0.0, 0.0, -1.0])
            world = _read(h5, S.OBJECT_WORLD_T_OBJECT) if S.OBJECT_WORLD_T_OBJECT.key in h5 else None
            stats = {k: int(v) for k, v in h5[S.STATS.key].attrs.items()} if S.STATS.key in h5 else {}
            h5[S.PAIRS.key]  # KeyError: no pairs
            index = _checked_index(path, h5)
            m = len(index)
            d_c2c = _read(h5, S.PAIRS_D_C2C).reshape(m)
            contacts = _read(h5, S.PAIRS_CONTACTS).reshape(m, 4, 3)
            passed = _read(h5, S.FC_PASSED, bool).reshape(m)
            quality = _read(h5, S.FC_QUALITY).reshape(m) if S.FC_QUALITY.key in h5 else np.full(m, np.nan)
            outcome, codes, figures, record_dir = _read_sim(h5, m, notes)
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp dataset file ({type(exc).__name__}: {exc})") from None
    config = _parse_config(config_text, notes)
    recordings = read_recordings(path, record_dir, m, notes)
    return RunFile(path=path, given=given or str(path), sha256=file_sha256(path), size=path.stat().st_size, name=name,
                   attrs=attrs, config_text=config_text, config=config, stats=stats, index=index,
                   d_c2c=d_c2c, contacts=contacts, passed=passed, quality=quality, outcome=outcome, codes=codes,
                   figures=figures, mesh_path=mesh_path, scale=scale, gravity=gravity, world_T_object=world,
                   recordings=recordings, notes=tuple(notes))


PER_PAIR = (S.PAIRS_D_C2C, S.FC_PASSED, S.FC_QUALITY, S.SIM_OUTCOME)  # one value per /pairs/index row


def _read(h5: h5py.File, node: S.Node, dtype: type = np.float64) -> NDArray[Any]:
    """The dataset of the schema entry `node` as an array of `dtype`."""
    return np.asarray(h5[node.key][()], dtype=dtype)


def _checked_index(path: Path, h5: h5py.File) -> NDArray[np.int64]:
    """/pairs/index (M, 2); InputError naming the file where /object/mass is not a positive number, an
    index is not a row of /grasps, or a label or outcome is not one per pair (as `simgrasp sim` checks)."""
    mass_node, index_node = S.OBJECT_BODY.mass, S.PAIRS_INDEX
    if mass_node.key in h5:
        mass = float(h5[mass_node.key][()])
        if not (np.isfinite(mass) and mass > 0):
            raise InputError(path, f"{mass_node} must be a positive number, got {mass}")
    raw = np.asarray(h5[index_node.key][()])
    if raw.size and not np.issubdtype(raw.dtype, np.integer):
        raise InputError(path, f"{index_node} must hold integer rows of {S.GRASPS}, not {raw.dtype}")
    index = raw.astype(np.int64).reshape(-1, 2)
    rows = len(h5[S.GRASPS.key]) if S.GRASPS.key in h5 else None
    if index.size and (index.min() < 0 or (rows is not None and index.max() >= rows)):
        where = f"0..{rows - 1}" if rows is not None else ">= 0"
        raise InputError(path, f"{index_node} must hold rows of {S.GRASPS} ({where}), got {index.min()}..{index.max()}")
    for node in PER_PAIR:
        if node.key in h5 and h5[node.key].size != len(index):
            raise InputError(path, f"{node} has {h5[node.key].size} values, {index_node} {len(index)} rows")
    return index


def _read_sim(h5: h5py.File, m: int, notes: list[str]
              ) -> tuple[NDArray[np.int64], dict[int, str], dict[str, NDArray[np.float64]], str | None]:
    """Outcome codes (M,), their table, the other (M,) figures and the `record_dir` attribute."""
    if S.SIM_OUTCOME.key not in h5:
        return np.full(m, NOT_RUN, dtype=np.int64), dict(DEFAULT_CODES), {}, None
    sim, stored = h5[S.SIM.key], h5[S.SIM_OUTCOME.key]
    outcome = np.asarray(stored[()], dtype=np.int64).reshape(m)
    raw = stored.attrs.get("outcome_codes", sim.attrs.get("outcome_codes"))
    codes = parse_outcome_codes(raw) if raw is not None else None
    if codes is None:
        codes = dict(DEFAULT_CODES)
        if raw is not None or np.any(outcome != NOT_RUN):
            notes.append("no readable outcome_codes table; assumed " +
                         ", ".join(f"{c} {n}" for c, n in DEFAULT_CODES.items()))
    figures = {}
    for key, ds in sim.items():
        if key == S.SIM_OUTCOME.name or not isinstance(ds, h5py.Dataset):
            continue
        if ds.shape == (m,) and np.issubdtype(ds.dtype, np.number):
            figures[key] = np.asarray(ds[()], dtype=np.float64)
    record_dir = sim.attrs.get("record_dir")
    return outcome, codes, figures, None if record_dir is None else _text(record_dir)


def _parse_config(text: str, notes: list[str]) -> dict[str, Any]:
    import yaml

    try:
        data = yaml.safe_load(text) if text else {}
    except yaml.YAMLError:
        notes.append("the stored config is not valid YAML")
        return {}
    return data if isinstance(data, dict) else {}


def read_recordings(h5_path: Path, record_dir: str | None, m: int, notes: list[str]) -> dict[int, dict[str, Path]]:
    """pair -> {format: file} from `record_dir`/index.json, for the files that exist.

    index.json: {"source": ..., "trials": [{"pair": i, "outcome": name, "files": {"mcap": ..., "rrd": ...}}]},
    file names relative to the recording directory. A missing or unreadable index gives no links.
    """
    if not record_dir:
        return {}
    root = Path(record_dir)
    if not root.is_absolute():
        root = h5_path.parent / root
    index_path = root / RECORD_INDEX
    try:
        data = json.loads(index_path.read_text())
        trials = data["trials"]
    except (OSError, ValueError, KeyError, TypeError):
        notes.append(f"recordings: {index_path} cannot be read; no links to recordings")
        return {}
    out: dict[int, dict[str, Path]] = {}
    for trial in trials if isinstance(trials, list) else []:
        try:
            pair = int(trial["pair"])
            files = dict(trial["files"])
        except (KeyError, TypeError, ValueError):
            continue
        if not 0 <= pair < m:
            continue
        existing = {str(fmt): root / str(name) for fmt, name in files.items() if (root / str(name)).is_file()}
        if existing:
            out[pair] = existing
    return out


def stored_mesh(f: RunFile) -> "trimesh.Trimesh | None":
    """The mesh the pipeline used, as the file stores it (/object/vertices, /object/faces; checked against
    /object mesh_sha256, as `simgrasp sim` reads it), or None where the file stores none (older files)."""
    from simgrasp.sim.run import stored_object_mesh

    try:
        with h5py.File(f.path, "r") as h5:
            return stored_object_mesh(h5[S.OBJECT.key]) if S.OBJECT.key in h5 else None
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(f.path, f"the stored mesh cannot be read ({type(exc).__name__}: {exc})") from None


def collect(paths: Iterable[str | Path]) -> list[RunFile]:
    """Every dataset file of the given paths, read."""
    return [read_run_file(resolved, given) for given, resolved in expand_paths(paths)]
