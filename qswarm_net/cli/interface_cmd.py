"""`qswarm interface [KIND]`: the message kinds, or one kind's fields, units and JSON Schema."""

from __future__ import annotations

import argparse
import json

from qswarm_net.cli._flags import add_json_flag
from qswarm_net.cli._live import JsonLines, print_line
from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", nargs="?", default=None, metavar="KIND",
                        help="a message class (StatusUpdate) or kind code (1); "
                             "without it, every kind")
    add_json_flag(parser, "one object a kind, with its fields and JSON Schema,", lines=True)
    parser.add_argument("--schema", action="store_true",
                        help="print only the JSON Schema of KIND")


def _constraint_text(constraints: dict) -> str:
    symbols = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<", "min_length": "length >=",
               "max_length": "length <="}
    return ", ".join(f"{symbols[name]} {value}" for name, value in constraints.items())


def kind_json(cls: type) -> dict:
    """{"kind", "name", "family", "fields": [...], "schema"} of one message class."""
    from dataclasses import asdict

    from qswarm_net.cli._interface import field_infos, json_schema

    return {"kind": cls.KIND, "name": cls.__name__, "family": cls.FAMILY.value,
            "fields": [asdict(info) for info in field_infos(cls)], "schema": json_schema(cls)}


def _kind_text(cls: type) -> list[str]:
    from qswarm_net.cli._interface import field_infos, summary

    lines = [f"{cls.__name__}: kind {cls.KIND}, family {cls.FAMILY.value}"]
    if summary(cls):
        lines.append(f"  {summary(cls)}")
    lines.append("fields, in wire order (name: type [unit; range]):")
    for info in field_infos(cls):
        extra = [part for part in (info.unit and f"unit {info.unit}",
                                   _constraint_text(info.constraints)) if part]
        lines.append(f"  {info.name}: {info.type}" + (f" [{'; '.join(extra)}]" if extra else ""))
        if info.description:
            lines.append(f"      {info.description}")
    return lines


def run(args: argparse.Namespace) -> int:
    from qswarm_net.cli._interface import json_schema, message_classes, resolve_kind
    from qswarm_net.errors import ConfigError

    if args.kind is None:
        if args.schema:
            raise ConfigError("schema", "--schema needs a KIND")
        out = JsonLines(args.json)
        for cls in message_classes().values():
            out.emit(kind_json(cls), f"{cls.KIND:>3}  {cls.__name__:<18} {cls.FAMILY.value}")
        out.close()
        return ExitCode.OK
    cls = resolve_kind(args.kind)
    if args.schema:
        print_line(json.dumps(json_schema(cls), indent=2))
        return ExitCode.OK
    out = JsonLines(args.json)
    out.emit(kind_json(cls), lambda: "\n".join(_kind_text(cls)))
    out.close()
    if out.text:
        print_line("JSON Schema (--schema for it alone):")
        print_line(json.dumps(json_schema(cls), indent=2))
    return ExitCode.OK
