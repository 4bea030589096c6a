"""The seed sets of the evaluation protocol (docs/evaluation.md, "Seed sets").

Every task draws its scene from the seed, so one set of seed numbers serves every
task; the sets are disjoint:

- ``COLLECTION``: demonstrations are collected here (``dele.collect`` starts at its
  first seed and refuses every other set);
- ``VALIDATION``: every choice (recipe, step count, checkpoint, expert setting) is
  made on these;
- ``FINAL``: a checkpoint reported in the README runs here once, and every such run
  is reported; nothing is chosen on it;
- ``EARLIER``: the sets the experts' and the first door checkpoints' figures were
  measured on, before this protocol; choices were made on some of them, so they are
  neither collected on nor a final set.
"""

from __future__ import annotations

__all__ = ["COLLECTION", "EARLIER", "FINAL", "NAMED", "VALIDATION", "reserved"]

COLLECTION = range(10000, 60000)
VALIDATION = range(2000, 2100)
FINAL = range(70000, 70050)
EARLIER = (range(0, 40), range(100, 140), range(1000, 1020))

NAMED = {"validation": VALIDATION, "final": FINAL}
"""The sets a run can name (``run_task.py --seed-set``)."""


def reserved() -> frozenset[int]:
    """Every seed outside ``COLLECTION`` that a set names: never collected on."""
    return frozenset(s for r in (VALIDATION, FINAL, *EARLIER) for s in r)
