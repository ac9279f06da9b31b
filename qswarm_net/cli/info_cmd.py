"""`qswarm info FILE`: what a recording holds (duration, messages, channels, kinds, metadata)."""

from __future__ import annotations

import argparse

from qswarm_net.cli._flags import add_json_flag, console, json_on_stdout, write_json
from qswarm_net.errors import ConfigError, ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="an MCAP recording")
    add_json_flag(parser, "the summary")
    parser.add_argument("--channels", type=int, default=30, metavar="N",
                        help="show the N busiest channels (default 30; 0 = all)")


def run(args: argparse.Namespace) -> int:
    from qswarm_net.recording import summarize

    if args.channels < 0:
        raise ConfigError("channels", f"{args.channels} must be >= 0 (0 = all)")
    summary = summarize(args.file)
    if args.json:
        write_json(args.json, summary)
        if json_on_stdout(args):
            return ExitCode.OK
    print_summary(summary, channels=args.channels)
    return ExitCode.OK


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} B"


def print_summary(summary: dict, *, channels: int) -> None:
    """The summary as rich tables on stdout."""
    import datetime

    from rich.table import Table

    out = console()
    overview = Table(show_header=False, title=f"[bold]{summary['path']}[/]", title_justify="left")
    overview.add_column(style="bold")
    overview.add_column()
    overview.add_row("file size", _size(summary["file_bytes"]))
    if not summary["complete"]:
        overview.add_row(
            "state", "[yellow]unfinished (no summary): read up to the last complete chunk[/]"
        )
    if summary["start_ns"] is not None:
        for label, key in (("start", "start_ns"), ("end", "end_ns")):
            when = datetime.datetime.fromtimestamp(summary[key] / 1e9, tz=datetime.UTC)
            overview.add_row(label, when.isoformat(timespec="milliseconds"))
    overview.add_row("duration", f"{summary['duration_s']:.3f} s")
    overview.add_row("messages", f"{summary['messages']:,}")
    overview.add_row("message bytes", _size(summary["bytes"]))
    overview.add_row("channels", str(len(summary["channels"])))
    out.print(overview)

    for name, entries in summary["metadata"].items():
        table = Table(title=f"metadata [bold]{name}[/]", title_justify="left")
        table.add_column("name")
        table.add_column("value")
        for key, value in entries.items():
            table.add_row(key, value)
        out.print(table)

    duration = summary["duration_s"]
    kinds = Table(title="per kind", title_justify="left")
    for col in ("kind", "schema", "family", "messages", "bytes", "rate /s"):
        right = col in ("kind", "messages", "bytes", "rate /s")
        kinds.add_column(col, justify="right" if right else "left")
    for row in summary["kinds"]:
        rate = f"{row['messages'] / duration:,.1f}" if duration > 0 else "-"
        kinds.add_row(str(row["kind"]), f"qswarm.{row['name']}", row["family"],
                      f"{row['messages']:,}", _size(row["bytes"]), rate)
    out.print(kinds)

    rows = sorted(summary["channels"], key=lambda r: (-r["messages"], r["topic"]))
    shown = rows if channels == 0 else rows[:channels]
    table = Table(title="per channel", title_justify="left")
    table.add_column("topic")
    table.add_column("schema")
    table.add_column("messages", justify="right")
    table.add_column("bytes", justify="right")
    for row in shown:
        table.add_row(row["topic"], row["schema"], f"{row['messages']:,}", _size(row["bytes"]))
    out.print(table)
    if len(shown) < len(rows):
        out.print(f"... and {len(rows) - len(shown)} more channels (--channels 0 shows all)")
