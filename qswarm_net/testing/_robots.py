"""The toolkit's `robot={ids: Class or SPEC}` option, read once for `SwarmHandle` and
`ProcessSwarm`: ids an int, a sequence or "1-3,7"; a `qswarm_net.robots.Robot` subclass or
a SPEC string (docs/robots.md)."""

from __future__ import annotations

from typing import Any

from qswarm_net.errors import ConfigError

__all__ = ["robot_choices"]


def robot_choices(robot: Any) -> list[tuple[tuple[int, ...], type | str]]:
    """[(ids, Class or SPEC), ...] of the option; ConfigError("robot", ...) for a bad one."""
    from qswarm_net.robots import Robot
    from qswarm_net.swarm import parse_ids

    if robot is None:
        return []
    if not isinstance(robot, dict):
        raise ConfigError("robot", f"{robot!r} is not {{ids: Robot subclass or SPEC}}")
    out = []
    for ids, what in robot.items():
        chosen = (ids,) if isinstance(ids, int) else parse_ids(ids) if isinstance(ids, str) \
            else tuple(int(i) for i in ids)
        if not (isinstance(what, str) or (isinstance(what, type) and issubclass(what, Robot))):
            raise ConfigError("robot", f"{what!r} is neither a Robot subclass nor a SPEC")
        out.append((chosen, what))
    return out
