"""What the robots host does with mission control, tasks and roles: rare events, worked
robot by robot on the host's arrays with the same rules as `robot_agent._handlers` (a
mixin of `RobotsHost`, which holds the state and the acts it calls)."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

import numpy as np

from protocol import (
    Envelope,
    GlobalAlert,
    MissionComplete,
    MissionPause,
    MissionResume,
    MissionStart,
    RobotMode,
    Role,
    TaskAnnounce,
    TaskClaim,
    TaskComplete,
)
from robot_agent._handlers import COORDINATOR

if TYPE_CHECKING:
    from collections import Counter

    from numpy.typing import NDArray

__all__ = ["ACTIVE", "DONE", "IDLE", "PAUSED", "RETURNING", "HostControl"]

IDLE, ACTIVE, PAUSED, RETURNING, DONE = (int(RobotMode.IDLE), int(RobotMode.ACTIVE),
                                         int(RobotMode.PAUSED), int(RobotMode.RETURNING),
                                         int(RobotMode.DONE))
"""The modes as the host's `mode` array holds them."""


class HostControl:
    """The handlers of mission control (`global`), tasks and roles, robot by robot."""

    # what RobotsHost holds and does (the state and acts these handlers use)
    alive: NDArray[np.bool_]
    mode: NDArray[np.int8]
    rare: list[Counter[str]]
    config: Any

    def count(self, rows: Any, name: str, n: int = 1) -> None: ...
    def send(self, r: int, message: Any) -> None: ...
    def claim(self, r: int) -> None: ...
    def go_home(self, r: int, reason: str) -> None: ...
    def clock_of(self, r: int, loop_time: float) -> float: ...

    def on_global(self, env: Envelope) -> None:
        m = env.message
        rows = np.flatnonzero(self.alive)
        if env.sender != COORDINATOR:
            self.count(rows, "not_coordinator")
            return
        if type(m) is not MissionStart:
            before = env.stamp_ns < self.started_ns[rows]
            self.count(rows[before], "before_start")
            rows = rows[~before]
        for r in rows.tolist():
            match m:
                case MissionStart():
                    self._start(r, m)
                    if m.mission_id == self.mission_id[r]:
                        self.started_ns[r] = max(int(self.started_ns[r]), env.stamp_ns)
                case MissionPause():
                    self._pause(r, m.mission_id)
                case MissionResume():
                    self._resume(r, m.mission_id)
                case MissionComplete():
                    self._complete(r, m.mission_id)
                case GlobalAlert():
                    self.rare[r][f"alert_level_{m.level}"] += 1
                    if m.level >= self.config.alert_level:
                        self.go_home(r, "alert_return")
                case _:
                    self.rare[r]["unexpected_kind"] += 1

    def _mission_matches(self, r: int, mission_id: int) -> bool:
        mine = self.mission_id[r]
        if mine is None or mission_id == mine:
            return True
        self.rare[r]["foreign_mission"] += 1
        return False

    def _start(self, r: int, m: MissionStart) -> None:
        if self.mode[r] == DONE:
            self.rare[r]["after_done"] += 1
            return
        if m.mission_id == self.mission_id[r]:
            self.rare[r]["duplicate_start"] += 1
            self.following[r], self.candidate[r], self.seen[r] = False, -1, 0
            self.last_round[r], self.cloud_round[r] = -1, -1
            return
        self.target[r] = (m.target_x, m.target_y)
        self.has_target[r] = True
        if self.mission_id[r] is None and self.mode[r] != IDLE:
            self.mission_id[r] = m.mission_id
            self.rare[r]["mission_adopted"] += 1
            return
        self.mission_id[r] = m.mission_id
        self.has_cloud[r], self.cloud_round[r] = False, -1
        self.last_round[r] = -1
        self.following[r], self.candidate[r], self.seen[r] = False, -1, 0
        self.mode[r] = ACTIVE
        self.rare[r]["mission_start"] += 1
        said = self._sense_one(r)
        self.psi[r] = self.initial_psi(r, float(self.proximity[r]))
        messages = [*self.reports(np.array([r], dtype=np.intp), 0), *said, self.status(r)]
        cfg = self.config
        self._answer(r, messages, 0.0, cfg.report_spread_s)
        self.claim(r)

    def _pause(self, r: int, mission_id: int) -> None:
        if not self._mission_matches(r, mission_id):
            return
        if self.mode[r] not in (ACTIVE, RETURNING):
            self.rare[r]["unexpected_pause"] += 1
            return
        self.resume_mode[r], self.mode[r] = self.mode[r], PAUSED
        self.rare[r]["paused"] += 1
        self.send(r, self.status(r))

    def _resume(self, r: int, mission_id: int) -> None:
        if not self._mission_matches(r, mission_id):
            return
        if self.mode[r] != PAUSED:
            self.rare[r]["unexpected_resume"] += 1
            return
        self.mode[r] = self.resume_mode[r]
        self.rare[r]["resumed"] += 1
        self.send(r, self.status(r))

    def _complete(self, r: int, mission_id: int) -> None:
        if self.mode[r] == DONE:
            return
        mine = self.mission_id[r]
        if mission_id != mine if mine is not None else self.mode[r] == IDLE:
            self.rare[r]["foreign_mission"] += 1
            return
        self.finish(r, "completed")

    def finish(self, r: int, reason: str) -> None:
        """Robot r is DONE (counting `reason`); the host ends when every robot is."""
        self.mode[r] = DONE
        self.rare[r][reason] += 1
        self.send(r, self.status(r))
        if not (self.alive & (self.mode != DONE)).any():
            self._stop.set()

    def end_mission(self, r: int, mission_id: int) -> bool:
        """`RobotAgent.end_mission` of robot r."""
        mine = self.mission_id[r]
        if self.mode[r] == DONE or mine not in (None, mission_id):
            return False
        self.finish(r, "completed_by_host")
        self._notify()
        return True

    def on_task(self, env: Envelope) -> None:
        m = env.message
        rows = np.flatnonzero(self.alive)
        rows = rows[self.ids[rows] != env.sender]
        if type(m) is TaskAnnounce and env.sender != COORDINATOR:
            self.count(rows, "not_coordinator")
            return
        loop_now = asyncio.get_running_loop().time()
        for r in rows.tolist():
            board = self.boards[r]
            match m:
                case TaskAnnounce():
                    board.announce(m.task_id, m.x, m.y, m.deadline_s,
                                   now=self.clock_of(r, loop_now))
                    self.claim(r)
                case TaskClaim():
                    if board.hear_claim(m.task_id, m.cost, env.sender):
                        self.rare[r]["task_yielded"] += 1
                        self.claim(r)
                case TaskComplete():
                    if board.hear_complete(m.task_id):
                        self.rare[r]["task_lost"] += 1
                        self.claim(r)

    def on_role(self, env: Envelope) -> None:
        m = env.message
        if env.sender != COORDINATOR:
            self.count(np.flatnonzero(self.alive), "not_coordinator")
            return
        r = self._row.get(m.robot_id)
        if r is not None and self.alive[r]:
            self.scout[r] = m.role is Role.SCOUT
            self.roles[r] = m.role
            self.rare[r]["role_assigned"] += 1


