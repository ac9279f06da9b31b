"""RSS growth of a long `qswarm run` after warm-up, per 1 000 rounds and per robot per round.

Run by hand: `python bench/bench_memory.py [--run 100:3000:500:50] [--run 10000:40:10:2]
[--link ideal]`. Each `--run ROBOTS:ROUNDS:WARMUP:TAIL` starts `qswarm run --robots ROBOTS
--iterations ROUNDS+TAIL --tolerance 0 --quiet --json FILE` as a child process (every round
is run, none stops it early) and follows its rounds in the stream it writes beside FILE
(`FILE.rounds.jsonl`, docs/cli.md: a line per round, flushed as the round ends). It reads
the child's resident set size (`VmRSS`) when round WARMUP has ended and when round ROUNDS
has (the TAIL rounds after it keep the child running while it is read), and prints the growth between the two, per 1 000 rounds and per robot per round, with
the child's peak RSS (`VmHWM`) and its wall time. Polling the stream (every 0.1 s) places
each reading within a round or so of its round, which is all a growth over thousands of
rounds needs.

The target (docs/performance.md, "Memory"): after warm-up, under 1 MB per 1 000 rounds at
100 robots.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # for testkit

POLL_S = 0.1


def _status_kb(pid: int, field: str) -> int:
    """A `VmRSS`-style field of /proc/<pid>/status, kB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise KeyError(field)


class _Lines:
    """Counts the lines of the rounds stream as the child writes it (its temp file while
    the run lasts)."""

    def __init__(self, folder: Path, name: str) -> None:
        self._folder, self._name = folder, name
        self._path: Path | None = None
        self._offset = 0
        self.count = 0

    def poll(self) -> int:
        if self._path is None:
            found = sorted(self._folder.glob(f".{self._name}.*.tmp"))
            if not found:
                return 0
            self._path = found[0]
        try:
            with self._path.open("rb") as handle:
                handle.seek(self._offset)
                chunk = handle.read()
        except FileNotFoundError:  # moved into place: the run is over
            return self.count
        whole = chunk.rfind(b"\n") + 1
        self.count += chunk[:whole].count(b"\n")
        self._offset += whole
        return self.count


def measure(robots: int, rounds: int, warm_up: int, tail: int, *, link: str) -> dict:
    """One child run; the RSS at round `warm_up` and at round `rounds`, MB."""
    from qswarm_net.swarm import qswarm_command, rounds_path

    from testkit import free_port

    if not 0 <= warm_up < rounds or tail < 1:
        raise SystemExit(f"need 0 <= WARMUP < ROUNDS and TAIL >= 1: {warm_up}, {rounds}, "
                         f"{tail}")
    with tempfile.TemporaryDirectory(prefix="bench-memory-") as folder:
        out = Path(folder) / "run.json"
        argv = qswarm_command(
            "run", "--robots", str(robots), "--iterations", str(rounds + tail), "--tolerance", "0",
            "--link", link, "--quiet", "--json", str(out),
            "--join-timeout", str(max(30.0, robots / 50)),
            "-l", f"tcp/127.0.0.1:{free_port()}")
        started = time.perf_counter()
        child = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 text=True)
        lines = _Lines(Path(folder), rounds_path(out).name)
        readings: dict[int, tuple[float, float]] = {}
        try:
            for mark in (warm_up, rounds):  # round k has ended once line k + 1 is in
                while lines.poll() < mark + 1:
                    if child.poll() is not None:
                        raise SystemExit(f"qswarm run exited {child.returncode} before "
                                         f"round {mark}: {child.stderr.read()[-2000:]}")
                    time.sleep(POLL_S)
                readings[mark] = (_status_kb(child.pid, "VmRSS") / 1024,
                                  time.perf_counter() - started)
            peak = _status_kb(child.pid, "VmHWM") / 1024
            _, err = child.communicate(timeout=600)
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
        if child.returncode != 0:
            raise SystemExit(f"qswarm run exited {child.returncode}: {err[-2000:]}")
        wall = time.perf_counter() - started
    (rss_a, t_a), (rss_b, t_b) = readings[warm_up], readings[rounds]
    span = rounds - warm_up
    growth = rss_b - rss_a
    return {"robots": robots, "rounds": rounds, "warm_up": warm_up, "link": link,
            "rss_warm_mb": rss_a, "rss_end_mb": rss_b, "growth_mb": growth,
            "per_1000_rounds_mb": growth * 1000 / span,
            "per_robot_round_bytes": growth * 2**20 / span / robots,
            "peak_mb": peak, "round_s": (t_b - t_a) / span, "wall_s": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", metavar="ROBOTS:ROUNDS:WARMUP:TAIL",
                        help="one measurement (repeatable; default 100:3000:500:50 and "
                             "10000:40:10:2)")
    parser.add_argument("--link", default="ideal")
    args = parser.parse_args()
    runs = args.run or ["100:3000:500:50", "10000:40:10:2"]
    print(f"{'robots':>7} {'rounds':>7} {'warm':>5} {'RSS warm':>9} {'RSS end':>8} "
          f"{'growth':>7} {'/1000 rounds':>12} {'/robot/round':>12} {'peak':>7} "
          f"{'round':>8}", flush=True)
    for spec in runs:
        robots, rounds, warm_up, tail = (int(x) for x in spec.split(":"))
        r = measure(robots, rounds, warm_up, tail, link=args.link)
        print(f"{r['robots']:>7} {r['rounds']:>7} {r['warm_up']:>5} "
              f"{r['rss_warm_mb']:>7.1f}MB {r['rss_end_mb']:>6.1f}MB "
              f"{r['growth_mb']:>5.1f}MB {r['per_1000_rounds_mb']:>10.2f}MB "
              f"{r['per_robot_round_bytes']:>11.1f}B {r['peak_mb']:>5.0f}MB "
              f"{r['round_s'] * 1e3:>6.1f}ms", flush=True)


if __name__ == "__main__":
    main()
