"""How a robot answers what it hears: updates, mission control, tasks and roles.

`Handlers` is mixed into `RobotAgent` and works on its state: the bus calls these methods
on the event loop; they only change the agent's state and queue messages. A MixingUpdate
applied here runs the round step (`robot_agent._round`).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from protocol import (
    U32_MAX,
    Envelope,
    GlobalAlert,
    MissionComplete,
    MissionPause,
    MissionResume,
    MissionStart,
    MixingUpdate,
    RobotMode,
    TargetCloud,
    TaskAnnounce,
    TaskClaim,
    TaskComplete,
)
from qswarm_net.errors import InvalidStateError
from qswarm_net.quantum import mix_states
from robot_agent._round import MOVING

log = logging.getLogger("robot_agent")


class Handlers:
    """The message handlers of `RobotAgent` (a mixin: it has no state of its own)."""

    def _guard(self, handler: Callable[[Envelope], None]) -> Callable[[Envelope, str], None]:
        """`handler` that counts and logs its own failures (it must never stop the agent)."""

        def guarded(env: Envelope, key: str) -> None:
            try:
                handler(env)
            except Exception:
                self.counters["internal_error"] += 1
                log.exception("robot %d failed on a %s", self.robot_id, type(env.message).__name__)
            self._notify()

        return guarded

    def _position_handler(self, j: int, loop: asyncio.AbstractEventLoop) -> Callable[..., None]:
        heard, clock = self._heard, loop.time

        def on_position(env: Envelope, key: str) -> None:
            m = env.message
            heard[j] = (m.x, m.y, clock())

        return on_position

    def _intent_handler(self, j: int, loop: asyncio.AbstractEventLoop) -> Callable[..., None]:
        heard, intents, clock = self._heard, self._intents, loop.time

        def on_intent(env: Envelope, key: str) -> None:
            m = env.message
            heard[j] = intents[j] = (m.x, m.y, clock())

        return on_intent

    def _on_role(self, env: Envelope, key: str) -> None:
        m = env.message
        if m.robot_id == self.robot_id:
            self.role = m.role
            self.counters["role_assigned"] += 1
            self._notify()

    def _on_update(self, env: Envelope) -> None:
        mode = self.mode
        if mode is RobotMode.DONE:
            return
        if mode is RobotMode.PAUSED:
            self.counters["paused_update"] += 1
            return
        m = env.message
        if type(m) is TargetCloud:
            self._apply_cloud(m)
        else:
            self._apply_mixing(m)

    def _apply_cloud(self, m: TargetCloud) -> None:
        if m.round < self._cloud_round:
            self.counters["stale_cloud"] += 1
            return
        self._cloud = (np.array([m.x, m.y]), m.sigma)
        self._cloud_round = m.round
        self.counters["cloud"] += 1

    def _apply_mixing(self, m: MixingUpdate) -> None:
        counters = self.counters
        if m.target.shape[0] != self.encoding.dim:
            counters["wrong_dimension"] += 1
            return
        gamma = m.gamma_for(self.robot_id)
        if gamma is None:
            counters["not_addressed"] += 1
            return
        if m.round < self.last_round:
            counters["stale_update"] += 1
            return
        if m.round == self.last_round:
            counters["duplicate_update"] += 1
            return
        if m.round >= U32_MAX:
            counters["round_overflow"] += 1
            return
        if self.mode is RobotMode.IDLE:
            self._join_late()
        try:
            psi = mix_states(self._psi, gamma, m.target)
        except InvalidStateError:
            counters["bad_update"] += 1
            return
        self._psi = psi
        self.last_round = m.round
        counters["applied"] += 1
        self._round_step(m.round + 1)

    def _on_global(self, env: Envelope) -> None:
        m = env.message
        match m:
            case MissionStart():
                self._start(m)
            case MissionPause():
                self._pause(m.mission_id)
            case MissionResume():
                self._resume(m.mission_id)
            case MissionComplete():
                self._complete(m.mission_id)
            case GlobalAlert():
                self._alert(m)
            case _:
                self.counters["unexpected_kind"] += 1

    def _on_task(self, env: Envelope) -> None:
        if env.sender == self.robot_id:
            return
        m, book = env.message, self.tasks
        match m:
            case TaskAnnounce():
                book.announce(m.task_id, m.x, m.y, m.deadline_s, now=self._modelled())
                self._claim()
            case TaskClaim():
                if book.hear_claim(m.task_id, m.cost, env.sender):
                    self.counters["task_yielded"] += 1
                    self._claim()
            case TaskComplete():
                if book.hear_complete(m.task_id):
                    self.counters["task_lost"] += 1
                    self._claim()

    # -- mission control ------------------------------------------------------------------

    def _mission_matches(self, mission_id: int) -> bool:
        if self.mission_id is None or mission_id == self.mission_id:
            return True
        self.counters["foreign_mission"] += 1
        return False

    def _start(self, m: MissionStart) -> None:
        if self.mode is RobotMode.DONE:
            self.counters["after_done"] += 1
            return
        if m.mission_id == self.mission_id:
            self.counters["duplicate_start"] += 1
            return
        self._target = np.array([m.target_x, m.target_y])
        if self.mission_id is None and self.mode is not RobotMode.IDLE:
            # joined late on a MixingUpdate; the mission is the one already under way
            self.mission_id = m.mission_id
            self.counters["mission_adopted"] += 1
            return
        self.mission_id = m.mission_id
        self._cloud, self._cloud_round = None, -1
        self.last_round = -1
        self.mode = RobotMode.ACTIVE
        self.counters["mission_start"] += 1
        out: list[Any] = []
        self._sense(out)
        self._psi = self._initial_psi(self.proximity)
        out.insert(0, self._report(0))
        out.append(self._status())
        self._answer(out)
        self._claim()

    def _join_late(self) -> None:
        """A MixingUpdate before any MissionStart: the mission started without us."""
        self.mode = RobotMode.ACTIVE
        self.counters["late_join"] += 1
        out: list[Any] = []
        self._sense(out)
        self._psi = self._initial_psi(self.proximity)
        self._send_all(out)
        self._send(self._status())

    def _pause(self, mission_id: int) -> None:
        if not self._mission_matches(mission_id):
            return
        if self.mode not in MOVING:
            self.counters["unexpected_pause"] += 1
            return
        self._resume_mode, self.mode = self.mode, RobotMode.PAUSED
        self.counters["paused"] += 1
        self._send(self._status())

    def _resume(self, mission_id: int) -> None:
        if not self._mission_matches(mission_id):
            return
        if self.mode is not RobotMode.PAUSED:
            self.counters["unexpected_resume"] += 1
            return
        self.mode = self._resume_mode
        self.counters["resumed"] += 1
        self._send(self._status())

    def _complete(self, mission_id: int) -> None:
        if self.mode is RobotMode.DONE or not self._mission_matches(mission_id):
            return
        self.mode = RobotMode.DONE
        self.counters["completed"] += 1
        self._send(self._status())
        self._stop.set()

    def _alert(self, m: GlobalAlert) -> None:
        self.counters[f"alert_level_{m.level}"] += 1
        if m.level < self.config.alert_level:
            return
        self._go_home("alert_return")

    def _go_home(self, reason: str) -> None:
        if self.mode is RobotMode.ACTIVE:
            self.mode = RobotMode.RETURNING
        elif self.mode is RobotMode.PAUSED and self._resume_mode is RobotMode.ACTIVE:
            self._resume_mode = RobotMode.RETURNING
        else:
            return
        self.counters[reason] += 1
        self._send(self._status())

    def _claim(self) -> None:
        if self.mode is not RobotMode.ACTIVE:
            return
        claim = self.tasks.choose(float(self._pos[0]), float(self._pos[1]), now=self._modelled())
        if claim is not None:
            self.counters["task_claimed"] += 1
            self._send(claim)
