"""A coordinator and real robot agents over real Zenoh on loopback: the A/B/C loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from protocol import Family, StateReport, decode, encode, keys
from qswarm_net.swarm import Mission, open_swarm, run_swarm
from qswarm_net.transport import SessionConfig

from testkit import free_port

pytestmark = pytest.mark.asyncio

_names = itertools.count()


def _config(**overrides) -> dict:
    """`open_swarm`'s arguments: a mission on its own loopback port and swarm name."""
    swarm = f"it{next(_names)}"
    session = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    options = dict(robots=10, swarm=swarm, seed=7)
    options.update(overrides)
    return {"mission": Mission.checked(**options), "session": session}


@pytest.mark.parametrize(
    ("strategy", "iterations"), [("hybrid", 200), ("cptp", 60), ("pure-cptp", 3)]
)
async def test_ten_agents_converge_under_each_strategy(strategy, iterations):
    result = await run_swarm(**_config(strategy=strategy, iterations=iterations, tolerance=1e-3))
    distances = [r["trace_distance"] for r in result.rounds]
    assert result.converged, distances[-5:]
    assert distances[-1] < 1e-3 < distances[0]
    assert all(r["reports"] == 10 and r["missing"] == 0 for r in result.rounds)
    assert result.messages["rejected"] == 0


async def test_cptp_model_contracts_by_one_minus_eta_each_round():
    eta = 0.3
    result = await run_swarm(
        **_config(strategy="cptp", iterations=12, tolerance=0.0, strategy_params=(("eta", eta),))
    )
    rounds = result.rounds
    # The coordinator's model maps rho -> (1 - eta) rho + eta rho_T, so its prediction for
    # round k+1 is exactly (1 - eta) D_k, and iterating it from D_0 gives (1 - eta)^k D_0.
    for prev, cur in itertools.pairwise(rounds):
        predicted = (1 - eta) * prev["trace_distance"]
        assert cur["predicted_distance"] == pytest.approx(predicted, rel=1e-9)
    model = rounds[0]["trace_distance"] * (1 - eta) ** np.arange(len(rounds))
    chained = [rounds[0]["trace_distance"]]
    for _ in rounds[1:]:
        chained.append((1 - eta) * chained[-1])
    np.testing.assert_allclose(chained, model, rtol=1e-12)


async def test_pure_cptp_with_eta_and_beta_one_reaches_the_target_in_one_round():
    result = await run_swarm(**_config(strategy="pure-cptp", iterations=5, tolerance=1e-5))
    distances = [r["trace_distance"] for r in result.rounds]
    assert distances[0] > 0.1
    # float32 amplitudes on the wire: "exactly" means to the wire's precision.
    assert distances[1] < 1e-5
    assert len(distances) == 2


async def test_killing_three_of_ten_leaves_the_rest_converging_with_missing_counted():
    async with open_swarm(**_config(strategy="cptp", iterations=80, tolerance=1e-3)) as swarm:
        await swarm.coordinator.wait_round(3, timeout=20)
        # They die out of reach: silent at once, their liveliness tokens gone a second later.
        for robot_id in (2, 5, 9):
            swarm.kill(robot_id, lease_s=1.0)
        result = await swarm.run()
    rounds = result.rounds
    assert result.converged
    # the ideal link loses nothing: a silent member is only late, so the round waits for
    # the dead until their tokens go; they are never counted missing
    assert max(r["missing"] for r in rounds) == 0
    assert all(r["reports"] in (10, 7) for r in rounds)
    assert rounds[-1]["reports"] == 7 and rounds[-1]["missing"] == 0  # then dropped
    assert set(result.members) == set(range(1, 11)) - {2, 5, 9}


async def test_a_late_joiner_is_taken_in_at_the_next_round():
    config = _config(robots=5, strategy="cptp", iterations=60, tolerance=1e-3)
    async with open_swarm(**config) as swarm:
        await swarm.coordinator.wait_round(2, timeout=20)
        late = await swarm.add_agent()
        result = await swarm.run()
    assert late.robot_id in result.members
    reports = [r["reports"] for r in result.rounds]
    assert reports[0] == 5 and reports[-1] == 6
    assert late.last_round is not None and late.last_round > 0


async def test_garbage_and_replayed_frames_change_only_the_rejected_counters():
    clean = await run_swarm(**_config(strategy="cptp", iterations=15, tolerance=0.0))

    attacked_cfg = _config(strategy="cptp", iterations=15, tolerance=0.0)
    async with open_swarm(**attacked_cfg) as swarm:
        swarm_name = swarm.swarm
        captured: list[tuple[str, bytes]] = []

        class Tap:  # a raw observer on the wire, to capture a real frame to replay
            def on_payload(self, key, payload, attachment):
                captured.append((key, payload))

        swarm.hub.add_receiver(keys.family_pattern(swarm_name, Family.QUANTUM), Tap())
        await swarm.coordinator.wait_round(2, timeout=20)
        report_key, report_frame = next(
            (k, p) for k, p in captured if isinstance(decode(p).message, StateReport)
        )
        rng = np.random.default_rng(3)
        for key in (report_key, keys.update_key(swarm_name, None), keys.global_key(swarm_name)):
            for _ in range(20):
                swarm.hub.put_raw(key, rng.bytes(int(rng.integers(1, 60))))
        swarm.hub.put_raw(report_key, report_frame)  # a replay of a real report
        env = decode(report_frame)
        forged_old = encode(env.message, env.sender, env.seq, env.stamp_ns - 1)
        swarm.hub.put_raw(report_key, forged_old)  # out of order
        attacked = await swarm.run()

    assert attacked.final_distance == pytest.approx(clean.final_distance, abs=1e-9)
    assert [r["trace_distance"] for r in attacked.rounds] == pytest.approx(
        [r["trace_distance"] for r in clean.rounds], abs=1e-9
    )
    rejected = attacked.messages["rejected_by_cause"]
    assert rejected.get("malformed", 0) > 0
    # the replay and the out-of-order copy are stale, counted apart from bad input
    assert attacked.messages["stale"] >= 2 and "stale" not in rejected
    assert attacked.messages["rejected"] == sum(rejected.values())
    assert clean.messages["rejected"] == 0


async def test_the_same_seed_on_ideal_gives_the_same_final_distance():
    first = await run_swarm(**_config(strategy="hybrid", iterations=20, tolerance=0.0, seed=11))
    second = await run_swarm(**_config(strategy="hybrid", iterations=20, tolerance=0.0, seed=11))
    assert first.final_distance == pytest.approx(second.final_distance, abs=1e-9)
    other = await run_swarm(**_config(strategy="hybrid", iterations=20, tolerance=0.0, seed=12))
    assert abs(other.final_distance - first.final_distance) > 1e-6


async def test_the_queryable_answers_with_the_current_state():
    import msgpack

    async with open_swarm(**_config(strategy="cptp", iterations=200, tolerance=0.0)) as swarm:
        await swarm.coordinator.wait_round(2, timeout=20)
        observer = swarm.hub.open_bus(99, role=None)
        replies = await observer.query(keys.state_key(swarm.swarm), timeout=2.0)
        assert len(replies) == 1
        state = msgpack.unpackb(replies[0])
        assert state["round"] >= 2
        assert sorted(state["members"]) == list(range(1, 11))
        rho = np.array([[complex(re, im) for re, im in row] for row in state["rho_swarm"]])
        assert rho.shape == (8, 8)
        assert np.trace(rho).real == pytest.approx(1.0, abs=1e-6)
        assert 0.0 <= state["trace_distance"] <= 1.0
