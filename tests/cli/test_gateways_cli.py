"""`qswarm launch --gateways 2` and `qswarm run --gateways 2`: the coordinator sums two
partials a round covering every robot, and gives the flat mission's D_k."""

from __future__ import annotations

import json

from qswarm_net.testing import free_endpoint

from testkit import run_qswarm

TIMEOUT = 90
MISSION = ["--robots", "8", "--strategy", "cptp", "--seed", "3", "--iterations", "3",
           "--tolerance", "0", "--quiet"]


def test_launch_with_two_gateways_sums_two_partials_a_round_as_the_flat_run(tmp_path):
    sited, flat = tmp_path / "sited.json", tmp_path / "flat.json"
    proc = run_qswarm("launch", *MISSION, "--processes", "2", "--gateways", "2",
                      "--json", str(sited), "--logs", str(tmp_path / "logs"),
                      "-l", free_endpoint(), timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    proc = run_qswarm("run", *MISSION, "--json", str(flat), "-l", free_endpoint(),
                      timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    a, b = json.loads(flat.read_text()), json.loads(sited.read_text())
    assert b["schema"] == 14 and b["config"]["gateways"] == 2
    assert [(r["reports"], r["partials"]) for r in b["rounds"]] == [(8, 2)] * 4
    assert [r["partials"] for r in a["rounds"]] == [0] * 4
    for x, y in zip(a["rounds"], b["rounds"], strict=True):
        assert abs(x["trace_distance"] - y["trace_distance"]) < 1e-9


def test_a_secure_launch_with_two_gateways_converges_with_two_partials_a_round(tmp_path):
    keys = tmp_path / "keys"
    port = free_endpoint().rsplit(":", 1)[1]
    proc = run_qswarm("secure", "init", str(keys), "--robots", "4", "--gateways", "2",
                      "--port", port, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    mission = ["--robots", "4", "--strategy", "cptp", "--seed", "3", "--iterations", "60",
               "--quiet"]
    sited = tmp_path / "sited.json"
    proc = run_qswarm("launch", *mission, "--secure", str(keys), "--gateways", "2",
                      "--json", str(sited), "--logs", str(tmp_path / "logs"), timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    b = json.loads(sited.read_text())  # (the flat run's D_k: the insecure launch's test)
    assert b["converged"] and b["rounds_run"] < 60
    assert {(r["reports"], r["partials"]) for r in b["rounds"]} == {(4, 2)}
    distances = [r["trace_distance"] for r in b["rounds"]]
    assert distances[-1] < b["config"]["tolerance"] < distances[0]
    assert b["rejected_input"]["total"] == 0 and not b["messages"]["rejected_by_cause"]
    for site in (0, 1):
        gateway = json.loads((tmp_path / "logs" / f"gateway-{site}.json").read_text())
        assert gateway["counters"] == {"partials": len(b["rounds"])}
        assert gateway["rejected"] == {}  # every report of its site took its tag check


def test_a_secure_folder_made_for_other_gateways_is_refused(tmp_path):
    proc = run_qswarm("secure", "init", str(tmp_path / "keys"), "--robots", "4",
                      "--gateways", "3", "--port", free_endpoint().rsplit(":", 1)[1],
                      timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    for argv in (["launch", "--robots", "4"], ["gateway", "--site", "0"]):
        proc = run_qswarm(*argv, "--gateways", "2", "--secure", str(tmp_path / "keys"),
                          timeout=TIMEOUT)
        assert proc.returncode == 2, proc.stderr
        assert "gateways: the mission has 2 gateways" in proc.stderr


def test_gateways_with_a_strategy_without_quantum_states_is_refused(tmp_path):
    proc = run_qswarm("run", "--robots", "4", "--strategy", "classical", "--gateways", "2",
                      timeout=TIMEOUT)
    assert proc.returncode == 2
    assert "gateways" in proc.stderr


def test_a_gateway_refuses_a_site_the_mission_has_not():
    proc = run_qswarm("gateway", "--site", "2", "--gateways", "2", timeout=TIMEOUT)
    assert proc.returncode == 2 and "site: 2 is not a site" in proc.stderr


def test_a_coordinator_without_its_gateways_names_the_missing_sites():
    proc = run_qswarm("coordinator", *MISSION, "--gateways", "2", "--join-timeout", "0.5",
                      "-l", free_endpoint(), timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    assert "0 of 2 gateways answered within 0.5 s (missing sites: 0, 1)" in proc.stderr
