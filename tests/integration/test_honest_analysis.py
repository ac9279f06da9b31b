"""`analyze` of real recorded runs tells link loss from frames never sent, and reports
latency in the run's modelled milliseconds; the run counts collisions once."""

from __future__ import annotations

import json

import pytest

from qswarm_net.links import TX_DROP_CAUSES
from qswarm_net.recording import LINK_DROPS_METADATA_NAME, analyze, read_metadata
from qswarm_net.swarm import Mission, open_swarm
from qswarm_net.testing import unique_swarm_name
from qswarm_net.transport import SessionConfig

from testkit import free_port

pytestmark = pytest.mark.asyncio


def _config(**overrides) -> dict:
    """`open_swarm`'s arguments: a seeded mission on its own loopback port and swarm."""
    swarm = unique_swarm_name()
    session = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    options = dict(robots=6, swarm=swarm, seed=11, iterations=8, tolerance=0.0)
    options.update(overrides)
    return {"mission": Mission.checked(**options), "session": session}


def _lost_entries(data, where: str = "") -> list[tuple[str, object]]:
    """Every (path, value) of `data` under a key that contains `lost`."""
    out: list[tuple[str, object]] = []
    if isinstance(data, dict):
        for key, value in data.items():
            if "lost" in key:
                out.append((f"{where}.{key}", value))
            out += _lost_entries(value, f"{where}.{key}")
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += _lost_entries(value, f"{where}[{i}]")
    return out


async def _record(tmp_path, **overrides) -> tuple[dict, dict]:
    path = tmp_path / "run.mcap"
    async with open_swarm(**_config(**overrides), record=path) as swarm:
        result = (await swarm.run()).as_dict()
    return result, analyze(path) | {"metadata": read_metadata(path)}


async def test_an_ideal_run_loses_nothing_and_frames_never_sent_are_named_apart(tmp_path):
    run, result = await _record(tmp_path, link="ideal")
    lost = _lost_entries(result)
    assert lost and all(value == 0 for _, value in lost), lost
    d = result["delivery"]
    assert d["loss_from"] == "drop reasons"  # `run --record` writes them: none here
    assert d["received"] + d["not_sent"] == d["expected"]  # what is missing is not loss
    assert all(r["delivery_ratio"] == 1.0 for r in d["per_sender"])
    # every frame sent by the time the result was taken is in, and those the robots said
    # while the swarm closed (the recorder stops last) come on top
    assert d["received"] >= run["messages"]["sent"]
    assert result["time_scale"] == 1.0 and result["latency_ms"] == result["latency_wall_ms"]


async def test_zigbee_latency_is_modelled_ms_and_the_link_loss_its_drop_reasons(tmp_path):
    run, result = await _record(tmp_path, link="zigbee", time_scale=10.0, robots=8)
    assert result["time_scale"] == 10.0  # learnt from the run's own recording
    for family, wall in result["latency_wall_ms"].items():
        modelled = result["latency_ms"][family]
        assert modelled["count"] == wall["count"]
        assert modelled["p50"] == pytest.approx(10 * wall["p50"]), family
    # the recorder saw every frame a transmitter put on Zenoh: the gaps are its drops
    drops = {int(node): json.loads(causes) for node, causes in
             result["metadata"][LINK_DROPS_METADATA_NAME].items()}
    d = result["delivery"]
    assert d["loss_from"] == "drop reasons"
    for row in d["per_sender"]:
        tx = sum(drops.get(row["sender"], {}).get(c, 0) for c in TX_DROP_CAUSES)
        assert row["lost"] == min(row["gaps"], tx), row
    assert d["lost"] > 0  # a contended 802.15.4 channel, 8 robots: some frames drop
    link = run["link_stats"]
    assert link["collisions"] > 0  # the medium's count (0 here before)
    assert link["drops"]["collision"] <= link["collisions"]
    assert run["messages"]["dropped"].get("collision", 0) == link["drops"]["collision"]
