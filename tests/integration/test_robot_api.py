"""A user's own robot in the swarm, through the public robot API: in one process (the test
toolkit and `qswarm run`), over processes (`qswarm launch`), and when its code fails."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from qswarm_net.robots import Robot
from qswarm_net.testing import SwarmHandle, free_endpoint

from testkit import run_qswarm

ROUNDS = 20
MISSION = ["--robots", "5", "--strategy", "cptp", "--iterations", str(ROUNDS), "--tolerance",
           "0", "--seed", "2", "--quiet", "--json", "-"]


class Stubborn(Robot):
    """Never moves its state toward the target."""

    def mix(self, psi, gamma, target):
        return psi


class Listener(Robot):
    """The paper's robot, which also keeps what it hears and says so on a timer."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.heard: list[str] = []
        self.ticks = 0

    def on_message(self, message, sender) -> None:
        self.heard.append(type(message).__name__)
        if self.ticks == 0 and type(message).__name__ == "MissionStart":
            self.context.every(0.5, self._tick)

    def _tick(self) -> None:
        self.ticks += 1


async def _final_distance(**options) -> tuple[float, SwarmHandle]:
    async with SwarmHandle(5, strategy="cptp", seed=2, **options) as swarm:
        records = await swarm.run_rounds(ROUNDS)
        return records[-1].trace_distance, swarm


@pytest.mark.asyncio
async def test_a_robot_that_overrides_only_mix_holds_the_swarm_back():
    reference, _ = await _final_distance()
    held, swarm = await _final_distance(robot={5: Stubborn})
    assert held > 10 * reference
    assert isinstance(swarm.swarm.agents[5], Stubborn)
    assert not isinstance(swarm.swarm.agents[4], Stubborn)
    # the stubborn robot still takes part: it reports every round and is never dropped
    assert swarm.coordinator.members() == frozenset(range(1, 6))
    assert swarm.swarm.agents[5].counters["applied"] >= ROUNDS - 1


@pytest.mark.asyncio
async def test_a_robot_hears_every_message_and_keeps_modelled_timers():
    async with SwarmHandle(3, strategy="cptp", seed=1, robot={2: Listener}) as swarm:
        await swarm.run_rounds(5)
        robot = swarm.swarm.agents[2]
        assert {"MissionStart", "MixingUpdate"} <= set(robot.heard)
        assert robot.ticks >= 1  # the swarm's rounds take modelled seconds: the timer ran
        assert robot.context.robot_id == 2 and set(robot.context.neighbours()) <= {1, 3}


def _robot_file(tmp_path, body: str) -> str:
    path = tmp_path / "my_robots.py"
    path.write_text("from qswarm_net.robots import Robot\n\n\n" + textwrap.dedent(body))
    return str(path)


