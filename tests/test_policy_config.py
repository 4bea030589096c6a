"""Tests of dele.config: the named configs, derived sizes, validation."""

from __future__ import annotations

from dataclasses import fields

import pytest
import torch
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from dele.config import CONFIGS, DeleConfig, TrainConfig, check_real, named_config, parse_overrides
from dele.errors import PolicyConfigError
from dele.model import DeleModel
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc.errors import ConfigError


def test_default_is_small_and_its_token_counts():
    cfg = DeleConfig()
    assert cfg == CONFIGS["small"] == named_config("small")
    assert (cfg.hidden, cfg.depth, cfg.heads, cfg.horizon, cfg.action_dim) == (128, 4, 4, 60, 14)
    assert cfg.vision_tokens == 27  # 3 views x 3 x 3 (EfficientNet-Lite0 at 96 px)
    assert cfg.condition_tokens == 1 + 27 + 1
    assert cfg.train_tokens == 29 + 60 + 27 == 116
    assert cfg.inference_tokens == 89
    assert cfg.continuous_dims == (0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12)


def test_paper_config_builds():
    cfg = named_config("paper")
    assert cfg.hidden == 1024 and cfg.horizon == 60
    with torch.device("meta"):
        model = DeleModel(cfg)
    n = sum(p.numel() for p in model.parameters())
    assert 1e8 < n < 1e9
    assert model.action_head.out_features == 14 and model.future_head.out_features == cfg.vision_dim


def test_dict_round_trip_and_overrides():
    cfg = named_config("small", lambda_o=0.0, vision_grid=[1, 1])
    assert cfg.vision_grid == (1, 1) and cfg.lambda_o == 0.0
    assert DeleConfig.from_dict(cfg.to_dict()) == cfg
    tcfg = TrainConfig(steps=10, betas=[0.9, 0.99])
    assert TrainConfig.from_dict(tcfg.to_dict()) == tcfg


def test_a_config_written_without_noise_layers_reads_as_none():
    assert DeleConfig().noise_layers == 0
    old = DeleConfig().to_dict()
    del old["noise_layers"]
    assert DeleConfig.from_dict(old) == DeleConfig()
    with_layer = named_config("small", **parse_overrides(["noise_layers=1"]))
    assert with_layer.noise_layers == 1 and DeleConfig.from_dict(with_layer.to_dict()) == with_layer


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(hidden=130, heads=4), "divisible"),
        (dict(gripper_dims=(6, 14)), "gripper_dims"),
        (dict(gripper_dims=(6, 6)), "distinct"),
        (dict(lambda_o=-1.0), "lambda_o"),
        (dict(depth=0), "depth"),
        (dict(vision_grid=(3,)), "vision_grid"),
        (dict(timestep_scale=0.0), "timestep_scale"),
        (dict(hidden=True), "hidden"),
        (dict(text_encoder=""), "text_encoder"),
    ],
)
def test_bad_fields_raise_named_error(kwargs, words):
    with pytest.raises(PolicyConfigError, match=words):
        DeleConfig(**kwargs)


def test_unknown_names_and_fields():
    with pytest.raises(PolicyConfigError, match="unknown config"):
        named_config("huge")
    with pytest.raises(PolicyConfigError, match="no fields"):
        named_config("small", width=3)
    with pytest.raises(PolicyConfigError, match="unknown fields"):
        DeleConfig.from_dict({"hidden": 64, "colour": 1})
    for bad in (dict(steps=0), dict(lr=0.0), dict(betas=(0.9, 1.0)), dict(ema_decay=1.5)):
        with pytest.raises(PolicyConfigError):
            TrainConfig(**bad)


def test_check_real_returns_a_float_or_raises_the_asked_error():
    assert check_real("Owner", "x", 1, 0.0, 2.0) == 1.0 and isinstance(check_real("Owner", "x", 1, 0, 2), float)
    with pytest.raises(PolicyConfigError, match=r"Owner.x must be in \(0.0, 2.0\], got 0.0"):
        check_real("Owner", "x", 0.0, 0.0, 2.0, open_low=True)
    for bad in (float("nan"), True, "1"):
        with pytest.raises(ValueError, match="Owner.x must be a finite real number"):
            check_real("Owner", "x", bad, 0.0, 2.0, error=ValueError)


def test_overrides_parse_as_json_and_reach_the_config():
    got = parse_overrides(
        ["hidden=192", "euler_steps = 12", "vision_grid=[1, 1]", "text_encoder=some-name", "lambda_o=0"]
    )
    assert got == {"hidden": 192, "euler_steps": 12, "vision_grid": (1, 1), "text_encoder": "some-name", "lambda_o": 0}
    cfg = named_config("small", **got)
    assert (cfg.hidden, cfg.euler_steps, cfg.vision_grid, cfg.lambda_o) == (192, 12, (1, 1), 0.0)
    for bad, words in ((["hidden"], "FIELD=VALUE"), (["=3"], "FIELD=VALUE"), (["depth=2", "depth=3"], "twice")):
        with pytest.raises(PolicyConfigError, match=words):
            parse_overrides(bad)
    with pytest.raises(PolicyConfigError, match="hidden"):
        named_config("small", **parse_overrides(["hidden=wide"]))


CONFIG_FIELDS = [(DeleConfig, f.name) for f in fields(DeleConfig)] + [
    (TrainConfig, f.name) for f in fields(TrainConfig)
]


def build(cls, name):
    return lambda value: cls(**{name: value})


@pytest.mark.parametrize("cls, name", CONFIG_FIELDS)
def test_every_field_is_checked_and_named(cls, name):
    assert assert_named(build(cls, name), cls.__name__, name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build(cls, name), cls.__name__, name, value)


@ANY_VALUES
@given(field=st.sampled_from(CONFIG_FIELDS), value=anything())
def test_any_value_of_any_field_is_accepted_or_a_config_error_naming_it(field, value):
    cls, name = field
    assert_named(build(cls, name), cls.__name__, name, value)


def test_the_policy_raises_its_own_config_error_a_config_error_of_the_project():
    with pytest.raises(PolicyConfigError, match=r"^DeleConfig\.heads = 0 is outside its range \[1, inf\)$") as caught:
        DeleConfig(heads=0)
    assert isinstance(caught.value, ConfigError)
    with pytest.raises(
        PolicyConfigError, match=r"^TrainConfig\.betas\[1\] = 1\.0 is outside its range \[0\.0, 1\.0\)$"
    ):
        TrainConfig(betas=(0.9, 1.0))
    with pytest.raises(PolicyConfigError, match=r"^DeleConfig\.hidden = 130 is not divisible by heads = 4$"):
        DeleConfig(hidden=130)


def test_numbers_keep_their_values():
    cfg = DeleConfig(lambda_o=1, vision_grid=[2, 2], gripper_dims=[6, 13])
    assert type(cfg.lambda_o) is float and cfg.lambda_o == 1.0 and cfg.vision_grid == (2, 2)
    assert cfg.gripper_dims == (6, 13) and DeleConfig(qk_temperature=None).qk_temperature is None
    tcfg = TrainConfig(lr=1, betas=[0, 0.5])
    assert type(tcfg.lr) is float and tcfg.lr == 1.0 and tcfg.betas == (0.0, 0.5)
