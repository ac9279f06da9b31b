"""The mission as the coordinator announces it, and the check an agents process makes.

The coordinator process answers queries on `qswarm/<s>/coordinator/mission` with this JSON:
its version, the mission id, the link's name and time scale as resolved, and the whole
`Mission`. An agents process reads it before its robots announce themselves, builds its
robots from the announced mission (the assembly), and refuses a mission whose link, time
scale, strategy, encoding or seed differs from its own settings.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from protocol import keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._assembly import MISSION_ID
from qswarm_net.swarm._errors import MissionMismatchError
from qswarm_net.swarm._mission import Mission, mission_from

ANNOUNCEMENT_VERSION = 2
"""2: the whole mission (`mission`) beside the resolved link and time scale; 1: a few of its
fields."""
CHECKED = ("link", "time_scale", "strategy", "encoding", "seed")
"""What every process of one mission must agree on (the link as its profile's name, the
time scale as resolved)."""


@dataclass(frozen=True, slots=True)
class Announcement:
    """A mission as announced: `link` and `time_scale` as the coordinator resolved them."""

    mission_id: int
    mission: Mission
    link: str
    time_scale: float

    def to_json(self) -> bytes:
        return json.dumps({"version": ANNOUNCEMENT_VERSION, "mission_id": self.mission_id,
                           "link": self.link, "time_scale": self.time_scale,
                           "mission": self.mission.as_dict()}, sort_keys=True).encode()

    @classmethod
    def from_json(cls, payload: bytes) -> Announcement:
        """Raises ValueError for bytes that are not an announcement of this version."""
        try:
            data = json.loads(payload)
        except ValueError as err:
            raise ValueError(f"not a mission announcement: {err}") from err
        if not isinstance(data, dict) or data.get("version") != ANNOUNCEMENT_VERSION:
            raise ValueError(f"not a mission announcement of version {ANNOUNCEMENT_VERSION}")
        try:
            return cls(mission_id=int(data["mission_id"]), mission=mission_from(data["mission"]),
                       link=str(data["link"]), time_scale=float(data["time_scale"]))
        except (KeyError, TypeError, ValueError, ConfigError) as err:
            raise ValueError(f"not a mission announcement: {err}") from err

    def differences(self, **mine: object) -> dict[str, tuple[object, object]]:
        """The checked settings where `mine` differs: {name: (mine, the mission's)}."""
        out = {}
        for name in CHECKED:
            if name not in mine:
                continue
            ours = mine[name]
            theirs = getattr(self, name) if name in ("link", "time_scale") else getattr(
                self.mission, name)
            if name == "time_scale":
                same = math.isclose(float(ours), float(theirs), rel_tol=1e-9)  # type: ignore[arg-type]
            else:
                same = ours == theirs
            if not same:
                out[name] = (ours, theirs)
        return out

    def check(self, **mine: object) -> None:
        """Raise MissionMismatchError naming every checked setting that differs."""
        diff = self.differences(**mine)
        if diff:
            first = next(iter(diff))
            detail = "; ".join(f"--{name.replace('_', '-')} {ours} here, {theirs} in the "
                               "mission" for name, (ours, theirs) in diff.items())
            raise MissionMismatchError(
                first.replace("_", "-"),
                f"this process's settings differ from the mission the coordinator announced: "
                f"{detail}",
            )


def declare_announcement(bus: Any, mission: Mission, link: Any) -> None:
    """Answer queries on `coordinator/mission` from `bus` (the coordinator's) with the
    announcement of `mission` on `link` (the profile as resolved), made once."""
    payload = Announcement(mission_id=MISSION_ID, mission=mission, link=link.name,
                           time_scale=link.time_scale).to_json()
    bus.declare_queryable(keys.mission_key(bus.swarm), lambda: payload)
