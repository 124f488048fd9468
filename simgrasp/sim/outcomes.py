"""The trial outcome codes of `/pairs/sim/outcome`, apart from the simulator so that writing a
dataset does not import MuJoCo. They are simgrasp.fileio.schema's `Outcome`; the names here are its aliases."""

from __future__ import annotations

from simgrasp.fileio.schema import OUTCOME_CODES, OUTCOME_TABLE, Outcome

NOT_RUN, DROPPED, HELD, SIM_ERROR = Outcome.NOT_RUN, Outcome.DROPPED, Outcome.HELD, Outcome.SIM_ERROR
SUPPORTED, PUSHED, KNOCKED, DISPLACED = Outcome.SUPPORTED, Outcome.PUSHED, Outcome.KNOCKED, Outcome.DISPLACED
OUTCOME_NAMES = {code: name for code, name in OUTCOME_CODES.items() if code != NOT_RUN}  # the codes of a trial run
# the code table of /pairs/sim/outcome (its attribute `outcome_codes`): OUTCOME_CODES, OUTCOME_TABLE; codes 0-2
# never change meaning
__all__ = ["APPROACH", "CLOSE", "DISPLACED", "DROPPED", "HELD", "HOLD", "KNOCKED", "LOAD", "NOT_RUN", "OUTCOME_CODES",
           "OUTCOME_NAMES", "OUTCOME_TABLE", "PHASE_NAMES", "PUSHED", "RAMP", "SHAKE", "SIM_ERROR", "SUPPORTED",
           "Outcome"]

# Trajectory.phase ids: the trial's named phases in the order they run (simgrasp.sim.trial); recordings, not the file
PHASE_NAMES = ("approach", "close", "load", "ramp", "shake", "hold")
APPROACH, CLOSE, LOAD, RAMP, SHAKE, HOLD = range(len(PHASE_NAMES))
