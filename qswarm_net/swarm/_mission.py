"""`Mission`: the one declaration of what a swarm run is asked to do.

Every other form is made from it: the flags of `run`, `launch`, `coordinator`, `agents`,
`channel` and `experiment latency` (`qswarm_net.cli`), the `--file` schema (TOML or JSON),
the mission the coordinator announces on `coordinator/mission`, the file a child process of
`launch` is given, and the `config` block of `--json`. Each field's range, unit and meaning
are in its `Meta`; `Mission.checked()` (or `mission_from`) validates them.

The tables `strategy_params`, `agent` and `coordinator` override fields of the strategy's
parameters (`qswarm_net.strategies`), of every robot's `robot_agent.AgentConfig` and of the
`coordinator.CoordinatorConfig`; their own declarations check them. The `backhaul` table
names the link behind the gateways (`BACKHAUL_KEYS`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from protocol import MAX_MIXING_ROBOTS, MAX_SITES, Encoding
from qswarm_net.errors import ConfigError
from qswarm_net.links import TIME_SCALE_RANGE
from qswarm_net.strategies import STRATEGY_NAMES

__all__ = [
    "AGENT_MANAGED",
    "BACKHAUL_KEYS",
    "COORDINATOR_MANAGED",
    "DEFAULT_BACKHAUL",
    "MAX_PER_ROBOT_ROBOTS",
    "MAX_ROBOTS",
    "Mission",
    "mission_from",
    "read_mission_file",
]

MAX_GATEWAYS = MAX_SITES
"""Most gateways (sites) of a mission."""
MAX_PER_ROBOT_ROBOTS = 65_535
"""Most robots of a swarm without gateways, with per-robot updates (ids fit the 16-bit
form of the wire); with broadcast updates the limit is what one MixingUpdate carries,
`MAX_MIXING_ROBOTS`."""
MAX_ROBOTS = 2**32 - 1 - MAX_GATEWAYS
"""Most robots of a swarm with gateways: their ids (uint32 on the wire) stay below the
gateways' own, which count down from 2**32 - 1."""
DEFAULT_BACKHAUL = "ethernet"
"""The link behind the gateways unless the `backhaul` table names one."""
BACKHAUL_KEYS = ("link",)
"""The keys of the `backhaul` table: `link`, a profile name or TOML file."""

AGENT_MANAGED = frozenset({
    "robot_id", "encoding", "arena", "start", "initial_state", "strategy", "neighbours",
    "beta", "attraction", "report", "report_spread_s", "seed", "step_s", "paced",
})
"""`AgentConfig` fields the assembly sets from the mission (not keys of `[agent]`)."""

COORDINATOR_MANAGED = frozenset({
    "strategy", "params", "iterations", "tolerance", "stop_on", "encoding", "target", "arena",
    "broadcast", "expected_robots", "join_timeout_s", "step_s", "paced", "mission_id",
    "complete_repeats", "batched_intake", "tasks", "roles", "gateways",
})
"""`CoordinatorConfig` fields the assembly sets (not keys of `[coordinator]`)."""

Scalar = bool | int | float | str
Pair = tuple[float, float]
Amplitudes = tuple[tuple[float, float], ...]


def _meta(description: str, *, side: str, unit: str | None = None, metavar: str | None = None,
          **bounds: Any) -> msgspec.Meta:
    """A field's Meta: `side` "robot" (every node must agree: agents take it too) or
    "mission" (the coordinator's side), the unit, and the flag's metavar."""
    extra = {"side": side}
    if unit is not None:
        extra["unit"] = unit
    if metavar is not None:
        extra["metavar"] = metavar
    return msgspec.Meta(description=description, extra=extra, **bounds)


