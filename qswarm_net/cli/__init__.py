"""The `qswarm` command: a thin argument layer over one module per subcommand.

Each subcommand lives in `qswarm_net/cli/<name>.py` and defines
`add_arguments(parser)` and `run(args) -> int`. Modules import their heavy dependencies
inside `run`, so that `qswarm --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from qswarm_net.errors import ExitCode, QswarmError

__all__ = ["COMMANDS", "build_parser", "main"]

# (subcommand, module, one-line help). The order is the order of `qswarm --help`.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("run", "run_cmd", "run a coordinator and N robot agents in one process"),
    ("router", "router_cmd", "a Zenoh router for swarms across processes and hosts"),
    ("coordinator", "coordinator_cmd",
     "the global node alone: waits for N robots, runs a mission"),
    ("agents", "agents_cmd", "many robot agents in one process, on one session"),
    ("gateway", "gateway_cmd", "the gateway of one site: its robots' reports summed for the "
     "coordinator"),
    ("channel", "channel_cmd", "the shared radio channel of a swarm split over processes"),
    ("launch", "launch_cmd", "a router, a coordinator and K agents processes, supervised"),
    ("secure", "secure_cmd", "certificates, keys and Zenoh configs for a secure swarm"),
    ("paper", "paper_cmd", "the paper's worked examples: our values, the paper's, the verdict"),
    ("links", "links_cmd", "the radio link profiles, their airtime and capacity"),
    ("plugins", "plugins_cmd", "the robots, strategies and links installed packages offer"),
    ("record", "record_cmd", "record a swarm's traffic to an MCAP file"),
    ("info", "info_cmd", "summarize an MCAP recording"),
    ("replay", "replay_cmd", "re-publish a recording on Zenoh with its recorded timing"),
    ("analyze", "analyze_cmd", "latency, delivery and convergence from a recording alone"),
    ("experiment", "experiment_cmd", "sweeps over link profiles, swarm sizes and strategies"),
    ("nodes", "nodes_cmd", "the coordinator and robots of a running swarm, with their status"),
    ("echo", "echo_cmd", "print a running swarm's messages, decoded"),
    ("hz", "hz_cmd", "message rates of a running swarm, per key and in all"),
    ("bw", "bw_cmd", "bandwidth of a running swarm's traffic, per key and in all"),
    ("state", "state_cmd", "the coordinator's state: round, members, trace distance, rho_swarm"),
    ("interface", "interface_cmd", "the fields, units and JSON Schema of the message kinds"),
    ("pub", "pub_cmd", "publish one typed message into a running swarm"),
    ("completion", "completion_cmd", "a shell completion script: qswarm completion bash|zsh"),
)


def version_text() -> str:
    """`qswarm --version`: the version and the commit it runs from."""
    from qswarm_net import __version__
    from qswarm_net.provenance import git_commit

    commit = git_commit()
    return f"qswarm-net {__version__} ({'commit ' + commit if commit else 'unknown commit'})"


class _VersionAction(argparse.Action):
    """`--version`, its text made only when asked (finding the commit runs git)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print the version and the commit, and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def _no_abbreviations(parser: argparse.ArgumentParser) -> None:
    """No flag works by a prefix of its name, on this parser and every subparser."""
    parser.allow_abbrev = False
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _no_abbreviations(child)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with one subparser per available subcommand."""
    from qswarm_net.cli._logging import add_log_flags

    parser = argparse.ArgumentParser(
        prog="qswarm", description="Networked robot swarms as density matrices, over Zenoh.",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action=_VersionAction)
    add_log_flags(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name, help_text in COMMANDS:
        try:
            module = importlib.import_module(f"qswarm_net.cli.{module_name}")
        except ModuleNotFoundError as err:
            if err.name != f"qswarm_net.cli.{module_name}":
                raise
            continue
        cmd = sub.add_parser(name, help=help_text, description=help_text, allow_abbrev=False)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    _no_abbreviations(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `qswarm` console script; returns the process exit code."""
    from qswarm_net.cli._logging import start_logging

    parser = build_parser()
    args = parser.parse_args(argv)
    start_logging(args)
    if not getattr(args, "_run", None):
        parser.print_help()
        return ExitCode.CONFIG
    try:
        return int(args._run(args) or ExitCode.OK)
    except QswarmError as err:
        print(f"qswarm {args.command}: error: {err}", file=sys.stderr)
        return int(getattr(err, "exit_code", ExitCode.CONFIG))
    except KeyboardInterrupt:
        return ExitCode.INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
