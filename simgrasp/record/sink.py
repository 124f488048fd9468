"""The recording formats behind one small interface: a trial or an analytic verdict goes to one file.

Formats are `mcap` (Foxglove), `rrd` (rerun) and `npz` (the trial's raw samples, trials only).
A sink's module, and with it rerun or mcap, is imported only when that format is asked for.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import import_module
from pathlib import Path
from typing import Protocol

from simgrasp.errors import InputError
from simgrasp.record.samples import Part, TrialSamples, Verdict

FORMATS = {"mcap": ("simgrasp.record.mcap_sink", "McapSink"),
           "rrd": ("simgrasp.record.rerun_sink", "RerunSink"),
           "npz": ("simgrasp.record.npz_sink", "NpzSink")}
DEFAULT_FORMATS = ("mcap", "rrd")


def suffix_of(fmt: str) -> str:
    """The file extension of a format, without importing its sink."""
    return f".{fmt}"


class Sink(Protocol):
    def trial(self, path: Path, samples: TrialSamples, scene: Sequence[Part]) -> None:
        """Write one trial over simulation time (atomically: a temp file renamed to `path`)."""

    def verdict(self, path: Path, verdict: Verdict, scene: Sequence[Part]) -> None:
        """Write one analytic verdict as a static scene (atomically)."""


def parse_formats(text: str, allowed: Sequence[str] = tuple(FORMATS)) -> tuple[str, ...]:
    """'mcap,rrd' -> ('mcap', 'rrd'); an unknown or empty list is bad input."""
    names = tuple(dict.fromkeys(n.strip().lower() for n in str(text).split(",") if n.strip()))
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise InputError(None, f"--record-format takes a comma-separated list of {', '.join(allowed)}, got {text!r}")
    return names


def sink_for(name: str) -> Sink:
    module, cls = FORMATS[name]
    return getattr(import_module(module), cls)()  # type: ignore[no-any-return]
