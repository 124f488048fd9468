"""The trial's outcome rules, on measures alone: no MuJoCo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simgrasp.config import SimConfig
from simgrasp.sim.classify import TrialMeasures, classify, let_go
from simgrasp.sim.motion import ramp_multiple
from simgrasp.sim.outcomes import DISPLACED, DROPPED, HELD, KNOCKED, PUSHED, SIM_ERROR, SUPPORTED

S = SimConfig()
HELD_AT_TEN = TrialMeasures(load_multiple=10.0, k_sim=25.0, pad_patch_distance=np.zeros(4), support_fraction=0.0)


def with_(**changes: object) -> TrialMeasures:
    return dataclasses.replace(HELD_AT_TEN, **changes)


def test_held_is_k_sim_at_least_the_labels_load():
    assert classify(HELD_AT_TEN, S) == HELD
    assert classify(with_(k_sim=10.01), S) == HELD  # held k through the dwell, let go after it
    assert classify(with_(k_sim=10.0), S) == DROPPED  # let go while the ramp held the load at k
    assert classify(with_(k_sim=9.99), S) == DROPPED
    assert classify(with_(k_sim=0.0), S) == DROPPED  # let go under its bare weight
    assert classify(with_(k_sim=S.ramp_max), S) == HELD


ALL_PADS = np.ones((2, 2), dtype=bool)


def test_the_grasp_lets_go_when_the_object_slipped_in_both_grippers():
    limit = S.slip_translation  # 5 mm
    either = dataclasses.replace(S, slip_grippers="either")
    one_slid = np.array([limit + 1e-4, limit - 1e-4])  # creeping in the left gripper, held by the right
    assert not let_go(one_slid, 0.0, ALL_PADS, S) and let_go(one_slid, 0.0, ALL_PADS, either)
    assert let_go(np.full(2, limit + 1e-4), 0.0, ALL_PADS, S)  # slipped in both: the pair gave way
    assert not let_go(np.full(2, limit), 0.0, ALL_PADS, S) and not let_go(np.zeros(2), 0.0, ALL_PADS, either)
    # a pivot in one gripper while the other slides: the turn alone lets go, with either rule
    turned = np.deg2rad(S.slip_rotation_deg) + 1e-6
    assert let_go(one_slid, turned, ALL_PADS, S) and let_go(np.zeros(2), turned, ALL_PADS, either)
    assert not let_go(np.zeros(2), np.deg2rad(S.slip_rotation_deg) - 1e-6, ALL_PADS, S)
    # a gripper whose both pads lost the object has let go; one pad of each still touching has not
    lost = np.array([[True, True], [False, False]])
    one_each = np.array([[True, False], [False, True]])
    assert let_go(np.zeros(2), 0.0, lost, S) and not let_go(np.zeros(2), 0.0, one_each, S)


def test_a_failed_simulation_is_an_error_never_a_hold():
    assert classify(with_(error="NaN in the state"), S) == SIM_ERROR
    assert classify(with_(k_sim=np.nan), S) == SIM_ERROR


OFF_PATCH = np.array([0.0, 0.011, 0.0, 0.0])  # one pad 11 mm from its analytic patch: past push_translation


@pytest.mark.parametrize("changes, expected", [
    ({"slip_close_translation": 0.011, "pad_patch_distance": OFF_PATCH}, PUSHED),
    ({"slip_close_rotation": np.deg2rad(11.0), "close_load_turn": np.deg2rad(11.0)}, PUSHED),
    ({"pad_patch_distance": np.array([0.0, 0.0, S.patch_tolerance + 1e-3, np.nan])}, DISPLACED),
    ({"support_fraction": 0.2}, SUPPORTED),
    ({"knock_translation": 0.02, "knock_rotation": 0.0}, KNOCKED),
])
def test_each_rule_makes_a_held_trial_not_held(changes, expected):
    assert classify(with_(**changes), S) == expected


def test_the_rules_apply_in_order():
    # knocked before pushed before displaced before dropped before supported
    everything = with_(knock_translation=0.02, knock_rotation=0.0, slip_close_translation=0.02,
                       pad_patch_distance=np.full(4, 0.02), k_sim=2.0, support_fraction=0.5)
    assert classify(everything, S) == KNOCKED
    assert classify(dataclasses.replace(everything, knock_translation=0.0), S) == PUSHED
    assert classify(dataclasses.replace(everything, knock_translation=0.0, slip_close_translation=0.0), S) == DISPLACED
    assert classify(dataclasses.replace(everything, knock_translation=0.0, slip_close_translation=0.0,
                                        pad_patch_distance=np.zeros(4)), S) == DROPPED
    # a pad without contact (NaN distance) is no displacement; the patch tolerance is the setting's
    assert classify(with_(pad_patch_distance=np.full(4, np.nan)), S) == HELD
    assert classify(with_(pad_patch_distance=np.full(4, 0.009)), dataclasses.replace(S, patch_tolerance=0.01)) == HELD
    assert classify(with_(pad_patch_distance=np.full(4, 0.009)), dataclasses.replace(S, patch_tolerance=0.008)) == DISPLACED


def test_a_push_is_a_closing_motion_that_changed_the_grasp():
    moved = with_(slip_close_translation=0.03, slip_close_rotation=np.deg2rad(30.0))
    # the object rolled 30 degrees about the load's axis (a pen about its own axis) and the pads still
    # press on their analytic patches: the labelled grasp, tested as labelled
    assert classify(moved, S) == HELD
    assert classify(dataclasses.replace(moved, k_sim=5.0), S) == DROPPED
    # the same motion with a pad pushed off its patch, with a pad that no longer touches, or with the
    # load's direction in the object frame turned past push_rotation_deg: another grasp
    assert classify(dataclasses.replace(moved, pad_patch_distance=OFF_PATCH), S) == PUSHED
    assert classify(dataclasses.replace(moved, pad_patch_distance=np.array([0.0, np.nan, 0.0, 0.0])), S) == PUSHED
    assert classify(dataclasses.replace(moved, close_load_turn=np.deg2rad(10.5)), S) == PUSHED
    assert classify(dataclasses.replace(moved, close_load_turn=np.deg2rad(9.5)), S) == HELD
    # a pad off its patch or a turned load without the object moving is no push (off the patch past
    # patch_tolerance it is displaced)
    assert classify(with_(pad_patch_distance=OFF_PATCH, close_load_turn=np.deg2rad(20.0)), S) == HELD
    # the limits are the settings'
    wide = dataclasses.replace(S, push_translation=0.05, push_rotation_deg=40.0)
    assert classify(dataclasses.replace(moved, pad_patch_distance=OFF_PATCH, close_load_turn=0.5), wide) == HELD


def test_the_load_turn_counts_only_what_tilts_the_load_in_the_body_frame():
    from scipy.spatial.transform import Rotation

    from simgrasp.sim.poses import direction_turn

    down = np.array([0.0, 0.0, -1.0])

    before = np.eye(4)
    before[:3, 3] = [0.1, 0.2, 0.3]
    after = before.copy()
    after[:3, :3] = Rotation.from_rotvec([0.0, 0.0, 0.7]).as_matrix()  # about world z, the load's axis
    assert direction_turn(before, after, down) == pytest.approx(0.0, abs=1e-9)
    after[:3, :3] = Rotation.from_rotvec([0.25, 0.0, 0.0]).as_matrix()  # tilts the load by 0.25 rad
    assert direction_turn(before, after, down) == pytest.approx(0.25)
    turned = np.eye(4)
    turned[:3, :3] = Rotation.from_rotvec([0.0, 0.4, 0.0]).as_matrix()
    tilt = np.eye(4)
    tilt[:3, :3] = Rotation.from_rotvec([0.0, -0.25, 0.0]).as_matrix()  # a world turn about y tilts the load
    assert direction_turn(turned, tilt @ turned, down) == pytest.approx(0.25)  # relative to where it started


def test_the_ramp_is_geometric_from_one_to_its_top():
    assert ramp_multiple(0.0, 2.0, 60.0) == 1.0
    assert ramp_multiple(2.0, 2.0, 60.0) == pytest.approx(60.0)
    assert ramp_multiple(5.0, 2.0, 60.0) == pytest.approx(60.0)  # stays at the top
    assert ramp_multiple(1.0, 2.0, 60.0) == pytest.approx(np.sqrt(60.0))  # halfway in time: the geometric mean
    # the same relative rise per instant, whatever the load
    a = ramp_multiple(0.51, 2.0, 60.0) / ramp_multiple(0.5, 2.0, 60.0)
    b = ramp_multiple(1.51, 2.0, 60.0) / ramp_multiple(1.5, 2.0, 60.0)
    assert a == pytest.approx(b)
