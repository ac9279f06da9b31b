"""`--json` of the swarm commands: alone on standard output with `-`, never over an existing
file without `-f`, the endpoints of `-c`, stale apart from rejected, and the provenance."""

from __future__ import annotations

import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path

import pytest

from qswarm_net.swarm._result import message_counters

from testkit import free_port, run_qswarm

ROOT = Path(__file__).resolve().parents[2]


def _checkout_commit() -> str | None:
    done = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                          capture_output=True, text=True, check=False)
    return done.stdout.strip() if done.returncode == 0 else None


def _check_provenance(entries: dict, *words: str) -> None:
    assert entries["python"] == platform.python_version()
    assert entries["zenoh"] == metadata.version("eclipse-zenoh")
    assert entries["version"] == metadata.version("qswarm-net")
    assert entries["host"] == platform.node()
    assert entries.get("git_commit") == _checkout_commit()
    for word in words:
        assert word in entries["command"]


def test_json_to_stdout_is_alone_there_and_shows_the_config_files_endpoints(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    zenoh_file = tmp_path / "z.json5"
    zenoh_file.write_text(json.dumps({"mode": "peer", "listen": {"endpoints": [endpoint]},
                                      "scouting": {"multicast": {"enabled": False}}}))
    done = run_qswarm("run", "-c", str(zenoh_file), "--robots", "2", "--iterations", "3",
                      "--quiet", "--json", "-")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)  # nothing but the JSON on standard output
    assert data["schema"] == 14 and len(data["rounds"]) == 4
    assert data["config"]["endpoints"] == [endpoint]
    assert f"on {endpoint}:" in done.stderr and "connect-only" not in done.stderr
    assert "final trace distance" in done.stderr  # the summary went to standard error
    assert data["messages"]["stale"] == 0 and data["messages"]["rejected"] == 0
    _check_provenance(data["provenance"], "run", "--json -", str(zenoh_file))


@pytest.mark.parametrize("command", [["run"], ["coordinator"], ["launch", "--processes", "1"]])
def test_an_existing_json_file_is_refused_without_force(command, tmp_path):
    out = tmp_path / "result.json"
    out.write_text("earlier result\n")
    done = run_qswarm(*command, "--robots", "2", "--iterations", "2", "--json", str(out),
                      "--logs", str(tmp_path / "logs")) if command[0] == "launch" else \
        run_qswarm(*command, "--robots", "2", "--iterations", "2", "--json", str(out))
    assert done.returncode == 2
    assert "json" in done.stderr and "-f/--force" in done.stderr
    assert out.read_text() == "earlier result\n"
    assert not (tmp_path / "logs").exists()  # refused before anything started


def test_force_overwrites_the_json_and_run_record_keeps_the_provenance(tmp_path):
    from qswarm_net.recording import read_metadata

    out = tmp_path / "result.json"
    out.write_text("earlier result\n")
    mcap = tmp_path / "run.mcap"
    done = run_qswarm("run", "--robots", "2", "--iterations", "2", "--quiet", "-f",
                      "--json", str(out), "--record", str(mcap),
                      "-l", f"tcp/127.0.0.1:{free_port()}")
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["schema"] == 14
    assert "final trace distance" in done.stdout  # with a file, the summary stays on stdout
    _check_provenance(read_metadata(mcap)["qswarm"], "run", "--record")


def test_stale_frames_are_counted_apart_from_rejected_input():
    stats = {"sent": 5, "delivered": 4, "rejected": {"stale": 3, "malformed": 1},
             "dropped": {}, "sent_by_family": {}, "delivered_by_family": {}}
    block = message_counters(stats)
    assert block["stale"] == 3
    assert block["rejected"] == 1 and block["rejected_by_cause"] == {"malformed": 1}


def test_every_round_streams_to_the_rounds_file_beside_the_json(tmp_path):
    out = tmp_path / "result.json"
    done = run_qswarm("run", "--robots", "2", "--iterations", "5", "--tolerance", "0",
                      "--quiet", "--json", str(out), "-l", f"tcp/127.0.0.1:{free_port()}")
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    stream = tmp_path / "result.rounds.jsonl"
    assert data["rounds_file"] == str(stream) and data["rounds_run"] == 6
    lines = [json.loads(line) for line in stream.read_text().splitlines()]
    assert lines == data["rounds"]  # a short mission keeps every round in the JSON too
    assert not list(tmp_path.glob(".*.tmp"))
    out.unlink()  # the JSON is gone, its rounds file is not: refused without -f
    refused = run_qswarm("run", "--robots", "2", "--iterations", "2", "--json", str(out))
    assert refused.returncode == 2 and "result.rounds.jsonl exists" in refused.stderr
