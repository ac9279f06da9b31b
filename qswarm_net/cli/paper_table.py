"""`qswarm paper --table`: the paper's convergence table, recomputed with our three strategies.

The swarm is the paper's 10 robots (algorithm.md E5, plane encoding) and the target
|11><11|, the corner (w, h) of the arena. Each strategy runs with its documented default
parameters (docs/algorithm.md); nothing is fitted to the paper's digits. Columns: the
offline model's reported distance ("ours"), the strategy's own model iterated alone
("model"), the paper's number, and, when asked for, a real 10-robot run on the ideal link
("net", through qswarm_net.swarm).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from typing import Any

from qswarm_net.errors import ExitCode

__all__ = [
    "CHECKPOINTS",
    "PAPER_INITIAL",
    "PAPER_TABLE",
    "TableRow",
    "convergence_table",
    "networked_distances",
    "run_table",
]

CHECKPOINTS = (5, 20, 30)
"""The iteration counts of the paper's table."""
PAPER_INITIAL = 0.740199
"""The initial distance the paper's table states."""
PAPER_TABLE: dict[str, tuple[float, float, float]] = {
    "hybrid": (0.54, 0.24, 0.18),
    "cptp": (0.47, 0.40, 0.40),
    "pure-cptp": (0.0072, 0.0000031, 0.00000002),
}
"""The paper's distances after 5, 20 and 30 iterations, by strategy."""
_LABELS = {"hybrid": "quantum-classical hybrid", "cptp": "CPTP only",
           "pure-cptp": "pure CPTP global update"}
_ARENA = (10.0, 10.0)


@dataclass(frozen=True, slots=True)
class TableRow:
    """One strategy: its parameters and D after each of CHECKPOINTS iterations."""

    strategy: str
    params: dict[str, Any]
    ours: tuple[float, ...]
    model: tuple[float, ...]
    paper: tuple[float, ...]
    networked: tuple[float, ...] | None = None
    networked_note: str | None = None


def convergence_table(
    *, variant: str = "printed", networked: bool = False
) -> tuple[float, list[TableRow]]:
    """(D_0, one TableRow per strategy) for the 10-robot swarm of the paper.

    `variant` picks psi7 (see qswarm_net.paper_examples.ten_robot_states). `networked`
    also runs each strategy on a real swarm (see `networked_distances`); when that cannot
    run, its column is None and `networked_note` says why. Raises ConfigError for an
    unknown variant.
    """
    from coordinator import STRATEGIES, simulate, strategy_params
    from qswarm_net.paper_examples import ten_robot_states, ten_robot_target_state

    psis = ten_robot_states(variant)
    target = ten_robot_target_state()
    iterations = max(CHECKPOINTS)
    rows = []
    initial = 0.0
    for name in STRATEGIES:
        params = strategy_params(name)
        recs = simulate(psis, target, name, params, iterations)
        initial = recs[0].trace_distance
        net, note = None, None
        if networked:
            try:
                net = networked_distances(name, psis, iterations=iterations)
                note = None if net is not None else "qswarm_net.swarm is not installed"
            except Exception as err:  # the offline table must not die of the network run
                note = f"{type(err).__name__}: {err}"
        rows.append(TableRow(
            strategy=name,
            params=dataclasses.asdict(params),
            ours=tuple(recs[k].trace_distance for k in CHECKPOINTS),
            model=tuple(recs[k].model_distance for k in CHECKPOINTS),
            paper=PAPER_TABLE[name],
            networked=None if net is None else tuple(net[k] for k in CHECKPOINTS if k < len(net)),
            networked_note=note,
        ))
    return initial, rows


def networked_distances(strategy: str, psis: Any, *, iterations: int = 30, seed: int = 0,
                        swarm: str = "paper-table") -> list[float] | None:
    """The networked column: D_k of a real run of len(psis) robots on the ideal link.

    Runs `qswarm_net.swarm.run_swarm` with the robots starting in `psis` (plane encoding),
    the target in the arena's top right corner (|11>) and tolerance 0, so that every
    round up to `iterations` is measured. Returns None when the launcher is not installed.
    """
    try:
        from qswarm_net.swarm import Mission, run_swarm
    except ImportError:
        return None
    import asyncio

    import numpy as np

    states = np.asarray(psis, dtype=np.complex128)
    mission = Mission.checked(
        robots=states.shape[0], strategy=strategy, iterations=iterations, tolerance=0.0,
        encoding="plane", initial_states=np.stack([states.real, states.imag], -1).tolist(),
        target=_ARENA, arena=_ARENA, seed=seed, swarm=swarm)
    result = asyncio.run(run_swarm(mission))
    return [float(r["trace_distance"]) for r in result.rounds]


def _fmt(value: float) -> str:
    return f"{value:.3g}" if value >= 1e-3 or value == 0.0 else f"{value:.2e}"


def _print(initial: float, rows: list[TableRow], variant: str) -> None:
    out = sys.stdout
    out.write("Convergence of the paper's 10-robot swarm (plane encoding) to rho_T = |11><11|\n")
    out.write(f"initial D: ours {initial:.6f} (psi7 {variant}, every state normalised), "
              f"paper {PAPER_INITIAL}\n\n")
    show_net = any(r.networked is not None for r in rows)
    cols = ["ours", "model", "paper"] + (["net"] if show_net else [])
    head = f"{'strategy':<26}" + "".join(
        f"| {f'{k} iterations':<{9 * len(cols)}}" for k in CHECKPOINTS)
    sub = f"{'':<26}" + "".join("| " + "".join(f"{c:<9}" for c in cols) for _ in CHECKPOINTS)
    out.write(head.rstrip() + "\n" + sub.rstrip() + "\n" + "-" * len(sub) + "\n")
    for r in rows:
        line = f"{_LABELS[r.strategy]:<26}"
        for i in range(len(CHECKPOINTS)):
            cells = [r.ours[i], r.model[i], r.paper[i]]
            if show_net:
                net = r.networked
                cells.append(net[i] if net is not None and i < len(net) else float("nan"))
            line += "| " + "".join(f"{_fmt(c):<9}" for c in cells)
        out.write(line.rstrip() + "\n")
    out.write("\nours: D of the robots' reported states (offline model of the A/B/C loop);\n"
              "model: the strategy's own update iterated on rho_swarm alone; net: a real\n"
              "10-robot run on the ideal link. Parameters (docs/algorithm.md):\n")
    for r in rows:
        params = ", ".join(f"{k}={v}" for k, v in r.params.items())
        out.write(f"  {r.strategy}: {params}\n")
    for r in rows:
        if r.networked_note:
            out.write(f"net column of {r.strategy} unavailable: {r.networked_note}\n")


def run_table(args: argparse.Namespace) -> int:
    """Print the table (uses args.variant, args.networked and args.json when present)."""
    variant = getattr(args, "variant", None) or "printed"
    networked = bool(getattr(args, "networked", False))
    initial, rows = convergence_table(variant=variant, networked=networked)
    target = getattr(args, "json", None)
    if target is not None:
        data = {"initial_distance": initial, "paper_initial_distance": PAPER_INITIAL,
                "checkpoints": list(CHECKPOINTS), "variant": variant,
                "rows": [dataclasses.asdict(r) for r in rows]}
        text = json.dumps(data, indent=2) + "\n"
        if target == "-":
            sys.stdout.write(text)
            return ExitCode.OK
        from qswarm_net.files import write_text_atomic

        write_text_atomic(target, text, field="--json")
    _print(initial, rows, variant)
    return ExitCode.OK