def test_run_and_launch_host_a_robot_from_a_file_alike(tmp_path):
    spec = _robot_file(tmp_path, """
        class Stubborn(Robot):
            def mix(self, psi, gamma, target):
                return psi
        """) + ":Stubborn"
    runs = {}
    for name, args in (("reference", ["run"]), ("run", ["run", "--robot", f"5={spec}"]),
                       ("launch", ["launch", "--processes", "2", "-l", free_endpoint(),
                                   "--robot", f"5={spec}"])):
        proc = run_qswarm(*args, *MISSION, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        runs[name] = json.loads(proc.stdout)["final"]["trace_distance"]
    assert runs["run"] > 10 * runs["reference"]
    assert runs["launch"] == pytest.approx(runs["run"], abs=1e-6)


def test_a_failing_hook_takes_only_its_robot_out(tmp_path):
    spec = _robot_file(tmp_path, """
        class Broken(Robot):
            def mix(self, psi, gamma, target):
                if self.context.counters["applied"] >= 3:
                    raise RuntimeError("my model diverged")
                return super().mix(psi, gamma, target)
        """) + ":Broken"
    for args in (["run"], ["launch", "--processes", "2", "-l", free_endpoint()]):
        proc = run_qswarm(*args, *MISSION, "--robot", f"2={spec}", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        data = json.loads(proc.stdout)
        assert data["robot_failures"] == [
            {"robot": 2, "hook": "mix", "error": "RuntimeError: my model diverged"}]
        assert data["final"]["members"] == [1, 3, 4, 5]  # it left; the others went on
        assert len(data["rounds"]) == ROUNDS + 1
        assert all(r["reports"] == 4 for r in data["rounds"][6:])


@pytest.mark.parametrize("entry, words", [
    ("5=no_such_file.py:Stubborn", "no such file"),
    ("5=my_robots.py:Missing", "has no 'Missing'"),
    ("5=os:path", "not a subclass of qswarm_net.robots.Robot"),
    ("5=no.such.module:Name", "does not import"),
    ("0-2=my_robots.py:Stubborn", "0 is the coordinator"),
])
def test_a_bad_robot_spec_is_refused_before_anything_starts(tmp_path, entry, words):
    _robot_file(tmp_path, """
        class Stubborn(Robot):
            pass
        """)
    # `launch` checks the entries with the same code as `run` (absolute_robot_entries): it is
    # tried with the first entry only
    commands = ("run", "launch") if entry.startswith("5=no_such_file") else ("run",)
    for command in commands:
        proc = run_qswarm(command, "--robots", "3", "--robot", entry, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert "robot" in proc.stderr and words in proc.stderr
        assert proc.stderr.count("\n") == 1  # one line


def test_the_default_hooks_are_the_papers_loop():
    from qswarm_net.quantum import mix_states

    rng = np.random.default_rng(4)
    psi = rng.normal(size=8) + 1j * rng.normal(size=8)
    psi /= np.linalg.norm(psi)
    target = np.eye(8)[7].astype(complex)
    robot = Robot()
    assert np.array_equal(robot.mix(psi, 0.3, target), mix_states(psi, 0.3, target))
    assert robot.sense(0.4, (1.0, 2.0)) == 0.4
    assert robot.plan((3.0, 4.0), (1.0, 2.0)) == (3.0, 4.0)
    assert Stubborn().mix(psi, 0.3, target) is psi


def test_a_strategy_of_ones_own_steers_the_swarm_in_run_and_launch_alike():
    from pathlib import Path

    spec = f"{Path(__file__).resolve().parents[2] / 'examples' / 'my_strategy.py'}:Laggards"
    runs = {}
    mine = ["--strategy", spec, "--strategy-params", "sharpness=2"]
    for name, args in (("cptp", ["run", *MISSION]), ("run", ["run", *MISSION, *mine]),
                       ("launch", ["launch", "--processes", "2", "-l", free_endpoint(),
                                   *MISSION, *mine])):
        proc = run_qswarm(*args)
        assert proc.returncode == 0, proc.stderr
        data = json.loads(proc.stdout)
        runs[name] = [r["trace_distance"] for r in data["rounds"]]
    assert runs["run"] != runs["cptp"]  # its own gamma rule
    assert runs["launch"] == pytest.approx(runs["run"], abs=1e-6)
    proc = run_qswarm("run", "--strategy", "no_such.py:Laggards")
    assert proc.returncode == 2 and "--strategy" in proc.stderr and "no such file" in proc.stderr


class Slow(Robot):
    """Holds the event loop once, in its first sensor reading."""

    slept = False

    def sense(self, proximity, position):
        import time

        if not Slow.slept:
            Slow.slept = True
            time.sleep(0.3)  # blocks every robot of the process: what is under test
        return proximity


@pytest.mark.asyncio
async def test_a_hook_that_holds_the_loop_is_reported_by_name(caplog):
    async with SwarmHandle(3, strategy="cptp", seed=1, robot={2: Slow}) as swarm:
        await swarm.run_rounds(3)
        assert swarm.swarm.agents[2].counters["hook_slow:sense"] == 1
        assert swarm.coordinator.members() == frozenset({1, 2, 3})  # slow is not failed
    assert any("robot 2: its sense hook held the event loop" in r.getMessage()
               for r in caplog.records)


def test_a_robot_class_that_cannot_be_built_stops_run_and_launch_before_the_mission(tmp_path):
    spec = _robot_file(tmp_path, """
        class BadInit(Robot):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                raise ValueError("no calibration file")
        """) + ":BadInit"
    logs = tmp_path / "logs"
    for args in (["run"], ["launch", "--logs", str(logs), "-l", free_endpoint()]):
        proc = run_qswarm(*args, "--robots", "3", "--robot", f"2={spec}")
        assert proc.returncode == 2, proc.stderr
        assert "robot 2: BadInit() failed: ValueError: no calibration file" in proc.stderr
    assert not logs.exists()  # launch started nothing
