"""A seeded run and the paper table give the numbers they gave before the code was reorganised.

The expected values in `data/behaviour_before_refactor.json` were recorded from the code as
it was before its modules were reorganised (the agent's parts, the quantum math's one home,
the shared round planning): `qswarm run --robots 20 --link ideal --strategy cptp
--iterations 15 --seed 3 --json FILE` and `qswarm paper --table --json -`. A value recorded
from earlier code is the point here: a reorganisation must not move behaviour. If a later
change of the algorithm moves these numbers on purpose, record them again and say why.

Recorded again once, on purpose: each robot's start position now derives from (seed, robot
id) alone (a robot behaves the same whichever process hosts it), where the launcher used to
draw every start from one stream of the seed. The run's final distance moved from
0.017861047815882485 to 0.017083598403239357; the paper table did not move.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from testkit import free_port, run_qswarm

TIMEOUT = 90
RECORDED = json.loads((Path(__file__).parent / "data" / "behaviour_before_refactor.json")
                      .read_text())
TOL = 1e-12  # reordering float arithmetic may move the last bits, nothing more


def test_the_seeded_cptp_run_follows_the_recorded_distances(tmp_path):
    out = tmp_path / "run.json"
    listen = ["--listen", f"tcp/127.0.0.1:{free_port()}"]
    proc = run_qswarm(*RECORDED["run"]["command"], "--quiet", "--json", str(out), *listen,
                      timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    expected = RECORDED["run"]
    assert data["final"]["trace_distance"] == pytest.approx(expected["final_trace_distance"],
                                                            abs=TOL)
    assert data["converged"] is expected["converged"]
    assert len(data["rounds"]) == len(expected["rounds"])
    for got, want in zip(data["rounds"], expected["rounds"], strict=True):
        assert got["round"] == want["round"]
        assert got["reports"] == want["reports"]
        assert got["trace_distance"] == pytest.approx(want["trace_distance"], abs=TOL)
        if want["predicted_distance"] is None:
            assert got["predicted_distance"] is None
        else:
            assert got["predicted_distance"] == pytest.approx(want["predicted_distance"], abs=TOL)


def test_the_paper_table_rows_are_the_recorded_ones():
    proc = run_qswarm("paper", "--table", "--json", "-", timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    expected = RECORDED["paper_table"]
    assert data["checkpoints"] == expected["checkpoints"]
    assert data["initial_distance"] == pytest.approx(expected["initial_distance"], abs=TOL)
    assert [row["strategy"] for row in data["rows"]] == [r["strategy"] for r in expected["rows"]]
    for got, want in zip(data["rows"], expected["rows"], strict=True):
        assert got["params"] == want["params"], want["strategy"]
        assert got["paper"] == want["paper"], want["strategy"]
        assert got["ours"] == pytest.approx(want["ours"], abs=TOL), want["strategy"]
        assert got["model"] == pytest.approx(want["model"], abs=TOL), want["strategy"]
