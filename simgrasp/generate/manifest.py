"""RUN/manifest.json: the run's config and hash, versions, seed, and every shard's state.

Only the driver writes it, atomically, after each shard. A shard counts as done only when the
manifest says so and its file still has the recorded SHA-256.
"""

from __future__ import annotations

import json
import platform
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.fileio.digest import file_sha256
from simgrasp.generate.shards import ShardOutput

MANIFEST = "manifest.json"
MANIFEST_VERSION = 1


def software_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("simgrasp", "numpy", "mujoco", "coacd", "trimesh", "cvxpy", "clarabel", "numba", "h5py"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


@dataclass
class ShardState:
    status: str = "pending"  # pending | done | failed
    file: str = ""
    sha256: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    attempts: int = 0
    error: str = ""


@dataclass
class Manifest:
    config: dict[str, Any]
    config_sha256: str
    seed: int
    versions: dict[str, str]
    shards: dict[str, ShardState]
    version: int = MANIFEST_VERSION

    def record(self, out: ShardOutput, attempts: int) -> None:
        self.shards[out.id] = ShardState("done", out.file, out.sha256, out.counts, round(out.wall_s, 3), attempts)

    def fail(self, shard_id: str, error: str, attempts: int) -> None:
        self.shards[shard_id] = ShardState("failed", attempts=attempts, error=error)

    def write(self, run_dir: Path) -> None:
        with atomic_output(run_dir / MANIFEST) as tmp:
            tmp.write_text(json.dumps(asdict(self), indent=2, sort_keys=True) + "\n")

    def is_done(self, shard_id: str, run_dir: Path) -> bool:
        """Done in the manifest, and its file (if it has one) unchanged on disk."""
        state = self.shards.get(shard_id)
        if state is None or state.status != "done":
            return False
        if not state.file:
            return True
        path = run_dir / state.file
        return path.is_file() and file_sha256(path) == state.sha256


def read_manifest(run_dir: Path) -> Manifest | None:
    path = run_dir / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        shards = {k: ShardState(**v) for k, v in data["shards"].items()}
        return Manifest(data["config"], data["config_sha256"], int(data["seed"]), data["versions"], shards,
                        int(data.get("version", MANIFEST_VERSION)))
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(path, f"not a simgrasp run manifest ({type(exc).__name__}: {exc})") from None
