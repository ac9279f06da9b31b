"""`qswarm -v` / `--log-level LEVEL`: this package's log and Zenoh's own, on standard error.

Zenoh's Rust log (`tracing`) stays off unless asked for, by a level here or by `RUST_LOG`
(which wins, as Zenoh's users expect: `RUST_LOG=debug qswarm run`). zenoh-python 1.10's
`init_log_from_env_or` writes to file descriptor 1, standard output, on every line: that
would corrupt `--json -`. So, once logging is on, descriptor 1 is standard error for good,
and Python's `sys.stdout` moves to a duplicate of the original descriptor 1: `print` and
the JSON still reach the real standard output, Zenoh's lines go to standard error.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

__all__ = ["LEVELS", "add_log_flags", "start_logging"]

LEVELS = ("error", "warn", "info", "debug", "trace")
"""Zenoh's (Rust's) level names, least verbose first."""

_PYTHON_LEVELS = {"error": logging.ERROR, "warn": logging.WARNING, "info": logging.INFO,
                  "debug": logging.DEBUG, "trace": logging.DEBUG}


def add_log_flags(parser: argparse.ArgumentParser) -> None:
    """`-v` (repeatable) and `--log-level LEVEL` on the top-level parser."""
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log to standard error: -v info, -vv debug, -vvv trace "
                             "(this package's log and Zenoh's)")
    parser.add_argument("--log-level", choices=LEVELS, default=None, metavar="LEVEL",
                        help=f"the log level, one of {', '.join(LEVELS)} (default: none; "
                             "RUST_LOG, when set, gives Zenoh's own filter)")


def log_level(args: argparse.Namespace) -> str | None:
    """The level the flags ask for, None for none."""
    if getattr(args, "log_level", None):
        return args.log_level
    verbose = getattr(args, "verbose", 0) or 0
    return LEVELS[min(1 + verbose, len(LEVELS) - 1)] if verbose else None


def _stdout_elsewhere() -> None:
    """Descriptor 1 to standard error; `sys.stdout` on a duplicate of the old descriptor 1."""
    sys.stdout.flush()
    real = os.dup(1)
    os.dup2(2, 1)
    old = sys.stdout
    sys.stdout = os.fdopen(real, "w", buffering=1 if old.line_buffering else -1,
                           encoding=old.encoding, errors=old.errors)


def start_logging(args: argparse.Namespace) -> None:
    """Turn on the logs the flags or `RUST_LOG` ask for; nothing when neither does."""
    level = log_level(args)
    rust_log = os.environ.get("RUST_LOG", "").strip()
    if level is None and not rust_log:
        return
    if level is not None:
        logging.basicConfig(stream=sys.stderr, level=_PYTHON_LEVELS[level],
                            format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    import zenoh

    _stdout_elsewhere()
    zenoh.init_log_from_env_or(level or "error")
