"""`qswarm plugins`: the robots, strategies and links that installed packages offer by name
(entry points `qswarm.robots`, `qswarm.strategies`, `qswarm.links`; docs/robots.md)."""

from __future__ import annotations

import argparse
import json

from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from qswarm_net.swarm import plugins

    found = plugins()
    if args.json:
        print(json.dumps({group: [{"name": n, "value": v} for n, v in entries]
                          for group, entries in found.items()}, indent=2))
        return ExitCode.OK
    for group, entries in found.items():
        print(f"{group}: {len(entries)}")
        for name, value in entries:
            print(f"  {name:<24} {value}")
    return ExitCode.OK


__all__ = ["add_arguments", "run"]
