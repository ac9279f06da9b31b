"""The built-in profiles against links.md, TOML loading and its errors, with_options."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import scipy.stats

import qswarm_net.links
from qswarm_net.errors import ConfigError
from qswarm_net.links import (
    LatencyConfig,
    LinkProfile,
    load_profile,
    profile,
    profile_names,
    with_options,
)

EXAMPLES = Path(qswarm_net.links.__file__).parent / "profiles"


def write(tmp_path: Path, text: str, name: str = "custom.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_required_builtin_exists() -> None:
    names = profile_names()
    required = ["ideal", "wifi", "zigbee", "ble", "lora", *(f"lora-sf{sf}" for sf in range(7, 13))]
    for name in required:
        assert name in names
        assert profile(name).name == name


def test_builtins_carry_the_links_md_numbers() -> None:
    wifi, zigbee, ble, lora = (profile(n) for n in ("wifi", "zigbee", "ble", "lora"))
    assert (wifi.bitrate_bps, wifi.overhead_bytes, wifi.max_payload_bytes) == (30e6, 66, 1472)
    assert (wifi.medium.kind, wifi.medium.slot_s, wifi.medium.sifs_s, wifi.medium.difs_s) == (
        "csma", 9e-6, 16e-6, 34e-6)
    assert (wifi.medium.cw_min, wifi.medium.cw_max, wifi.retries) == (15, 1023, 7)
    assert (zigbee.bitrate_bps, zigbee.max_payload_bytes, zigbee.retries) == (250e3, 84, 3)
    m = zigbee.medium
    assert (m.kind, m.min_be, m.max_be, m.max_backoffs) == ("csma-ca", 3, 5, 4)
    assert (m.unit_backoff_s, m.cca_s, m.turnaround_s, m.ack_wait_s) == (
        320e-6, 128e-6, 192e-6, 864e-6)
    assert (ble.bitrate_bps, ble.overhead_bytes, ble.max_payload_bytes) == (1e6, 21, 20)
    assert profile("ble-dle").max_payload_bytes == 244
    assert (ble.medium.kind, ble.medium.interval_s, ble.latency.kind) == (
        "ble", 0.030, "connection-interval")
    assert (lora.medium.kind, lora.duty_cycle, lora.overhead_bytes) == ("aloha", 0.01, 13)


def test_wifi_latency_is_lognormal_with_the_calibrated_median_and_p99() -> None:
    lat = profile("wifi").latency
    assert lat.kind == "lognormal"
    dist = scipy.stats.lognorm(s=lat.sigma, scale=lat.median_s)
    assert dist.median() == pytest.approx(1.5e-3)
    assert dist.ppf(0.99) == pytest.approx(125e-3)
    assert lat.mean_s(0.0) == pytest.approx(dist.mean())


@pytest.mark.parametrize(("name", "p", "r", "approx"),
                         [("wifi", 0.002, 0.4, 0.005), ("zigbee", 0.01, 0.3, 0.03),
                          ("lora", 0.01, 0.5, 0.02)])
def test_gilbert_elliott_mean_loss_is_the_stationary_formula(
    name: str, p: float, r: float, approx: float
) -> None:
    loss = profile(name).loss
    assert (loss.kind, loss.p, loss.r, loss.k, loss.h) == ("gilbert-elliott", p, r, 1.0, 0.0)
    bad = p / (p + r)
    assert loss.mean_loss == pytest.approx((1 - bad) * 0.0 + bad * 1.0)
    assert loss.mean_loss == pytest.approx(approx, rel=0.4)  # links.md "~0.5 %", "~3 %"


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(ConfigError) as info:
        profile("carrier-pigeon")
    assert info.value.field == "link"
    for name in profile_names():
        assert name in info.value.reason


def test_profiles_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        profile("wifi").retries = 1  # type: ignore[misc]


def test_toml_overrides_a_base_and_keeps_the_rest(tmp_path: Path) -> None:
    path = write(tmp_path, 'base = "zigbee"\nmax_payload_bytes = 60\n[loss]\np = 0.05\n')
    p = profile(path)
    base = profile("zigbee")
    assert p.name == "custom"
    assert p.max_payload_bytes == 60
    assert (p.loss.kind, p.loss.p, p.loss.r) == ("gilbert-elliott", 0.05, base.loss.r)
    assert p.medium == base.medium and p.bitrate_bps == base.bitrate_bps
    assert dataclasses.replace(p, name="zigbee", max_payload_bytes=84,
                               loss=base.loss) == base


def test_toml_optional_fields_take_none_and_p99_gives_sigma(tmp_path: Path) -> None:
    text = ('base = "wifi"\nname = "w"\nmax_payload_bytes = "none"\n'
            '[latency]\nmedian_s = 0.002\np99_s = 0.2\n')
    p = load_profile(write(tmp_path, text))
    assert p.name == "w" and p.max_payload_bytes is None
    assert p.latency.median_s == 0.002
    assert scipy.stats.lognorm(s=p.latency.sigma, scale=0.002).ppf(0.99) == pytest.approx(0.2)


def test_toml_lora_spreading_factor_brings_its_eu868_payload(tmp_path: Path) -> None:
    p = profile(write(tmp_path, 'base = "lora"\n[lora]\nsf = 12\n'))
    assert p.lora is not None and p.lora.sf == 12
    assert p.max_payload_bytes == 51
    assert p.airtime(20) == profile("lora-sf12").airtime(20)
    explicit = profile(write(tmp_path, 'base = "lora"\nmax_payload_bytes = 30\n[lora]\nsf = 12\n',
                             "b.toml"))
    assert explicit.max_payload_bytes == 30


def test_a_file_that_is_not_utf8_is_refused_naming_the_link(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'base = "wifi"\nname = "caf\xe9"\n')
    with pytest.raises(ConfigError) as info:
        profile(path)
    assert info.value.field == "link" and "not UTF-8" in info.value.reason


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        ('base = "wifi"\nbitrat_bps = 1e6\n', "bitrat_bps", ["unknown", "bitrate_bps"]),
        ('base = "wifi"\n[loss]\nq = 0.1\n', "loss.q", ["unknown", "p, r, k, h"]),
        ('base = "wifi"\nbitrate_bps = "fast"\n', "bitrate_bps", ["'fast'", "number", "none"]),
        ('base = "wifi"\nretries = 1.5\n', "retries", ["integer"]),
        ('base = "wifi"\n[loss]\np = 1.5\n', "loss.p", ["probability"]),
        ('base = "wifi"\n[medium]\nkind = "tdma"\n', "medium.kind",
         ["'tdma'", "csma", "csma-ca", "aloha", "ble"]),
        ('base = "wifi"\ntime_scale = 0\n', "time_scale", [">= 0.001", "<= 10000"]),
        ('base = "wifi"\ntime_scale = 1e6\n', "time_scale", [">= 0.001", "<= 10000"]),
        ('base = "lora"\nduty_cycle = 1e-300\n', "duty_cycle", [">= 0.001", "<= 1", "none"]),
        ("", "base", ["describes no link", "wifi", "--link ideal"]),
        ('name = "fast"\nseed = 3\n', "base", ["describes no link"]),
        ('base = "lora"\n[lora]\nsf = 13\n', "lora.sf", ["7..12"]),
        ('base = "lora"\nbitrate_bps = 1000\n', "bitrate_bps", ["LoRa"]),
        ('base = "nope"\n', "base", ["ideal", "wifi", "lora-sf12"]),
        ('base = "wifi"\nloss = 3\n', "loss", ["table"]),
        ('base = "wifi"\n[latency]\nsigma = 1.0\np99_s = 0.1\n', "latency.p99_s", ["not both"]),
    ],
)
def test_toml_errors_name_the_field_and_what_is_allowed(
    tmp_path: Path, text: str, field: str, words: list[str]
) -> None:
    with pytest.raises(ConfigError) as info:
        profile(write(tmp_path, text))
    assert info.value.field == field
    for word in words:
        assert word in info.value.reason


def test_toml_syntax_error_and_missing_file_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not valid TOML"):
        profile(write(tmp_path, "base = \n"))
    with pytest.raises(ConfigError, match="cannot read"):
        profile(tmp_path / "missing.toml")


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_examples_load(path: Path) -> None:
    p = profile(path)
    assert isinstance(p, LinkProfile) and not p.is_ideal
    assert p.airtime(24) > 0.0


def test_shipped_example_values() -> None:
    g3 = profile(EXAMPLES / "lora-sf9-g3.toml")
    assert (g3.name, g3.duty_cycle, g3.max_payload_bytes, g3.medium.channels) == (
        "lora-sf9-g3", 0.1, 115, 1)
    assert g3.lora is not None and g3.lora.sf == 9


def test_with_options_replaces_time_scale_and_seed_only() -> None:
    wifi = profile("wifi")
    fast = with_options(wifi, time_scale=50, seed=7)
    assert (fast.time_scale, fast.seed) == (50.0, 7)
    assert dataclasses.replace(fast, time_scale=1.0, seed=0) == wifi
    assert with_options(wifi) is wifi
    assert fast.modelled_to_real(1.0) == pytest.approx(0.02)
    with pytest.raises(ConfigError) as info:
        with_options(wifi, time_scale=-1.0)
    assert info.value.field == "time_scale"
    with pytest.raises(ConfigError) as info:
        with_options(wifi, seed=-3)
    assert info.value.field == "seed"


def test_lognormal_constructor_needs_exactly_one_spread() -> None:
    with pytest.raises(ConfigError):
        LatencyConfig.lognormal(1e-3)
    with pytest.raises(ConfigError):
        LatencyConfig.lognormal(1e-3, p99_s=1e-2, sigma=1.0)
    assert LatencyConfig.lognormal(1e-3, sigma=0.5).p99_s == pytest.approx(
        1e-3 * math.exp(0.5 * scipy.stats.norm.ppf(0.99)))
