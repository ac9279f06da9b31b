"""The flags that the swarm commands share (`run`, `coordinator`, `agents`, `launch`,
`channel`, `experiment latency`). The mission's flags are made from `Mission`'s declaration,
so that names, units, ranges and defaults are the same everywhere and in the file."""

from __future__ import annotations

import argparse
import asyncio
import signal
from collections.abc import Awaitable, Callable
from typing import Any

ROBOT_SIDE = "robot"
"""The mission fields every node must agree on (`Meta.extra["side"]`): what `agents` takes."""

NO_FLAG = frozenset({"initial_states"})
"""Mission fields that only a file gives."""


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers A,B, e.g. 8,8") from None
    return (x, y)


def _setting(text: str) -> tuple[str, Any]:
    """NAME=VALUE, the value read as TOML reads it (true, 3, 0.5, "text" or bare text)."""
    import tomllib

    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return name.strip(), parsed


def _bounds(info: Any) -> str:
    parts = []
    for attr, sign in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
        value = getattr(info, attr, None)
        if value is not None:
            parts.append(f"{sign} {_number(value)}")
    return " and ".join(parts)


def _number(value: float) -> str:
    """A bound as a reader writes it: integers whole (4294963199, 2**63-1), floats short."""
    if value == 2**63 - 1:
        return "2**63-1"
    return str(value) if isinstance(value, int) else f"{value:g}"


def _mission_fields(sides: tuple[str, ...], only: tuple[str, ...] | None):
    """(name, type info, Meta.extra, description, default) of the flagged mission fields."""
    import msgspec

    from qswarm_net.swarm import Mission

    for field in msgspec.inspect.type_info(Mission).fields:
        info = field.type
        optional = isinstance(info, msgspec.inspect.UnionType)
        if optional:
            info = next(t for t in info.types if not isinstance(t, msgspec.inspect.NoneType))
        extra = getattr(info, "extra", None) or {}
        description = (getattr(info, "extra_json_schema", None) or {}).get("description", "")
        inner = getattr(info, "type", info)
        if field.name in NO_FLAG or extra.get("side") not in sides:
            continue
        if only is not None and field.name not in only:
            continue
        yield field.name, inner, extra, description, field.default


def add_mission_flags(parser: argparse.ArgumentParser, *, robot_side_only: bool = False,
                      only: tuple[str, ...] | None = None,
                      exclude: tuple[str, ...] = ()) -> None:
    """`--file` and a flag for each `Mission` field (names, help with units, ranges and
    defaults, all from the declaration), in a group of their own. A flag given wins over
    the file, the file over the default; so no flag has a default of its own here
    (`mission_from_args`). `robot_side_only`: the fields every node agrees on (`agents`);
    `only`/`exclude`: a command's own subset."""
    import msgspec

    group = parser.add_argument_group("mission (a flag wins over --file, which wins over "
                                      "the default; docs/cli.md)")
    group.add_argument("--file", default=None, metavar="MISSION",
                       help="the mission's settings in a TOML (or JSON) file, keyed by these "
                            "flags' names (time_scale = 5; tables [strategy_params], [agent], "
                            "[coordinator])")
    sides = (ROBOT_SIDE,) if robot_side_only else (ROBOT_SIDE, "mission")
    for name, info, extra, description, default in _mission_fields(sides, only):
        if name in exclude:
            continue
        flag = "--" + name.replace("_", "-")
        notes = [n for n in (extra.get("unit"), _bounds(info)) if n]
        if isinstance(info, msgspec.inspect.LiteralType):
            notes.insert(0, "one of " + ", ".join(map(str, info.values)))
        if isinstance(info, msgspec.inspect.DictType | msgspec.inspect.VarTupleType):
            notes.append("repeatable")
        elif default is not msgspec.NODEFAULT and default is not None:
            shown = ",".join(f"{v:g}" for v in default) if isinstance(default, tuple) else (
                str(default).lower() if isinstance(default, bool) else f"{default}")
            notes.append(f"default {shown}")
        text = description + (f" ({'; '.join(notes)})" if notes else "")
        text = text.replace("%", "%%")
        options: dict[str, Any] = {"dest": name, "default": argparse.SUPPRESS, "help": text}
        if isinstance(info, msgspec.inspect.BoolType):
            group.add_argument(flag, action=argparse.BooleanOptionalAction, **options)
            if name == "broadcast":
                group.add_argument("--per-robot", dest=name, action="store_false",
                                   default=argparse.SUPPRESS,
                                   help="one MixingUpdate per robot per round (= --no-broadcast)")
            continue
        if isinstance(info, msgspec.inspect.DictType):
            options.update(action="append", type=_setting)
        elif isinstance(info, msgspec.inspect.VarTupleType):  # a list of entries
            options.update(action="append")
        elif isinstance(info, msgspec.inspect.TupleType):
            options["type"] = _pair
        elif isinstance(info, msgspec.inspect.IntType):
            options["type"] = int
        elif isinstance(info, msgspec.inspect.FloatType):
            options["type"] = float
        elif isinstance(info, msgspec.inspect.LiteralType):
            options["choices"] = list(info.values)
        options["metavar"] = extra.get("metavar", name.upper() if "choices" not in options
                                       else None)
        if options["metavar"] is None:
            del options["metavar"]
        group.add_argument(flag, **options)


