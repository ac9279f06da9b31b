"""Setup time and round latency of a swarm spread over processes, against one process.

Run by hand: `python bench/bench_processes.py [--robots 100] [--processes 1,2,4]
[--rounds 20] [--link ideal] [--repeat 1]`.

Each configuration is a real `qswarm launch` (a router, a coordinator and K agents
processes on loopback) run for a fixed number of rounds with the tolerance at 0. Setup is
the wall time from the launcher's start to MissionStart (every process started, connected,
the robots announced); a round's latency is the coordinator's wall time per round, round 0
left out. The baseline, measured in the same run, is `qswarm run` with the same flags: every
node in one process on one session; its setup is the process's wall time minus its rounds.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from qswarm_net.swarm import qswarm_command


def _flags(args: argparse.Namespace) -> list[str]:
    return ["--robots", str(args.robots), "--iterations", str(args.rounds), "--tolerance", "0",
            "--link", args.link, "--strategy", "cptp", "--quiet"]


def _round_p50(data: dict) -> float:
    return float(np.percentile([r["wall_s"] for r in data["rounds"][1:]], 50) * 1e3)


def one_process(args: argparse.Namespace, folder: Path) -> dict:
    out = folder / "run.json"
    t0 = time.perf_counter()
    subprocess.run(qswarm_command("run", *_flags(args), "--json", str(out)), check=True,
                   capture_output=True, timeout=600)
    total = time.perf_counter() - t0
    data = json.loads(out.read_text())
    setup = total - sum(r["wall_s"] for r in data["rounds"])
    return {"processes": 0, "setup_s": setup, "p50_ms": _round_p50(data),
            "reports_min": min(r["reports"] for r in data["rounds"])}


def launched(args: argparse.Namespace, folder: Path, processes: int) -> dict:
    out = folder / f"launch-{processes}.json"
    subprocess.run(qswarm_command("launch", *_flags(args), "--processes", str(processes),
                                  "--json", str(out), "--logs", str(folder / f"logs-{processes}")),
                   check=True, capture_output=True, timeout=600)
    data = json.loads(out.read_text())
    return {"processes": processes, "setup_s": data["time"]["setup_s"],
            "p50_ms": _round_p50(data),
            "reports_min": min(r["reports"] for r in data["rounds"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--processes", default="1,2,4")
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--link", default="ideal")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    counts = [int(k) for k in args.processes.split(",")]
    rows: dict[int, list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-processes-") as tmp:
        folder = Path(tmp)
        for _ in range(args.repeat):  # alternate, so that every setting sees the same host
            rows.setdefault(0, []).append(one_process(args, folder))
            for k in counts:
                rows.setdefault(k, []).append(launched(args, folder, k))
    base = rows[0]
    base_setup = float(np.median([r["setup_s"] for r in base]))
    base_p50 = float(np.median([r["p50_ms"] for r in base]))
    print(f"{args.robots} robots, link {args.link}, {args.rounds} rounds, cptp; "
          f"median of {args.repeat}")
    print(f"{'processes':>10} {'setup s':>9} {'x 1-proc':>9} {'round p50 ms':>13} "
          f"{'x 1-proc':>9} {'min reports':>12}")
    for k, runs in rows.items():
        setup = float(np.median([r["setup_s"] for r in runs]))
        p50 = float(np.median([r["p50_ms"] for r in runs]))
        label = "run (1)" if k == 0 else str(k)
        print(f"{label:>10} {setup:9.2f} {setup / base_setup:9.2f} {p50:13.2f} "
              f"{p50 / base_p50:9.2f} {min(r['reports_min'] for r in runs):12d}")


if __name__ == "__main__":
    main()
