"""`qswarm record / info / replay / analyze` as a user runs them: subprocesses with timeouts."""

from __future__ import annotations

import asyncio
import contextlib
import json
import re
import resource
import signal
from collections import Counter

import numpy as np
import pytest

from protocol import (
    Encoding,
    PositionUpdate,
    RobotMode,
    RoundSummary,
    StateReport,
    StatusUpdate,
    decode,
    encode,
    keys,
)
from qswarm_net.recording import McapFile, part_path
from qswarm_net.transport import SessionConfig, open_session

from testkit import (
    Collector,
    free_port,
    qswarm_process_async,
    read_mcap,
    run_qswarm,
    wait_matching,
)

TIMEOUT = 60


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = np.abs(rng.normal(size=n))
    return v / np.linalg.norm(v)


async def read_line(stream, contains: str, timeout: float = TIMEOUT) -> str:
    """The first line of a subprocess stream that contains `contains`."""
    async with asyncio.timeout(timeout):
        while True:
            line = (await stream.readline()).decode()
            if not line:
                raise AssertionError(f"stream ended before a line with {contains!r}")
            if contains in line:
                return line


@contextlib.asynccontextmanager
async def recording_hub(path, swarm: str, *flags: str, **options):
    """A hub on a fresh endpoint, with a coordinator's token (a recorder records a swarm
    that has one), and `qswarm record <path> --connect` to it, subscribed.

    Yields (the recorder's process, robot 1's bus on the hub).
    """
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    command = ("record", str(path), "--connect", endpoint, "--swarm", swarm, *flags)
    async with (
        open_session(SessionConfig(swarm=swarm, listen=(endpoint,))) as hub,
        qswarm_process_async(*command, **options) as proc,
    ):
        hub.open_bus(0, role="coordinator")
        await read_line(proc.stderr, "recording")
        await wait_matching(hub, keys.robot_key(swarm, "quantum", 1), timeout=20.0)
        yield proc, hub.open_bus(1)


@pytest.mark.asyncio
async def test_record_stopped_with_sigint_mid_run_leaves_a_readable_file(tmp_path):
    path = tmp_path / "run.mcap"
    rng = np.random.default_rng(12)
    async with recording_hub(path, "clirec", "--meta", "profile=ideal") as (proc, bus):
        sent = []
        exited = asyncio.ensure_future(proc.wait())
        while not exited.done():  # SIGINT arrives while the robot keeps publishing
            for _ in range(20):
                msg = StateReport(len(sent), Encoding.PLANE_S, unit(rng, 8), 0.0, 0.0, 0.5)
                await bus.publish(msg)
                sent.append(msg)
            if len(sent) == 400:
                proc.send_signal(signal.SIGINT)
            await asyncio.wait([exited], timeout=0.001)
        last = await read_line(proc.stderr, "wrote")
        assert await asyncio.wait_for(exited, TIMEOUT) == 0
    assert path.exists() and not part_path(path).exists()
    records, metadata, _ = read_mcap(path)
    envelopes = [decode(m.data) for _, _, m in records]
    assert 0 < len(records) <= len(sent)
    assert [e.seq for e in envelopes] == list(range(len(records)))  # nothing lost, in order
    assert all(e.message == decode(encode(sent[e.seq], 1, 0, 0)).message for e in envelopes)
    assert f"wrote {len(records)} messages" in last
    assert metadata["qswarm"]["profile"] == "ideal"
    assert metadata["qswarm"]["source"] == "qswarm record"
    assert metadata["qswarm.recorder"]["written"] == str(len(records))


def _limit_file_size() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (32 * 1024, 32 * 1024))


@pytest.mark.asyncio
async def test_record_write_error_is_reported_and_leaves_no_file(tmp_path):
    path = tmp_path / "run.mcap"
    rng = np.random.default_rng(13)
    async with recording_hub(path, "clifull", preexec_fn=_limit_file_size) as (proc, bus):
        exited = asyncio.ensure_future(proc.wait())
        k = 0
        while not exited.done():  # until the recorder gives up on the full "disk"
            for _ in range(50):
                psi = rng.normal(size=8) + 1j * rng.normal(size=8)
                psi /= np.linalg.norm(psi)
                await bus.publish(StateReport(k, Encoding.PLANE_S, psi, 0.0, 0.0, 0.5))
                k += 1
            await asyncio.wait([exited], timeout=0.001)
        error = await read_line(proc.stderr, "error")
        assert await asyncio.wait_for(exited, TIMEOUT) == 2
    assert "cannot write" in error and str(part_path(path)) in error
    assert not path.exists()


def make_file(path, *, lost: set[int]) -> dict:
    """A recording written directly: robot 1 misses the seqs in `lost`; 6 rounds."""
    metadata = {"swarm": "cli", "keys": keys.swarm_pattern("cli"), "seed": "4"}
    file = McapFile(path, metadata=metadata)
    t = 1_700_000_000_000_000_000
    kinds = Counter()
    for seq in range(40):
        t += 1_000_000
        if seq in lost:
            continue
        msg = StatusUpdate(0.5, RobotMode.ACTIVE, 0) if seq % 2 else PositionUpdate(1.0, 1.0, 0.0)
        frame = encode(msg, 1, seq, t)
        file.write(keys.key_for(msg, "cli", 1), msg.KIND, t + 500_000, t, seq, frame)
        kinds[msg.KIND] += 1
    for k in range(6):
        t += 1_000_000
        msg = RoundSummary(k, 0.5 ** k, 1, 0)
        file.write(keys.key_for(msg, "cli", 0), msg.KIND, t + 500_000, t, k, encode(msg, 0, k, t))
        kinds[msg.KIND] += 1
    file.finish()
    return kinds


