"""Tests of dele.collect.config: the evaluation's seeds are refused unless explicitly allowed."""

from __future__ import annotations

import pytest
from dele.collect.config import DEFAULT_START_SEED, EVAL_SEEDS, CollectError, check_seeds
from dele.errors import DatasetError


def test_evaluation_seeds_and_the_default_start():
    assert EVAL_SEEDS == set(range(0, 40)) | set(range(100, 140)) | set(range(1000, 1020)) | set(
        range(2000, 2100)
    ) | set(range(70000, 70050))
    assert not EVAL_SEEDS & set(range(DEFAULT_START_SEED, DEFAULT_START_SEED + 10000))


def test_check_seeds_refuses_an_overlap_and_names_it():
    check_seeds(40, 60, allow_eval_seeds=False)  # 40 .. 99: clear
    with pytest.raises(
        CollectError,
        match=r"seeds 95 \.\. 104 include the evaluation's seeds \[100, 101, 102, 103, "
        r"104\]; collect elsewhere \(default start 10000\)",
    ):
        check_seeds(95, 10, allow_eval_seeds=False)
    with pytest.raises(CollectError, match=r"\[100, 101, 102, 103, 104\] \.\.\."):
        check_seeds(100, 20, allow_eval_seeds=False)
    check_seeds(100, 20, allow_eval_seeds=True)
    assert issubclass(CollectError, DatasetError)  # what the command line reports with exit status 2
