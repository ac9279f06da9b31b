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
    parser.add_argument("--all", action="store_true",
                        help="show every sender and every round (as --senders 0 --rounds 0)")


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
    if args.all:
        args.senders = args.rounds = 0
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


def _spans(numbers: list[int]) -> str:
    """Sorted whole numbers as ranges: [1, 2, 3, 7, 9, 10] -> "1-3, 7, 9-10"."""
    out: list[str] = []
    start = prev = None
    for n in [*numbers, None]:
        if start is not None and (n is None or n != prev + 1):
            out.append(str(start) if start == prev else f"{start}-{prev}")
            start = None
        if n is not None and start is None:
            start = n
        prev = n
    return ", ".join(out)


def skipped_rounds(curve: list[dict], shown: list[dict]) -> str | None:
    """The line that says which rounds of `curve` the table leaves out, None if none."""
    kept = {p["round"] for p in shown}
    left_out = [p["round"] for p in curve if p["round"] not in kept]
    if not left_out:
        return None
    spans = _spans(left_out)
    if spans.count(",") >= 3:  # evenly spread: say the stride, not every gap
        stride = round((len(curve) - 1) / max(len(shown) - 1, 1))
        spans = f"between the shown ones (about 1 round in {stride} is shown)"
    return (f"{len(left_out)} of {len(curve)} rounds not shown: {spans}; "
            "--all to show every row")


def print_analysis(result: dict, *, senders: int, rounds: int) -> None:
    """The analysis as rich tables on stdout."""
    from rich.table import Table

    from qswarm_net.cli._flags import console as make_console

    console = make_console()
    console.print(f"[bold]{result['path']}[/]: {result['messages']:,} messages over "
                  f"{result['duration_s']:.3f} s")

    scale = result.get("time_scale")
    tables = [("latency_wall_ms", "latency (wall clock, ms)")]
    if scale is not None:
        tables.insert(0, ("latency_ms", f"latency (modelled ms: wall clock x time scale "
                                        f"{scale:g})"))
    for key, title in tables:
        if not result.get(key):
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
    source = {"drop reasons": "the recorded drop reasons",
              "ideal link": "an ideal link drops none",
              "sequence gaps": "every sequence gap"}.get(d.get("loss_from"), "?")
    console.print(f"delivery: {d['received']:,} of {d['expected']:,} numbered frames from "
                  f"{d['senders']} senders; {d['lost']:,} lost on the link ({source}), "
                  f"{d['not_sent']:,} not sent or not seen by the recorder; ratio {ratio}; "
                  f"{d['duplicates']:,} duplicates", highlight=False)
    worst = sorted(d["per_sender"], key=lambda r: (-r["lost"], -r["not_sent"], r["sender"]))
    shown = worst if senders == 0 else worst[:senders]
    if shown:
        table = Table(title="per sender (most loss first)", title_justify="left")
        for col in ("sender", "messages", "seq range", "lost", "not sent", "duplicates",
                    "delivery"):
            table.add_column(col, justify="right")
        for r in shown:
            table.add_row(str(r["sender"]), f"{r['messages']:,}",
                          f"{r['first_seq']}..{r['last_seq']}", f"{r['lost']:,}",
                          f"{r['not_sent']:,}", f"{r['duplicates']:,}",
                          f"{r['delivery_ratio']:.4f}")
        console.print(table)
        if len(shown) < len(worst):
            console.print(f"{len(worst) - len(shown)} of {len(worst)} senders not shown; "
                          "--all to show every row", highlight=False)
    reordered = sum(k["out_of_order"] for k in result["keys"])
    console.print(f"keys: {len(result['keys'])}, "
                  f"frames out of order or repeated on a key: {reordered}")

    conv = result["convergence"]
    if conv["rounds"]:
        curve = conv["curve"]
        table = Table(title=f"convergence (rounds {curve[0]['round']}..{curve[-1]['round']}: "
                            f"{conv['rounds']} rows)", title_justify="left")
        for col in ("round", "t (s)", "trace distance", "reports", "missing"):
            table.add_column(col, justify="right")
        picked = _pick(curve, rounds)
        for p in picked:
            table.add_row(str(p["round"]), f"{p['t_s']:.3f}", f"{p['trace_distance']:.6f}",
                          str(p["reports"]), str(p["missing"]))
        console.print(table)
        line = skipped_rounds(curve, picked)
        if line is not None:
            console.print(line, highlight=False)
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
