"""`qswarm paper` as a user runs it: a subprocess with a timeout."""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import pytest

from testkit import run_qswarm

TIMEOUT = 60

# What algorithm.md section 5 says of each quantity (our reading, see docs/quantum.md).
EXPECTED = {
    ("E1", "rho1 (paper ordering |11>,|10>,|01>,|00>)"): "matches",
    ("E1", "rho2 (paper ordering)"): "matches",
    ("E1", "P(x=1) of R1, R2"): "matches",
    ("E1", "P(x=1) of the barycenter"): "matches",
    ("E1", "Tr_s rho1 (basis |0>,|1>)"): "paper wrong",
    ("E1", "Tr_s rho2 (basis |0>,|1>)"): "matches",
    ("E2", "rho_swarm = (rho1 + rho2)/2 (paper ordering)"): "matches",
    ("E2", "Tr rho_swarm"): "matches",
    ("E2", "Tr rho_swarm^2"): "matches",
    ("E2", "rho_r = Tr_s rho_swarm (basis |0>,|1>)"): "paper wrong",
    ("E2", "L(rho_r), H = dE/2 sigma_z, L = |0><0|, gamma = 1, at dE = 1"): "paper wrong",
    ("E3", "rhoA(t0)"): "matches",
    ("E3", "rhoA(t1)"): "matches",
    ("E3", "Tr[L(rhoA(t1)) (rhoA(t1) - rhoA(t0))], H = dE/2 sigma_z, at dE = 1"): (
        "not reproducible"
    ),
    ("E3", "D(rhoA(t0), rho_T), rho_T = |0><0|"): "paper wrong",
    ("E4", "rho_mix(t0)"): "matches",
    ("E4", "rho_mix(t1)"): "matches",
    ("E4", "paper-svd: ||O rho_mix(t0) - rho_mix(t1)||_F, printed matrices"): "paper wrong",
    ("E4", "paper-svd: D(O rho_mix(t0) hermitised, rho_mix(t1)), printed matrices"): (
        "paper wrong"
    ),
    ("E5", "rho_swarm,10(t0), psi7 as printed, states normalised"): "not reproducible",
    ("E5", "Tr rho_swarm,10(t0)"): "paper wrong",
    ("E5", "D(rho_swarm,10(t0), rho_T), psi7 as printed, normalised"): "not reproducible",
    ("E5", "D(rho_swarm,10(t0), rho_T), psi7 last amplitude 1/sqrt3"): "not reproducible",
    ("E5", "D(printed rho_swarm,10(t0), rho_T)"): "not reproducible",
    ("E5", "rho_swarm,10(t0), psi7 = (-1,-1,0,1)/sqrt3, psi8 unnormalised"): "matches",
    ("E5", "D(that unnormalised rho_swarm,10(t0), rho_T)"): "matches",
    ("E5", "D(printed rho_swarm,10(t1), rho_T)"): "matches",
}


def check_rows(data: object) -> None:
    assert isinstance(data, list)
    for item in data:
        assert set(item) == {"id", "quantity", "ours", "paper", "verdict"}
        assert isinstance(item["id"], str) and isinstance(item["quantity"], str)
    verdicts = {(item["id"], item["quantity"]): item["verdict"] for item in data}
    assert verdicts == EXPECTED


def test_json_file(tmp_path: Path) -> None:
    out = tmp_path / "out.json"
    result = run_qswarm("paper", "--json", "out.json", cwd=tmp_path, timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text(encoding="utf-8"))
    check_rows(data)
    by_key = {(d["id"], d["quantity"]): d for d in data}
    d_t1 = by_key[("E5", "D(printed rho_swarm,10(t1), rho_T)")]
    assert d_t1["paper"] == 0.5399
    assert abs(d_t1["ours"] - 0.5399) < 5e-5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no temp file left
    # the table goes to stdout as well
    assert "paper wrong" in result.stdout
    assert "not reproducible" in result.stdout


def test_json_stdout(tmp_path: Path) -> None:
    result = run_qswarm("paper", "--json", "-", cwd=tmp_path, timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr
    check_rows(json.loads(result.stdout))


def test_json_into_missing_folder(tmp_path: Path) -> None:
    result = run_qswarm("paper", "--json", "nowhere/out.json", cwd=tmp_path, timeout=TIMEOUT)
    assert result.returncode == 2
    assert "--json" in result.stderr
    assert "does not exist" in result.stderr


def table_available() -> bool:
    for name in ("coordinator.paper_table", "qswarm_net.cli.paper_table"):
        try:
            if importlib.util.find_spec(name) is not None:
                return True
        except ModuleNotFoundError:
            continue
    return False


@pytest.mark.skipif(not table_available(), reason="no convergence table installed")
def test_table_is_handed_over(tmp_path: Path) -> None:
    result = run_qswarm("paper", "--table", "--variant", "printed", cwd=tmp_path, timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr
    assert "CPTP" in result.stdout


def test_table_without_the_coordinator(monkeypatch: pytest.MonkeyPatch) -> None:
    from qswarm_net.cli import paper_cmd
    from qswarm_net.errors import ConfigError

    monkeypatch.setattr(paper_cmd, "_TABLE_MODULES", ("qswarm_no_such_package.paper_table",))
    args = argparse.Namespace(table=True, json=None, variant=None, networked=False)
    with pytest.raises(ConfigError, match="the convergence table needs the coordinator") as info:
        paper_cmd.run(args)
    assert info.value.field == "--table"


def test_variants_agree_with_the_examples() -> None:
    from qswarm_net.cli import paper_cmd
    from qswarm_net.paper_examples import TEN_ROBOT_VARIANTS

    assert paper_cmd._VARIANTS == TEN_ROBOT_VARIANTS


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--table", "--variant", "rounded"], "--variant: unknown 'rounded'; allowed: printed"),
        (["--networked"], "--networked: only applies with --table"),
    ],
)
def test_bad_flags_name_the_field(tmp_path: Path, args: list[str], message: str) -> None:
    result = run_qswarm("paper", *args, cwd=tmp_path, timeout=TIMEOUT)
    assert result.returncode == 2
    assert message in result.stderr
