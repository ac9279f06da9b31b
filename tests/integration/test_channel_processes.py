"""One radio channel across processes, with real processes: N nodes split over K processes
through a `qswarm channel` service see the same delivery ratio and transmit-delay
distribution as the same N nodes in one process (binomial and Kolmogorov-Smirnov bounds),
for pure ALOHA on `lora-sf7` and 802.15.4 CSMA-CA on `zigbee`; and the same bounds tell
apart K processes that each model their own channel, so the comparison can fail.

Each run offers the same seeded Poisson load (tests/channel_load.py:
PositionUpdates from (seed, node) alone, each handed to its radio ahead of its time with its
arrival time), so the runs differ only in how the channel is modelled. The one process runs
on a virtual clock: the model's own answer, which the host's load cannot bend (a one-process
channel in real time decides in the order its loop runs timers, which drifts on a loaded
2-core machine; bench/bench_channel.py shows it beside the others).

Significance (`channel_load.compare`): each of the four equality checks is at alpha = 1e-5
(two-sided), so the module fails by chance with probability below 4e-5 (< 1e-4 for the
whole suite, these being its only checks of this kind). The bounds are wider than for
independent samples: a collision kills two frames or more at once (the variance of the
delivered count is taken as 3x the binomial's), and one sender's consecutive delays are
tied through its queue and backoff (KS on a quarter of the samples). The separate-channels
checks pass with a wide margin (bench/bench_channel.py prints the figures).
"""

from __future__ import annotations

import pytest

from qswarm_net.swarm import format_ids, split_ids

from channel_load import compare, run_split

# (link, time scale, nodes, frames per node per modelled s, modelled s, processes)
LOADS = {
    "lora-sf7": ("lora-sf7", 50.0, 300, 0.05, 200.0, 3),
    "zigbee": ("zigbee", 4.0, 50, 3.0, 15.0, 3),
}


def _splits(nodes: int, k: int) -> list[str]:
    return [format_ids(ids) for ids in split_ids(nodes, k)]


@pytest.fixture(scope="module", params=sorted(LOADS))
def runs(request, tmp_path_factory) -> dict:
    link, scale, nodes, rate, duration, k = LOADS[request.param]
    folder = tmp_path_factory.mktemp(f"channel-{link}")
    common = dict(link=link, rate=rate, duration=duration, time_scale=scale, seed=1)
    return {
        "link": link,
        "one": run_split(folder / "one", splits=_splits(nodes, 1), channel="local",
                         virtual=True, **common),
        "shared": run_split(folder / "shared", splits=_splits(nodes, k), channel="shared",
                            **common),
        "separate": run_split(folder / "separate", splits=_splits(nodes, k), channel="local",
                              **common),
    }


def test_same_load_in_every_run(runs) -> None:
    assert runs["one"]["offered"] == runs["shared"]["offered"] == runs["separate"]["offered"]
    assert runs["shared"]["processes"] == runs["separate"]["processes"] > 1


def test_shared_channel_gives_the_delivery_ratio_of_one_process(runs) -> None:
    one, shared = runs["one"], runs["shared"]
    c = compare(one, shared)
    assert one["sent"] < one["offered"]            # the load contends: something is lost
    assert c["z"] < c["z_bound"], (runs["link"], one["sent"], shared["sent"], one["offered"])
    service = shared["service"]
    assert service["frames"] == shared["offered"]  # every frame was decided by the service
    assert service["malformed"] == service["refused"] == 0
    assert service["late"] <= 0.01 * service["frames"], service


def test_shared_channel_gives_the_delay_distribution_of_one_process(runs) -> None:
    c = compare(runs["one"], runs["shared"])
    assert c["ks"] < c["ks_bound"], (runs["link"], c)


def test_separate_channels_per_process_are_told_apart(runs) -> None:
    c = compare(runs["one"], runs["separate"])
    assert c["z"] > c["z_bound"] or c["ks"] > c["ks_bound"], (runs["link"], c)
