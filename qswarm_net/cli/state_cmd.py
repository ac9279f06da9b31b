"""`qswarm state`: the coordinator's state (round, members, D, rho_swarm) from its queryable."""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from typing import Any

from qswarm_net.cli._live import (
    RETRY_INTERVAL_S,
    JsonLines,
    UnreachableError,
    add_live_arguments,
    check_seconds,
    json_value,
    live_config,
    open_zenoh,
    query,
    refused_note,
    require_coordinator,
)
from qswarm_net.cli._matrix import matrix_lines, population_lines
from qswarm_net.errors import ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timeout", type=float, default=5.0, metavar="S",
                        help="wait up to S seconds for the coordinator to answer (default 5)")
    parser.add_argument("--matrix", action="store_true",
                        help="print the whole rho_swarm, not only its diagonal")
    add_live_arguments(parser)


def query_state(zsession: Any, key: str, timeout: float, *, auth: Any = None,
                refused: Any = None) -> bytes | None:
    """The payload of the first reply on `key`, asking again until `timeout` s have passed
    (a session just opened may not know the coordinator's queryable yet). With `auth` only
    a reply the coordinator tagged counts (`_live.query`)."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        for payload in query(zsession, key, timeout=max(min(left, 1.0), 0.05), auth=auth,
                             refused=refused):
            return payload
        if time.monotonic() >= deadline:
            return None
        time.sleep(RETRY_INTERVAL_S)


def _text(state: dict, matrix: bool) -> list[str]:
    distance = state["trace_distance"]
    lines = [
        f"mission {state['mission_id']}, round {state['round']}"
        + (" (done)" if state["done"] else ""),
        "trace distance D: " + ("-" if distance is None else f"{distance:.3e}"),
        f"members ({len(state['members'])}): " + " ".join(str(m) for m in state["members"]),
    ]
    rho = state["rho_swarm"]
    if rho is None:
        lines.append("rho_swarm: none yet")
        return lines
    if matrix:
        lines.append("rho_swarm:")
        lines += matrix_lines(rho)
    else:
        lines.append("rho_swarm diagonal (populations; --matrix for the whole matrix):")
        lines += population_lines(rho)
    return lines


def run(args: argparse.Namespace) -> int:
    from coordinator.state import decode_state
    from protocol import keys

    check_seconds("timeout", args.timeout)
    config = live_config(args)
    key = keys.state_key(config.swarm)
    zsession = open_zenoh(config, args.connect_timeout)
    refused: Counter = Counter()
    try:
        require_coordinator(zsession, config, args.connect_timeout)
        payload = query_state(zsession, key, args.timeout, auth=config.auth, refused=refused)
    finally:
        zsession.close()
    note = refused_note(refused)
    if note is not None:
        print(note, file=sys.stderr, flush=True)
    if payload is None:
        raise UnreachableError(f"no coordinator answered on {key} within {args.timeout:g} s "
                               f"(is swarm {config.swarm!r} running?)")
    try:
        state = decode_state(payload)
    except ValueError as err:
        raise UnreachableError(f"the reply on {key} is {err}") from None
    out = JsonLines(args.json)
    out.emit({name: json_value(value) for name, value in state.items()},
             lambda: "\n".join(_text(state, args.matrix)))
    out.close()
    return ExitCode.OK
