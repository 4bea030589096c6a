"""A spring-return push button: a cap on a sprung slide behind a panel face.

The button's frame (``pos``, ``quat`` in its parent body) has its z axis along
the panel's outward normal; the cap (a cylinder, ``cap_radius``) stands
``protrusion`` proud of the face at rest. Its joint ``<name>_slide`` slides
along -z (positive = pressed in) over ``[0, travel]``, with a spring whose
reference sits ``preload`` beyond the rest stop, so at rest the cap leans on
its 0 stop with ``F_0 = stiffness * preload`` and pressing it by ``s`` takes

    F(s) = stiffness * (preload + s),   0 <= s <= travel.

Let go, the spring returns it to its stop; ``damping`` (near-critical for the
cap's mass and armature) keeps it from bouncing. The cap collides with
everything of the default contact bit (a fingertip presses it); its stops are
firm (``STOP_SOLREF``). The appliance reads the travel with :func:`button_travel`
and counts a press at ``press_threshold`` (a real button's switch closes a
little before the end of its travel).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from ...errors import ConfigError
from ..params import check_non_negative

__all__ = ["PushButtonParams", "add_push_button", "button_travel"]

STOP_SOLREF = (0.004, 1.0)  # firm travel stops (two timesteps)
CAP_SOLREF = (0.01, 1.0)
CAP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class PushButtonParams:
    """Geometry and dynamics of one push button.

    Attributes:
        stiffness: return spring [N/m] (200-800 N/m: 1-6 N over a few mm, a
            panel button's feel).
        preload: spring compression at rest [m]: the force that holds the cap on
            its stop is ``stiffness * preload``.
        travel: stroke from rest to the bottom stop [m].
        press_threshold: travel at which the switch closes [m], below ``travel``.
        damping: viscous damping of the slide [N s/m].
        cap_radius: cap radius [m]; protrusion: how far the cap stands proud of
            the face at rest [m] (more than ``travel``, so a flat fingertip
            bottoms the button before it touches the panel).
        mass: cap mass [kg]; armature: slide armature [kg], the switch mechanism's inertia: it lends the
            travel stops (mass-scaled) their firmness; damping about critical on it.
    """

    stiffness: float = 400.0
    preload: float = 0.004
    travel: float = 0.006
    press_threshold: float = 0.004
    damping: float = 10.0
    cap_radius: float = 0.015
    protrusion: float = 0.008
    mass: float = 0.01
    armature: float = 0.05

    def __post_init__(self) -> None:
        check_non_negative(self)
        if not 0.0 < self.press_threshold < self.travel < self.protrusion:
            raise ConfigError(
                f"PushButtonParams: need 0 < press_threshold ({self.press_threshold}) < travel "
                f"({self.travel}) < protrusion ({self.protrusion})"
            )

    def force(self, travel: float) -> float:
        """Spring force [N] at ``travel`` [m]: ``stiffness * (preload + travel)``."""
        return self.stiffness * (self.preload + travel)


def add_push_button(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    name: str,
    pos,
    quat,
    params: PushButtonParams,
    rgba=(0.85, 0.85, 0.85, 1.0),
) -> mujoco.MjsBody:
    """Add the button ``name`` (body, joint ``<name>_slide``, geom ``<name>_cap``) to ``parent``.

    ``pos``: the point of the panel face under the cap's centre; ``quat`` (wxyz):
    the frame whose z axis is the face's outward normal. Returns the cap's body.
    The cap's contacts with ``parent`` (the panel it sinks into) are excluded.
    """
    body = parent.add_body(name=name, pos=list(pos), quat=list(quat))
    body.add_joint(
        name=f"{name}_slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 0.0, -1.0],  # positive: pressed in
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, params.travel],
        stiffness=[params.stiffness, 0.0, 0.0],
        springref=-params.preload,
        damping=[params.damping, 0.0, 0.0],
        armature=params.armature,
        solref_limit=STOP_SOLREF,
    )
    # The cap reaches from behind the face (so no gap shows when pressed) to
    # ``protrusion`` in front of it.
    behind = params.travel + 0.002
    body.add_geom(
        name=f"{name}_cap",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[0.0, 0.0, -behind, 0.0, 0.0, params.protrusion],
        size=[params.cap_radius, 0.0, 0.0],
        mass=params.mass,
        rgba=list(rgba),
        solref=CAP_SOLREF,
        solimp=CAP_SOLIMP,
        condim=3,
    )
    spec.add_exclude(bodyname1=parent.name, bodyname2=name)
    return body


def button_travel(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """The button's travel [m] (0 at rest, positive pressed in); ``name`` as given to
    :func:`add_push_button`. In a loop read ``data.qpos`` at the joint's address instead."""
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{name}_slide")
    if j < 0:
        raise ConfigError(f"the model has no push button {name!r}")
    return float(data.qpos[model.jnt_qposadr[j]])
