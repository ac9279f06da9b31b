"""`qswarm interface [KIND]`: the message kinds, or one kind's fields, units and JSON Schema."""

from __future__ import annotations

import argparse
import json

from qswarm_net.cli._live import print_json, print_line
from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", nargs="?", default=None, metavar="KIND",
                        help="a message class (StatusUpdate) or kind code (1); "
                             "without it, every kind")
    parser.add_argument("--json", action="store_true",
                        help="JSON: one object a kind, with its fields and JSON Schema")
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
    from qswarm_net.cli._interface import field_infos

    lines = [f"{cls.__name__}: kind {cls.KIND}, family {cls.FAMILY.value}"]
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
        for cls in message_classes().values():
            if args.json:
                print_json(kind_json(cls))
            else:
                print_line(f"{cls.KIND:>3}  {cls.__name__:<18} {cls.FAMILY.value}")
        return ExitCode.OK
    cls = resolve_kind(args.kind)
    if args.schema:
        print_line(json.dumps(json_schema(cls), indent=2))
    elif args.json:
        print_json(kind_json(cls))
    else:
        print_line("\n".join(_kind_text(cls)))
        print_line("JSON Schema (--schema for it alone):")
        print_line(json.dumps(json_schema(cls), indent=2))
    return ExitCode.OK