def mission_from_args(args: argparse.Namespace, **changes: Any):  # -> Mission
    """The `Mission` of `--file` and the mission flags of `args`: a flag given wins over
    the file, the file over the default, whatever the flag's value; `changes` win over
    both (what the command itself fixes). The swarm's name comes from `QSWARM_SWARM` when
    neither `--swarm` nor the file gives it. A table (`[agent]`, ...) is merged key by key.
    ConfigError names the file and the key, the flag, or the variable."""
    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import Mission, mission_from, read_mission_file
    from qswarm_net.transport import SWARM_ENV, env_swarm

    data: dict[str, Any] = {}
    if getattr(args, "file", None):
        data = read_mission_file(args.file)
        mission_from(data, source=args.file)  # the file's own errors name the file
    from_env = "swarm" not in data and getattr(args, "swarm", None) is None
    if from_env and env_swarm() is not None:
        data = {**data, "swarm": env_swarm()}
    given = {}
    for name in Mission.__struct_fields__:
        if not hasattr(args, name):
            continue
        value = getattr(args, name)
        if isinstance(value, list) and value and isinstance(value[0], tuple):
            value = {**data.get(name, {}), **dict(value)}
        given[name] = value
    data = {**data, **given, **changes}
    try:
        return mission_from(data)
    except ConfigError as err:
        key, _, entry = err.field.partition(".")
        if key == "swarm" and from_env and key not in given:
            raise ConfigError(SWARM_ENV, err.reason) from None
        if key in given:
            flag = "--" + key.replace("_", "-") + (f" {entry}" if entry else "")
            raise ConfigError(flag, err.reason) from None
        raise


JSON_STDOUT = "-"
"""`--json` alone, or `--json -`: the JSON on standard output, alone."""


def add_json_flag(parser: argparse.ArgumentParser | Any, what: str = "the result",
                  *, lines: bool = False) -> None:
    """`--json [FILE]`, the same on every command: with no FILE or with `-` the JSON goes
    to standard output alone (the text form goes to standard error, or nowhere); with
    FILE it is written there and the text form still goes to standard output. `lines`:
    one JSON object a line (the live verbs)."""
    form = "one JSON object a line" if lines else "JSON"
    parser.add_argument(
        "--json", nargs="?", const=JSON_STDOUT, default=None, metavar="FILE",
        help=f"write {what} as {form} to FILE; alone or with - to standard output, which "
             "then holds the JSON alone")


def json_on_stdout(args: argparse.Namespace) -> bool:
    """Whether `--json` owns standard output (no FILE, or `-`)."""
    return getattr(args, "json", None) == JSON_STDOUT


def add_output_flags(parser: argparse.ArgumentParser, *, record: bool = True) -> None:
    add_json_flag(parser)
    if record:
        parser.add_argument("--record", default=None, metavar="FILE",
                            help="record the swarm's traffic to an MCAP file")
        parser.add_argument("-f", "--force", action="store_true",
                            help="overwrite the --record and --json files, or the .FILE.part "
                                 "an unfinished recording left, if they exist")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, only the summary")
    parser.add_argument("--matrix", action="store_true",
                        help="print the whole final rho_swarm, not only its populations")


def check_json_target(args: argparse.Namespace, *, rounds: bool = False) -> None:
    """Refuse, before anything runs, a `--json` FILE that exists unless `-f/--force` (as
    `--record` does): a run must not overwrite an earlier result by accident; with
    `rounds`, the same for the rounds stream beside it (`FILE.rounds.jsonl`)."""
    from pathlib import Path

    from qswarm_net.errors import ConfigError

    path = getattr(args, "json", None)
    if not path or path == "-" or getattr(args, "force", False):
        return
    if Path(path).exists():
        raise ConfigError("json", f"{path} exists (overwrite it with -f/--force)")
    if rounds:
        from qswarm_net.swarm import rounds_path

        stream = rounds_path(path)
        if stream.exists():
            raise ConfigError("json", f"{stream} exists (overwrite it with -f/--force)")


PIPE_WIDTH = 4096
"""The width of a console that is not a terminal: wide enough that nothing wraps (a pipe,
a file or grep reads whole lines)."""


def console(*, stderr: bool = False, wide: bool = False):  # -> rich.console.Console
    """A rich Console on standard output (or error): at the terminal's width on a terminal,
    and unwrapped when the stream is a pipe or a file, unless COLUMNS asks for a width
    (`wide`: even then; for a table that is wide by nature, as `paper`'s)."""
    import os
    import sys

    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    if stream.isatty() or (not wide and os.environ.get("COLUMNS", "").strip().isdigit()):
        return Console(stderr=stderr)
    return Console(stderr=stderr, width=PIPE_WIDTH, soft_wrap=True)


def summary_console(args: argparse.Namespace):  # -> rich.console.Console
    """Where the summary goes: standard output, or standard error when `--json` (or
    `--json -`) has standard output for the JSON alone."""
    return console(stderr=json_on_stdout(args))


def write_json(path: str, data: Any) -> None:
    """`data` to `path` atomically, or to standard output for "-"."""
    import json
    import sys

    from qswarm_net.files import write_json_atomic

    if path == "-":
        json.dump(data, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        write_json_atomic(path, data, field="json")


def run_swarm_process(main: Awaitable[int], mission: Any) -> int:
    """Run a swarm process's `main` (a coroutine): on a model clock when the mission's channel
    is the shared one, whose service keeps the clock of every process (docs/links.md, "One
    clock across processes"), else on the precise wall-clock loop."""
    from qswarm_net.transport import run, run_modelled

    runner = run_modelled if mission.channel == "shared" else run
    return runner(main)  # type: ignore[arg-type]


async def until_signal(work: Callable[[asyncio.Event], Awaitable[int]]) -> int:
    """Run `work(stop)` with SIGINT and SIGTERM setting `stop`; its exit code."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        return await work(stop)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
