"""The add-ice expert's phases and its speeds, offsets and angles (:class:`IceExpertConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LEFT_PHASES", "RIGHT_PHASES", "IceExpertConfig"]

RIGHT_PHASES = ("reach", "approach", "grasp", "lift", "over_bin", "dip", "drag", "level", "raise", "stage",
                "to_cup", "tilt", "pour", "unpour", "return", "lower", "release", "retreat", "rest")  # fmt: skip
LEFT_PHASES = ("under_lip", "lift_lid", "back_off", "cup_above", "cup_reach", "cup_approach", "cup_grasp", "cup_lift",
               "cup_hold", "cup_out", "cup_in", "cup_wait", "cup_back", "cup_down", "cup_release", "cup_retreat",
               "lid_side", "lid_over", "lid_hook", "lid_pull", "lid_leave", "rest")  # fmt: skip


@dataclass(frozen=True)
class IceExpertConfig:
    """Speeds, offsets and angles of the scripted add-ice task (metres, radians, seconds)."""

    horizon: int = 60
    action_rate: float = 30.0
    speed: float = 0.25  # hand speed [m/s]
    angular_speed: float = 0.8  # hand rotation speed [rad/s]
    pregrasp_distance: float = 0.08
    handle_grip: float = 0.03  # the pads' middle from the handle's end [m]: their 60 mm along it
    grasp_time: float = 0.8  # closed-gripper dwell: the fingers' stroke and squeeze
    release_time: float = 0.7
    scoop_lift: float = 0.20  # the scoop's origin above the counter once picked up [m]
    lip_clearance: float = 0.006  # the fingertips below the lid's lip before lifting [m]
    tip_reach: float = 0.03  # the fingertips beyond the tool site [m]
    lead_angle: float = 0.4  # lid-following targets lead the lid by this [rad]
    lid_open_angle: float = 1.40  # the lid pushed to 80 degrees, where its friction stay holds every seed's lid
    lid_release_angle: float = 0.65  # the lid pulled back to 37 degrees, below every seed's stay, then let fall
    hook_depth: float = 0.05  # the hooking fingertips behind the lid's edge, along its top face [m]
    hook_press: float = 0.006  # the pulling target this far into the lid's top face [m]
    hook_clearance: float = 0.035  # the fingers off the lid's top face while they move in beside its bar [m]
    cup_pregrasp: float = 0.10
    cup_grasp_height: float = 0.06  # the tool site above the cup's bottom [m]
    cup_carry: float = 0.06  # the cup's bottom above the counter while held [m]
    cup_pour_x: float = 0.075  # the cup's centre in front of the bin's front face for the pour [m]
    cup_pour_y: float = -0.10  # ... and left of the bin's middle [m] (right: nearer the scooping hand)
    cup_pour_height: float = 0.02  # the cup's bottom above the counter for the pour [m]
    dip_pitch: float = 0.25  # the bowl's nose down while it enters the bin [rad]
    dip_x: float = 0.106  # the lip behind the bin's inside front face going down [m]: the bowl's back clear of it
    lip_above_floor: float = 0.004  # the lip above the bin's floor while it drags [m]: the ramp's edge 0.5 mm into it
    drag_distance: float = 0.076  # the lip dragged this far on, the ramp's edge to 1 mm from the back wall [m]
    drag_time: float = 2.5  # the drag's longest push [s]: a cube jammed at the wall does not give way later
    scoopful: int = 3  # fewer cubes than this in the raised bowl: scoop again
    # each attempt's furrow, left of the bin's middle [m]: along one column of the pile (their
    # pitch is 65 mm), so the bowl takes the column whole and brushes none beside it
    scoop_offsets: tuple[float, ...] = (-0.0325, 0.0325, -0.0975)
    carry_height: float = 0.08  # the scoop's origin above the rim while carried [m]
    stage_height: float = 0.10  # the scoop waits this far above its pouring place [m]
    tilt_pitch: float = 0.85  # nose down over the cup before the pour: the cubes slide onto the lip [rad]
    pour_pitch: float = 1.05  # nose down to pour [rad]: 60 degrees, where 22-28 mm cubes roll over the lip;
    # steeper turns the right wrist beyond where the arm keeps the lip over the cup
    pour_clearance: float = 0.06  # the scoop's origin above the cup's rim when it tips [m]
    pour_setback: float = 0.07  # ... and behind the cup's centre: cubes leave the lip moving forward [m]
    pour_time: float = 1.5
    unpour_rise: float = 0.08  # the scoop rises this far while it levels after the pour [m]
    phase_timeout: float = 12.0  # a phase that has not ended by then moves on [s]
    reach_tolerance: float = 0.012
