"""The runner's seam (``dele_wbc.eval.runner``): arguments, merging, callbacks.

Each executor's own behaviour is tested with it: ``test_eval_pool`` (local
processes, their faults, Ctrl-C), ``test_eval_cluster`` (Ray, and serial = 2
workers = Ray on the door).
"""

from __future__ import annotations

import time

import pytest
from eval_fakes import FakeFactory, Policy, Recorder

from dele_wbc.errors import ConfigError, RolloutInterrupted
from dele_wbc.eval import Factory, RolloutSpec, check_workers, evaluate, run_rollouts
from dele_wbc.eval.progress import ProgressBar
from dele_wbc.eval.runner import _policy_label


@pytest.mark.parametrize("bad", [0, -2, 2.5, "2", True, None])
def test_bad_workers_values_are_config_errors_naming_the_value(bad):
    t = time.perf_counter()
    with pytest.raises(ConfigError, match=f"workers must be a positive int .*got {bad!r}"):
        evaluate(Policy(), FakeFactory(), n_trials=2, progress=False, workers=bad)
    assert time.perf_counter() - t < 1.0


def test_check_workers():
    import numpy as np

    assert check_workers(1) == 1 and check_workers(np.int64(3)) == 3


def test_outcomes_in_seed_order_and_each_trial_seen_once(tmp_path, capsys):
    seen = []
    spec = RolloutSpec(
        Policy(), FakeFactory(), n_trials=3, start_seed=4, observer=Factory(Recorder), record_dir=tmp_path
    )
    outcomes = run_rollouts(spec, on_trial=seen.append, progress=ProgressBar(3, "p"))
    assert [o.record.seed for o in outcomes] == [4, 5, 6]
    assert sorted(o.record.episode_ix for o in seen) == [0, 1, 2]
    assert outcomes[2].recorded["path"] == str(tmp_path / "episode_000002" / "episode.jsonl")
    assert "trial 3/3" in capsys.readouterr().err


def test_a_factory_policy_is_named_after_its_target():
    assert _policy_label(Factory("dele_wbc.experts:DoorExpert")) == "door_expert"
    assert _policy_label(Factory(Policy)) == "Policy"
    assert _policy_label(Policy(name="p")) == "p"
    with pytest.raises(ConfigError, match="no_such_module"):
        evaluate(Factory("no_such_module:Policy"), FakeFactory(), n_trials=1, progress=False)


def test_ctrl_c_hands_back_the_finished_trials(tmp_path):
    with pytest.raises(RolloutInterrupted) as info:
        evaluate(Policy(interrupt_at=(7,)), FakeFactory(), n_trials=4, start_seed=5, progress=False)
    exc = info.value
    assert isinstance(exc, KeyboardInterrupt) and exc.n_trials == 4
    assert [o.record.seed for o in exc.outcomes] == [5, 6]
    assert [t.seed for t in exc.result.trials] == [5, 6] and exc.result.num_stages == 4
    assert "2 of 4 trials" in str(exc)
    full = evaluate(Policy(), FakeFactory(), n_trials=2, start_seed=5, progress=False)
    assert exc.result.trials[1].end == full.trials[1].end and "seeds 5..6" in exc.result.table()


def test_ctrl_c_before_any_trial_finished_has_no_result():
    with pytest.raises(RolloutInterrupted) as info:
        evaluate(Policy(interrupt_at=(0,)), FakeFactory(), n_trials=3, progress=False)
    assert info.value.outcomes == [] and info.value.result is None