class Mission(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """A swarm run: its size, link, strategy, robots and coordinator, and its stopping rule.

    Build one with `Mission.checked(**fields)` (or `mission_from`); `Mission(...)` alone does
    not check ranges. Raises ConfigError(field, reason) for a value that is not allowed.
    """

    # -- what every node of the swarm must agree on ------------------------------------
    link: Annotated[str, _meta(
        "link profile name or TOML file (see `qswarm links`)", side="robot",
        metavar="PROFILE")] = "ideal"
    strategy: Annotated[str, _meta(
        f"how the swarm is steered: {', '.join(STRATEGY_NAMES)}, or a plug-in's "
        "module:Name or file.py:Name (docs/robots.md)", side="robot",
        metavar="NAME")] = STRATEGY_NAMES[0]
    seed: Annotated[int, _meta("seed of every random draw", side="robot",
                               ge=0, le=2**63 - 1)] = 0
    encoding: Annotated[Literal[tuple(Encoding.labels())], _meta(  # type: ignore[valid-type]
        "which qubits psi holds", side="robot")] = Encoding.PLANE_S.label
    time_scale: Annotated[float, _meta(
        "divide every modelled delay by this (speeds a run up; the profile's when unset)",
        side="robot", ge=TIME_SCALE_RANGE[0], le=TIME_SCALE_RANGE[1])] | None = None
    swarm: Annotated[str, _meta("swarm name, the key chunk after qswarm/", side="robot",
                                metavar="NAME")] = "default"
    join_timeout: Annotated[float, _meta(
        "give up (exit code 3) when no robot has joined for this long while the swarm comes "
        "together (other waits: within this)",
        side="robot", unit="s", gt=0)] = 30.0
    neighbours: Annotated[int, _meta("radio neighbours of each robot (a ring)",
                                     side="robot", ge=1)] = 6
    step: Annotated[float, _meta("the robots' motion step per round (modelled)", side="robot",
                                 unit="s", gt=0)] = 1.0
    pace: Annotated[bool, _meta(
        "run at the modelled pace in wall time (a round's step takes step / time_scale s), "
        "to be watched from another terminal", side="robot")] = False
    channel: Annotated[Literal["local", "shared"], _meta(
        "local: each process models its radio channel; shared: every frame goes through "
        "the swarm's channel service (`qswarm channel`)", side="robot")] = "local"
    strategy_params: Annotated[dict[str, Scalar], _meta(
        "the strategy's parameters (docs/algorithm.md)", side="robot",
        metavar="NAME=VALUE")] = {}
    agent: Annotated[dict[str, Scalar], _meta(
        "robot parameters, fields of AgentConfig (docs/agents.md)", side="robot",
        metavar="NAME=VALUE")] = {}
    robot: Annotated[tuple[str, ...], _meta(
        "the robot class of some or all robots: [IDS=]SPEC, SPEC package.module:Name, "
        "path/to/file.py:Name or an installed robot's name (docs/robots.md)", side="robot",
        metavar="[IDS=]SPEC")] = ()
    initial_states: Annotated[tuple[Amplitudes, ...], _meta(
        "each robot's initial psi as [re, im] pairs (default: from its start position)",
        side="robot")] | None = None

    # -- the coordinator's side ---------------------------------------------------------
    robots: Annotated[int, _meta(
        f"number of robots (without gateways up to {MAX_MIXING_ROBOTS} with broadcast "
        f"updates, {MAX_PER_ROBOT_ROBOTS} with per-robot ones)", side="mission",
        ge=1, le=MAX_ROBOTS)] = 10
    iterations: Annotated[int, _meta("round limit (the run stops earlier at tolerance)",
                                     side="mission", ge=1)] = 200
    tolerance: Annotated[float, _meta("stop when the distance that stop_on names is below this",
                                      side="mission", ge=0)] = 1e-3
    stop_on: Annotated[Literal["state", "score"], _meta(
        "the distance the tolerance stops on: state, the strategy's own D (psi's trace "
        "distance for the density-matrix strategies, the position-based one for the "
        "others); score, the position_distance every strategy is scored by, which a "
        "comparison of strategies stops on (docs/algorithm.md, \"Scoring\")",
        side="mission")] = "state"
    arena: Annotated[Pair, _meta("arena width and height", side="mission", unit="m",
                                 metavar="W,H")] = (10.0, 10.0)
    target: Annotated[Pair, _meta("target position (default 80 % of the way to the top "
                                  "right corner)", side="mission", unit="m",
                                  metavar="X,Y")] | None = None
    broadcast: Annotated[bool, _meta(
        "one MixingUpdate for all robots per round (false: one per robot)",
        side="mission")] = True
    gateways: Annotated[int, _meta(
        "gateways, one a site, that sum their robots' reports for the coordinator, which "
        "then sends one RoundUpdate a round (0: the coordinator takes every report; "
        "docs/distributed.md)", side="mission", ge=0, le=MAX_GATEWAYS)] = 0
    backhaul: Annotated[dict[str, Scalar], _meta(
        "the link between the gateways and the coordinator: link = a profile name or TOML "
        f"file (default {DEFAULT_BACKHAUL}; the robots reach their gateway over `link`; "
        "docs/distributed.md)", side="mission",
        metavar="NAME=VALUE")] = msgspec.field(default_factory=lambda: {
            "link": DEFAULT_BACKHAUL})
    coordinator: Annotated[dict[str, Scalar], _meta(
        "coordinator parameters, fields of CoordinatorConfig (docs/algorithm.md)",
        side="mission", metavar="NAME=VALUE")] = {}

    def __post_init__(self) -> None:
        from protocol.keys import validate_swarm
        from qswarm_net.errors import ProtocolError
        from qswarm_net.swarm._plugins import is_spec, known_plugin, strategy_of

        if is_spec(self.strategy) and ":" not in self.strategy and not known_plugin(
                "qswarm.strategies", self.strategy):
            raise ConfigError("strategy", f"unknown {self.strategy!r}; allowed: "
                                          f"{', '.join(STRATEGY_NAMES)}, or a plug-in's "
                                          "module:Name or file.py:Name")
        if self.broadcast and self.robots > MAX_MIXING_ROBOTS and not self.gateways:
            raise ConfigError("robots", f"{self.robots} is more than one broadcast MixingUpdate "
                                        f"carries ({MAX_MIXING_ROBOTS}); up to "
                                        f"{MAX_PER_ROBOT_ROBOTS} with per-robot updates, "
                                        f"up to {MAX_ROBOTS} with gateways (gateways = K)")
        if self.robots > MAX_PER_ROBOT_ROBOTS and not self.gateways:
            raise ConfigError("robots", f"{self.robots} is more than a swarm without gateways "
                                        f"addresses ({MAX_PER_ROBOT_ROBOTS}); up to "
                                        f"{MAX_ROBOTS} with gateways (gateways = K)")
        for key, value in self.backhaul.items():
            if key not in BACKHAUL_KEYS:
                raise ConfigError(f"backhaul.{key}", "not a setting; allowed: "
                                                     f"{', '.join(BACKHAUL_KEYS)}")
            if not isinstance(value, str) or not value:
                raise ConfigError(f"backhaul.{key}", f"{value!r} is not a profile name or "
                                                     "TOML file")
        try:
            validate_swarm(self.swarm)
        except ProtocolError as err:
            raise ConfigError("swarm", err.reason) from None
        w, h = self.arena
        if not (w > 0 and h > 0):
            raise ConfigError("arena", f"{list(self.arena)}: width and height must be > 0 m")
        if self.target is not None:
            x, y = self.target
            if not (0.0 <= x <= w and 0.0 <= y <= h):
                raise ConfigError("target", f"{list(self.target)} is outside the arena "
                                            f"0..{w:g} x 0..{h:g} m")
        if is_spec(self.strategy):
            strategy_of(self.strategy, {})  # the plug-in loads (ConfigError("strategy"))
        _prefixed("strategy_params", lambda: strategy_of(self.strategy,
                                                         dict(self.strategy_params)))
        from coordinator import CoordinatorConfig
        from robot_agent import AgentConfig

        _check_table("agent", self.agent, AgentConfig, AGENT_MANAGED, robot_id=1)
        _check_table("coordinator", self.coordinator, CoordinatorConfig, COORDINATOR_MANAGED)
        from qswarm_net.swarm._plugins import parse_robot_entry

        for entry in self.robot:
            parse_robot_entry(entry)  # its syntax; the class is loaded where robots are built
        if self.initial_states is not None:
            if len(self.initial_states) != self.robots:
                raise ConfigError("initial_states", f"{len(self.initial_states)} states for "
                                                    f"{self.robots} robots")
            dim = Encoding.from_label(self.encoding).dim
            if any(len(state) != dim for state in self.initial_states):
                raise ConfigError("initial_states", f"encoding {self.encoding!r} needs {dim} "
                                                    "amplitudes per state")

    # -- making one ---------------------------------------------------------------------

    @classmethod
    def checked(cls, **fields: Any) -> Mission:
        """A checked mission of `fields` (the others default). `initial_states` may be
        given as an (N, d) complex array, the tables as (name, value) pairs."""
        states = fields.get("initial_states")
        if states is not None:
            import numpy as np

            array = np.asarray(states)
            if array.ndim == 2:  # complex amplitudes, not [re, im] pairs yet
                array = array.astype(np.complex128)
                fields["initial_states"] = np.stack([array.real, array.imag], -1).tolist()
        for table in ("strategy_params", "agent", "coordinator", "backhaul"):
            if isinstance(fields.get(table), (list, tuple)):
                fields[table] = dict(fields[table])
        return mission_from(fields)

    def replace(self, **changes: Any) -> Mission:
        """This mission with `changes`, checked."""
        return mission_from({**self.as_dict(), **changes})

    @property
    def backhaul_profile(self) -> str:
        """The backhaul's profile name or file (`DEFAULT_BACKHAUL` unless the table names
        one)."""
        return str(self.backhaul.get("link", DEFAULT_BACKHAUL))

    @property
    def target_xy(self) -> Pair:
        """The target in metres (the default one when none was given)."""
        if self.target is not None:
            return self.target
        return (0.8 * self.arena[0], 0.8 * self.arena[1])

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists for pairs), as JSON and TOML hold it."""
        return msgspec.to_builtins(self)

    def to_json(self) -> bytes:
        return msgspec.json.encode(self)

    def write(self, path: str | Path) -> Path:
        """Write as a JSON mission file (atomically); what `launch` hands its children."""
        from qswarm_net.files import write_json_atomic

        return write_json_atomic(path, self.as_dict(), field="file")


def mission_from(data: Mapping[str, Any], *, source: str | None = None) -> Mission:
    """The checked mission of plain data `data` (a TOML or JSON table).

    Raises ConfigError naming `source` (a file) and the key, with what is allowed.
    """
    try:
        return msgspec.convert(dict(data), Mission)
    except msgspec.ValidationError as err:
        key, reason = _explain(str(err))
        raise ConfigError(key if source is None else f"{source}: {key}", reason) from None


def read_mission_file(path: str | Path) -> dict[str, Any]:
    """The table of a mission file (`.toml`, or `.json` as `launch` writes for its children).

    Only the plain data: `mission_from` checks it. Raises ConfigError("file", ...).
    """
    import tomllib

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file", f"no such file: {path}") from None
    except OSError as err:
        raise ConfigError("file", f"{path}: {err.strerror}") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as err:
        raise ConfigError("file", f"{path}: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError("file", f"{path}: not a table of mission settings")
    return data


# -- checks of the tables and messages -----------------------------------------------------


def _prefixed(table: str, check: Any) -> None:
    """Run `check`, naming `table` in the ConfigError it raises."""
    try:
        check()
    except ConfigError as err:
        raise ConfigError(f"{table}.{err.field}", err.reason) from None


def _check_table(table: str, values: Mapping[str, Any], config: type,
                 managed: frozenset[str], **required: Any) -> None:
    """Refuse keys of `table` that are not settable fields of the dataclass `config`, and
    values that `config` itself refuses (one trial instance, with `required` fields)."""
    import dataclasses

    allowed = sorted(f.name for f in dataclasses.fields(config) if f.name not in managed)
    for key in values:
        if key not in allowed:
            raise ConfigError(f"{table}.{key}", f"not a setting; allowed: {', '.join(allowed)}")
    _prefixed(table, lambda: config(**required, **values))


def _explain(message: str) -> tuple[str, str]:
    """(key, reason) of a msgspec validation message, with what the key allows."""
    head, sep, where = message.rpartition(" - at `$")
    if not sep:
        if message.startswith("Object contains unknown field"):
            name = message.split("`")[1]
            allowed = ", ".join(Mission.__struct_fields__)
            return name, f"not a setting; allowed: {allowed}"
        field, colon, reason = message.partition(": ")
        return (field, reason) if colon else ("mission", message)
    path = where.rstrip("`").lstrip(".")
    key = path.split("[")[0].split(".")[0] or "mission"
    reason = head
    allowed = _allowed(key)
    if allowed and "Invalid enum value" in head:
        reason = f"{head.replace('Invalid enum value', 'invalid value')}; allowed: {allowed}"
    return path.replace("[...]", "") or key, reason


def _allowed(key: str) -> str:
    """The values a Literal field allows, as text ('' for other fields)."""
    from msgspec import inspect

    for field in inspect.type_info(Mission).fields:
        if field.name != key:
            continue
        arms = field.type.types if isinstance(field.type, inspect.UnionType) else (field.type,)
        for arm in arms:
            arm = getattr(arm, "type", arm)
            if isinstance(arm, inspect.LiteralType):
                return ", ".join(str(v) for v in arm.values)
    return ""
