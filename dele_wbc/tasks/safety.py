"""One set of unsafe rules for every task: strikes, slams, and the scene's free objects.

Every task's monitor ends a trial as unsafe when a reading of physics breaks a rule
(the slam's reads the hands' contacts since they began; the figures and their
reasons: ``docs/decisions.md``, "Unsafe rules"):

1. **strike**: a robot geom that is not a hand (``RobotModel.hand_geoms`` and the
   gripper's bodies) presses on a geom of the scene with a normal force, summed
   over the pair's contact points, above ``strike_force``. The floor is not the
   scene's geometry (the chassis stands on it); a task names the parts a link may
   push (``pushable``, the door's leaf), bounded by its own ``max_contact_force``;
2. **slam**: a hand arrives on a geom of the scene (pushable or not, a free
   object included) at speed and hard: at the pair's contact onset the hand was
   heading into the part faster than ``slam_speed``, and within ``slam_window`` of
   that onset the pair's force exceeds ``slam_force``. The onset is the first
   reading of the pair's current run of readings in contact (a reading without the
   pair ends the run; its next touch is a new onset); the approach speed is the
   larger of the hand geom's velocity (of its centre) along the contact normal, from
   the hand into the part, at the onset reading and at the reading before it, so
   that an impact the onset reading catches half over still counts at the speed it
   came in with.
   A hand that closes on a part slowly and then squeezes or leans on it, as hard as
   the task's ``max_contact_force`` allows, does not slam; nor does one that brushes
   a part fast and lightly;
3. **on the floor**: a free object of the scene (a body with a free joint that is
   not the robot's) touches a floor plane;
4. **off its support**: a free object left to itself lies with its centre more
   than ``drop_distance`` below where the scene put it (a can fallen to a lower
   shelf; a package dropped off the counter);
5. **tipped**: a free object left to itself has its body z axis (every task builds
   its free objects standing along it) more than ``tip_angle`` from the world's up
   (a can lying on its side on its shelf).

An object a hand holds or touches may be tilted and carried below its start:
rules 4 and 5 read only objects left to themselves, that no robot geom has touched
for ``settle_time`` (a can held between two pads may lose both contacts for a
reading). :func:`safety_reading` digests
the contacts and the objects' poses once (physics only, no thresholds and no
memory); :class:`ContactOnsets` remembers, across a trial's readings, when each
hand-scene pair touched and how fast; :func:`unsafe_reason` applies a
:class:`SafetyConfig` to a reading and those onsets, the objects' rules (3, 4, 5)
before the forces' (1, 2),
so that a can knocked over is named as such even while the link that knocked it
is still pressing on it. :class:`SafetyRules` is the three together, the unsafe
hook of one monitor: call it with every reading of a trial, in time order, and
:meth:`SafetyRules.reset` at the start of the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from .params import check_fields, param
from .safety_reading import (
    SAFE,
    FreeObject,
    HandContact,
    Pair,
    SafetyIds,
    SafetyReading,
    safety_ids,
    safety_reading,
    worst,
)

__all__ = [
    "SAFE",
    "ContactOnsets",
    "FreeObject",
    "HandContact",
    "SafetyConfig",
    "SafetyIds",
    "SafetyReading",
    "SafetyRules",
    "check_below_max_force",
    "safety_ids",
    "safety_reading",
    "hand_impact",
    "unsafe_reason",
]

TIME_EPS = 1e-9
"""Slack [s] on the slam window, for floating-point sums of time steps."""


@dataclass(frozen=True)
class SafetyConfig:
    """Thresholds of the unsafe rules (module docstring), each a
    :func:`~dele_wbc.tasks.params.param`; override with
    :func:`~dele_wbc.tasks.params.override_config`. Their values and the reasons for
    them: ``docs/decisions.md``, "Unsafe rules".

    Attributes:
        strike_force: largest pair force of a link that is not a hand on the scene [N].
        slam_speed: the approach speed of a hand onto the scene above which its
            arrival may be an impact [m/s].
        slam_force: largest pair force of a hand arriving faster than ``slam_speed``
            within ``slam_window`` of the pair's contact onset [N].
        slam_window: how long after a hand-scene pair's contact onset the slam rule
            reads its force [s]: the time an impact takes to reach its peak.
        tip_angle: largest tilt of a free object left to itself [rad]: past the
            tipping angle of the cans and the package, so that an object beyond it
            is falling or lying against something.
        drop_distance: how far a free object left to itself may lie below its start
            [m]: more than an object settles, less than any shelf's pitch.
        settle_time: how long no robot geom must have touched a free object before it
            counts as left to itself [s].

    Raises:
        ConfigError: a threshold is not a number in its range.
    """

    strike_force: float = param(50.0, 0.0, 5000.0, "N")
    slam_speed: float = param(0.2, 0.0, 10.0, "m/s")
    slam_force: float = param(200.0, 0.0, 5000.0, "N")
    slam_window: float = param(0.05, 0.0, 1.0, "s")
    tip_angle: float = param(math.radians(45.0), 0.0, math.pi, "rad")
    drop_distance: float = param(0.05, 0.0, 2.0, "m")
    settle_time: float = param(0.1, 0.0, 10.0, "s")

    def __post_init__(self) -> None:
        check_fields(self)


def check_below_max_force(owner: str, safety: SafetyConfig, max_contact_force: float) -> None:
    """Raise ConfigError when a force of ``safety`` exceeds a monitor's ``max_contact_force``
    (that rule would then end every trial the strike or slam rule is meant to end)."""
    for name in ("strike_force", "slam_force"):
        if getattr(safety, name) > max_contact_force:
            raise ConfigError(
                f"{owner}.safety.{name} ({getattr(safety, name)}) exceeds max_contact_force ({max_contact_force})"
            )


def _along(velocity: tuple[float, float, float] | None, normal: tuple[float, float, float]) -> float:
    return 0.0 if velocity is None else float(np.dot(velocity, normal))


@dataclass
class ContactOnsets:
    """When and how fast each hand-scene pair in contact arrived, kept across a trial's readings.

    After :meth:`update` with readings ``r_1 .. r_n`` (in time order), for every pair
    ``p`` in contact in ``r_n``: ``since[p]`` is the time of the earliest ``r_k`` such
    that ``p`` is in contact in every reading ``r_k .. r_n`` (its onset), and
    ``speed[p]`` the hand's approach speed then: the largest of ``v . n`` over the
    hand geom's velocity ``v`` in ``r_k`` and in ``r_(k-1)``, with ``n`` the pair's
    normal in ``r_k`` (0 if both are negative). Pairs not in contact in ``r_n`` have
    no entry: a pair that separates and touches again starts anew. ``touched[o]`` is
    the time of the last reading in which a robot geom touched free object ``o``.
    """

    since: dict[Pair, float] = field(default_factory=dict)
    speed: dict[Pair, float] = field(default_factory=dict)
    touched: dict[str, float] = field(default_factory=dict)
    _velocities: dict[str, tuple[float, float, float]] = field(default_factory=dict, repr=False)

    def reset(self) -> None:
        """Forget every pair, velocity and touch (the start of a trial)."""
        self.since, self.speed, self.touched, self._velocities = {}, {}, {}, {}

    def update(self, reading: SafetyReading) -> None:
        """Take in the next reading of the trial."""
        now = dict(reading.hand_velocities)
        since, speed = {}, {}
        for c in reading.hands:
            p = c.pair
            if p in self.since:
                since[p], speed[p] = self.since[p], self.speed[p]
            else:
                since[p] = reading.time
                speed[p] = max(0.0, _along(now.get(c.hand), c.normal), _along(self._velocities.get(c.hand), c.normal))
        self.since, self.speed, self._velocities = since, speed, now
        self.touched.update((name, reading.time) for name in reading.held)


def hand_impact(
    reading: SafetyReading, config: SafetyConfig, onsets: ContactOnsets | None = None
) -> tuple[HandContact, float, float] | None:
    """``(contact, approach speed [m/s], time since onset [s])`` of the strongest
    hand-scene pair of ``reading`` that arrived faster than ``config.slam_speed`` no
    longer than ``config.slam_window`` ago, or None.

    Args:
        onsets: the trial's onsets, updated with ``reading``; None: a reading with no
            history, every pair touching first at ``reading.time`` with the approach
            speed of its hand's velocity in ``reading``.
    """
    if onsets is None:
        onsets = ContactOnsets()
        onsets.update(reading)
    worst = None
    for c in reading.hands:
        p = c.pair
        age, speed = reading.time - onsets.since[p], onsets.speed[p]
        if speed > config.slam_speed and age <= config.slam_window + TIME_EPS:
            if worst is None or c.force > worst[0].force:
                worst = (c, speed, age)
    return worst


def unsafe_reason(reading: SafetyReading, config: SafetyConfig, onsets: ContactOnsets | None = None) -> str | None:
    """Why ``reading`` breaks a rule (naming the rule, the geoms or the object), or None.

    Args:
        onsets: the trial's onsets, updated with ``reading``: the hand-scene pairs' (as
            for :func:`hand_impact`) and the free objects' last touches (rules 4 and 5
            then read only the objects untouched for ``settle_time``); None: a reading
            with no history, every untouched object left to itself.
    """
    if reading.on_floor is not None:
        return f"object on the floor: {reading.on_floor} fell to the floor"
    drop, tilt = reading.drop, reading.tilt
    if onsets is not None and reading.loose:  # the objects left to themselves for settle_time
        last = onsets.touched
        settled = [
            o for o in reading.loose if reading.time - last.get(o[0], -math.inf) >= config.settle_time - TIME_EPS
        ]
        drop, tilt = worst(settled)
    if drop is not None and drop[1] > config.drop_distance:
        name, depth = drop
        return (
            f"object off its support: {name} lies {1e3 * depth:.0f} mm below where it stood "
            f"(drop_distance {1e3 * config.drop_distance:.0f} mm)"
        )
    if tilt is not None and tilt[1] > config.tip_angle:
        name, angle = tilt
        return (
            f"object tipped over: {name} stands {math.degrees(angle):.0f} deg from upright "
            f"(tip_angle {math.degrees(config.tip_angle):.0f} deg)"
        )
    if reading.strike is not None and reading.strike[2] > config.strike_force:
        a, b, force = reading.strike
        return f"robot struck the scene: {a} hit {b} with {force:.0f} N (strike_force {config.strike_force:.0f} N)"
    impact = hand_impact(reading, config, onsets)
    if impact is not None and impact[0].force > config.slam_force:
        c, speed, age = impact
        return (
            f"hand slammed into the scene: {c.hand} hit {c.part} at {speed:.2f} m/s, {c.force:.0f} N "
            f"{1e3 * age:.0f} ms after touching it (slam_speed {config.slam_speed:.2f} m/s, "
            f"slam_force {config.slam_force:.0f} N within {1e3 * config.slam_window:.0f} ms)"
        )
    return None


class SafetyRules:
    """The unsafe rules of one monitor: ``rules(reading) -> reason | None``.

    Call it with every reading of a trial in time order (it keeps the hand-scene
    pairs' :class:`ContactOnsets`) and :meth:`reset` at the start of each trial.

    Args:
        config: the thresholds.
    """

    def __init__(self, config: SafetyConfig) -> None:
        self.config = config
        self.onsets = ContactOnsets()

    def reset(self) -> None:
        """Start a trial: no pair has touched yet."""
        self.onsets.reset()

    def __call__(self, reading: SafetyReading) -> str | None:
        self.onsets.update(reading)
        return unsafe_reason(reading, self.config, self.onsets)
