"""Tests of dele_wbc.robot.exclusions: body pairs within ``exclude_within_links`` joints."""

from __future__ import annotations

from dele_wbc.robot.exclusions import excluded_body_pairs


def test_a_body_and_its_moving_child_are_excluded(robot):
    desc = robot.description
    with_geoms = {b.name for b in desc.bodies if b.geoms}
    excluded = {frozenset(p) for p in excluded_body_pairs(desc)}
    for body in desc.bodies:
        if body.parent in with_geoms and body.name in with_geoms and 0 < len(body.joints) <= desc.exclude_within_links:
            assert frozenset((body.parent, body.name)) in excluded, body.name


def test_pairs_are_unique_bodies_with_geoms(robot):
    desc = robot.description
    with_geoms = {b.name for b in desc.bodies if b.geoms}
    pairs = excluded_body_pairs(desc)
    assert pairs and len({frozenset(p) for p in pairs}) == len(pairs)
    assert all(a != b and {a, b} <= with_geoms for a, b in pairs)
