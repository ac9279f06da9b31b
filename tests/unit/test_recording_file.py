"""The MCAP file layout, reading, summaries, and what a crash or a write error leaves."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from collections import Counter

import numpy as np
import pytest

from protocol import (
    Encoding,
    MissionStart,
    PositionUpdate,
    RobotMode,
    StateReport,
    StatusUpdate,
    decode,
    encode,
    keys,
)
from qswarm_net.errors import RecordingError
from qswarm_net.recording import (
    McapFile,
    export_json,
    message_to_json,
    part_path,
    read_metadata,
    read_recording,
    summarize,
)

from testkit import read_mcap

SWARM = "unit"
T0 = 1_700_000_000_000_000_000


def traffic(n: int, seed: int = 5) -> list[tuple[str, int, int, bytes]]:
    """n frames from robots 1..3 and the coordinator: (key, kind, log_time, frame)."""
    rng = np.random.default_rng(seed)
    seqs = Counter()
    out = []
    for i in range(n):
        sender = int(rng.integers(0, 4))
        if sender == 0:
            msg = MissionStart(7, 1.0, 2.0)
        else:
            psi = np.abs(rng.normal(size=8))
            psi /= np.linalg.norm(psi)
            msg = (StatusUpdate(float(rng.uniform()), RobotMode.ACTIVE, 0),
                   PositionUpdate(float(rng.normal()), float(rng.normal()), 0.1),
                   StateReport(i, Encoding.PLANE_S, psi, 0.0, 1.0, 0.5))[i % 3]
        stamp = T0 + i * 1_000_000
        frame = encode(msg, sender, seqs[sender], stamp)
        seqs[sender] += 1
        out.append((keys.key_for(msg, SWARM, sender), msg.KIND, stamp + 250_000, frame))
    return out


def write(path, frames, **kw) -> McapFile:
    file = McapFile(path, metadata={"profile": "wifi", "seed": "5"}, **kw)
    for key, kind, log_time, frame in frames:
        env = decode(frame)
        file.write(key, kind, log_time, env.stamp_ns, env.seq, frame)
    return file


def test_layout_channels_schemas_encodings_and_times(tmp_path):
    frames = traffic(200)
    path = tmp_path / "run.mcap"
    file = write(path, frames)
    assert part_path(path).exists() and not path.exists()
    assert file.finish({"written": str(len(frames))}) == path
    assert path.exists() and not part_path(path).exists()

    got, metadata, summary = read_mcap(path)
    assert len(got) == len(frames)
    for (schema, channel, message), (key, kind, log_time, frame) in zip(got, frames, strict=True):
        env = decode(frame)
        assert channel.topic == key
        assert channel.message_encoding == "msgpack"
        assert schema.encoding == "jsonschema"
        assert schema.name == f"qswarm.{type(env.message).__name__}"
        assert json.loads(schema.data)["x-qswarm"]["kind"] == kind
        assert message.data == frame
        times = (message.log_time, message.publish_time, message.sequence)
        assert times == (log_time, env.stamp_ns, env.seq)
    assert summary.statistics.message_count == len(frames)
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert metadata["qswarm"] == {"profile": "wifi", "seed": "5"}
    assert metadata["qswarm.recorder"] == {"written": "200"}


def test_read_recording_and_summarize_match_what_was_written(tmp_path):
    frames = traffic(300, seed=8)
    path = tmp_path / "run.mcap"
    write(path, frames).finish()
    msgs = list(read_recording(path))
    assert [m.data for m in msgs] == [f[3] for f in frames]
    assert all(m.envelope == decode(m.data) for m in msgs)

    summary = summarize(path)
    assert summary["complete"] is True
    assert summary["messages"] == len(frames)
    assert summary["bytes"] == sum(len(f[3]) for f in frames)
    assert summary["start_ns"] == frames[0][2] and summary["end_ns"] == frames[-1][2]
    assert summary["duration_s"] == pytest.approx((frames[-1][2] - frames[0][2]) / 1e9)
    per_channel = Counter((f[0], f[1]) for f in frames)
    assert {(c["topic"], c["kind"]): c["messages"] for c in summary["channels"]} == per_channel
    per_kind = Counter(f[1] for f in frames)
    assert {k["kind"]: k["messages"] for k in summary["kinds"]} == per_kind
    bytes_per_kind = Counter()
    for f in frames:
        bytes_per_kind[f[1]] += len(f[3])
    assert {k["kind"]: k["bytes"] for k in summary["kinds"]} == bytes_per_kind
    assert summary["metadata"]["qswarm"]["profile"] == "wifi"


def test_keys_filter_reads_only_matching_topics(tmp_path):
    frames = traffic(120)
    path = tmp_path / "run.mcap"
    write(path, frames).finish()
    status = list(read_recording(path, keys=keys.family_pattern(SWARM, "status")))
    assert [m.data for m in status] == [f[3] for f in frames if "/status/" in f[0]]


@pytest.fixture
def files():
    """McapFile objects a test leaves unfinished, closed at the end (as a crash would)."""
    opened: list[McapFile] = []
    yield opened
    for file in opened:
        file.abort()


def test_a_crash_loses_at_most_the_chunk_in_progress(tmp_path, files):
    frames = traffic(90)
    path = tmp_path / "run.mcap"
    file = write(path, frames[:40])
    files.append(file)
    file.flush()  # what the recorder's timer does: chunk 1 closed and on disk
    size_after_one = part_path(path).stat().st_size
    for key, kind, log_time, frame in frames[40:70]:
        env = decode(frame)
        file.write(key, kind, log_time, env.stamp_ns, env.seq, frame)
    file.flush()  # chunk 2 closed
    size_after_two = part_path(path).stat().st_size
    for key, kind, log_time, frame in frames[70:]:
        env = decode(frame)
        file.write(key, kind, log_time, env.stamp_ns, env.seq, frame)  # chunk 3 in memory only
    crash = tmp_path / "crash.mcap.part"
    shutil.copyfile(part_path(path), crash)  # the disk as a killed process leaves it
    assert crash.stat().st_size == size_after_two
    assert [m.data for m in read_recording(crash)] == [f[3] for f in frames[:70]]
    s = summarize(crash)
    assert s["complete"] is False and s["messages"] == 70
    assert read_metadata(crash)["qswarm"]["seed"] == "5"

    cut = tmp_path / "cut.mcap.part"  # killed in the middle of writing chunk 2
    cut.write_bytes(crash.read_bytes()[: (size_after_one + size_after_two) // 2])
    assert [m.data for m in read_recording(cut)] == [f[3] for f in frames[:40]]


def test_existing_file_is_not_overwritten_unless_asked(tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(RecordingError, match="exists"):
        McapFile(path, metadata={})
    assert path.read_bytes() == b"precious"
    write(path, traffic(5), overwrite=True).finish()
    assert summarize(path)["messages"] == 5


def test_a_crashed_recordings_part_file_is_not_deleted_by_a_rerun(tmp_path):
    path = tmp_path / "run.mcap"
    part = part_path(path)
    crashed = write(path, traffic(5))  # never finished: what a crash leaves
    crashed.abort()
    left = part.read_bytes()
    with pytest.raises(RecordingError, match="did not finish"):
        McapFile(path, metadata={})
    assert part.read_bytes() == left and not path.exists()
    write(path, traffic(3), overwrite=True).finish()
    assert summarize(path)["messages"] == 3


@pytest.mark.parametrize("where", ["missing_folder", "parent_is_a_file", "a_folder"])
def test_unwritable_path_raises_recording_error_and_leaves_nothing(tmp_path, where):
    if where == "missing_folder":
        path = tmp_path / "no" / "such" / "run.mcap"
    elif where == "parent_is_a_file":
        (tmp_path / "file").write_text("x")
        path = tmp_path / "file" / "run.mcap"
    else:
        path = tmp_path / "run.mcap"
        path.mkdir()
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(RecordingError) as info:
        McapFile(path, metadata={})
    assert str(path) in str(info.value)
    assert sorted(tmp_path.rglob("*")) == before


def test_reading_something_that_is_not_a_recording(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        summarize(junk)
    with pytest.raises(RecordingError, match="cannot open"):
        read_recording(tmp_path / "absent.mcap")


WRITE_FAILS = textwrap.dedent("""
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # exceed the limit -> EFBIG, not a kill
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
    import numpy as np
    from protocol import StateReport, Encoding, encode, decode
    from qswarm_net.errors import RecordingError
    from qswarm_net.recording import McapFile
    rng = np.random.default_rng(3)
    file = McapFile(sys.argv[1], metadata={}, chunk_size=4096)
    try:
        for i in range(100_000):
            psi = rng.normal(size=8) + 1j * rng.normal(size=8)
            msg = StateReport(i, Encoding.PLANE_S, psi / np.linalg.norm(psi), 0.0, 0.0, 0.5)
            file.write("qswarm/w/quantum/1", 70, i, i, i, encode(msg, 1, i, i))
        file.finish()
    except RecordingError as err:
        print("RecordingError:", err)
        sys.exit(3)
