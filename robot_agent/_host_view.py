"""One robot of a `RobotsHost` as a `RobotAgent` shows itself: `HostedRobot` (what
`swarm.agents[id]` is for a hosted robot) and its `HostedBattery`, read-only views of the
host's arrays."""

from __future__ import annotations

import asyncio
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from protocol import Encoding, RobotMode, Role

__all__ = ["HostedBattery", "HostedRobot"]


class HostedRobot:
    """One robot of a `RobotsHost`, as a `RobotAgent` shows itself: its state (read-only
    views of the host's arrays) and counters."""

    def __init__(self, host: Any, row: int) -> None:
        self._host = host
        self._row = row
        self.robot_id = int(host.ids[row])
        self.config = host.configs[row]
        self.bus = host.buses[row]
        self.failure: dict | None = None

    @property
    def started(self) -> asyncio.Event:
        return self._host.started

    @property
    def psi(self) -> NDArray[np.complex128]:
        psi = self._host.psi[self._row].copy()
        psi.setflags(write=False)
        return psi

    @property
    def position(self) -> tuple[float, float]:
        x, y = self._host.pos[self._row]
        return float(x), float(y)

    @property
    def home(self) -> tuple[float, float]:
        x, y = self._host.home[self._row]
        return float(x), float(y)

    @property
    def heading(self) -> float:
        return float(self._host.heading[self._row])

    @property
    def cloud(self) -> tuple[float, float, float] | None:
        h, r = self._host, self._row
        if not h.has_cloud[r]:
            return None
        return float(h.cloud[r, 0]), float(h.cloud[r, 1]), float(h.sigma[r])

    @property
    def mode(self) -> RobotMode:
        return RobotMode(int(self._host.mode[self._row]))

    @property
    def role(self) -> Role:
        return self._host.roles[self._row]

    @property
    def mission_id(self) -> int | None:
        return self._host.mission_id[self._row]

    @property
    def last_round(self) -> int:
        return int(self._host.last_round[self._row])

    @property
    def report_round(self) -> int:
        return int(self._host.report_round[self._row])

    @property
    def proximity(self) -> float:
        return float(self._host.proximity[self._row])

    @property
    def error_code(self) -> int:
        return int(self._host.error_code[self._row])

    @property
    def battery_level(self) -> float:
        return float(self._host.level[self._row])

    @property
    def counters(self) -> Counter[str]:
        return self._host.counters(self._row)

    @property
    def tasks(self) -> Any:
        """The robot's `TaskBoard`."""
        return self._host.boards[self._row]

    @property
    def battery(self) -> HostedBattery:
        return HostedBattery(self._host, self._row)

    @property
    def encoding(self) -> Encoding:
        return self._host.encoding

    def heard(self) -> frozenset[int]:
        """The neighbours heard within `heard_within_s` (consensus uses these); the host
        listens to their positions only under hybrid, and to their intents only where the
        separation push or consensus reads them."""
        h = self._host
        since = asyncio.get_running_loop().time() - h.link.modelled_to_real(
            self.config.heard_within_s)
        cols = h.nbr[self._row]
        return frozenset(j for j, c in zip(self.config.neighbours, cols.tolist(), strict=False)
                         if h.heard_t[c] >= since)

    def end_mission(self, mission_id: int) -> bool:
        return self._host.end_mission(self._row, mission_id)

    async def wait_until(self, predicate: Callable[[HostedRobot], bool], *,
                         timeout: float) -> None:
        await self._host.wait_until(lambda: predicate(self), timeout=timeout)


class HostedBattery:
    """A hosted robot's battery, as `Battery` reads (the host's arrays)."""

    def __init__(self, host: Any, row: int) -> None:
        self._host = host
        self._row = row

    @property
    def level(self) -> float:
        return float(self._host.level[self._row])

    @property
    def is_low(self) -> bool:
        return bool(self._host.below_low[self._row])

    @property
    def is_critical(self) -> bool:
        return bool(self._host.below_critical[self._row])

    @property
    def empty(self) -> bool:
        return self.level <= 0.0
