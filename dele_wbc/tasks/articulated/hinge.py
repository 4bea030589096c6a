"""A hinged leaf (door, fridge door, microwave door): its joint and an optional closer.

Hinge: a limited hinge joint whose positive angle opens the leaf, with viscous
damping ``b``, dry friction ``f`` (MuJoCo's ``frictionloss``) and armature
``I_a``, so the torque it resists an opening with is

    tau_hinge = -b * theta_dot - f * sign(theta_dot)   (plus the limits at the range's ends).

Closer: an actuator on the hinge with zero gain and an affine bias, independent
of ``ctrl``, adding the closing moment

    tau_c(theta) = -(torque + rate * theta),

force-limited to ``[-torque, 0]`` (a closer only closes, at most its moment at
the closed position). A negative ``rate`` makes the moment fall as the leaf
opens, as a rack-and-pinion closer's does. The leaf closes from any angle when
``tau_c(theta_max) > f``; the hinge damping is the closer's hydraulic check.

Ranges used by the tasks (document a task's own in its config, as ``DoorConfig``
does): a room door's damping 4-5.5 N m s/rad, friction 0.3-1.5 N m, closer
7-10 N m and -2 to -0.5 N m/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from ...errors import ConfigError

__all__ = ["CloserParams", "HingeParams", "add_closer", "add_hinge"]


@dataclass(frozen=True)
class HingeParams:
    """One hinge joint.

    Attributes:
        axis: the joint axis in the leaf body's frame; a positive angle about it opens.
        range: ``(closed, fully open)`` [rad], the closed end usually 0 (the stop).
        damping: viscous damping ``b`` [N m s/rad], >= 0.
        frictionloss: dry friction ``f`` [N m], >= 0.
        armature: reflected inertia of the hinge [kg m^2], >= 0.

    Raises:
        ConfigError: a negative coefficient, an empty or non-finite range.
    """

    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    range: tuple[float, float] = (0.0, 1.7)
    damping: float = 4.5
    frictionloss: float = 0.8
    armature: float = 0.02

    def __post_init__(self) -> None:
        for name in ("damping", "frictionloss", "armature"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"HingeParams.{name} = {value} must be finite and >= 0")
        lo, hi = self.range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError(f"HingeParams.range = {self.range} must be finite with low < high [rad]")


@dataclass(frozen=True)
class CloserParams:
    """A closer's closing moment ``tau_c(theta) = torque + rate * theta``.

    Attributes:
        torque: moment at the closed position [N m], > 0.
        rate: change per radian of opening [N m/rad] (negative: falls as it opens).
    """

    torque: float
    rate: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.torque) and self.torque > 0.0 and math.isfinite(self.rate)):
            raise ConfigError(f"CloserParams: torque = {self.torque} must be > 0 N m, rate = {self.rate} finite")

    def moment(self, angle: float) -> float:
        """The closing moment [N m] at ``angle`` [rad]."""
        return self.torque + self.rate * angle


def add_hinge(body: mujoco.MjsBody, name: str, params: HingeParams, degree: bool) -> mujoco.MjsJoint:
    """Add the hinge joint ``name`` to the leaf ``body``.

    ``degree``: the spec's ``compiler.degree`` (the range is written in its unit).
    """
    unit = math.degrees if degree else float
    return body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=list(params.axis),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[unit(params.range[0]), unit(params.range[1])],
        damping=[params.damping, 0.0, 0.0],
        frictionloss=params.frictionloss,
        armature=params.armature,
    )


def add_closer(spec: mujoco.MjSpec, joint: str, name: str, params: CloserParams) -> mujoco.MjsActuator:
    """Add the closer ``name`` on the hinge ``joint``; see the module docstring."""
    closer = spec.add_actuator(
        name=name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        target=joint,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
    )
    closer.gainprm[0] = 0.0
    closer.biasprm[:3] = [-params.torque, -params.rate, 0.0]
    closer.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    closer.forcerange = [-params.torque, 0.0]
    return closer
