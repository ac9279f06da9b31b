"""`qswarm completion bash|zsh`: a shell completion script for `qswarm`, made by shtab from
the parser itself (so it knows every command and flag)."""

from __future__ import annotations

import argparse

from qswarm_net.errors import ExitCode

SHELLS = ("bash", "zsh", "tcsh")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("shell", choices=SHELLS,
                        help="the shell; e.g. `qswarm completion bash > "
                             "~/.local/share/bash-completion/completions/qswarm`, or "
                             "`eval \"$(qswarm completion bash)\"` in ~/.bashrc")


def run(args: argparse.Namespace) -> int:
    import shtab

    from qswarm_net.cli import build_parser
    from qswarm_net.cli._live import print_line

    print_line(shtab.complete(build_parser(), shell=args.shell).rstrip("\n"))
    return ExitCode.OK


__all__ = ["add_arguments", "run"]
