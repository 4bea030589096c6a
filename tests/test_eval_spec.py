"""Picklable rollout specifications (``dele_wbc.eval.spec``)."""

from __future__ import annotations

import functools
import pickle

import pytest
from eval_fakes import FakeFactory, Policy, fake_env

from dele_wbc.errors import ConfigError, UnknownTaskError
from dele_wbc.eval import EnvSpec, Factory, RolloutSpec, check_picklable, episode_dir
from dele_wbc.experts import DoorExpert
from dele_wbc.realtime import AsyncExecution, LatencyModel
from dele_wbc.tasks import make_env


def test_factory_by_path_or_by_reference():
    by_path = Factory("dele_wbc.experts:DoorExpert")
    assert by_path.label == "dele_wbc.experts:DoorExpert"
    assert by_path.resolve() is DoorExpert and isinstance(by_path.build(), DoorExpert)
    by_ref = Factory(Policy, {"name": "p", "privileged": True})
    policy = by_ref.build()
    assert policy.name == "p" and policy.privileged
    assert by_ref.label == "eval_fakes:Policy"
    assert pickle.loads(pickle.dumps(by_ref)) == by_ref
    assert Factory("dele_wbc.eval.spec:Factory.resolve").resolve() is Factory.resolve  # dotted names


def test_factory_errors_name_the_target():
    for bad in ("DoorExpert", ":DoorExpert", "dele_wbc.experts:"):
        with pytest.raises(ConfigError, match="package.module:name"):
            Factory(bad)
    with pytest.raises(ConfigError, match="callable"):
        Factory(42)
    with pytest.raises(ConfigError, match="no_such_module"):
        Factory("no_such_module:X").resolve()
    with pytest.raises(ConfigError, match="'Nope'"):
        Factory("dele_wbc.experts:Nope").resolve()
    with pytest.raises(ConfigError, match="mapping"):
        Factory(Policy, kwargs=[1, 2])


def test_env_spec_options():
    assert EnvSpec("door").options() == {}
    spec = EnvSpec(
        "door", overrides={"door_width": 0.9}, n_exec=15, backend="placo", image_size=[64, 48], video_fps=15.0
    )
    assert spec.image_size == (64, 48)
    assert spec.options() == {
        "door_width": 0.9,
        "n_exec": 15,
        "backend": "placo",
        "image_size": (64, 48),
        "video_fps": 15.0,
    }
    assert EnvSpec("door", images=False, image_size=(8, 8)).options() == {"image_size": None}
    execution = AsyncExecution(LatencyModel(fixed_ms=100.0))
    assert EnvSpec("door", execution=execution).options() == {"execution": execution}
    with pytest.raises(ConfigError, match="execution must be an AsyncExecution"):
        EnvSpec("door", execution=LatencyModel())
    with pytest.raises(UnknownTaskError, match="window"):
        EnvSpec("window")
    with pytest.raises(ConfigError, match="n_exec"):
        EnvSpec("door", n_exec=0)
    env = EnvSpec("door", n_exec=15, images=False).build()
    try:
        assert env.n_exec == 15 and env.image_size is None and env.stage_names[0] == "handle contact"
    finally:
        env.close()


@pytest.mark.parametrize("size", [(0, 96), (96, -1), (96,), 96, (9.5, 9), (True, 8)])
def test_a_bad_image_size_is_a_config_error(size):
    with pytest.raises(ConfigError, match="image_size must be"):
        EnvSpec("door", image_size=size)


def test_rollout_spec_checks_and_seeds():
    spec = RolloutSpec(Policy(), FakeFactory(), n_trials=3, start_seed=7)
    assert [spec.seed(i) for i in range(3)] == [7, 8, 9]
    assert spec.task is None and RolloutSpec(Policy(), EnvSpec("door")).task == "door"
    for kwargs, match in [
        ({"n_trials": 0}, "n_trials"),
        ({"n_trials": 2.0}, "n_trials"),
        ({"max_chunks": -1}, "max_chunks"),
        ({"start_seed": "0"}, "start_seed"),
        ({"start_seed": -5}, "start_seed must be a non-negative int"),
        ({"video_fps": 0.0}, "video_fps"),
        ({"observer": Policy()}, "observer"),
        ({"env": 3}, "env"),
    ]:
        with pytest.raises(ConfigError, match=match):
            RolloutSpec(**{"policy": Policy(), "env": FakeFactory(), **kwargs})
    assert episode_dir("/data/run", 12).name == "episode_000012"


def test_picklable_specs_pass():
    for env in (EnvSpec("door", n_exec=15), FakeFactory(), fake_env, functools.partial(make_env, "door")):
        for policy in (Factory("dele_wbc.experts:DoorExpert"), Policy(), DoorExpert()):
            spec = RolloutSpec(policy, env, n_trials=2)
            assert isinstance(pickle.loads(check_picklable(spec)), RolloutSpec)


def test_unpicklable_parts_say_what_to_pass_instead():
    with pytest.raises(ConfigError, match=r"the env .* cannot be sent to worker processes.*EnvSpec"):
        check_picklable(RolloutSpec(Policy(), lambda seed: make_env("door", seed=seed)))

    class Local(Policy):
        pass

    with pytest.raises(ConfigError, match=r"the policy .* cannot be sent.*Factory\('package.module:name'"):
        check_picklable(RolloutSpec(Local(), FakeFactory()))
    with pytest.raises(ConfigError, match="the policy"):
        check_picklable(RolloutSpec(Factory(lambda: Policy()), FakeFactory()))
    with pytest.raises(ConfigError, match="the observer"):
        check_picklable(RolloutSpec(Policy(), FakeFactory(), observer=Factory(lambda: None)))
