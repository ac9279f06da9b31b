"""`qswarm experiment latency` as a user runs it: a subprocess, then --resume, then bad flags."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import time

import pytest

from qswarm_net.cli import main

from testkit import check_png, free_port, qswarm_process, run_qswarm


def test_sweep_writes_csv_json_and_plots_then_resume_skips_it(tmp_path):
    out = tmp_path / "sweep"
    flags = ["experiment", "latency", "--links", "ideal,zigbee", "--robots", "3,5",
             "--strategies", "cptp", "--iterations", "3", "--time-scale", "10", "--seed", "4",
             "--out", str(out), "--first-port", str(free_port())]

    first = run_qswarm(*flags)

    assert first.returncode == 0, first.stderr
    assert "4 runs executed (0 failed), 0 skipped" in first.stderr
    with (out / "results.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert sorted((t["link"], int(t["robots"])) for t in table) == [
        ("ideal", 3), ("ideal", 5), ("zigbee", 3), ("zigbee", 5)]
    assert {t["status"] for t in table} == {"ok"}
    assert {int(t["seed"]) for t in table} == {4}
    for name in ("latency_cdf.png", "distance.png", "rounds_to_tolerance.png"):
        check_png(out / name)
    runs = json.loads((out / "results.json").read_text())["runs"]
    # the summary table on standard output: one line per combination, within 80 columns
    lines = first.stdout.splitlines()
    assert all(len(line) <= 80 for line in lines)
    table_rows = [line.split() for line in lines if line.split()[:1] in (["ideal"], ["zigbee"])]
    assert [(r[0], int(r[1]), r[2], r[3]) for r in table_rows] == [
        ("ideal", 3, "cptp", "1/1"), ("ideal", 5, "cptp", "1/1"),
        ("zigbee", 3, "cptp", "1/1"), ("zigbee", 5, "cptp", "1/1")]
    finals = {(t["link"], int(t["robots"])): float(t["final_distance"]) for t in table}
    for r in table_rows:
        assert float(r[6]) == pytest.approx(finals[(r[0], int(r[1]))], rel=1e-2)
    for run in runs:  # the per-round modelled times the distance plot's time panel uses
        assert len(run["round_modelled_s"]) == run["rounds"]
        assert sum(run["round_modelled_s"]) == pytest.approx(run["modelled_s"])

    second = run_qswarm(*flags, "--resume", "--quiet")

    assert second.returncode == 0, second.stderr
    assert "0 runs executed (0 failed), 4 skipped" in second.stderr
    assert json.loads((out / "results.json").read_text())["runs"] == runs


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--links", "ideal,wlan", "--robots", "3"], ["links", "'wlan'", "zigbee", "lora-sf7"]),
        (["--links", "ideal", "--robots", "3,x"], ["robots", "'x'", "whole number"]),
        (["--links", "ideal", "--robots", "3", "--strategies", "greedy"],
         ["strategies", "hybrid, cptp, pure-cptp"]),
        (["--links", "ideal", "--robots", "3", "--repeats", "two"], ["repeats", "whole number"]),
        (["--links", "ideal", "--robots", "3", "--time-scale", "fast"], ["time_scale", "> 0"]),
        (["--links", "ideal", "--robots", "3", "--time-scale", "wifi=2"],
         ["time_scale", "'wifi'", "ideal"]),
        (["--links", "ideal", "--robots", "5,3", "--processes", "4"],
         ["processes", "4 processes for 3 robots"]),
        (["--links", "ideal", "--robots", "3", "--processes", "-1"], ["processes", ">= 0"]),
    ],
)
def test_a_bad_flag_names_the_field_and_the_allowed_values(tmp_path, capsys, flags, words):
    code = main(["experiment", "latency", *flags, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    for word in words:
        assert word in err
    assert not (tmp_path / "o").exists()  # nothing ran


def test_experiment_without_a_name_prints_the_list(capsys):
    assert main(["experiment"]) == 2
    assert "latency" in capsys.readouterr().out


def test_ctrl_c_keeps_the_finished_runs_and_exits_130(tmp_path):
    out = tmp_path / "sweep"
    # lora-sf7 in real time: its first round alone waits two minutes for reports.
    flags = ["experiment", "latency", "--links", "ideal,lora-sf7", "--robots", "2,3",
             "--iterations", "5", "--tolerance", "0", "--out", str(out), "--quiet",
             "--first-port", str(free_port())]
    with qswarm_process(*flags, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        # Wait (bounded) until the two ideal runs are on disk.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                runs = json.loads((out / "results.json").read_text())["runs"]
            except (OSError, ValueError):
                runs = []
            if len(runs) >= 2:
                break
            time.sleep(0.05)
        else:
            pytest.fail("no run finished within 60 s")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    runs = json.loads((out / "results.json").read_text())["runs"]
    assert [(r["link"], r["robots"], r["status"]) for r in runs] == [
        ("ideal", 2, "ok"), ("ideal", 3, "ok")]
    check_png(out / "distance.png")
