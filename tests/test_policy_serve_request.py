"""Tests of dele.serve.request: each key of a request is checked, and a problem names its key."""

from __future__ import annotations

import numpy as np
import pytest
from dele.errors import RequestError
from dele.inference import observation_state
from dele.serve.request import parse_request
from serve_helpers import observation


def parse(message):
    return parse_request(message, 3, 25)


def test_a_door_observation_is_read_as_the_policy_reads_it():
    obs = observation()
    request = parse(obs)
    assert request.images.shape == (3, 96, 96, 3) and request.images.dtype == np.uint8
    np.testing.assert_array_equal(request.images[1], obs["images"]["left_wrist"])
    np.testing.assert_array_equal(request.state, observation_state(obs))
    assert request.instruction == "open the door" and request.prefix is None and request.seed is None


def test_state_prompt_stacked_views_prefix_and_seed():
    obs = observation()
    stacked = np.stack([obs["images"][v] for v in ("head", "left_wrist", "right_wrist")])
    message = {
        "images": stacked,
        "state": observation_state(obs).astype(np.float32),
        "prompt": "open the door",
        "prefix": {"actions": np.zeros((10, 14)), "delay": np.int64(3)},
        "seed": np.int64(5),
        "something_else": "ignored",
    }
    request = parse(message)
    np.testing.assert_array_equal(request.images, stacked)
    assert request.state.dtype == np.float64 and request.instruction == "open the door"
    assert request.prefix.delay == 3 and request.prefix.actions.shape == (10, 14) and request.seed == 5


def without(key):
    obs = observation()
    del obs[key]
    return obs


@pytest.mark.parametrize(
    ("message", "named"),
    [
        ([1, 2], "map of observation fields"),
        (without("images"), "missing key 'images'"),
        (without("instruction"), "missing key 'instruction'"),
        (without("q"), "missing key 'state'"),
        (
            {**observation(), "images": {"head": np.zeros((96, 96, 3), np.uint8)}},
            "lacks the views ['left_wrist', 'right_wrist']",
        ),
        ({**observation(), "images": "three views"}, "'images' is a map of views"),
        ({**observation(), "images": np.zeros((2, 96, 96, 3), np.uint8)}, "'images' has shape (2, 96, 96, 3)"),
        ({**observation(), "images": np.zeros((3, 96, 96, 4), np.uint8)}, "images[0] (head) has shape (96, 96, 4)"),
        (
            {**observation(), "images": {**observation()["images"], "head": np.zeros((3, 96, 96), np.uint8)}},
            "images['head'] has shape (3, 96, 96)",
        ),
        (
            {**observation(), "images": {**observation()["images"], "head": np.zeros((96, 96, 3), np.float32)}},
            "images['head'] has dtype float32",
        ),
        (
            {**observation(), "images": {**observation()["images"], "head": np.zeros((64, 64, 3), np.uint8)}},
            "views differ in shape",
        ),
        ({**observation(), "images": {**observation()["images"], "head": [[1, 2, 3]]}}, "images['head'] is list"),
        ({**observation(), "q": np.zeros(22)}, "q and gripper hold 24 values, expected 25"),
        ({**observation(), "state": np.zeros(3)}, "state hold 3 values, expected 25"),
        ({**observation(), "state": np.full(25, np.nan)}, "'state' has a non-finite value"),
        ({**observation(), "state": "q"}, "'state' must be an array of reals"),
        ({**observation(), "instruction": 3}, "'instruction' must be a string"),
        ({**observation(), "prefix": np.zeros((4, 14))}, "'prefix' must be a map"),
        ({**observation(), "prefix": {"actions": np.zeros((4, 13)), "delay": 1}}, "bad 'prefix'"),
        ({**observation(), "prefix": {"actions": np.zeros((4, 14)), "delay": 5}}, "delay"),
        ({**observation(), "prefix": {"actions": np.zeros((4, 14)), "delay": 1.5}}, "delay"),
        ({**observation(), "seed": -1}, "'seed' must be an int"),
        ({**observation(), "seed": True}, "'seed' must be an int"),
    ],
)
def test_a_bad_request_names_its_key(message, named):
    with pytest.raises(RequestError) as info:
        parse(message)
    assert named in str(info.value), str(info.value)
