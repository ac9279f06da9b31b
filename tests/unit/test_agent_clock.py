"""The robot's modelled clock: link time plus motion steps, counted over a round, monotone."""

from __future__ import annotations

import pytest

from qswarm_net.links import profile, with_options
from robot_agent._clock import ModelledClock


def _clock(*, paced: bool = False, scale: float = 2.0) -> ModelledClock:
    return ModelledClock(with_options(profile("ideal"), time_scale=scale), step_s=1.0,
                         paced=paced)


def test_an_unpaced_step_is_counted_over_the_previous_rounds_wall_time():
    clock = _clock()
    assert clock.now(10.0) == pytest.approx(20.0)  # link time alone: 10 s x scale 2
    clock.step(10.0)  # the first step, nothing to go by: counted at once
    assert clock.now(10.0) == pytest.approx(21.0)
    clock.step(10.5)  # the previous round took 0.5 s: this step is counted over 0.5 s
    assert clock.now(10.5) == pytest.approx(22.0)
    assert clock.now(10.75) == pytest.approx(22.0 + 0.5 + 0.5)
    assert clock.now(11.0) == pytest.approx(24.0) and clock.now(12.0) == pytest.approx(26.0)
    # the wall time until a reading, across the ramp and after it
    assert clock.wall_until(23.0, 10.5) == pytest.approx(1.0 / (2.0 + 2.0))
    assert clock.wall_until(25.0, 10.5) == pytest.approx(0.5 + 0.5)
    assert clock.wall_until(20.0, 10.5) == 0.0


def test_a_step_before_the_last_is_fully_counted_catches_up_and_never_goes_back():
    clock = _clock()
    clock.step(0.0)
    clock.step(1.0)  # counted over 1 s
    before = clock.now(1.2)
    clock.step(1.2)  # early: the rest of the last step counts at once
    assert clock.now(1.2) == pytest.approx(2.4 + 2.0) and clock.now(1.2) >= before
    assert clock.skipped_s == 3.0


def test_a_paced_clock_is_the_links_time_alone():
    clock = _clock(paced=True)
    clock.step(1.0)
    clock.step(2.0)
    assert clock.now(3.0) == pytest.approx(6.0) and clock.skipped_s == 0.0
