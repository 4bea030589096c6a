"""Body pairs too close in the tree to be checked for collision.

Two bodies with geoms are excluded when at most ``exclude_within_links`` moving
joints lie on the tree path between them (a joint of every body strictly below
their common ancestor, on either side): neighbours overlap at their joints by
design. The MJCF writes them as contact ``<exclude>``s, placo's
``collisions.json`` and the loader's collision groups leave them out.
"""

from __future__ import annotations

from .description import Description

__all__ = ["excluded_body_pairs"]


def _moving_joint_distance(desc: Description) -> dict[tuple[str, str], int]:
    """Number of moving joints on the tree path between every two bodies."""
    parent = {b.name: b.parent for b in desc.bodies}
    njoints = {b.name: len(b.joints) for b in desc.bodies}

    def ancestry(name: str) -> list[str]:
        out = []
        while name is not None:
            out.append(name)
            name = parent[name]
        return out

    paths = {b.name: ancestry(b.name) for b in desc.bodies}
    dist = {}
    for a in desc.bodies:
        for b in desc.bodies:
            pa, pb = paths[a.name], paths[b.name]
            common = next(n for n in pa if n in set(pb))
            # joints of every body strictly below the common ancestor on both paths
            d = sum(njoints[n] for n in pa[: pa.index(common)]) + sum(njoints[n] for n in pb[: pb.index(common)])
            dist[(a.name, b.name)] = d
    return dist


def excluded_body_pairs(desc: Description) -> list[tuple[str, str]]:
    """Body pairs with geoms that are at most ``exclude_within_links`` joints apart."""
    with_geoms = [b.name for b in desc.bodies if b.geoms]
    dist = _moving_joint_distance(desc)
    out = []
    for i, a in enumerate(with_geoms):
        for b in with_geoms[i + 1 :]:
            if dist[(a, b)] <= desc.exclude_within_links:
                out.append((a, b))
    return out
