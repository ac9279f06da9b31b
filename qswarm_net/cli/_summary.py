"""The summary table printed at the end of `qswarm run`."""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table


def _fmt(value: float | None, spec: str = ".6f") -> str:
    return "-" if value is None else format(value, spec)


def print_summary(console: Console, result: Any) -> None:
    """Rounds, distances, final rho_swarm, message counters, latency, time."""
    data = result.as_dict()
    overview = Table(title="run", show_header=False)
    overview.add_row("robots / link / strategy",
                     f"{data['robots']} / {data['link']} / {data['strategy']}")
    overview.add_row("rounds", str(len(data["rounds"])))
    overview.add_row("initial trace distance", _fmt(data["initial"]["trace_distance"]))
    overview.add_row("final trace distance", _fmt(data["final"]["trace_distance"]))
    overview.add_row("converged", "yes" if data["converged"] else "no")
    t = data["time"]
    overview.add_row("modelled / wall time", f"{t['modelled_s']:.3f} s / {t['wall_s']:.3f} s")
    console.print(overview)

    rho = data["final"]["rho_swarm"]
    if rho is not None:
        matrix = np.array([[complex(re, im) for re, im in row] for row in rho])
        table = Table(title="final rho_swarm", show_header=False)
        for row in matrix:
            table.add_row(*(_complex(z) for z in row))
        console.print(table)

    msg = data["messages"]
    counters = Table(title="messages")
    for name in ("sent", "delivered", "rejected"):
        counters.add_column(name, justify="right")
    counters.add_column("dropped by cause")
    dropped = ", ".join(f"{k} {v}" for k, v in msg["dropped"].items()) or "none"
    counters.add_row(str(msg["sent"]), str(msg["delivered"]), str(msg["rejected"]), dropped)
    console.print(counters)

    refused = data.get("rejected_input") or {}
    if refused:
        table = Table(title=f"rejected input: {refused.get('total', 0)}")
        for col in ("by", "reasons (non-zero)"):
            table.add_column(col)
        for who in ("bus", "coordinator", "robots"):
            reasons = ", ".join(f"{k} {v}" for k, v in refused.get(who, {}).items() if v)
            table.add_row(who, reasons or "none")
        console.print(table)

    if data["latency_ms"]:
        lat = Table(title="latency per family (ms, modelled)")
        for col in ("family", "p50", "p90", "p99"):
            lat.add_column(col, justify="right" if col != "family" else "left")
        for family, pct in data["latency_ms"].items():
            lat.add_row(family, *(f"{pct.get(p, float('nan')):.3f}" for p in ("p50", "p90", "p99")))
        console.print(lat)


def _complex(z: complex) -> str:
    if abs(z.imag) < 5e-5:
        return f"{z.real:+.4f}"
    return f"{z.real:+.4f}{z.imag:+.4f}j"
