"""The robots host's clocks in arrays read what each robot's own `ModelledClock` reads."""

from __future__ import annotations

import numpy as np
import pytest

from qswarm_net.links import profile, with_options
from robot_agent._clock import ModelledClock
from robot_agent._host_clock import ModelledClocks


@pytest.mark.parametrize("paced", [False, True])
def test_many_clocks_step_and_read_as_one_clock_each(paced):
    link = with_options(profile("ideal"), time_scale=3.0)
    rng = np.random.default_rng(4)
    n = 5
    alone = [ModelledClock(link, step_s=1.0, paced=paced) for _ in range(n)]
    clocks = ModelledClocks(link, n, step_s=1.0, paced=paced)
    t = 10.0
    for _ in range(30):
        t += float(rng.uniform(0.0, 0.4))
        stepped = np.flatnonzero(rng.random(n) < 0.6)  # some robots step, some do not
        for r in stepped:
            alone[r].step(t)
        clocks.step(t, stepped)
        later = t + float(rng.uniform(0.0, 0.5))
        assert clocks.now(later) == pytest.approx([c.now(later) for c in alone], abs=1e-12)
        targets = np.array([c.now(later) for c in alone]) + rng.uniform(-0.5, 3.0, n)
        want = [c.wall_until(float(v), t) for c, v in zip(alone, targets, strict=True)]
        assert clocks.wall_until(targets, t) == pytest.approx(want, abs=1e-12)
