"""Tests of dele_wbc.robot.conventions: numbers read back exactly, rpy round-trips, children by name."""

from __future__ import annotations

import numpy as np

from dele_wbc.robot.conventions import child_bodies, matrix_to_rpy, num, rpy_to_matrix, vec


def test_numbers_read_back_exactly():
    assert (num(1), num(-2.0), num(0.1), num(1e-7)) == ("1.0", "-2.0", "0.1", "1e-07")
    rng = np.random.default_rng(0)
    for x in rng.normal(size=100) * 10.0 ** rng.integers(-8, 8, size=100):
        assert float(num(x)) == x
    assert vec([0, 0.5, 3]) == "0.0 0.5 3.0"


def test_matrix_to_rpy_inverts_rpy_to_matrix():
    rng = np.random.default_rng(1)
    for rpy in rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], size=(50, 3)):
        assert np.allclose(matrix_to_rpy(rpy_to_matrix(rpy)), rpy, atol=1e-12)


def test_children_are_sorted_by_name_and_cover_the_tree(robot):
    children = child_bodies(robot.description)
    assert len(children[None]) >= 1
    for kids in children.values():
        assert [b.name for b in kids] == sorted(b.name for b in kids)
    assert sum(len(k) for k in children.values()) == len(robot.description.bodies)