def test_info_prints_tables_and_json(tmp_path):
    path = tmp_path / "run.mcap"
    kinds = make_file(path, lost=set())
    proc = run_qswarm("info", str(path), "--json", timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["messages"] == sum(kinds.values())
    assert {k["kind"]: k["messages"] for k in info["kinds"]} == kinds
    assert info["metadata"]["qswarm"]["seed"] == "4"
    table = run_qswarm("info", str(path), timeout=TIMEOUT)
    assert table.returncode == 0, table.stderr
    for text in ("qswarm.StatusUpdate", keys.robot_key("cli", "status", 1), "seed", "per channel"):
        assert text in table.stdout


def test_analyze_prints_loss_latency_and_convergence(tmp_path):
    path = tmp_path / "run.mcap"
    make_file(path, lost={3, 4, 17})
    proc = run_qswarm("analyze", str(path), "--json", timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    robot = next(r for r in result["delivery"]["per_sender"] if r["sender"] == 1)
    assert (robot["expected"], robot["lost"]) == (40, 3)
    assert result["latency_wall_ms"]["status"]["p50"] == pytest.approx(0.5)
    assert result["latency_ms"] is None  # the file does not say the time scale
    curve = result["convergence"]["curve"]
    assert [p["trace_distance"] for p in curve] == [0.5 ** k for k in range(6)]
    table = run_qswarm("analyze", str(path), timeout=TIMEOUT)
    assert table.returncode == 0, table.stderr
    for text in ("latency", "convergence", "3 lost"):
        assert text in table.stdout
    assert "time scale unknown" in table.stdout


def test_analyze_says_which_rounds_it_leaves_out_and_all_shows_them(tmp_path):
    path = tmp_path / "run.mcap"
    make_file(path, lost=set())  # rounds 0..5
    few = run_qswarm("analyze", str(path), "--rounds", "3", timeout=TIMEOUT)
    assert few.returncode == 0, few.stderr
    assert "3 of 6 rounds not shown: 1, 3-4; --all to show every row" in few.stdout
    every = run_qswarm("analyze", str(path), "--rounds", "3", "--all", timeout=TIMEOUT)
    assert every.returncode == 0, every.stderr
    assert "not shown" not in every.stdout
    rows = re.findall(r"^│\s+(\d+) │\s+[0-9.]+ │\s+\d\.\d{6} │", every.stdout, re.M)
    assert rows == [str(k) for k in range(6)]


@pytest.mark.asyncio
async def test_replay_process_loops_the_recording_in_order(tmp_path):
    swarm = "cli"
    path = tmp_path / "run.mcap"
    make_file(path, lost=set())
    recorded = [(c.topic, m.data) for _, c, m in read_mcap(path).records]
    endpoint = f"tcp/127.0.0.1:{free_port()}"

    def whole_pass(calls: list) -> bool:
        got = [(key, payload) for key, payload, _ in calls]
        n = len(recorded)
        return len(got) >= n and any(got[i:i + n] == recorded for i in range(len(got) - n + 1))

    command = ("replay", str(path), "--connect", endpoint, "--swarm", swarm,
               "--rate", "50", "--loop", "--delay", "0")
    async with open_session(SessionConfig(swarm=swarm, listen=(endpoint,))) as sink:
        inbox = Collector()
        sink.add_receiver(keys.swarm_pattern(swarm), inbox)
        async with qswarm_process_async(*command) as proc:
            await inbox.wait_until(lambda _: whole_pass(inbox.calls), TIMEOUT)  # a whole pass
            proc.send_signal(signal.SIGINT)
            last = await read_line(proc.stderr, "published")
            assert await asyncio.wait_for(proc.wait(), TIMEOUT) == 0
    assert "passes" in last


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["record", "x.mcap", "--duration", "-1", "--listen", "tcp/127.0.0.1:1"], "duration"),
        (["record", "x.mcap", "--keys", "a//b", "--listen", "tcp/127.0.0.1:1"], "keys"),
        (["record", "x.mcap", "--meta", "novalue", "--listen", "tcp/127.0.0.1:1"], "meta"),
        (["replay", "x.mcap", "--rate", "0"], "rate"),
        (["info", "x.mcap", "--channels", "-1"], "channels"),
        (["analyze", "x.mcap", "--rounds", "-2"], "rounds"),
    ],
)
def test_a_bad_argument_names_the_field(tmp_path, args, field):
    proc = run_qswarm(*args, cwd=tmp_path, timeout=TIMEOUT)
    assert proc.returncode == 2
    assert f"error: {field}:" in proc.stderr


def test_record_into_a_missing_folder_fails_clearly(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    target = tmp_path / "missing" / "run.mcap"
    proc = run_qswarm("record", str(target), "--listen", endpoint, "--duration", "5",
                      timeout=TIMEOUT)
    assert proc.returncode == 2
    assert "cannot record" in proc.stderr and str(target) in proc.stderr
    assert not (tmp_path / "missing").exists()
