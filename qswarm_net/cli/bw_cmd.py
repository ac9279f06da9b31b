"""`qswarm bw FAMILY|KEYEXPR`: wall-clock bandwidth of a running swarm, per key and in all."""

from __future__ import annotations

import argparse

from qswarm_net.cli._rates import add_rate_arguments, run_rates


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_rate_arguments(parser)


def _row(key: str, stats: dict) -> str:
    return (f"{key:<40} {stats['bytes_per_s'] / 1e3:10.2f} kB/s "
            f"{stats['mean_bytes']:8.1f} B mean {stats['messages']:8d} messages")


def run(args: argparse.Namespace) -> int:
    return run_rates(args, _row)
