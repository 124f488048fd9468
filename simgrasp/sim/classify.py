"""A trial's outcome from its measures: a pure function, testable without MuJoCo.

The binary dynamic label is judged at the analytic label's load: a trial is *held* when its slow
load ramp reached `load_multiple` (k, 10 weights by default) and held it for `dwell_time` before the
grasp let go (`let_go`: the object slipped past the slip limits relative to both grippers, or turned
past the rotation limit, or a gripper lost all pad contact), i.e. k_sim > k (k_sim = k: it let go
while the load was held at k). The shake that follows is a robustness
figure of its own (`shake_held`) and decides no outcome: its accelerations (about 2 g on top of the
10 g) are a load the analytic check does not test.

In this order:
1. *sim error*: the simulator failed (NaN, divergence, a MuJoCo warning, an exception);
2. *knocked*: in its scene, a neighbour that a gripper touched moved or turned past the knock limits;
3. *pushed*: closing moved the object (its analytic contacts past `push_translation`, or turned it
   past `push_rotation_deg`, in the world) and so changed the grasp: once squeezed, a pad presses
   farther than `push_translation` from its jaw's analytic contact patch (or not at all), or the
   load's direction in the object frame turned past `push_rotation_deg`. A motion that changes
   neither (a pen rolling about its own axis under the pads, the load along that axis) leaves the
   labelled grasp as it was, and the later rules judge it;
4. *displaced*: a pad's pressure centre, once the squeeze settled, lies farther than
   `patch_tolerance` from its jaw's analytic contact patch (in the jaw's plane): the pads close on
   another feature than the one labelled, so the trial tests another grasp;
5. *dropped*: k_sim ≤ k, the grasp let go before it had held the label's load;
6. *supported*: it held, but palm, wrist or fingertip contacts carried more than `support_fraction`
   of the load on average up to k: held with help the analytic four-contact model does not have;
7. *held*.
Every outcome but held is *not held* in the agreement; sim errors are counted apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from simgrasp.config import SimConfig
from simgrasp.sim.outcomes import DISPLACED, DROPPED, HELD, KNOCKED, PUSHED, SIM_ERROR, SUPPORTED


@dataclass(frozen=True)
class TrialMeasures:
    """What a trial measured that decides its outcome."""

    load_multiple: float  # k, the load (in weights) the analytic label is judged at
    k_sim: float  # weights the ramp reached before the grasp let go (ramp_max: never); NaN: not measured
    error: str = ""  # non-empty: the simulator failed
    slip_close_translation: float = 0.0  # m, the object's motion at its analytic contacts while closing
    slip_close_rotation: float = 0.0  # rad
    close_load_turn: float = 0.0  # rad, how far closing turned the load's direction in the object frame
    pad_patch_distance: NDArray[np.float64] = field(default_factory=lambda: np.full(4, np.nan))  # (4,) m
    support_fraction: float = np.nan  # share of the load carried by support contacts, up to k
    knock_translation: float = np.nan  # m; NaN: no neighbours
    knock_rotation: float = np.nan  # rad


def is_knocked(m: TrialMeasures, s: SimConfig) -> bool:
    return bool(m.knock_translation > s.knock_translation or m.knock_rotation > np.deg2rad(s.knock_rotation_deg))


def is_pushed(m: TrialMeasures, s: SimConfig) -> bool:
    turn = np.deg2rad(s.push_rotation_deg)
    moved = m.slip_close_translation > s.push_translation or m.slip_close_rotation > turn
    if not moved:
        return False
    d = np.asarray(m.pad_patch_distance, dtype=np.float64)
    off_patch = bool(np.any(~np.isfinite(d)) or np.any(d > s.push_translation))
    return off_patch or bool(m.close_load_turn > turn)


def let_go(translation: NDArray[np.float64], rotation: float, pads: NDArray[np.bool_], s: SimConfig) -> bool:
    """Whether the grasp let go (a check step of the ramp, the lift or the shake): the object slipped past
    `slip_translation` relative to both grippers (`slip_grippers` both; either: to one of them), or
    turned past `slip_rotation_deg` relative to a gripper, or a gripper has no pad touching it.
    translation (2,): each gripper's slip (m); rotation: the larger turn (rad); pads (2, 2) [side, finger]."""
    slid = np.asarray(translation) > s.slip_translation
    return bool((slid.all() if s.slip_grippers == "both" else slid.any())
                or rotation > np.deg2rad(s.slip_rotation_deg) or not np.asarray(pads).any(axis=1).all())


def is_displaced(m: TrialMeasures, s: SimConfig) -> bool:
    d = np.asarray(m.pad_patch_distance, dtype=np.float64)
    return bool(np.any(d[np.isfinite(d)] > s.patch_tolerance))


def classify(m: TrialMeasures, s: SimConfig) -> int:
    """The outcome code of a trial (simgrasp.sim.outcomes), by the rules of this module's docstring."""
    if m.error or np.isnan(m.k_sim):
        return SIM_ERROR
    if is_knocked(m, s):
        return KNOCKED
    if is_pushed(m, s):
        return PUSHED
    if is_displaced(m, s):
        return DISPLACED
    if m.k_sim <= m.load_multiple:
        return DROPPED
    if m.support_fraction > s.support_fraction:
        return SUPPORTED
    return HELD
