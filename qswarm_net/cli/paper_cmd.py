"""`qswarm paper`: the paper's worked examples, our values beside the paper's, the verdicts."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import TYPE_CHECKING

from qswarm_net.cli._flags import add_json_flag, console
from qswarm_net.errors import ConfigError, ExitCode
from qswarm_net.files import write_text_atomic

if TYPE_CHECKING:
    from qswarm_net.paper_examples import ExampleRow

# Where the convergence table may live, first found wins; each has run_table(args) -> int.
_TABLE_MODULES = ("coordinator.paper_table", "qswarm_net.cli.paper_table")
# The readings of the paper's 10-robot states (paper_examples.TEN_ROBOT_VARIANTS).
_VARIANTS = ("printed", "corrected", "reconstructed")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The `paper` subcommand's flags."""
    add_json_flag(parser, "the rows (a list of {id, quantity, ours, paper, verdict}; with "
                          "--table, the table)")
    parser.add_argument(
        "--table",
        action="store_true",
        help="print the paper's convergence table instead (needs the coordinator)",
    )
    parser.add_argument(
        "--variant",
        metavar="NAME",
        help=f"with --table: the 10-robot states to start from ({', '.join(_VARIANTS)}; "
        "default printed)",
    )
    parser.add_argument(
        "--networked",
        action="store_true",
        help="with --table: also run a real 10-robot swarm for the table's net column",
    )


def run(args: argparse.Namespace) -> int:
    """Print the worked examples as a table; with --json also write them as JSON."""
    if args.variant is not None and args.variant not in _VARIANTS:
        raise ConfigError("--variant", f"unknown {args.variant!r}; allowed: {', '.join(_VARIANTS)}")
    if args.table:
        return _run_table(args)
    for flag, given in (("--variant", args.variant is not None), ("--networked", args.networked)):
        if given:
            raise ConfigError(flag, "only applies with --table")

    from qswarm_net.paper_examples import evaluate_examples, rows_as_json

    rows = evaluate_examples()
    if args.json is not None:
        text = json.dumps(rows_as_json(rows), indent=2) + "\n"
        if args.json == "-":
            sys.stdout.write(text)
            return ExitCode.OK
        write_text_atomic(args.json, text, field="--json")
    _print_table(rows)
    return ExitCode.OK


def _run_table(args: argparse.Namespace) -> int:
    """Hand over to the convergence table's `run_table(args)` (it reads json, variant,
    networked), or raise ConfigError when no module provides it."""
    for name in _TABLE_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name is None or not (name == err.name or name.startswith(err.name + ".")):
                raise  # the module exists but something it imports does not
            continue
        run_table = getattr(module, "run_table", None)
        if callable(run_table):
            return int(run_table(args) or 0)
    raise ConfigError(
        "--table",
        "the convergence table needs the coordinator "
        f"(run_table in {' or '.join(_TABLE_MODULES)}), which is not installed",
    )


def _print_table(rows: list[ExampleRow]) -> None:
    from rich.table import Table

    styles = {"matches": "green", "paper wrong": "red", "not reproducible": "yellow"}
    table = Table(title="The paper's worked examples (algorithm.md section 5)", show_lines=True)
    table.add_column("id", no_wrap=True)
    table.add_column("quantity")
    table.add_column("ours", no_wrap=True)
    table.add_column("paper", no_wrap=True)
    table.add_column("verdict", no_wrap=True)
    table.add_column("note")
    for row in rows:
        verdict = f"[{styles.get(row.verdict, 'white')}]{row.verdict}[/]"
        table.add_row(
            row.id,
            row.quantity,
            _format_value(row.ours),
            _format_value(row.paper),
            verdict,
            row.note,
        )
    console(wide=True).print(table)


def _format_value(value: object) -> str:
    """A number, vector or matrix as compact text: 4 significant digits, i for imaginary."""
    import numpy as np

    arr = np.asarray(value)
    if arr.ndim == 0:
        return _format_number(complex(arr))
    if arr.ndim == 1:
        return "[" + ", ".join(_format_number(complex(v)) for v in arr) + "]"
    cells = [[_format_number(complex(v)) for v in row] for row in arr]
    width = max(len(c) for row in cells for c in row)
    return "\n".join(" ".join(c.rjust(width) for c in row) for row in cells)


def _format_number(z: complex) -> str:
    re = 0.0 if abs(z.real) < 1e-12 else z.real
    im = 0.0 if abs(z.imag) < 1e-12 else z.imag
    if im == 0.0:
        return f"{re:.4g}"
    if re == 0.0:
        return f"{im:.4g}i"
    return f"{re:.4g}{im:+.4g}i"
