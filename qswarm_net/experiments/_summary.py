"""The table printed at the end of a sweep: one line per combination, its repeats pooled."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["SUMMARY_COLUMNS", "summary_rows"]

SUMMARY_COLUMNS: tuple[str, ...] = (
    "link", "robots", "strategy", "runs", "reached", "rounds_to_tolerance", "final_distance",
    "report_ratio", "modelled_s", "wall_s",
)


def _mean(values: Sequence[float | None]) -> float | None:
    kept = [float(v) for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def summary_rows(rows: Sequence[Mapping]) -> list[dict[str, Any]]:
    """One dict per (link, robots, strategy), in the order the sweep ran them: `runs`
    (finished ok / all), `reached` (how many reached the tolerance), the mean
    `rounds_to_tolerance` of those that did (None if none), the median `final_distance`,
    and the mean `report_ratio`, `modelled_s` and `wall_s` of the finished runs."""
    groups: dict[tuple[str, int, str], list[Mapping]] = defaultdict(list)
    for row in rows:
        groups[(row["link"], row["robots"], row["strategy"])].append(row)
    out = []
    for (link, robots, strategy), group in groups.items():
        ok = [r for r in group if r.get("status") == "ok"]
        reached = [r["rounds_to_tolerance"] for r in ok if r.get("rounds_to_tolerance") is not None]
        finals = [r["final_distance"] for r in ok if r.get("final_distance") is not None]
        out.append({
            "link": link, "robots": robots, "strategy": strategy,
            "runs": f"{len(ok)}/{len(group)}", "reached": len(reached),
            "rounds_to_tolerance": _mean(reached),
            "final_distance": float(np.median(finals)) if finals else None,
            "report_ratio": _mean([r.get("report_ratio") for r in ok]),
            "modelled_s": _mean([r.get("modelled_s") for r in ok]),
            "wall_s": _mean([r.get("wall_s") for r in ok]),
        })
    return out
