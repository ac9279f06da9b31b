"""The shared range checks: what they accept, what they return, and how they refuse."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qswarm_net.checks import check_number, check_one_of, check_pair, check_whole
from qswarm_net.errors import ConfigError


def test_check_number_returns_a_plain_float_within_the_bounds():
    assert check_number("x", np.float32(0.5), lo=0.0, hi=1.0) == 0.5
    assert type(check_number("x", np.int64(3), lo=0.0)) is float
    assert check_number("x", 0.0, lo=0.0) == 0.0
    assert check_number("x", 1.0, hi=1.0) == 1.0


@pytest.mark.parametrize(
    ("value", "bounds", "words"),
    [
        (0.0, {"lo": 0.0, "lo_open": True}, ["> 0"]),
        (1.0, {"hi": 1.0, "hi_open": True}, ["< 1"]),
        (1.5, {"lo": 0.0, "hi": 1.0}, [">= 0 and <= 1"]),
        (math.inf, {}, ["finite"]),
        (math.nan, {"lo": 0.0}, ["nan"]),
        (True, {}, ["True"]),
        ("2", {}, ["'2'"]),
    ],
)
def test_check_number_names_the_field_and_the_rule(value, bounds, words):
    with pytest.raises(ConfigError) as err:
        check_number("speed", value, **bounds)
    assert err.value.field == "speed"
    for word in words:
        assert word in err.value.reason


def test_check_number_words_the_value_and_the_alternative():
    with pytest.raises(ConfigError) as err:
        check_number("p", 2.0, lo=0.0, hi=1.0, what="probability", alternative="none for off")
    assert err.value.reason == "2.0 is not a probability >= 0 and <= 1, or none for off"


def test_check_whole():
    assert check_whole("n", np.int32(4), 1) == 4
    assert type(check_whole("n", np.int32(4), 1)) is int
    for bad in (0, 1.0, True, 10):
        with pytest.raises(ConfigError) as err:
            check_whole("n", bad, 1, 9)
        assert err.value.field == "n" and "1..9" in err.value.reason


def test_check_one_of_and_check_pair():
    assert check_one_of("mode", "peer", ("peer", "client")) == "peer"
    with pytest.raises(ConfigError) as err:
        check_one_of("mode", "router", ("peer", "client"))
    assert err.value.field == "mode" and "peer, client" in err.value.reason
    assert check_pair("at", (1, 2)) == (1.0, 2.0)
    for bad in ((1,), "xy", (1.0, math.inf)):
        with pytest.raises(ConfigError) as err:
            check_pair("at", bad)
        assert err.value.field == "at"
