"""What `qswarm run` prints: distances, rho_swarm at 80 columns, progress without a terminal."""

from __future__ import annotations

import io
import re

import numpy as np
from rich.console import Console

from qswarm_net.cli._matrix import basis_labels, matrix_lines, population_lines
from qswarm_net.cli._progress import RoundProgress
from qswarm_net.cli._summary import _fmt, print_summary


def _density(rng: np.random.Generator, dim: int, *, real: bool) -> np.ndarray:
    a = rng.normal(size=(dim, dim)) + (0 if real else 1j * rng.normal(size=(dim, dim)))
    rho = a @ a.conj().T
    return rho / np.trace(rho)


def test_small_distances_are_not_printed_as_zero():
    assert _fmt(4.2e-7) == "4.200e-07" and float(_fmt(4.2e-7)) == 4.2e-7
    assert _fmt(0.0123456) == "0.012346" and _fmt(None) == "-"


def test_populations_and_a_real_matrix_fit_80_columns_with_labels():
    rho = _density(np.random.default_rng(3), 8, real=True)
    pops = population_lines(rho)
    assert all(len(line) <= 80 for line in pops)
    found = re.findall(r"(\|[01]{3}>) ([0-9.]+)", " ".join(pops))
    assert [label for label, _ in found] == basis_labels(8)
    assert np.allclose([float(v) for _, v in found], np.diag(rho).real, atol=5e-4)
    lines = matrix_lines(rho)
    assert all(len(line) <= 80 for line in lines)
    assert lines[0].split() == basis_labels(8)
    values = np.array([[float(v) for v in line.split()[1:]] for line in lines[1:]])
    assert np.allclose(values, rho.real, atol=1e-4)


def test_a_complex_matrix_shows_its_imaginary_parts():
    rho = _density(np.random.default_rng(4), 4, real=False)
    rows = [line.split()[1:] for line in matrix_lines(rho)[1:]]
    values = np.array([[complex(v) for v in row] for row in rows])
    assert np.allclose(values, rho, atol=1e-4)  # 4 decimals per part
    assert basis_labels(4) == ["|00>", "|01>", "|10>", "|11>"]


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_without_a_terminal_progress_is_a_line_about_every_10_s_and_the_last_round():
    out = io.StringIO()
    clock = _Clock()
    progress = RoundProgress(Console(file=out, width=80), 40, clock=clock)
    assert not Console(file=out).is_terminal
    progress.start()
    for k in range(41):  # one round every 0.75 s: 30 s in all
        clock.now = 0.75 * k
        progress.update({"round": k, "trace_distance": 0.5 / (k + 1), "reports": 3,
                         "missing": 0})
    progress.stop()
    lines = out.getvalue().splitlines()
    rounds = [int(re.match(r"round (\d+)/40 ", line)[1]) for line in lines]
    times = [0.75 * k for k in rounds]
    assert rounds[-1] == 40 and len(lines) == 3  # at 10.5 s and 21 s, and the last at 30 s
    assert times[0] >= 10 and times[1] - times[0] >= 10
    assert "D = 1.220e-02  reports 3  missing 0  (30 s)" in lines[-1]


def _summary_text(data: dict) -> str:
    out = io.StringIO()
    print_summary(Console(file=out, width=80), data)
    return out.getvalue()


def _result(rng: np.random.Generator, *, rounds: int, limit: int, unadmitted: int = 0,
            collisions: int = 0, given_up: int = 0) -> dict:
    """A run's JSON dict (the shape `SwarmResult.as_dict()` gives) with seeded distances."""
    distances = np.sort(rng.uniform(1e-3, 0.9, size=rounds))[::-1]
    records = [{"round": k, "trace_distance": float(d), "reports": 4, "missing": 0}
               for k, d in enumerate(distances)]
    return {
        "robots": 4, "link": "zigbee", "strategy": "cptp", "config": {"iterations": limit},
        "rounds": records, "converged": True,
        "initial": {"trace_distance": records[0]["trace_distance"]},
        "final": {"trace_distance": records[-1]["trace_distance"], "rho_swarm": None},
        "time": {"wall_s": 1.0, "modelled_s": 2.0},
        "messages": {"sent": 10, "delivered": 30, "stale": 0, "rejected": 0,
                     "dropped": {"collision": given_up} if given_up else {}},
        "rejected_input": {"bus": {}, "coordinator": {}, "robots": {}, "total": 0},
        "membership": {"unadmitted": unadmitted},
        "link_stats": {"collisions": collisions, "drops": {"collision": given_up}},
        "latency_ms": {},
    }


def test_the_summary_numbers_rounds_as_the_progress_line_does():
    rng = np.random.default_rng(8)
    for rounds, limit in ((int(rng.integers(2, 60)), 200), (31, 30)):
        data = _result(rng, rounds=rounds, limit=limit)
        out = io.StringIO()
        progress = RoundProgress(Console(file=out, width=80), limit)
        progress.start()
        for record in data["rounds"]:
            progress.update(record)
        progress.stop()
        last_line = re.match(r"round (\d+/\d+) ", out.getvalue().splitlines()[-1])[1]
        row = re.search(r"rounds\s+│ (\S+)", _summary_text(data))[1]
        assert row == last_line == f"{rounds - 1}/{limit}"


def test_unadmitted_members_are_not_rejected_input():
    text = _summary_text(_result(np.random.default_rng(9), rounds=5, limit=5, unadmitted=2))
    assert "rejected input: 0" in text
    assert re.search(r"unadmitted members\s+│ 2 ", text)


def test_collisions_are_the_medium_count_beside_the_frames_given_up():
    text = _summary_text(_result(np.random.default_rng(10), rounds=3, limit=3,
                                 collisions=17, given_up=4))
    assert "collisions: 17 collided transmissions, 4 frames given up" in text
    assert "collision 4" in text  # the same figure among the drops by cause
