"""The sweep's PNG plots (matplotlib, Agg canvas, no pyplot state): latency CDF per link,
trace distance per round per link, rounds to tolerance against swarm size."""

from __future__ import annotations

import os
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CDF_FAMILIES",
    "PLOT_FILES",
    "distance_bands",
    "latency_cdf",
    "plot_distance",
    "plot_latency_cdf",
    "plot_rounds_to_tolerance",
    "write_plots",
]

CDF_FAMILIES: tuple[str, ...] = ("quantum", "update")
PLOT_FILES: tuple[str, ...] = ("latency_cdf.png", "distance.png", "rounds_to_tolerance.png")
_STYLES = ("-", "--", ":", "-.")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_PERCENTILE_Q = {"p50": 0.5, "p90": 0.9, "p99": 0.99}


def _figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _colour(i: int) -> Any:
    import matplotlib

    return matplotlib.colormaps["tab10"](i % 10)


def _ok(rows: Iterable[Mapping]) -> list[Mapping]:
    return [r for r in rows if r.get("status") == "ok"]


def _by_link(rows: Iterable[Mapping]) -> dict[str, list[Mapping]]:
    groups: dict[str, list[Mapping]] = defaultdict(list)
    for row in rows:
        groups[row["link"]].append(row)
    return dict(groups)


def _label(link: str, rows: Sequence[Mapping]) -> str:
    names = {r.get("profile") for r in rows if r.get("profile")}
    return names.pop() if len(names) == 1 else link


