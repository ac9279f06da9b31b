"""`qswarm analyze FILE`: latency, delivery and convergence from a recording alone."""

from __future__ import annotations

import argparse

from qswarm_net.cli._flags import add_json_flag, json_on_stdout, write_json
from qswarm_net.errors import ConfigError, ExitCode


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="an MCAP recording")
    add_json_flag(parser, "the analysis")
    parser.add_argument("--senders", type=int, default=10, metavar="N",
                        help="show the N senders with the most loss (default 10; 0 = all)")
    parser.add_argument("--rounds", type=int, default=20, metavar="N",
                        help="show at most N rounds of the convergence curve (default 20; 0 = all)")


def run(args: argparse.Namespace) -> int:
    from qswarm_net.recording import analyze

    for name in ("senders", "rounds"):
        if getattr(args, name) < 0:
            raise ConfigError(name, f"{getattr(args, name)} must be >= 0 (0 = all)")
    result = analyze(args.file)
    if args.json:
        write_json(args.json, result)
        if json_on_stdout(args):
            return ExitCode.OK
    print_analysis(result, senders=args.senders, rounds=args.rounds)
    return ExitCode.OK


def _pick(points: list, n: int) -> list:
    """At most n points, evenly spread, always with the first and the last."""
    if n == 0 or len(points) <= n:
        return points
    if n == 1:
        return points[-1:]
    step = (len(points) - 1) / (n - 1)
    return [points[round(i * step)] for i in range(n)]


def print_analysis(result: dict, *, senders: int, rounds: int) -> None:
    """The analysis as rich tables on stdout."""
    from rich.table import Table

    from qswarm_net.cli._flags import console as make_console

    console = make_console()
    console.print(f"[bold]{result['path']}[/]: {result['messages']:,} messages over "
                  f"{result['duration_s']:.3f} s")

    for key, title in (("latency_ms", "latency (wall clock, ms)"),
                       ("latency_modelled_ms", "latency (modelled, ms)")):
        if key not in result:
            continue
        table = Table(title=title, title_justify="left")
        for col in ("family", "count", "p50", "p90", "p99", "mean", "max"):
            table.add_column(col, justify="left" if col == "family" else "right")
        for family, row in result[key].items():
            table.add_row(family, f"{row['count']:,}", *(f"{row[c]:.3f}" for c in
                                                         ("p50", "p90", "p99", "mean", "max")))
        console.print(table)

    d = result["delivery"]
    ratio = "-" if d["delivery_ratio"] is None else f"{d['delivery_ratio']:.4f}"
    console.print(f"delivery: {d['received']:,} of {d['expected']:,} frames from "
                  f"{d['senders']} senders (ratio {ratio}), {d['lost']:,} lost, "
                  f"{d['duplicates']:,} duplicates")
    worst = sorted(d["per_sender"], key=lambda r: (-r["lost"], r["sender"]))
    worst = worst if senders == 0 else worst[:senders]
    if worst:
        table = Table(title="per sender (most loss first)", title_justify="left")
        for col in ("sender", "messages", "seq range", "lost", "duplicates", "delivery"):
            table.add_column(col, justify="right")
        for r in worst:
            table.add_row(str(r["sender"]), f"{r['messages']:,}",
                          f"{r['first_seq']}..{r['last_seq']}", f"{r['lost']:,}",
                          f"{r['duplicates']:,}", f"{r['delivery_ratio']:.4f}")
        console.print(table)
    reordered = sum(k["out_of_order"] for k in result["keys"])
    console.print(f"keys: {len(result['keys'])}, "
                  f"frames out of order or repeated on a key: {reordered}")

    conv = result["convergence"]
    if conv["rounds"]:
        table = Table(title=f"convergence ({conv['rounds']} rounds)", title_justify="left")
        for col in ("round", "t (s)", "trace distance", "reports", "missing"):
            table.add_column(col, justify="right")
        for p in _pick(conv["curve"], rounds):
            table.add_row(str(p["round"]), f"{p['t_s']:.3f}", f"{p['trace_distance']:.6f}",
                          str(p["reports"]), str(p["missing"]))
        console.print(table)
    else:
        console.print("convergence: no RoundSummary in the recording")
    for event in result["mission"]:
        extra = f" success={event['success']}" if "success" in event else ""
        console.print(f"mission {event['mission_id']} {event['event']} "
                      f"at {event['t_s']:.3f} s{extra}")
    rec = result["recorder"]
    if rec:
        console.print(f"recorder: received {rec.get('received')}, written {rec.get('written')}, "
                      f"rejected {rec.get('rejected')}, dropped {rec.get('bridge_dropped')}")
    for note in result["notes"]:
        console.print(f"[yellow]note:[/] {note}")
