"""The commanded motion of a trial: minimum-jerk blends, the lift and shake of the carried grippers,
and the slow load ramp.

Every profile here is a pure function of time, so a trial's commanded motion is known before it runs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import SimConfig

SHAKE_AXES = 6  # one period along x, y, z, then one about x, y, z
SHAKE_WAYPOINTS = ((0.0, 0.0), (0.25, 1.0), (0.75, -1.0), (1.0, 0.0))  # (fraction of the period, value)


def min_jerk(s: float) -> float:
    """The minimum-jerk blend 10s³ − 15s⁴ + 6s⁵ on [0, 1]: zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def shake_wave(s: float) -> float:
    """One shake period, s ∈ [0, 1]: minimum jerk through 0, +1, −1, 0 at s = 0, ¼, ¾, 1."""
    s = min(max(s, 0.0), 1.0)
    for (s0, v0), (s1, v1) in zip(SHAKE_WAYPOINTS[:-1], SHAKE_WAYPOINTS[1:]):
        if s <= s1:
            return v0 + (v1 - v0) * min_jerk((s - s0) / (s1 - s0))
    return 0.0


def ramp_multiple(tau: float, ramp_time: float, ramp_max: float) -> float:
    """The load multiple (in weights) tau seconds into the ramp: geometric from 1 to ramp_max in ramp_time.

    A geometric ramp raises the load by the same fraction every instant (d ln k / dt = ln(ramp_max) /
    ramp_time), so the lag between the load and the slip it causes is the same fraction of k* whether
    a grasp gives at 3 weights or at 40."""
    s = min(max(tau / ramp_time, 0.0), 1.0)
    return float(ramp_max ** s)


class Carrier:
    """The rigid motion shared by both grippers after closing: the lift, then the shake sequence.

    `at(phase, tau)` is the (4, 4) motion applied to both grasp poses, tau seconds into the phase:
    "lift" rises lift_height along world +z (minimum jerk); every later phase starts from the top, and
    "shake" moves through one period of shake_translation along x, y, z, then of shake_rotation_deg
    about x, y, z through `pivot` (world frame, before the lift).
    """

    def __init__(self, cfg: SimConfig, pivot: NDArray[np.float64]) -> None:
        self.cfg = cfg
        self.pivot = pivot
        self.period = 1.0 / cfg.shake_frequency

    @property
    def shake_duration(self) -> float:
        return SHAKE_AXES * self.period

    def at(self, phase: str, tau: float) -> NDArray[np.float64]:
        cfg = self.cfg
        M = np.eye(4)
        if phase == "lift":
            M[2, 3] = cfg.lift_height * min_jerk(tau / cfg.lift_time)
            return M
        M[2, 3] = cfg.lift_height
        if phase != "shake" or tau >= self.shake_duration:
            return M
        segment = min(int(tau / self.period), SHAKE_AXES - 1)
        wave = shake_wave((tau - segment * self.period) / self.period)
        axis = np.eye(3)[segment % 3]
        if segment < 3:
            M[:3, 3] += cfg.shake_translation * wave * axis
        else:
            R = Rotation.from_rotvec(np.deg2rad(cfg.shake_rotation_deg) * wave * axis).as_matrix()
            pivot = self.pivot + M[:3, 3]
            M[:3, :3] = R
            M[:3, 3] = pivot - R @ pivot + M[:3, 3]
        return M
