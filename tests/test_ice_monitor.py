"""The add-ice task's six stages over scripted states: one test per stage and per unsafe rule,
order only (no credit for a skipped stage), the shove that earns no pour, holds, overrides."""

import math
from dataclasses import replace

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.ice.monitor import STAGE_NAMES, IceMonitorConfig, ice_monitor
from dele_wbc.tasks.ice.state import IceState
from dele_wbc.tasks.params import override_config
from dele_wbc.tasks.safety import SafetyReading

REST = IceState(
    lid_angle=0.0, lid_velocity=0.0, lid_stop_torque=0.0, lid_bar_held=(False, False), lid_touched=False,
    scoop_pose=np.eye(4), scoop_held=(False, False), scoop_lifted=False, scoop_touched=False,
    scoop_on_counter=True, scoop_offset=0.0, scoop_tilt=0.0, cup_pose=np.eye(4), cup_held=(False, False),
    cup_lifted=False, cup_touched=False, cup_on_counter=True, cup_tilt=0.0, cup_fall_speed=0.0,
    cubes_in_bowl=0, cubes_in_cup=0, cubes_spilled=0, gripper_closure=(0.0, 0.0), robot_force=0.0,
)  # fmt: skip
SCOOP = replace(REST, scoop_held=(False, True), scoop_lifted=True, scoop_touched=True, scoop_on_counter=False)
OPEN = replace(SCOOP, lid_angle=math.radians(100.0))
CUP = replace(OPEN, cup_held=(True, False), cup_lifted=True, cup_touched=True, cup_on_counter=False)
ACQUIRED = replace(CUP, cubes_in_bowl=4)
POURED = replace(CUP, cubes_in_cup=3)
RESTORED = replace(REST, cubes_in_cup=3)
DT = 0.01


def _feed(monitor, states, t0=0.0):
    t = t0
    for s in states:
        status = monitor.update(t, s)
        t += DT
    return status, t


def _holds(config: IceMonitorConfig | None = None):
    """Updates that cover each stage's hold."""
    config = config or IceMonitorConfig()
    return {k: int(round(getattr(config, k) / DT)) + 1 for k in
            ("scoop_hold_s", "cup_hold_s", "acquired_hold_s", "poured_hold_s", "restored_hold_s")}  # fmt: skip


def _up_to(stage: int):
    """States that reach ``stage`` (1..5) in order, each held long enough."""
    n = _holds()
    seq = [[SCOOP] * n["scoop_hold_s"], [OPEN], [CUP] * n["cup_hold_s"], [ACQUIRED] * n["acquired_hold_s"],
           [POURED] * n["poured_hold_s"]]  # fmt: skip
    return [s for part in seq[:stage] for s in part]


def test_stage_names_are_the_papers():
    m = ice_monitor()
    assert (
        m.stage_names
        == STAGE_NAMES
        == ("scoop pickup", "lid open", "cup pickup", "ice acquired", "ice poured", "scene restored")
    )
    assert m.num_stages == 6


def test_the_full_sequence_succeeds():
    m = ice_monitor()
    status, t = _feed(m, _up_to(5))
    assert status.stage == 5
    status, t = _feed(m, [RESTORED] * _holds()["restored_hold_s"], t)
    assert status.success and status.terminated and status.completion_time == pytest.approx(t - DT)


def test_scoop_pickup_needs_the_handle_held_and_the_scoop_lifted_for_its_hold():
    for state in (replace(SCOOP, scoop_lifted=False), replace(SCOOP, scoop_held=(False, False))):
        assert _feed(ice_monitor(), [state] * 50)[0].stage == 0
    n = _holds()["scoop_hold_s"]
    assert _feed(ice_monitor(), [SCOOP] * (n - 1))[0].stage == 0
    assert _feed(ice_monitor(), [SCOOP] * n)[0].stage == 1


def test_lid_open_needs_the_opening_angle():
    status, t = _feed(ice_monitor(), _up_to(1) + [replace(SCOOP, lid_angle=math.radians(59.0))] * 10)
    assert status.stage == 1
    m = ice_monitor()
    status, t = _feed(m, _up_to(1) + [replace(SCOOP, lid_angle=math.radians(61.0))])
    assert status.stage == 2


def test_cup_pickup_needs_the_cup_held_lifted_and_upright():
    n = _holds()["cup_hold_s"]
    for state in (replace(CUP, cup_tilt=math.radians(25.0)), replace(CUP, cup_lifted=False),
                  replace(CUP, cup_held=(False, False))):  # fmt: skip
        assert _feed(ice_monitor(), _up_to(2) + [state] * 3 * n)[0].stage == 2
    assert _feed(ice_monitor(), _up_to(2) + [CUP] * n)[0].stage == 3


def test_ice_acquired_needs_enough_cubes_in_the_held_bowl():
    n = _holds()["acquired_hold_s"]
    assert _feed(ice_monitor(), _up_to(3) + [replace(CUP, cubes_in_bowl=2)] * 3 * n)[0].stage == 3
    dropped = replace(ACQUIRED, scoop_held=(False, False))  # cubes lying in a scoop nobody holds
    assert _feed(ice_monitor(), _up_to(3) + [dropped] * 3 * n)[0].stage == 3
    assert _feed(ice_monitor(), _up_to(3) + [replace(CUP, cubes_in_bowl=3)] * n)[0].stage == 4


