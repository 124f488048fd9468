"""The commanded motion of a trial: minimum-jerk blends, the lift and shake of the carried grippers,
and the slow load ramp.

Every profile here is a pure function of time, so a trial's commanded motion is known before it runs.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from simgrasp.config import SimConfig

ArrayOrFloat = TypeVar("ArrayOrFloat", float, NDArray[np.float64])

SHAKE_AXES = 3  # one period along and about x, then y, then z: a screw motion per axis
SHAKE_WAYPOINTS = ((0.0, 0.0), (0.25, 1.0), (0.75, -1.0), (1.0, 0.0))  # (fraction of the period, value)


def min_jerk(s: ArrayOrFloat) -> ArrayOrFloat:
    """The minimum-jerk blend 10s³ − 15s⁴ + 6s⁵ on [0, 1]: zero velocity and acceleration at both ends.
    s: a float, or an array of them (the blend of each)."""
    if isinstance(s, np.ndarray):
        s = np.clip(s, 0.0, 1.0)
    else:
        s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def shake_wave(s: ArrayOrFloat) -> ArrayOrFloat:
    """One shake period, s ∈ [0, 1]: minimum jerk through 0, +1, −1, 0 at s = 0, ¼, ¾, 1.
    s: a float, or an array of them."""
    many = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    out = np.zeros_like(many)
    segments = list(zip(SHAKE_WAYPOINTS[:-1], SHAKE_WAYPOINTS[1:]))
    for (s0, v0), (s1, v1) in reversed(segments):  # the first segment that reaches s wins
        on = many <= s1
        out[on] = v0 + (v1 - v0) * min_jerk((many[on] - s0) / (s1 - s0))
    return out if isinstance(s, np.ndarray) else float(out)


def ramp_multiple(tau: float, ramp_time: float, ramp_max: float) -> float:
    """The load multiple (in weights) tau seconds into the ramp: geometric from 1 to ramp_max in ramp_time.

    A geometric ramp raises the load by the same fraction every instant, c = d ln k / dt = ln(ramp_max) /
    ramp_time, so the lag between the load and the slip it causes is nearly the same fraction of k*
    whether a grasp gives at 3 weights or at 40: past k* the excess load c k* t m g accelerates the
    object, which slides the slip limit d in t = (6 d / (c k* g))^(1/3), when the load has overshot k*
    by c t = c^(2/3) (6 d / (k* g))^(1/3) (17 % at k* = 10 with the defaults, 26 % at 3, 11 % at 40)."""
    s = min(max(tau / ramp_time, 0.0), 1.0)
    return float(ramp_max ** s)


class Carrier:
    """The rigid motion shared by both grippers after closing: the lift, then the shake sequence.

    `at(phase, tau)` is the (4, 4) motion applied to both grasp poses, tau seconds into the phase:
    "lift" rises lift_height along world +z (minimum jerk); every later phase starts from the top, and
    "shake" moves through one period per world axis, x, then y, then z: shake_translation along the
    axis and, at the same time, shake_rotation_deg about it through `pivot` (world frame, before the
    lift), both on the one wave, so each axis's force and torque demands come at once.
    """

    def __init__(self, cfg: SimConfig, pivot: NDArray[np.float64]) -> None:
        self.cfg = cfg
        self.pivot = pivot
        self.period = 1.0 / cfg.shake_frequency

    @property
    def shake_duration(self) -> float:
        return SHAKE_AXES * self.period

    def at(self, phase: str, tau: float) -> NDArray[np.float64]:
        """(4, 4) the motion tau seconds into the phase."""
        return self.motions(phase, np.array([tau], dtype=np.float64))[0]

    def motions(self, phase: str, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n, 4, 4) the motions at times tau (n,) into the phase: a phase's steps at once."""
        cfg = self.cfg
        tau = np.asarray(tau, dtype=np.float64).reshape(-1)
        M = np.tile(np.eye(4), (len(tau), 1, 1))
        if phase == "lift":
            M[:, 2, 3] = cfg.lift_height * min_jerk(tau / cfg.lift_time)
            return M
        M[:, 2, 3] = cfg.lift_height
        if phase != "shake":
            return M
        shaking = tau < self.shake_duration
        segment = np.minimum((tau / self.period).astype(np.int64), SHAKE_AXES - 1)
        wave = shake_wave((tau - segment * self.period) / self.period)
        top = np.array([0.0, 0.0, cfg.lift_height])  # every phase after the lift starts there
        pivot = self.pivot + top  # the turns' fixed point, lifted with the grippers
        for axis in range(3):
            on = np.flatnonzero(shaking & (segment == axis))
            if not on.size:
                continue
            rotvec = np.zeros((on.size, 3))
            rotvec[:, axis] = np.deg2rad(cfg.shake_rotation_deg) * wave[on]
            R = Rotation.from_rotvec(rotvec).as_matrix()  # (k, 3, 3)
            M[on, :3, :3] = R
            M[on, :3, 3] = pivot - R @ self.pivot  # lift, then turn about the lifted pivot: R (x + top - pivot) + pivot
            M[on, axis, 3] += cfg.shake_translation * wave[on]
        return M
