"""Contacts between two sets of geoms, read from MuJoCo data, for stage monitors.

:func:`contacts_with` reads ``mjData`` as the last ``mj_forward``/``mj_step``
left it; pass it precomputed geom id sets in a control loop (a prefix is
resolved on every call).
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from dataclasses import dataclass, fields
from typing import Any

import mujoco
import numpy as np

__all__ = ["Contact", "active_contacts", "contacts_with", "equal_by_value", "geoms_with_prefix", "watched_pairs"]


def equal_by_value(a: Any, b: Any) -> bool:
    """Whether two dataclasses of one type hold equal fields, arrays compared elementwise.

    The ``__eq__`` of a state dataclass with array fields (``dataclass``'s own compares
    the arrays' truth value and raises); states in ``info`` must compare by value so
    that a seeded rerun is seen to be the same episode.
    """
    if type(a) is not type(b):
        return NotImplemented
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


@dataclass(frozen=True, eq=False)
class Contact:
    """One active contact between two geoms, oriented ``first`` -> ``second``.

    Attributes:
        geom1, geom2: geom names (``"<body name>#<geom id>"`` for an unnamed geom);
            ``geom1`` is from the first set passed to :func:`contacts_with`.
        geom1_id, geom2_id: geom ids.
        normal_force: normal force magnitude [N] (``mj_contactForce``, component 0).
        pos: contact point in world [m].
        normal: unit contact normal in world, pointing from ``geom1`` into ``geom2``.
    """

    geom1: str
    geom2: str
    geom1_id: int
    geom2_id: int
    normal_force: float
    pos: np.ndarray
    normal: np.ndarray

    __eq__ = equal_by_value


def geoms_with_prefix(model: mujoco.MjModel, prefix: str) -> frozenset[int]:
    """Ids of the geoms whose own name or whose body's name starts with ``prefix``.

    The geom name counts too because static geoms may sit in the world body
    (``fusestatic``) and robot MJCFs often leave geoms unnamed.
    """
    return frozenset(
        g
        for g in range(model.ngeom)
        if model.geom(g).name.startswith(prefix) or model.body(model.geom_bodyid[g]).name.startswith(prefix)
    )


def active_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, watched: np.ndarray | None = None
) -> Iterator[tuple[int, int, float, np.ndarray]]:
    """``(geom1, geom2, normal force [N], unit normal from geom1 into geom2)`` of every
    contact the solver acts on (not excluded, not only within the margin).

    Args:
        watched: ``(ngeom, ngeom)`` bool, symmetric (:func:`watched_pairs`): only the
            contacts of a watched pair are read. The selection is one array operation
            over every contact, so a scene of many loose bodies (a bin of ice) costs
            its watched contacts, not all of them.
    """
    n = data.ncon
    if n == 0:
        return
    contact = data.contact
    geom = contact.geom
    keep = (contact.efc_address >= 0) & (contact.exclude == 0)
    if watched is not None:
        keep &= watched[geom[:, 0], geom[:, 1]]
    frame = contact.frame
    wrench = np.zeros(6)
    for i in np.flatnonzero(keep):
        mujoco.mj_contactForce(model, data, int(i), wrench)
        # MuJoCo's normal (frame row 0) points from geom[0] into geom[1]
        yield int(geom[i, 0]), int(geom[i, 1]), abs(float(wrench[0])), frame[i, :3].copy()


def watched_pairs(model: mujoco.MjModel, *pairs: tuple[Collection[int], Collection[int]]) -> np.ndarray:
    """``(ngeom, ngeom)`` bool, symmetric: True for a geom of ``a`` against a geom of ``b``,
    for each ``(a, b)`` of ``pairs`` (the ``watched`` of :func:`active_contacts`)."""
    out = np.zeros((model.ngeom, model.ngeom), dtype=bool)
    for a, b in pairs:
        ia, ib = np.fromiter(a, dtype=int), np.fromiter(b, dtype=int)
        out[np.ix_(ia, ib)] = True
        out[np.ix_(ib, ia)] = True
    return out


def contacts_with(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    first: str | Collection[int],
    second: str | Collection[int],
) -> list[Contact]:
    """Active contacts between a geom of ``first`` and a geom of ``second``.

    Each side is a name prefix (see :func:`geoms_with_prefix`; e.g. ``robot.geom_prefix``
    for the robot, ``"door_"`` for the door) or a collection of geom ids. In a
    control loop pass precomputed id sets: a prefix is resolved on every call.
    Contacts the solver ignores (excluded, or only within the margin) are left out.
    """
    a = geoms_with_prefix(model, first) if isinstance(first, str) else frozenset(first)
    b = geoms_with_prefix(model, second) if isinstance(second, str) else frozenset(second)
    found: list[Contact] = []
    wrench = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if c.efc_address < 0 or c.exclude != 0:
            continue
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        sign = 1.0  # MuJoCo's normal (frame row 0) points from geom[0] into geom[1]
        if g1 in a and g2 in b:
            pass
        elif g2 in a and g1 in b:
            g1, g2, sign = g2, g1, -1.0
        else:
            continue
        mujoco.mj_contactForce(model, data, i, wrench)
        found.append(
            Contact(
                geom1=_geom_name(model, g1),
                geom2=_geom_name(model, g2),
                geom1_id=g1,
                geom2_id=g2,
                normal_force=abs(float(wrench[0])),
                pos=np.array(c.pos),
                normal=sign * np.array(c.frame[:3]),
            )
        )
    return found


def _geom_name(model: mujoco.MjModel, g: int) -> str:
    return model.geom(g).name or f"{model.body(model.geom_bodyid[g]).name}#{g}"