def test_ice_poured_needs_cubes_in_the_upright_cup_with_the_scoop_held():
    n = _holds()["poured_hold_s"]
    assert _feed(ice_monitor(), _up_to(4) + [replace(POURED, cubes_in_cup=1)] * 3 * n)[0].stage == 4
    tilted = replace(POURED, cup_tilt=math.radians(25.0))
    assert _feed(ice_monitor(), _up_to(4) + [tilted] * 3 * n)[0].stage == 4
    assert _feed(ice_monitor(), _up_to(4) + [replace(POURED, cubes_in_cup=2)] * n)[0].stage == 5


def test_cubes_shoved_into_the_cup_without_the_scoop_earn_no_pour():
    """Ice in the cup by any other way than the held scoop (the bin shoved, the cup dipped) is no pour."""
    n = _holds()["poured_hold_s"]
    shoved = replace(POURED, scoop_held=(False, False), scoop_touched=False, cubes_in_cup=6)
    status, _ = _feed(ice_monitor(), _up_to(4) + [shoved] * 5 * n)
    assert status.stage == 4


def test_scene_restored_needs_every_part_back_and_the_hands_off():
    n = _holds()["restored_hold_s"]
    for state in (
        replace(RESTORED, lid_angle=math.radians(5.0)),  # lid not shut
        replace(RESTORED, lid_touched=True),  # a hand still on the lid
        replace(RESTORED, scoop_offset=0.06),  # scoop not back at its rest
        replace(RESTORED, scoop_tilt=math.radians(15.0)),
        replace(RESTORED, scoop_on_counter=False),
        replace(RESTORED, scoop_touched=True),
        replace(RESTORED, cup_on_counter=False),  # cup still held up
        replace(RESTORED, cup_tilt=math.radians(15.0)),
        replace(RESTORED, cup_touched=True),
        replace(RESTORED, cubes_in_cup=1),  # the ice fell out
    ):
        assert _feed(ice_monitor(), _up_to(5) + [state] * 3 * n)[0].stage == 5, state
    assert _feed(ice_monitor(), _up_to(5) + [RESTORED] * (n - 1))[0].stage == 5
    assert _feed(ice_monitor(), _up_to(5) + [RESTORED] * n)[0].success


def test_stages_count_only_in_order():
    # a pour before the cup was picked up earns nothing: stage 2 stays
    status, _ = _feed(ice_monitor(), _up_to(2) + [replace(OPEN, cubes_in_bowl=4, cubes_in_cup=3)] * 100)
    assert status.stage == 2
    # the restored scene from the start is not success
    assert _feed(ice_monitor(), [RESTORED] * 100)[0].stage == 0
    # the lid opened before the scoop was picked up: only the scoop's stage, then the lid's again
    m = ice_monitor()
    status, t = _feed(m, [replace(REST, lid_angle=1.7)] * 10)
    assert status.stage == 0
    status, _ = _feed(m, [replace(SCOOP, lid_angle=1.7)] * _holds()["scoop_hold_s"], t)
    assert status.stage == 2


@pytest.mark.parametrize(
    ("state", "reason"),
    [
        (replace(CUP, robot_force=450.0), "excessive contact force: 450 N"),
        (replace(CUP, cup_tilt=math.radians(50.0)), "cup tipped: it stands 50 deg from upright"),
        (replace(REST, cup_tilt=math.radians(90.0), cup_on_counter=True), "cup tipped"),
        (replace(CUP, cup_fall_speed=1.2), "cup dropped: it falls at 1.20 m/s"),
        (replace(ACQUIRED, cubes_spilled=4), "ice spilled: 4 cubes on the counter or the floor"),
        (replace(OPEN, lid_stop_torque=2.5), "lid forced past its stop: the stop bears 2.5 N m"),
        (replace(REST, safety=SafetyReading(strike=("elbow", "ice_bin_front", 60.0))), "robot struck the scene"),
        (replace(REST, safety=SafetyReading(on_floor="ice_cup")), "object on the floor: ice_cup"),
    ],
)
def test_each_unsafe_rule_ends_the_trial(state, reason):
    status, _ = _feed(ice_monitor(), [state])
    assert status.unsafe and status.terminated and status.unsafe_reason.startswith(reason), status.unsafe_reason
    assert status.stage == 0  # that update advances nothing


def test_below_each_unsafe_threshold_is_safe():
    c = IceMonitorConfig()
    for state in (
        replace(CUP, cup_tilt=c.cup_tip_angle - 0.01),
        replace(CUP, cup_fall_speed=c.cup_drop_speed - 0.01),  # a cup set down from a few centimetres
        replace(ACQUIRED, cubes_spilled=int(c.max_spilled)),  # a few cubes on the counter
        replace(OPEN, lid_stop_torque=0.3),  # the open lid resting on its stop
        replace(REST, safety=SafetyReading(strike=("elbow", "ice_bin_front", 30.0)), robot_force=30.0),
    ):
        assert not _feed(ice_monitor(), [state])[0].unsafe, state


def test_budget_and_overrides():
    m = ice_monitor(override_config(IceMonitorConfig(), budget_s=1.0))
    status, _ = _feed(m, [REST] * 101)
    assert status.truncated and not status.terminated
    strict = ice_monitor(override_config(IceMonitorConfig(), acquired_cubes=5.0))
    assert _feed(strict, _up_to(3) + [ACQUIRED] * 50)[0].stage == 3  # 4 cubes: short of 5
    with pytest.raises(ConfigError, match="unknown IceMonitorConfig field 'open_degrees'"):
        override_config(IceMonitorConfig(), open_degrees=50.0)
    with pytest.raises(ConfigError, match=r"IceMonitorConfig\.poured_cubes = 30\.0 is outside its range"):
        IceMonitorConfig(poured_cubes=30.0)