def _empty(ax: Any, text: str = "no finished run") -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def latency_cdf(rows: Sequence[Mapping], family: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The pooled latency CDF of `family` over `rows`: (x ms sorted, F(x)), or None.

    Each run contributes its 101 stored quantiles, each weighted count / 101, so that the
    curve is the distribution of every frame of every run (a run with more frames weighs
    more), at a resolution of one percentile of each run.
    """
    values: list[np.ndarray] = []
    weights: list[np.ndarray] = []
    for row in rows:
        q = row.get("latency_quantiles", {}).get(family)
        if not q or not q.get("quantiles_ms"):
            continue
        v = np.asarray(q["quantiles_ms"], dtype=np.float64)
        values.append(v)
        weights.append(np.full(v.size, max(int(q.get("count", v.size)), 1) / v.size))
    if not values:
        return None
    x = np.concatenate(values)
    w = np.concatenate(weights)
    order = np.argsort(x, kind="stable")
    cdf = np.cumsum(w[order])
    return x[order], cdf / cdf[-1]


def plot_latency_cdf(rows: Sequence[Mapping], path: str | os.PathLike, *,
                     families: Sequence[str] = CDF_FAMILIES) -> Path:
    """One panel per family, one CDF per link (log x, ms); see `latency_cdf`.

    A run without stored quantiles (only p50/p90/p99) is drawn as its three percentile
    points. Returns the path written.
    """
    fig = _figure(5.0 * len(families), 4.0)
    axes = fig.subplots(1, len(families), squeeze=False)[0]
    groups = _by_link(_ok(rows))
    for ax, family in zip(axes, families, strict=True):
        drawn = False
        for i, (link, group) in enumerate(groups.items()):
            colour = _colour(i)
            curve = latency_cdf(group, family)
            frames = sum(int(r.get("latency_quantiles", {}).get(family, {}).get("count", 0))
                         for r in group)
            label = f"{_label(link, group)}: {len(group)} runs, {frames} frames"
            if curve is not None:
                x, f = curve
                ax.step(np.maximum(x, 1e-3), f, where="post", color=colour, label=label,
                        linestyle=_STYLES[i % len(_STYLES)])
                drawn = True
                continue
            points = [(pct[p], q) for r in group
                      for pct in [r.get("latency_ms", {}).get(family, {})]
                      for p, q in _PERCENTILE_Q.items() if pct.get(p) is not None]
            if points:
                px, py = zip(*points, strict=True)
                ax.plot(np.maximum(px, 1e-3), py, _MARKERS[i % len(_MARKERS)], color=colour,
                        label=f"{_label(link, group)}: {len(group)} runs, p50/p90/p99")
                drawn = True
        ax.set_title(f"{family} latency")
        ax.set_xlabel("publish to handler, modelled ms")
        ax.set_ylabel("fraction of frames")
        ax.set_ylim(0.0, 1.02)
        ax.grid(True, which="both", alpha=0.3)
        if drawn:
            ax.set_xscale("log")
            ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.18))
        else:
            _empty(ax, f"no {family} traffic")
    fig.suptitle("each curve pools every frame of every run of its link (all sizes and "
                 "strategies)\n" + _caption([r for g in groups.values() for r in g],
                                             repeats=False),
                 fontsize="small")
    return _save(fig, path)


def distance_bands(rows: Sequence[Mapping]) -> dict[tuple[int, str], dict[str, np.ndarray]]:
    """The repeats of each (robots, strategy) among `rows` pooled round by round.

    {(robots, strategy): {"round", "median", "low", "high", "time_s", "runs"}}: for round
    k, the median, minimum and maximum of D_k over the runs that reached round k, and the
    median of their modelled time at its end (cumulative `round_modelled_s`; NaN for rows
    that do not carry it); "runs" is the number of runs pooled at each round.
    """
    groups: dict[tuple[int, str], list[Mapping]] = defaultdict(list)
    for row in rows:
        if row.get("distance"):
            groups[(row["robots"], row["strategy"])].append(row)
    out = {}
    for key, group in sorted(groups.items()):
        length = max(len(r["distance"]) for r in group)
        d = np.full((len(group), length), np.nan)
        t = np.full((len(group), length), np.nan)
        for i, row in enumerate(group):
            dist = np.asarray(row["distance"], dtype=np.float64)
            d[i, : dist.size] = dist
            times = row.get("round_modelled_s")
            if times:
                cum = np.cumsum(np.asarray(times, dtype=np.float64))[: dist.size]
                t[i, : cum.size] = cum
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns of time
                out[key] = {
                    "round": np.arange(length),
                    "median": np.nanmedian(d, axis=0),
                    "low": np.nanmin(d, axis=0),
                    "high": np.nanmax(d, axis=0),
                    "time_s": np.nanmedian(t, axis=0),
                    "runs": np.sum(~np.isnan(d), axis=0),
                }
    return out


def _caption(rows: Sequence[Mapping], *, tolerance: float | None = None,
             repeats: bool = True) -> str:
    """What every plot states: the tolerance, each link's time scale, the repeats."""
    scales = {}
    for row in rows:
        scales.setdefault(_label(row["link"], [row]), row.get("time_scale"))
    scale_text = ", ".join(f"{name} {'?' if v is None else f'{v:g}'}"
                           for name, v in scales.items())
    per_curve = Counter((r["link"], r["robots"], r["strategy"]) for r in rows)
    counts = sorted(set(per_curve.values()))
    rep = "/".join(str(c) for c in counts) if counts else "0"
    parts = [f"time scale: {scale_text}" if scales else "no finished run"]
    if repeats:
        parts.append(f"repeats per curve: {rep}")
    if tolerance:
        parts.insert(0, f"tolerance D = {tolerance:g} (dashed)")
    return "  |  ".join(parts)


def plot_distance(rows: Sequence[Mapping], path: str | os.PathLike, *,
                  tolerance: float | None = None) -> Path:
    """Per link, two panels: trace distance D_k against round k, and against modelled
    time (s). One curve per (swarm size, strategy): the median over its repeats, with a
    band from their minimum to maximum. Colour and marker: swarm size; line style:
    strategy; the dashed grey line is the tolerance. The legend sits below the panels."""
    from matplotlib.ticker import MaxNLocator

    ok = _ok(rows)
    groups = _by_link(ok)
    sizes = sorted({r["robots"] for r in ok})
    strategies = sorted({r["strategy"] for r in ok})
    n = max(len(groups), 1)
    fig = _figure(9.6, 3.0 * n + 1.2)
    axes = fig.subplots(n, 2, squeeze=False)
    if not groups:
        _empty(axes[0][0])
        axes[0][1].set_visible(False)
    handles: dict[str, Any] = {}
    for (by_round, by_time), (link, group) in zip(axes, groups.items(), strict=False):
        for (robots, strategy), band in distance_bands(group).items():
            colour = _colour(sizes.index(robots))
            style = dict(color=colour, marker=_MARKERS[sizes.index(robots) % len(_MARKERS)],
                         markersize=4, markevery=max(1, band["round"].size // 8),
                         linestyle=_STYLES[strategies.index(strategy) % len(_STYLES)])
            label = f"{robots} robots, {strategy}"
            y = np.maximum(band["median"], 1e-6)
            line, = by_round.plot(band["round"], y, label=label, **style)
            handles.setdefault(label, line)
            if band["runs"].max() > 1:
                by_round.fill_between(band["round"], np.maximum(band["low"], 1e-6),
                                      np.maximum(band["high"], 1e-6), color=colour,
                                      alpha=0.15, linewidth=0)
            timed = ~np.isnan(band["time_s"])
            if timed.any():
                by_time.plot(band["time_s"][timed], y[timed], **style)
                if band["runs"].max() > 1:
                    by_time.fill_between(band["time_s"][timed],
                                         np.maximum(band["low"][timed], 1e-6),
                                         np.maximum(band["high"][timed], 1e-6),
                                         color=colour, alpha=0.15, linewidth=0)
        name = _label(link, group)
        for ax, xlabel in ((by_round, "round k"), (by_time, "modelled time, s")):
            if tolerance:
                ax.axhline(tolerance, color="grey", linestyle="--", linewidth=1)
            ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("trace distance D_k")
            ax.grid(True, which="both", alpha=0.3)
        by_round.xaxis.set_major_locator(MaxNLocator(integer=True))
        by_round.set_title(f"{name}: D_k per round")
        by_time.set_title(f"{name}: D_k against modelled time")
        if not any(r.get("round_modelled_s") for r in group):
            _empty(by_time, "no per-round times in these rows")
    fig.suptitle("each curve: the median of its repeats, band: their min to max\n"
                 + _caption(ok, tolerance=tolerance),
                 fontsize="small")
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncols=min(len(handles), 4), fontsize="small")
    return _save(fig, path)


def plot_rounds_to_tolerance(rows: Sequence[Mapping], path: str | os.PathLike, *,
                             iterations: int | None = None,
                             tolerance: float | None = None) -> Path:
    """Rounds to tolerance against swarm size, one line per (link, strategy).

    A point is the mean over the repeats that reached the tolerance, its error bar their
    minimum to maximum, and "k/R" says how many of the R repeats reached it; a size where
    no repeat reached it is an x on the dotted line at `iterations` + 1.
    """
    ok = _ok(rows)
    ceiling = (iterations or max((r["iterations"] for r in ok), default=1)) + 1
    fig = _figure(7.2, 5.0)
    ax = fig.subplots()
    lines: dict[tuple[str, str], dict[int, list[int | None]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for row in ok:
        lines[(row["link"], row["strategy"])][row["robots"]].append(row["rounds_to_tolerance"])
    links = list(dict.fromkeys(r["link"] for r in ok))
    strategies = sorted({r["strategy"] for r in ok})
    order = list(lines)
    for (link, strategy), by_size in lines.items():
        colour = _colour(links.index(link))
        style = _STYLES[strategies.index(strategy) % len(_STYLES)]
        marker = _MARKERS[order.index((link, strategy)) % len(_MARKERS)]
        # side by side, not on top of each other: a small shift per line
        shift = 1.0 + 0.03 * (order.index((link, strategy)) - (len(order) - 1) / 2)
        sizes = sorted(by_size)
        reached = []
        for size in sizes:
            values = [v for v in by_size[size] if v is not None]
            if values:
                reached.append((size * shift, float(np.mean(values)), min(values), max(values),
                                len(values), len(by_size[size])))
        missed = [s for s in sizes if all(v is None for v in by_size[s])]
        label = f"{_label(link, [r for r in ok if r['link'] == link])}, {strategy}"
        if reached:
            xs, ys, lo, hi, _, _ = (np.array(c) for c in zip(*reached, strict=True))
            ax.errorbar(xs, ys, yerr=[ys - lo, hi - ys], marker=marker, color=colour,
                        linestyle=style, capsize=3, label=label)
            for x, y, _, _, k, total in reached:
                if total > 1:
                    ax.annotate(f"{k}/{total}", (x, y), textcoords="offset points",
                                xytext=(4, 4), fontsize="x-small", color=colour)
        if missed:
            ax.plot([s * shift for s in missed], [ceiling] * len(missed), "x", color=colour,
                    markersize=9, label=None if reached else f"{label} (never)")
    if ok:
        ax.axhline(ceiling, color="grey", linestyle=":", linewidth=1,
                   label=f"x: not reached in {ceiling - 1} rounds")
        sizes = sorted({r["robots"] for r in ok})
        if sizes[-1] >= 10 * sizes[0]:
            ax.set_xscale("log")
        ax.set_xticks(sizes, [str(s) for s in sizes])
        ax.set_ylim(bottom=0, top=ceiling * 1.12)
        fig.legend(loc="outside lower center", ncols=2, fontsize="small")
    else:
        _empty(ax)
    fig.suptitle("each point: the mean of the repeats that reached the tolerance, bar: "
                 "their min to max, k/R: how many did\n"
                 + _caption(ok, tolerance=tolerance).replace(" (dashed)", ""),
                 fontsize="small")
    ax.set_xlabel("robots")
    ax.set_ylabel("rounds to tolerance")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def write_plots(rows: Sequence[Mapping], out: str | os.PathLike, *,
                tolerance: float | None = None, iterations: int | None = None) -> list[Path]:
    """The three PNGs (`PLOT_FILES`) into folder `out`; returns their paths."""
    folder = Path(out)
    return [
        plot_latency_cdf(rows, folder / PLOT_FILES[0]),
        plot_distance(rows, folder / PLOT_FILES[1], tolerance=tolerance),
        plot_rounds_to_tolerance(rows, folder / PLOT_FILES[2], iterations=iterations,
                                 tolerance=tolerance),
    ]


def _save(fig: Any, path: str | os.PathLike) -> Path:
    """Save through a temp file and a rename, like the result files."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp")
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return target
