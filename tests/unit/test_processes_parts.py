"""The pure parts of a swarm across processes: id lists, the mission announcement,
latency histograms, merged results."""

from __future__ import annotations

import numpy as np
import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.swarm import (
    Announcement,
    Mission,
    MissionMismatchError,
    format_ids,
    parse_ids,
    split_ids,
)
from qswarm_net.swarm._histogram import EDGES_MS, histogram, merge, percentiles, sparse
from qswarm_net.swarm._merge import merge_messages


def test_ids_take_ranges_and_lists():
    assert parse_ids("1-10,15,20-22") == (*range(1, 11), 15, 20, 21, 22)
    assert parse_ids(" 7 ") == (7,)
    assert format_ids(parse_ids("1-10,15,20-22")) == "1-10,15,20-22"


@pytest.mark.parametrize("text, hint", [
    ("", "1-10"), ("a-3", "'a-3'"), ("5-1", "reversed"), ("0-3", "0 is the coordinator"),
    ("1-3,3", "robot 3 is given twice"), ("1,,2", "''"),
])
def test_bad_ids_name_the_part(text, hint):
    with pytest.raises(ConfigError) as err:
        parse_ids(text)
    assert err.value.field == "ids" and hint in str(err.value)


def test_robots_are_split_into_near_equal_blocks():
    blocks = split_ids(10, 3)
    assert [len(b) for b in blocks] == [4, 3, 3]
    assert sum(blocks, ()) == tuple(range(1, 11))
    with pytest.raises(ConfigError, match="processes"):
        split_ids(2, 3)


def test_the_mission_announcement_round_trips_and_names_what_differs():
    mission = Mission.checked(robots=20, link="zigbee", time_scale=10.0, strategy="cptp",
                              encoding="plane", seed=3, agent={"max_speed": 0.7},
                              strategy_params={"eta": 0.3})
    announced = Announcement(mission_id=1, mission=mission, link="zigbee", time_scale=10.0)
    assert Announcement.from_json(announced.to_json()) == announced
    announced.check(link="zigbee", time_scale=10.0, strategy="cptp", encoding="plane", seed=3)
    with pytest.raises(MissionMismatchError) as err:
        announced.check(link="zigbee", time_scale=1.0, strategy="hybrid", encoding="plane",
                        seed=4)
    text = str(err.value)
    assert "--time-scale 1.0 here, 10.0 in the mission" in text
    assert "--strategy hybrid here, cptp in the mission" in text
    assert "--seed 4 here, 3 in the mission" in text
    for payload in (b'{"version": 99}', b'{"version": 2, "mission_id": 1, "link": "ideal", '
                    b'"time_scale": 1, "mission": {"robots": 0}}'):
        with pytest.raises(ValueError):
            Announcement.from_json(payload)


def test_histogram_percentiles_follow_the_samples():
    rng = np.random.default_rng(1)
    samples = rng.lognormal(mean=0.0, sigma=1.0, size=20_000)
    got = percentiles(np.asarray(histogram(samples)))
    width = EDGES_MS[1] / EDGES_MS[0]  # one bucket, ~6 %
    for q in (50, 90, 99):
        want = float(np.percentile(samples, q))
        assert want / width <= got[f"p{q}"] <= want * width


def test_merged_histograms_equal_the_histogram_of_all_samples():
    rng = np.random.default_rng(2)
    a, b = rng.exponential(2.0, 500), rng.exponential(20.0, 300)  # two unlike processes
    merged = merge([{"quantum": sparse(histogram(a))}, {"quantum": sparse(histogram(b))}])
    assert merged["quantum"].tolist() == histogram(np.concatenate([a, b]))
    # the merged p90 is not the mean of the two processes' p90s
    p90 = percentiles(merged["quantum"])["p90"]
    want = float(np.percentile(np.concatenate([a, b]), 90))
    assert abs(p90 - want) / want < 0.07


def test_a_reservoir_counts_for_every_value_it_stands_for():
    counts = histogram([1.0, 1.0, 10.0, 10.0], seen=400)
    assert sum(counts) == 400
    assert percentiles(np.asarray(counts))["p50"] < 1.1


def test_messages_add_up_across_processes():
    one = {"sent": 3, "delivered": 5, "stale": 2, "rejected": 1,
           "rejected_by_cause": {"malformed": 1},
           "dropped": {"loss": 2}, "sent_by_family": {"quantum": 3},
           "delivered_by_family": {"update": 5}}
    two = {"sent": 4, "delivered": 1, "rejected": 0, "rejected_by_cause": {},
           "dropped": {"loss": 1, "collision": 1}, "sent_by_family": {"quantum": 4},
           "delivered_by_family": {"update": 1}}
    out = merge_messages([one, two])
    assert (out["sent"], out["delivered"], out["rejected"]) == (7, 6, 1)
    assert out["stale"] == 2 and out["rejected_by_cause"] == {"malformed": 1}
    assert out["dropped"] == {"collision": 1, "loss": 3}
    assert out["sent_by_family"] == {"quantum": 7}
