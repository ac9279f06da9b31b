"""`qswarm links` as a user runs it: a subprocess with a timeout."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from testkit import run_qswarm

TIMEOUT = 60


def semtech_ms(pl: int, sf: int) -> float:
    """LoRa time on air, BW 125 kHz, CR 4/5, CRC on, explicit header, 8 preamble symbols."""
    t_sym = 2**sf / 125e3
    de = 1 if t_sym > 0.016 else 0
    n = 8 + max(math.ceil((8 * pl - 4 * sf + 28 + 16) / (4 * (sf - 2 * de))) * 5, 0)
    return ((8 + 4.25) + n) * t_sym * 1e3


def test_links_payload_table_lists_every_profile_with_its_airtime(tmp_path: Path) -> None:
    done = run_qswarm("links", "--payload", "24", cwd=tmp_path, timeout=TIMEOUT)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    for name in ("ideal", "wifi", "zigbee", "ble", "lora", "lora-sf7", "lora-sf12"):
        assert f" {name} " in out
    # 24 B + 13 B LoRaWAN header at SF7 and SF12
    assert f"{semtech_ms(37, 7):.2f} ms" in out
    assert f"{semtech_ms(37, 12) / 1e3:.3f} s" in out
    # zigbee: (24 + 47) B at 32 us per byte
    assert f"{(24 + 47) * 32e-3:.3f} ms" in out


def test_links_json_for_one_toml_profile(tmp_path: Path) -> None:
    path = tmp_path / "slow.toml"
    path.write_text('base = "zigbee"\nmax_payload_bytes = 20\n', encoding="utf-8")
    done = run_qswarm("links", "--link", str(path), "--payload", "50", "--json", cwd=tmp_path,
                      timeout=TIMEOUT)
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)
    assert row["name"] == "slow"
    assert row["fragments"] == 3
    assert row["airtime_s"] == pytest.approx((20 + 47 + 20 + 47 + 10 + 47) * 32e-6)


def test_links_json_writes_an_unlimited_rate_as_null(tmp_path: Path) -> None:
    done = run_qswarm("links", "--link", "ideal", "--payload", "10", "--json", cwd=tmp_path,
                      timeout=TIMEOUT)
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)
    assert row["max_rate_per_s"] is None and row["airtime_s"] == 0.0


def test_links_bad_arguments_name_the_field(tmp_path: Path) -> None:
    done = run_qswarm("links", "--link", "smoke-signals", cwd=tmp_path, timeout=TIMEOUT)
    assert done.returncode == 2
    assert "link" in done.stderr and "wifi" in done.stderr and "lora-sf12" in done.stderr
    bad = run_qswarm("links", "--payload", "-4", cwd=tmp_path, timeout=TIMEOUT)
    assert bad.returncode == 2 and "payload" in bad.stderr
    scale = run_qswarm("links", "--time-scale", "0", cwd=tmp_path, timeout=TIMEOUT)
    assert scale.returncode == 2 and "time_scale" in scale.stderr


def test_links_tables_fit_80_columns_without_cutting_a_value(tmp_path: Path) -> None:
    import os

    done = run_qswarm("links", "--payload", "89", "--time-scale", "10", cwd=tmp_path,
                      timeout=TIMEOUT, env={**os.environ, "COLUMNS": "80"})
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80 and "…" not in done.stdout
    zigbee = next(line.split() for line in lines if line.split()[:2] == ["zigbee", "2"])
    # 89 B on zigbee: fragments of 84 and 5 B, each with 47 B of overhead, at 32 us per byte
    assert zigbee[2:4] == [f"{(84 + 47 + 5 + 47) * 32e-3:.3f}", "ms"]
    assert "zigbee-noisy" in done.stdout  # the shipped profiles are listed too
