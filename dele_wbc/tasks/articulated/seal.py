"""A door seal: a short-range closing moment that holds a closed leaf shut.

A refrigerator's magnetic gasket pulls the door onto the cabinet only in the
last millimetres of its travel, and the pull to break it is what one feels at
the handle. It is modelled as an actuator on the leaf's hinge with zero gain
and an affine bias, force-limited, so that its moment on the hinge is

    tau_s(theta) = -clip(k (theta_s - theta), 0, M),   k = M / (theta_s - theta_f),

closing (negative: towards theta = 0) with the full holding moment ``M``
(``holding_moment``) from the closed stop up to ``full_angle`` theta_f, falling
linearly to zero at ``reach_angle`` theta_s and zero beyond: the affine bias is
``b0 + b1 theta`` with ``b0 = -k theta_s``, ``b1 = k``, and the force range
``[-M, 0]`` does the clipping (a seal only closes). Beyond ``reach_angle`` the
leaf feels nothing, so a door without a closer stays where it is left.

What it takes to open: a pull ``F`` at the handle, ``r`` from the hinge axis and
perpendicular to the leaf, opens the door past the seal when

    F r > M + f   (f the hinge's dry friction),

the breakaway force :func:`breakaway_force`. A smaller pull only parts the
gasket to the angle where ``F r = tau_s(theta) + f`` (inside ``reach_angle``),
and the seal pulls the leaf shut again when it is let go. A leaf swung to
within ``reach_angle`` is drawn onto its stop: the seal is *engaged*
(:func:`seal_engaged`) once the leaf is within ``ENGAGED_ANGLE`` of closed.

The ramp's stiffness ``k`` is large (hundreds of N m/rad) so that the band in
which dry friction can stall a leaf short of the stop, ``f / k``, is a few
hundredths of a degree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from ...errors import ConfigError

__all__ = ["ENGAGED_ANGLE", "SealParams", "add_seal", "breakaway_force", "seal_engaged"]

ENGAGED_ANGLE = math.radians(0.5)
"""A leaf within this angle [rad] of its closed stop sits on the seal: engaged."""


@dataclass(frozen=True)
class SealParams:
    """One seal's holding moment and reach.

    Attributes:
        holding_moment: ``M``, the closing moment at the closed stop [N m], > 0.
        full_angle: ``theta_f``, the angle up to which the full moment acts [rad], >= 0.
        reach_angle: ``theta_s``, the angle beyond which the seal acts no more [rad],
            > ``full_angle`` and > :data:`ENGAGED_ANGLE`.
    """

    holding_moment: float
    full_angle: float = math.radians(1.0)
    reach_angle: float = math.radians(2.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.holding_moment) and self.holding_moment > 0.0):
            raise ConfigError(f"SealParams.holding_moment = {self.holding_moment} must be > 0 N m")
        if not (0.0 <= self.full_angle < self.reach_angle and self.reach_angle > ENGAGED_ANGLE):
            raise ConfigError(
                f"SealParams angles: need 0 <= full_angle ({self.full_angle}) < reach_angle "
                f"({self.reach_angle}) and reach_angle > {ENGAGED_ANGLE:.4f} rad"
            )

    @property
    def stiffness(self) -> float:
        """``k = M / (theta_s - theta_f)`` [N m/rad]."""
        return self.holding_moment / (self.reach_angle - self.full_angle)

    def moment(self, angle: float) -> float:
        """The seal's closing moment magnitude at ``angle`` [rad]: ``clip(k (theta_s - angle), 0, M)``."""
        return min(self.holding_moment, max(0.0, self.stiffness * (self.reach_angle - angle)))


def add_seal(spec: mujoco.MjSpec, joint: str, name: str, params: SealParams) -> mujoco.MjsActuator:
    """Add the seal actuator ``name`` on the hinge ``joint`` (see the module docstring).

    The hinge's positive direction must open the leaf. Its ctrl does nothing
    (zero gain); it is force-limited to ``[-M, 0]`` like every actuator.
    """
    k = params.stiffness
    seal = spec.add_actuator(
        name=name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        target=joint,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
    )
    seal.gainprm[0] = 0.0
    # the bias acts on qpos in radians whatever compiler.angle says
    seal.biasprm[:3] = [-k * params.reach_angle, k, 0.0]
    seal.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    seal.forcerange = [-params.holding_moment, 0.0]
    seal.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    seal.ctrlrange = [0.0, 1.0]
    return seal


def breakaway_force(params: SealParams, radius: float, frictionloss: float = 0.0) -> float:
    """The pull [N] at ``radius`` [m] from the hinge, perpendicular to the leaf, that
    opens the leaf past its seal: ``(M + f) / r``."""
    if not radius > 0.0:
        raise ConfigError(f"radius = {radius} must be > 0 m")
    return (params.holding_moment + frictionloss) / radius


def seal_engaged(angle: float) -> bool:
    """Whether a leaf at ``angle`` [rad] sits on its seal (within :data:`ENGAGED_ANGLE`)."""
    return angle < ENGAGED_ANGLE
