"""Encode + decode throughput of every kind against plain msgpack (run by hand).

For each kind: the time of `decode(encode(msg, ...))` (validation, message and envelope
construction included) and of the floor, `msgpack.unpackb(msgpack.packb(x))` of the same
frame's plain form x (envelope and body, as a plain msgpack reader sees it), measured in
alternating runs in the same process. A run's ratio is floor time / codec time (above 1 the
codec is faster); the table shows the median over `--repeat` runs, so a busy machine slows
both alike. Targets: median over kinds >= 1.0, vector kinds (StateReport, MixingUpdate)
>= 0.5. Also shows encode and decode alone, building the message, and, for messages with
vectors, "numpy us": the least numpy work any array-valued field costs (per vector: one
`tobytes` to encode, one `frombuffer` and one `astype` to decode), all in microseconds.

    python bench/bench_protocol.py [--seconds 0.05] [--repeat 15] [--only StateReport]
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit
from collections.abc import Callable

import msgpack
import msgspec
import numpy as np

import protocol as p

SENDER, SEQ = 1000, 10**6


def samples(rng: np.random.Generator) -> list[tuple[str, Callable[[], object]]]:
    """(label, builder) of one typical message of every kind (MixingUpdate at 1 and 10 000
    robots); the builder makes the message, so that building can be timed too."""
    psi = rng.normal(size=8) + 1j * rng.normal(size=8)
    psi /= np.linalg.norm(psi)
    real = np.abs(psi)
    real /= np.linalg.norm(real)
    n = 10_000
    cells = bytes(rng.integers(-1, 101, 256, dtype=np.int8))
    ids, gammas = np.arange(1, n + 1), rng.uniform(0, 1, n)
    cov = np.eye(3).ravel() * 0.01
    return [
        ("StatusUpdate", lambda: p.StatusUpdate(0.87, p.RobotMode.ACTIVE, 0)),
        ("ErrorAlert", lambda: p.ErrorAlert(17, 2, "left wheel encoder stalled")),
        ("LowBattery", lambda: p.LowBattery(0.12, 540.0)),
        ("PositionUpdate", lambda: p.PositionUpdate(12.5, -3.25, 1.5707)),
        ("PositionUpdate (covariance)", lambda: p.PositionUpdate(12.5, -3.25, 1.5707, cov)),
        ("MapFragment", lambda: p.MapFragment(0.0, 0.0, 0.05, 16, 16, cells)),
        ("LandmarkDetected", lambda: p.LandmarkDetected(42, 3.5, 7.25, 0.9)),
        ("TaskAnnounce", lambda: p.TaskAnnounce(7, 10.0, 20.0, 3, 120.0)),
        ("TaskClaim", lambda: p.TaskClaim(7, 14.2)),
        ("TaskStatus", lambda: p.TaskStatus(7, p.TaskState.IN_PROGRESS, 0.4)),
        ("TaskComplete", lambda: p.TaskComplete(7, True)),
        ("MoveIntent", lambda: p.MoveIntent(1.0, 2.0, 0.3, -0.1, 2.0)),
        ("ObstacleDetected", lambda: p.ObstacleDetected(4.0, 5.0, 0.5)),
        ("FormationUpdate", lambda: p.FormationUpdate(2, 5, 1.5)),
        ("ConsensusValue", lambda: p.ConsensusValue(3, 0.731, 12)),
        ("Decision", lambda: p.Decision(3, 0.73, 998)),
        ("ResourceAvailable", lambda: p.ResourceAvailable(1, 2.5)),
        ("RoleAssignment", lambda: p.RoleAssignment(1000, p.Role.SCOUT)),
        ("LoadTransfer", lambda: p.LoadTransfer(1001, 7, 0.5)),
        ("MissionStart", lambda: p.MissionStart(1, 0.8, 0.6)),
        ("MissionPause", lambda: p.MissionPause(1)),
        ("MissionResume", lambda: p.MissionResume(1)),
        ("MissionComplete", lambda: p.MissionComplete(1, True)),
        ("GlobalAlert", lambda: p.GlobalAlert(1, 5, "battery swap at the dock")),
        ("StateReport (real)", lambda: p.StateReport(12, p.Encoding.PLANE_S, real, 0.4, 0.6, 0.2)),
        ("StateReport (complex)", lambda: p.StateReport(12, p.Encoding.PLANE_S, psi, 0.4, 0.6, 0.2)),
        ("MixingUpdate (1 robot)", lambda: p.MixingUpdate(12, real, np.array([1000]), np.array([0.3]))),
        ("MixingUpdate (10000 robots)", lambda: p.MixingUpdate(12, real, ids, gammas)),
        ("TargetCloud", lambda: p.TargetCloud(12, 0.8, 0.6, 0.05)),
        ("RoundSummary", lambda: p.RoundSummary(12, 0.0421, 998, 2)),
    ]


def _number(fn: Callable[[], object], seconds: float) -> int:
    n, t = timeit.Timer(fn).autorange()
    return max(1, int(n * seconds / t))


def alternate(fns: list[Callable[[], object]], seconds: float, repeat: int) -> list[list[float]]:
    """Seconds per call of each function in each of `repeat` rounds; in a round the functions
    run one after the other, so that a busy machine slows all of them alike."""
    timers = [timeit.Timer(fn) for fn in fns]
    numbers = [_number(fn, seconds) for fn in fns]
    rounds = []
    for _ in range(repeat):
        rounds.append([t.timeit(n) / n for t, n in zip(timers, numbers, strict=True)])
    return rounds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.05, help="length of one timing run")
    ap.add_argument("--repeat", type=int, default=15, help="alternating rounds per kind")
    ap.add_argument("--only", default="", help="time only the messages whose label has this")
    args = ap.parse_args()
    rng = np.random.default_rng(7)
    stamp = time.time_ns()
    head = f"{'message':<29}{'bytes':>7}{'floor us':>10}{'ours us':>9}{'enc us':>8}{'dec us':>8}"
    print(f"{head}{'build us':>10}{'ratio':>7}{'numpy us':>10}")
    ratios: dict[str, float] = {}
    for label, make in samples(rng):
        if args.only not in label:
            continue
        msg = make()
        data = p.encode(msg, SENDER, SEQ, stamp)
        plain = msgpack.unpackb(data)  # the frame as a plain msgpack reader sees it
        assert msgpack.packb(plain) == data and type(p.decode(data).message) is type(msg)

        def ours(msg: object = msg) -> object:
            return p.decode(p.encode(msg, SENDER, SEQ, stamp))  # type: ignore[arg-type]

        def floor(plain: object = plain) -> object:
            return msgpack.unpackb(msgpack.packb(plain))

        def enc(msg: object = msg) -> object:
            return p.encode(msg, SENDER, SEQ, stamp)  # type: ignore[arg-type]

        def dec(data: bytes = data) -> object:
            return p.decode(data)

        vectors = [v for v in msgspec.structs.astuple(msg) if isinstance(v, np.ndarray)]
        bins = [np.zeros(len(v), np.float32).tobytes() for v in vectors]

        def numpy_minimum(vectors: list = vectors, bins: list = bins) -> object:
            for v, b in zip(vectors, bins, strict=True):
                v.tobytes()
                np.frombuffer(b, np.float32).astype(v.dtype)
            return None

        fns = [floor, ours, enc, dec, make] + ([numpy_minimum] if vectors else [])
        rounds = alternate(fns, args.seconds, args.repeat)
        ratio = statistics.median(r[0] / r[1] for r in rounds)
        ratios[label] = ratio
        us = [statistics.median(r[i] for r in rounds) * 1e6 for i in range(len(fns))]
        cols = "".join(f"{u:>{w}.2f}" for u, w in zip(us, (10, 9, 8, 8, 10), strict=False))
        numpy_col = f"{us[5]:>10.2f}" if vectors else f"{'':>10}"
        print(f"{label:<29}{len(data):>7}{cols}{ratio:>7.2f}{numpy_col}")
    vector = [r for k, r in ratios.items() if k.startswith(("StateReport", "MixingUpdate"))]
    print(f"ratio floor/ours: median over kinds {statistics.median(ratios.values()):.2f} "
          f"(target >= 1.0), min {min(ratios.values()):.2f}", end="")
    if vector:
        print(f"; vector kinds median {statistics.median(vector):.2f}, min {min(vector):.2f} "
              "(target >= 0.5)", end="")
    print()


if __name__ == "__main__":
    main()