""")


def test_a_write_error_mid_recording_is_a_recording_error(tmp_path):
    path = tmp_path / "big.mcap"
    proc = subprocess.run([sys.executable, "-c", WRITE_FAILS, str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3, proc.stderr
    assert "RecordingError: cannot write" in proc.stdout
    assert str(part_path(path)) in proc.stdout
    assert not path.exists()


def test_json_copy_for_viewers_that_read_json(tmp_path):
    frames = traffic(60, seed=3)
    path = tmp_path / "run.mcap"
    write(path, frames).finish({"written": "60"})
    out = tmp_path / "run.json.mcap"
    assert export_json(path, out) == len(frames)
    got, metadata, _ = read_mcap(out)
    assert len(got) == len(frames)
    for (schema, channel, message), (key, _kind, log_time, frame) in zip(got, frames, strict=True):
        env = decode(frame)
        assert (channel.topic, channel.message_encoding) == (key, "json")
        name = f"qswarm.{type(env.message).__name__}"
        assert (schema.name, schema.encoding) == (name, "jsonschema")
        assert json.loads(message.data) == message_to_json(env.message)
        times = (message.log_time, message.publish_time, message.sequence)
        assert times == (log_time, env.stamp_ns, env.seq)
    assert metadata["qswarm"]["profile"] == "wifi"
    assert metadata["qswarm.recorder"] == {"written": "60"}
    assert not part_path(out).exists()
