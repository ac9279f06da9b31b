"""Sweeps over link profiles, swarm sizes and strategies (`qswarm experiment latency`):
the grid of runs, running them, their rows in CSV and JSON, and the plots."""

from qswarm_net.experiments._grid import (
    RunSpec,
    SweepConfig,
    parse_links,
    parse_robots,
    parse_strategies,
    parse_time_scale,
    plan_runs,
)
from qswarm_net.experiments._metrics import (
    DELIVERY_FAMILIES,
    QUANTILE_GRID,
    delivery_ratios,
    latency_quantiles,
    report_ratio,
    rounds_to_tolerance,
)
from qswarm_net.experiments._plots import (
    CDF_FAMILIES,
    PLOT_FILES,
    distance_bands,
    latency_cdf,
    plot_distance,
    plot_latency_cdf,
    plot_rounds_to_tolerance,
    write_plots,
)
from qswarm_net.experiments._progress import SweepProgress
from qswarm_net.experiments._results import (
    CSV_FILE,
    JSON_FILE,
    RESULTS_SCHEMA,
    csv_columns,
    csv_row,
    failed_row,
    load_results,
    ok_row,
    write_results,
)
from qswarm_net.experiments._summary import SUMMARY_COLUMNS, summary_rows
from qswarm_net.experiments._sweep import Runner, RunOutcome, SweepReport, run_one, run_sweep

__all__ = [
    "CDF_FAMILIES",
    "CSV_FILE",
    "DELIVERY_FAMILIES",
    "JSON_FILE",
    "PLOT_FILES",
    "QUANTILE_GRID",
    "RESULTS_SCHEMA",
    "SUMMARY_COLUMNS",
    "RunOutcome",
    "RunSpec",
    "Runner",
    "SweepConfig",
    "SweepProgress",
    "SweepReport",
    "csv_columns",
    "csv_row",
    "delivery_ratios",
    "distance_bands",
    "failed_row",
    "latency_cdf",
    "latency_quantiles",
    "load_results",
    "ok_row",
    "parse_links",
    "parse_robots",
    "parse_strategies",
    "parse_time_scale",
    "plan_runs",
    "plot_distance",
    "plot_latency_cdf",
    "plot_rounds_to_tolerance",
    "report_ratio",
    "rounds_to_tolerance",
    "run_one",
    "run_sweep",
    "summary_rows",
    "write_plots",
    "write_results",
]
