"""`qswarm run`'s summary and progress as a log file sees them: no terminal, 80 columns."""

from __future__ import annotations

import json
import os
import re

import numpy as np

from testkit import free_port, run_qswarm


def test_summary_fits_80_columns_and_progress_shows_without_a_terminal(tmp_path):
    env = {**os.environ, "COLUMNS": "80"}
    done = run_qswarm("run", "--robots", "3", "--iterations", "150", "--tolerance", "1e-12",
                      "--time-scale", "4", "--listen", f"tcp/127.0.0.1:{free_port()}",
                      "--json", str(tmp_path / "run.json"), timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    assert all(len(line) <= 80 for line in done.stdout.splitlines())
    assert re.search(r"^round 150/150  D = \S+  reports 3  missing 0", done.stderr, re.MULTILINE)
    result = json.loads((tmp_path / "run.json").read_text())
    final = result["final"]["trace_distance"]
    assert final < 1e-3  # small: printed in scientific notation, not as 0.000...
    assert re.search(rf"final trace distance\s+│ {final:.3e}", done.stdout)
    assert re.search(r"time scale\s+│ 4 \(modelled delays run 4x faster\)", done.stdout)
    pops = dict(re.findall(r"(\|[01]{3}>) ([0-9.]+)", done.stdout))
    rho = np.asarray(result["final"]["rho_swarm"])
    assert list(pops) == [f"|{i:03b}>" for i in range(8)]
    assert np.allclose([float(v) for v in pops.values()], np.diagonal(rho[..., 0]), atol=5e-4)
