"""Sweep files: a grid or a list of points over mission and link fields, the runs they
plan, the missions and link profiles of those runs, and one-line errors for bad files."""

from __future__ import annotations

import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.experiments import SweepConfig, plan_runs, read_sweep_file, sweep_axes
from qswarm_net.experiments._axes import write_link
from qswarm_net.links import profile

GRID = """
repeats = 2
seed = 7

[grid]
link = ["zigbee"]
robots = [3, 5]
link_params.loss.p = [0.0, 0.05]
strategy_params.eta = [0.3, 0.6]
"""


def test_a_grid_crosses_every_axis_and_repeats_each_configuration(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(GRID)
    axes = read_sweep_file(path)
    assert (axes.repeats, axes.seed) == (2, 7)
    config = SweepConfig(axes=axes, repeats=axes.repeats, seed=axes.seed)
    runs = plan_runs(config)

    assert len(runs) == 2 * 2 * 2 * 2
    assert len({r.key for r in runs}) == len(runs)
    assert len({r.configuration for r in runs}) == 8  # the repeats share it
    assert {(r.seed, r.repeat) for r in runs} == {(7, 0), (8, 1)}
    assert [r.robots for r in runs[:8]] == [3] * 8  # link, size first, then the file's order
    for run in runs:
        mission = run.mission("s")
        eta = dict(run.settings)["strategy_params.eta"]
        assert mission.strategy_params["eta"] == eta and mission.strategy == "cptp"
        assert run.factors["link_params.loss.p"] in (0.0, 0.05)
        assert run.link_params == {"link_params.loss.p": run.factors["link_params.loss.p"]}
    assert "link_params.loss.p=0.05" in runs[-1].key


def test_a_sweep_without_a_file_keeps_the_keys_of_earlier_sweeps():
    (run,) = plan_runs(SweepConfig(links=("ideal",), robots=(3,), tolerance=0.02,
                                   encoding="plane+s"))
    # what --resume matched runs by before sweep files: it must still match them
    assert run.key == ("link=ideal robots=3 strategy=cptp seed=0 iterations=30 "
                       "tolerance=0.02 time_scale=profile encoding=plane+s")
    assert run.configuration == run.key.replace(" seed=0", "")


def test_points_each_set_their_axes_and_cross_the_flags_they_leave_out():
    axes = sweep_axes({"point": [{"link": "ideal", "robots": 3},
                                 {"link": "zigbee", "agent": {"max_speed": 0.5}}]},
                      source="points.toml")
    runs = plan_runs(SweepConfig(axes=axes, strategies=("cptp", "hybrid"), robots=()))
    got = [(r.link, r.robots, r.strategy, dict(r.settings)) for r in runs]
    assert got == [("ideal", 3, "cptp", {}), ("ideal", 3, "hybrid", {}),
                   ("zigbee", 10, "cptp", {"agent.max_speed": 0.5}),
                   ("zigbee", 10, "hybrid", {"agent.max_speed": 0.5})]
    assert runs[2].mission("s").agent == {"max_speed": 0.5}  # 10: the base mission's size


def test_a_link_field_is_written_as_a_profile_that_loads_with_the_change(tmp_path):
    (run, *_) = plan_runs(SweepConfig(axes=sweep_axes(
        {"grid": {"link": ["zigbee-noisy"], "link_params": {"loss": {"r": [0.5]},
                                                            "retries": [1]}}},
        source="s.toml")))
    path = write_link(run.link, run.link_params, tmp_path / "links")
    changed, shipped = profile(str(path)), profile("zigbee-noisy")
    assert changed.loss.r == 0.5 and changed.retries == 1
    assert changed.name == shipped.name and changed.loss.p == shipped.loss.p  # the rest kept
    assert changed.max_payload_bytes == shipped.max_payload_bytes
    assert write_link(run.link, run.link_params, tmp_path / "links") == path  # one per change


@pytest.mark.parametrize(
    ("table", "where", "hint"),
    [
        ({"grid": {"robots": [3, 0]}}, "s.toml: grid.robots", ">= 1"),
        ({"grid": {"robots": 3}}, "s.toml: grid.robots", "a list"),
        ({"grid": {"links": ["ideal"]}}, "s.toml: grid.links", "link_params.FIELD"),
        ({"grid": {"seed": [1, 2]}}, "s.toml: grid.seed", "repeats"),
        ({"grid": {"link": ["wlan"]}}, "s.toml: grid.link", "zigbee"),
        ({"grid": {"strategy": ["greedy"]}}, "s.toml: grid.strategy", "pure-cptp"),
        ({"grid": {"strategy_params": {"eta": [0.5, 3.0]}}}, "s.toml: grid.strategy_params.eta",
         "<= 1"),
        ({"grid": {"agent": {"warp": [1]}}}, "s.toml: grid.agent.warp", "max_speed"),
        ({"grid": {"link": ["zigbee"], "link_params": {"loss": {"p": [-0.1]}}}},
         "s.toml: grid.link_params.loss.p", "probability"),
        ({"grid": {"link_params": {"bandwidth": [3]}}}, "s.toml: grid.link_params.bandwidth",
         "bitrate_bps"),
        ({"grid": {"robots": [3, 3]}}, "s.toml: grid.robots", "twice"),
        ({"point": [{"arena": [4, 4], "target": [8, 8]}]}, "s.toml: point 1: target",
         "outside the arena"),
        ({"point": [{}]}, "s.toml: point 1", "empty"),
        ({"grid": {"robots": [3]}, "point": [{"robots": 3}]}, "s.toml: grid", "not both"),
        ({"repeat": 3, "grid": {"robots": [3]}}, "s.toml: repeat", "repeats"),
        ({"repeats": 0, "grid": {"robots": [3]}}, "s.toml: repeats", ">= 1"),
        ({}, "s.toml: grid", "no axes"),
    ],
)
def test_a_bad_sweep_file_names_the_file_the_key_and_what_is_allowed(table, where, hint):
    with pytest.raises(ConfigError) as info:
        SweepConfig(axes=sweep_axes(table, source="s.toml"))
    assert info.value.field == where
    assert hint in info.value.reason
    assert "\n" not in str(info.value)


def test_an_axis_given_twice_or_beside_per_link_scales_is_refused():
    axes = sweep_axes({"grid": {"robots": [3, 5], "time_scale": [1.0, 5.0]}}, source="s.toml")
    with pytest.raises(ConfigError, match=r"grid\.robots: also given as robots"):
        SweepConfig(axes=axes, robots=(3,))
    with pytest.raises(ConfigError, match=r"grid\.time_scale: a time_scale axis"):
        SweepConfig(axes=axes, links=("ideal",), link_time_scales=(("ideal", 2.0),))


def test_an_unreadable_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        read_sweep_file(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("[grid\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        read_sweep_file(tmp_path / "bad.toml")


def test_the_example_sweep_file_plans_its_grid():
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "sweep.toml"
    axes = read_sweep_file(example)
    runs = plan_runs(SweepConfig(axes=axes, repeats=axes.repeats, seed=axes.seed))
    assert len(runs) == 2 * 3 * 3  # strategies x loss probabilities x repeats
    assert {r.factors["link_params.loss.p"] for r in runs} == {0.0, 0.05, 0.1}
    assert {r.factors["link_params.loss.kind"] for r in runs} == {"bernoulli"}


def test_the_gateway_sweep_file_plans_each_size_with_and_without_gateways():
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "sweep-gateways.toml"
    axes = read_sweep_file(example)
    runs = plan_runs(SweepConfig(axes=axes, repeats=axes.repeats, seed=axes.seed))
    assert len(runs) == 2 * 2 * 3  # robots x gateways x repeats
    assert {(r.factors["robots"], r.factors["gateways"]) for r in runs} == {
        (40, 0), (40, 4), (100, 0), (100, 4)}
