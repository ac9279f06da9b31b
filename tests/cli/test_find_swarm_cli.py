"""Finding a swarm and joining it late, as a user does: `QSWARM_CONNECT` and `QSWARM_SWARM`
instead of flags, a recorder started before or during a run, an observer of the wrong swarm.

Every process is a real `qswarm` subprocess with a timeout, on a port of its own (never
7447, which may be taken), stopped by its pid.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import zenoh

from protocol import MissionComplete, MissionStart, RoundSummary, decode, keys

from testkit import TIMEOUT, Collector, free_port, qswarm_process, run_qswarm


def swarm_env(endpoint: str, swarm: str) -> dict[str, str]:
    """This process's environment with the swarm named by the variables alone."""
    return {**os.environ, "QSWARM_CONNECT": endpoint, "QSWARM_SWARM": swarm}


def mcap_messages(path: Path) -> tuple[list, dict[str, dict[str, str]]]:
    """(topic, decoded envelope, data) of every message, and the metadata records, read
    with the mcap library alone."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        messages = [(channel.topic, decode(message.data), message.data)
                    for _, channel, message in reader.iter_messages(log_time_order=False)]
    return messages, metadata


def of_kind(messages: list, kind: type) -> list:
    return [(topic, env, data) for topic, env, data in messages if isinstance(env.message, kind)]


def test_the_readme_recipe_records_the_whole_mission_with_no_flags(tmp_path):
    """terminal 1: `qswarm run --pace ...`; terminal 2, started first: `qswarm record
    mission.mcap --until-complete`; the endpoint given once, in QSWARM_CONNECT."""
    env = swarm_env(f"tcp/127.0.0.1:{free_port()}", "recipe")
    with qswarm_process("record", "mission.mcap", "--until-complete", "--connect-timeout",
                        "60", cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE) as recorder:
        # paced (0.1 s a round) for the recorder's retries to find it early in the mission
        run = run_qswarm("run", "--pace", "--time-scale", "10", "--iterations", "30",
                         "--tolerance", "0", "--quiet", "--json", "run.json", cwd=tmp_path,
                         env=env, timeout=TIMEOUT)
        assert run.returncode == 0, run.stderr
        assert recorder.wait(timeout=TIMEOUT) == 0, recorder.stderr.read()
    messages, metadata = mcap_messages(tmp_path / "mission.mcap")
    starts = of_kind(messages, MissionStart)
    assert len(starts) == 1 and starts[0][0] == keys.global_key("recipe")
    assert len(of_kind(messages, MissionComplete)) >= 1
    result = json.loads((tmp_path / "run.json").read_text())
    rounds = sorted(env.message.round for _, env, _ in of_kind(messages, RoundSummary))
    last = result["rounds"][-1]["round"]
    assert rounds == list(range(rounds[0], last + 1))  # every round from when it connected
    mission = metadata["mission"]
    assert json.loads(mission["mission"])["swarm"] == "recipe"
    assert mission["mission_id"] == str(starts[0][1].message.mission_id)
    assert metadata["qswarm"]["source"] == "qswarm record"
    # and its analysis knows the link and time scale from the mission: nothing lost on ideal
    analysis = run_qswarm("analyze", str(tmp_path / "mission.mcap"), "--json", timeout=TIMEOUT)
    assert analysis.returncode == 0, analysis.stderr
    report = json.loads(analysis.stdout)
    assert (report["link"], report["time_scale"]) == ("ideal", 10.0)
    assert report["delivery"]["lost"] == 0 and report["delivery"]["loss_from"] == "ideal link"


def test_recorders_started_before_and_during_a_run_both_hold_its_mission_start(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = swarm_env(endpoint, "late")
    seen = Collector(lambda sample: decode(sample.payload.to_bytes()).message)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with qswarm_process("record", "early.mcap", "--until-complete", "--connect-timeout", "60",
                        cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE) as early, \
         qswarm_process("run", "--pace", "--time-scale", "10", "--iterations", "80",
                        "--tolerance", "0", "--quiet", "--json", "run.json", cwd=tmp_path,
                        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as run:
        assert "recording" in early.stderr.readline()
        assert "on " + endpoint in run.stderr.readline()  # the swarm is up
        session = zenoh.open(conf)
        try:
            session.declare_subscriber(keys.family_pattern("late", "quantum"), seen)
            # mid-run: some rounds are summed up already
            seen.block_until(lambda items: any(isinstance(m, RoundSummary) and m.round >= 3
                                               for m in items), timeout=TIMEOUT)
        finally:
            session.close()
        late = run_qswarm("record", "late.mcap", "--until-complete", cwd=tmp_path, env=env,
                          timeout=TIMEOUT)
        assert late.returncode == 0, late.stderr
        assert run.wait(timeout=TIMEOUT) == 0
        assert early.wait(timeout=TIMEOUT) == 0
    early_messages, _ = mcap_messages(tmp_path / "early.mcap")
    late_messages, late_meta = mcap_messages(tmp_path / "late.mcap")
    (first,) = of_kind(early_messages, MissionStart)
    (fetched,) = of_kind(late_messages, MissionStart)
    assert fetched == first  # the very frame, on its key: sender, seq, stamp, bytes
    assert of_kind(late_messages, MissionComplete)
    result = json.loads((tmp_path / "run.json").read_text())
    late_rounds = {env.message.round for _, env, _ in of_kind(late_messages, RoundSummary)}
    assert 0 not in late_rounds  # it joined during the run, and stayed to the end
    assert result["rounds"][-1]["round"] in late_rounds
    assert json.loads(late_meta["mission"]["mission"])["iterations"] == 80
    # the late recorder's question reached the coordinator alone: no robot saw a repeat
    rejected = result["rejected_input"]
    assert rejected["total"] == 0, rejected  # nothing stale, before_start, duplicate, ...


def test_state_finds_a_swarm_named_only_by_the_environment_and_an_observer_of_another_exits_3(
        tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = swarm_env(endpoint, "envswarm")
    with qswarm_process("run", "--iterations", "1000000", "--tolerance", "0", "--quiet",
                        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as run:
        assert endpoint in run.stderr.readline()  # it listens where the variable says
        state = run_qswarm("state", "--json", env=env, timeout=TIMEOUT)
        assert state.returncode == 0, state.stderr
        assert json.loads(state.stdout)["mission_id"] == 1
        # a flag beats the variable: swarm `default` has no coordinator there
        for verb in (["state"], ["nodes"], ["echo", "status"], ["hz", "quantum"],
                     ["record", str(tmp_path / "never.mcap")]):
            other = run_qswarm(*verb, "--swarm", "default", "--connect-timeout", "0.5",
                               env=env, timeout=TIMEOUT)
            assert other.returncode == 3, (verb, other.stderr)
            line = other.stderr.strip().splitlines()[-1]
            assert f"no coordinator of swarm 'default' at {endpoint}" in line, line
            assert "swarms seen there: envswarm" in line, line
        # the variable beats the default endpoint: nobody listens on 7447 for this swarm
        nodes = run_qswarm("nodes", "--json", env=env, timeout=TIMEOUT)
        assert nodes.returncode == 0, nodes.stderr
        assert {"role": "coordinator", "id": 0} in [json.loads(line) for line in
                                                    nodes.stdout.splitlines()]
    assert list(tmp_path.iterdir()) == []  # the recorder of no swarm left no file
