"""The trial's raw samples as one compressed .npz: every field of the trial's Trajectory, as sampled."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from simgrasp.errors import InputError
from simgrasp.fileio.atomic import atomic_output
from simgrasp.record.samples import Part, TrialSamples, Verdict


class NpzSink:

    def trial(self, path: Path, samples: TrialSamples, scene: Sequence[Part]) -> None:
        with atomic_output(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **samples.raw, outcome=np.int8(int(samples.meta["outcome_code"])))

    def verdict(self, path: Path, verdict: Verdict, scene: Sequence[Part]) -> None:
        raise InputError(path, "npz holds trial samples only; record verdicts as mcap or rrd")
