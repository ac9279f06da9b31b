"""`analyze` on recordings whose loss, latency and convergence are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from protocol import (
    MissionComplete,
    MissionStart,
    PositionUpdate,
    RobotMode,
    RoundSummary,
    StatusUpdate,
    decode,
    encode,
    keys,
)
from qswarm_net.recording import McapFile, analyze

SWARM = "ana"
T0 = 1_700_000_000_000_000_000


class Builder:
    """Frames in arrival order, with the latency each one is given."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.rows: list[tuple[str, int, int, int, int, bytes]] = []
        self.latency_ns: dict[str, list[int]] = {}
        self.t = T0

    def add(self, msg, sender: int, seq: int) -> None:
        self.t += 1_000_000
        family = msg.FAMILY.value
        lat = int(self.rng.exponential(2_000_000)) + 100_000
        self.latency_ns.setdefault(family, []).append(lat)
        frame = encode(msg, sender, seq, self.t)
        key = keys.key_for(msg, SWARM, sender)
        self.rows.append((key, msg.KIND, self.t + lat, self.t, seq, frame))

    def write(self, path, metadata: dict[str, str]) -> None:
        file = McapFile(path, metadata=metadata)
        for key, kind, log_time, stamp, seq, frame in self.rows:
            file.write(key, kind, log_time, stamp, seq, frame)
        file.finish({"received": str(len(self.rows))})


@pytest.fixture
def recording(tmp_path):
    rng = np.random.default_rng(21)
    b = Builder(rng)
    b.add(MissionStart(4, 1.0, 1.0), 0, 0)
    lost_1 = {10, 11, 30}
    for seq in range(50):  # robot 1: status and position alternate on two keys, one sequence
        if seq not in lost_1:
            msg = (StatusUpdate(0.9, RobotMode.ACTIVE, 0) if seq % 2
                   else PositionUpdate(1.0, 2.0, 0.0))
            b.add(msg, 1, seq)
    for seq in range(30):  # robot 2: status, seq 5 repeated twice at the end
        b.add(StatusUpdate(0.8, RobotMode.ACTIVE, 0), 2, seq)
    b.add(StatusUpdate(0.8, RobotMode.ACTIVE, 0), 2, 5)
    b.add(StatusUpdate(0.8, RobotMode.ACTIVE, 0), 2, 5)
    order_3 = list(range(100, 120))
    order_3[5], order_3[6] = order_3[6], order_3[5]  # robot 3 joined late; two frames swapped
    for seq in order_3:
        b.add(PositionUpdate(3.0, 3.0, 0.0), 3, seq)
    distances = [0.5 ** k for k in range(10)]
    for k, d in enumerate(distances):  # the coordinator's rounds; round 3 announced twice
        b.add(RoundSummary(k, d, 3, k % 2), 0, 1 + k + (k > 3))
        if k == 3:
            b.add(RoundSummary(3, 0.99, 0, 3), 0, 5)
    b.add(MissionComplete(4, True), 0, 12)
    path = tmp_path / "run.mcap"
    b.write(path, {"swarm": SWARM, "keys": keys.swarm_pattern(SWARM), "time_scale": "10"})
    return path, b, {"lost_1": lost_1, "distances": distances}


def test_loss_is_counted_per_sender_across_its_keys(recording):
    path, _, known = recording
    d = analyze(path)["delivery"]
    per = {r["sender"]: r for r in d["per_sender"]}
    assert per[1]["expected"] == 50 and per[1]["lost"] == len(known["lost_1"])
    assert per[1]["delivery_ratio"] == pytest.approx((50 - len(known["lost_1"])) / 50)
    assert per[2]["lost"] == 0 and per[2]["duplicates"] == 2 and per[2]["messages"] == 32
    assert (per[3]["first_seq"], per[3]["last_seq"], per[3]["lost"]) == (100, 119, 0)
    assert per[0]["expected"] == 13 and per[0]["lost"] == 0
    assert d["lost"] == len(known["lost_1"])
    assert d["duplicates"] == 2
    assert d["expected"] == 50 + 30 + 20 + 13
    assert d["received"] == d["expected"] - d["lost"]


def test_out_of_order_and_repeated_frames_per_key(recording):
    path, b, _ = recording
    per_key = {k["topic"]: k for k in analyze(path)["keys"]}
    assert per_key[keys.robot_key(SWARM, "status", 2)]["out_of_order"] == 2
    assert per_key[keys.robot_key(SWARM, "localization", 3)]["out_of_order"] == 1
    assert per_key[keys.robot_key(SWARM, "status", 1)]["out_of_order"] == 0
    assert per_key[keys.robot_key(SWARM, "status", 1)]["senders"] == 1
    assert sum(k["messages"] for k in per_key.values()) == len(b.rows)


def test_latency_percentiles_per_family_modelled_and_wall(recording):
    path, b, _ = recording
    result = analyze(path)
    assert result["time_scale"] == 10
    assert set(result["latency_wall_ms"]) == set(b.latency_ns)
    for family, lat in b.latency_ns.items():
        ms = np.asarray(lat) / 1e6
        row = result["latency_wall_ms"][family]
        assert row["count"] == ms.size
        for q in (50, 90, 99):
            assert row[f"p{q}"] == pytest.approx(np.percentile(ms, q))
        assert row["max"] == pytest.approx(ms.max())
        modelled = result["latency_ms"][family]  # modelled ms, as `qswarm run` reports
        assert modelled["p50"] == pytest.approx(10 * np.percentile(ms, 50))


