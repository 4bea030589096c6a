"""The evaluation's seed sets (``dele_wbc.eval.seeds``): disjoint, the final set untouched by the others."""

from __future__ import annotations

from dele_wbc.eval import seeds


def test_the_sets_are_disjoint():
    sets = [set(seeds.COLLECTION), set(seeds.VALIDATION), set(seeds.FINAL), *(set(r) for r in seeds.EARLIER)]
    for i, a in enumerate(sets):
        for b in sets[i + 1 :]:
            assert not a & b


def test_the_final_set_has_at_least_50_seeds_and_is_reserved():
    assert len(seeds.FINAL) >= 50
    assert set(seeds.FINAL) <= seeds.reserved() and set(seeds.VALIDATION) <= seeds.reserved()
    assert not seeds.reserved() & set(seeds.COLLECTION)
    assert seeds.NAMED == {"validation": seeds.VALIDATION, "final": seeds.FINAL}
