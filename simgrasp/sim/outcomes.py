"""The trial outcome codes of `/pairs/sim/outcome`, apart from the simulator so that writing a
dataset does not import MuJoCo."""

from __future__ import annotations

DROPPED, HELD, SIM_ERROR, SUPPORTED, PUSHED, KNOCKED, DISPLACED = 0, 1, 2, 3, 4, 5, 6
OUTCOME_NAMES = {DROPPED: "dropped", HELD: "held", SIM_ERROR: "sim error", SUPPORTED: "supported", PUSHED: "pushed",
                 KNOCKED: "knocked", DISPLACED: "displaced"}
NOT_RUN = -1
# the code table of /pairs/sim/outcome (its attribute `outcome_codes`); codes 0-2 never change meaning
OUTCOME_CODES = {NOT_RUN: "not run", **OUTCOME_NAMES}
OUTCOME_TABLE = ", ".join(f"{code} {name}" for code, name in sorted(OUTCOME_CODES.items()))

# Trajectory.phase ids: the trial's named phases in the order they run (simgrasp.sim.trial)
PHASE_NAMES = ("approach", "close", "load", "ramp", "shake", "hold")
APPROACH, CLOSE, LOAD, RAMP, SHAKE, HOLD = range(len(PHASE_NAMES))