def _gappy(tmp_path, metadata: dict[str, str], name: str = "gaps.mcap"):
    """Robot 1 numbers 20 frames and the recording lacks seqs 4, 5 and 9; robot 2's 10
    frames are all there."""
    b = Builder(np.random.default_rng(5))
    for seq in range(20):
        if seq not in (4, 5, 9):
            b.add(StatusUpdate(0.5, RobotMode.ACTIVE, 0), 1, seq)
    for seq in range(10):
        b.add(StatusUpdate(0.5, RobotMode.ACTIVE, 0), 2, seq)
    path = tmp_path / name
    b.write(path, {"swarm": SWARM, "keys": keys.swarm_pattern(SWARM), **metadata})
    return path


def test_gaps_of_an_ideal_run_are_not_link_loss(tmp_path):
    result = analyze(_gappy(tmp_path, {"profile": "ideal", "time_scale": "1.0"}))
    d = result["delivery"]
    assert (d["gaps"], d["lost"], d["not_sent"], d["loss_from"]) == (3, 0, 3, "ideal link")
    per = {r["sender"]: r for r in d["per_sender"]}
    assert (per[1]["lost"], per[1]["not_sent"], per[1]["delivery_ratio"]) == (0, 3, 1.0)
    assert d["received"] + d["lost"] + d["not_sent"] == d["expected"]


def test_recorded_drop_reasons_say_which_gaps_the_link_lost(tmp_path):
    from qswarm_net.recording import LINK_DROPS_METADATA_NAME

    path = _gappy(tmp_path, {"profile": "zigbee"})
    # rewrite with the drop reasons: robot 1's transmitter dropped 2 (a receiver's `loss`
    # never shows in a recording and does not count)
    b = McapFile(tmp_path / "drops.mcap", metadata={"swarm": SWARM, "profile": "zigbee"})
    from qswarm_net.recording import iter_frames

    for f in iter_frames(path):
        b.write(f.topic, f.kind, f.log_time, f.publish_time, f.sequence, f.data)
    b.finish({}, extra={LINK_DROPS_METADATA_NAME: {
        "1": '{"collision": 1, "channel_busy": 1, "loss": 7}', "2": '{"loss": 3}'}})
    d = analyze(tmp_path / "drops.mcap")["delivery"]
    assert (d["gaps"], d["lost"], d["not_sent"], d["loss_from"]) == (3, 2, 1, "drop reasons")
    without = analyze(path)
    assert without["delivery"]["lost"] == 3  # a lossy link, no reasons: every gap
    assert any("every sequence gap counts as lost" in n for n in without["notes"])


def test_an_unknown_time_scale_is_said_and_wall_ms_shown(tmp_path):
    result = analyze(_gappy(tmp_path, {}))
    assert result["time_scale"] is None and result["latency_ms"] is None
    assert result["latency_wall_ms"]["status"]["count"] == 27
    assert any("time scale unknown" in note for note in result["notes"])


def test_the_time_scale_comes_from_the_mission(tmp_path):
    result = analyze(_gappy(tmp_path, {"mission": '{"link": "wifi", "time_scale": 4}'}))
    assert result["time_scale"] == 4 and result["link"] == "wifi"
    wall, modelled = result["latency_wall_ms"]["status"], result["latency_ms"]["status"]
    assert modelled["p90"] == pytest.approx(4 * wall["p90"])


def test_convergence_curve_and_mission(recording):
    path, b, known = recording
    result = analyze(path)
    conv = result["convergence"]
    assert conv["rounds"] == len(known["distances"])
    assert [p["trace_distance"] for p in conv["curve"]] == known["distances"]
    assert [p["missing"] for p in conv["curve"]] == [k % 2 for k in range(10)]
    assert conv["final_trace_distance"] == known["distances"][-1]
    start = min(row[2] for row in b.rows)
    first_of_round = {}
    for _key, kind, log_time, _stamp, _seq, frame in b.rows:
        if kind == RoundSummary.KIND:
            first_of_round.setdefault(decode(frame).message.round, log_time)
    assert [p["t_s"] for p in conv["curve"]] == pytest.approx(
        [(first_of_round[k] - start) / 1e9 for k in range(10)])
    assert [e["event"] for e in result["mission"]] == ["start", "complete"]
    assert result["mission"][1]["success"] is True
    assert result["recorder"] == {"received": str(len(b.rows))}


def test_a_key_filter_is_noted(tmp_path):
    b = Builder(np.random.default_rng(2))
    b.add(StatusUpdate(0.5, RobotMode.IDLE, 0), 1, 0)
    b.add(StatusUpdate(0.5, RobotMode.IDLE, 0), 1, 2)
    path = tmp_path / "status.mcap"
    b.write(path, {"swarm": SWARM, "keys": keys.family_pattern(SWARM, "status")})
    result = analyze(path)
    assert result["delivery"]["lost"] == 1
    assert any("recorded with keys" in note for note in result["notes"])
    assert result["latency_ms"] is None  # no run description: the time scale is unknown


def test_an_empty_recording(tmp_path):
    path = tmp_path / "empty.mcap"
    McapFile(path, metadata={}).finish()
    result = analyze(path)
    assert result["messages"] == 0
    assert result["delivery"]["expected"] == 0 and result["delivery"]["delivery_ratio"] is None
    assert result["convergence"]["rounds"] == 0
