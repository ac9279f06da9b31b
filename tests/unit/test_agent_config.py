"""AgentConfig: defaults, coercion, and errors that name the field and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.strategies import strategy_params
from robot_agent import AgentConfig


def test_defaults():
    cfg = AgentConfig(robot_id=4)
    assert cfg.encoding == "plane+s" and cfg.dim == 8
    assert cfg.arena == (10.0, 10.0) and cfg.start is None and cfg.initial_state is None
    assert cfg.strategy == "hybrid"


@pytest.mark.parametrize("strategy", ["hybrid", "cptp", "pure-cptp"])
def test_motion_gains_default_to_the_strategy_s_own(strategy):
    cfg = AgentConfig(robot_id=1, strategy=strategy)
    motion = strategy_params(strategy).motion
    assert (cfg.beta, cfg.attraction) == (motion.beta, motion.attraction)
    assert AgentConfig(robot_id=1, strategy=strategy, beta=0.1).beta == 0.1


def test_initial_state_is_normalised_and_checked_against_the_encoding():
    cfg = AgentConfig(robot_id=1, encoding="plane", initial_state=np.array([3.0, 0, 0, 4.0]))
    assert np.allclose(cfg.initial_state, [0.6, 0, 0, 0.8], rtol=0, atol=1e-15)
    assert all(type(a) is complex for a in cfg.initial_state)
    with pytest.raises(ConfigError) as err:
        AgentConfig(robot_id=1, encoding="plane+s", initial_state=[1, 0, 0, 0])
    assert err.value.field == "initial_state" and "(8,)" in err.value.reason
    with pytest.raises(ConfigError):
        AgentConfig(robot_id=1, encoding="line", initial_state=[0, 0, 0, 0])


def test_neighbours_are_deduplicated_and_exclude_itself():
    assert AgentConfig(robot_id=2, neighbours=[3, 2, 3, 1]).neighbours == (3, 1)


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("encoding", "cube", "plane+s"),
        ("strategy", "greedy", "pure-cptp"),
        ("robot_id", 0, "1.."),
        ("arena", (10.0, 0.0), "> 0"),
        ("start", (11.0, 1.0), "outside"),
        ("max_speed", 0.0, "> 0"),
        ("beta", 1.5, "<= 1"),
        ("battery_critical", 0.5, "<= 0.2"),
        ("fault_probability", -0.1, ">= 0"),
        ("alert_level", 7, "0..4"),
        ("status_period_s", float("nan"), ">= 0"),
        ("neighbours", [1, -3], "0..2**32-1"),
    ],
)
def test_bad_values_name_the_field_and_the_allowed_values(field, value, allowed):
    with pytest.raises(ConfigError) as err:
        AgentConfig(**{"robot_id": 1, field: value})
    assert err.value.field == field
    assert allowed in err.value.reason
