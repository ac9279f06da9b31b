"""`qswarm run` as a user runs it: a subprocess, its JSON, and Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess

from testkit import free_port, qswarm_process, run_qswarm

TIMEOUT = 90


def _listen() -> list[str]:
    return ["--listen", f"tcp/127.0.0.1:{free_port()}"]


def test_run_writes_the_documented_json_schema(tmp_path):
    out = tmp_path / "run.json"
    proc = run_qswarm("run", "--robots", "5", "--iterations", "8", "--strategy", "cptp",
                      "--quiet", "--json", str(out), *_listen(), timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert (data["robots"], data["link"], data["strategy"], data["seed"]) == (5, "ideal", "cptp", 0)
    assert len(data["rounds"]) == 9
    for record in data["rounds"]:
        assert {"round", "trace_distance", "reports", "missing"} <= set(record)
    rho = data["final"]["rho_swarm"]
    assert len(rho) == 8 and all(len(row) == 8 and all(len(z) == 2 for z in row) for row in rho)
    assert abs(sum(rho[i][i][0] for i in range(8)) - 1.0) < 1e-6
    assert data["final"]["trace_distance"] == data["rounds"][-1]["trace_distance"]
    messages = data["messages"]
    assert {"sent", "delivered", "rejected", "dropped"} <= set(messages)
    assert messages["sent"] > 0 and messages["delivered"] >= messages["sent"] * 0.5
    for family, pct in data["latency_ms"].items():
        assert set(pct) == {"p50", "p90", "p99"}, family
        assert 0 <= pct["p50"] <= pct["p90"] <= pct["p99"]
    assert "final trace distance" in proc.stdout  # the summary table
    assert data["schema"] == 14
    refused = data["rejected_input"]
    assert set(refused) == {"bus", "coordinator", "robots", "total"}
    assert {"future_stamp", "expired_stamp", "sender_mismatch", "malformed"} <= set(
        refused["bus"])
    assert "stale" not in refused["bus"] and messages["stale"] >= 0  # reordering: not refused
    assert {"round_out_of_window", "not_coordinator", "foreign_mission"} <= set(refused["robots"])
    assert {"stale", "duplicate"} <= set(refused["coordinator"])
    assert "unadmitted" not in refused["coordinator"]  # not bad input: `membership`
    assert data["membership"] == {"unadmitted": 0, "equivocations": 0, "revoked": 0}
    assert refused["total"] == 0
    assert "rejected input: 0" in proc.stdout


def test_a_bad_argument_names_the_field_and_the_allowed_values():
    proc = run_qswarm("run", "--strategy", "fastest", timeout=TIMEOUT)
    assert proc.returncode == 2
    assert "strategy" in proc.stderr and "hybrid" in proc.stderr and "pure-cptp" in proc.stderr
    proc = run_qswarm("run", "--link", "carrier-pigeon", timeout=TIMEOUT)
    assert proc.returncode == 2
    assert "carrier-pigeon" in proc.stderr and "zigbee" in proc.stderr


async def _wait_for_round(endpoint: str, swarm: str, k: int, timeout: float) -> None:
    """Ask the running swarm's coordinator over Zenoh until it has finished round k."""
    import asyncio

    import msgpack

    from protocol import keys
    from qswarm_net.transport import SessionConfig, open_session

    config = SessionConfig(swarm=swarm, mode="client", connect=(endpoint,))
    async with open_session(config) as session:
        observer = session.open_bus(999, role=None)
        async with asyncio.timeout(timeout):
            while True:
                for reply in await observer.query(keys.state_key(swarm), timeout=1.0):
                    if msgpack.unpackb(reply)["round"] >= k:
                        return


def test_sigint_stops_the_run_cleanly_with_a_summary(tmp_path):
    import asyncio

    out = tmp_path / "partial.json"
    listen = _listen()
    with qswarm_process("run", "--robots", "5", "--iterations", "100000", "--tolerance", "0",
                        "--quiet", "--json", str(out), "--swarm", "sigint", *listen,
                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                        env={**os.environ, "PYTHONUNBUFFERED": "1"}) as proc:
        banner = proc.stderr.readline()  # printed once the swarm is up
        assert "swarm" in banner, banner
        asyncio.run(_wait_for_round(listen[1], "sigint", 2, timeout=30))
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    assert "final trace distance" in stdout
    data = json.loads(out.read_text())
    assert data["rounds"], "the rounds run before the interrupt are kept"
    assert "Traceback" not in stderr


BAD_NUMBERS = [
    (["--time-scale", "1e6"], "--time-scale", "<= 10000"),
    (["--time-scale", "1e-300"], "--time-scale", ">= 0.001"),
    (["--robots", "20000"], "--robots", "broadcast MixingUpdate carries (16384)"),
    (["--robots", "1000000000", "--per-robot"], "--robots", "without gateways addresses (65535)"),
    (["--link", "{tmp}/latin1.toml"], "link", "not UTF-8"),
    (["--link", "{tmp}/duty.toml"], "duty_cycle", ">= 0.001"),
    (["--link", "{tmp}/empty.toml"], "base", "describes no link"),
]


def test_bad_numbers_are_refused_in_one_line_naming_the_field_and_range(tmp_path, capsys):
    from qswarm_net.cli import main

    (tmp_path / "latin1.toml").write_bytes(b'base = "wifi"\nname = "caf\xe9"\n')
    (tmp_path / "duty.toml").write_text('base = "lora"\nduty_cycle = 1e-300\n')
    (tmp_path / "empty.toml").write_text("")
    for args, field, allowed in BAD_NUMBERS:
        argv = ["run", "--quiet", *(a.format(tmp=tmp_path) for a in args)]
        assert main(argv) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"error: {field}: " in err[0] and allowed in err[0], (args, err)


def test_help_states_the_allowed_ranges():
    proc = run_qswarm("run", "--help", timeout=TIMEOUT)
    text = " ".join(proc.stdout.split())
    assert ">= 0.001 and <= 10000" in text and "up to 16384 with broadcast" in text
    assert ">= 1 and <= 4294963199" in text and "65535 with per-robot" in text
