"""`qswarm links`: the radio link profiles, their airtime and capacity."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any

from qswarm_net.cli._flags import add_json_flag, json_on_stdout, write_json
from qswarm_net.errors import ConfigError, ExitCode

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `qswarm links`."""
    parser.add_argument("--link", metavar="NAME_OR_TOML",
                        help="show one profile: a built-in or shipped name (zigbee-noisy, ...) "
                             "or a .toml file")
    parser.add_argument("--payload", type=int, metavar="BYTES",
                        help="add airtime, fragments, delay and max messages/s for this size")
    parser.add_argument("--time-scale", type=float, metavar="X",
                        help="divide every modelled delay by X, within [1e-3, 1e4] (shown in "
                             "the real-time column)")
    parser.add_argument("--seed", type=int, help="the profiles' random seed")
    add_json_flag(parser, "the profiles")


def run(args: argparse.Namespace) -> int:
    """Print the profile table (or one profile); returns 0."""
    from qswarm_net.links import profile, profile_names, shipped_profile_names, with_options

    if args.payload is not None and args.payload < 0:
        raise ConfigError("payload", f"{args.payload} is not allowed; allowed: integers >= 0")
    names = [args.link] if args.link else [*profile_names(), *shipped_profile_names()]
    profiles = [with_options(profile(n), time_scale=args.time_scale, seed=args.seed)
                for n in names]
    rows = [_row(p, args.payload) for p in profiles]
    if args.json:
        write_json(args.json, [{k: _finite(v) for k, v in row.items()} for row in rows])
        if json_on_stdout(args):
            return ExitCode.OK
    _print_table(rows, args.payload, show_real=args.time_scale is not None)
    return ExitCode.OK


def _finite(value: Any) -> Any:
    """JSON has no infinity: an unlimited rate is written as null."""
    if isinstance(value, float) and math.isinf(value):
        return None
    return value


def _si(value: float, unit: str) -> str:
    for factor, prefix in ((1e6, "M"), (1e3, "k")):
        if value >= factor:
            return f"{value / factor:.3g} {prefix}{unit}"
    return f"{value:.3g} {unit}"


def _ms(seconds: float) -> str:
    if seconds >= 10.0:
        return f"{seconds:.1f} s"
    if seconds >= 1.0:
        return f"{seconds:.3f} s"
    return f"{seconds * 1e3:.3f} ms" if seconds < 0.01 else f"{seconds * 1e3:.2f} ms"


def _bitrate(p: LinkProfile) -> str:
    from qswarm_net.links import lora_nominal_bitrate

    if p.lora is not None:
        rate = lora_nominal_bitrate(p.lora.sf, p.lora.bw_hz, p.lora.cr)
        return f"{_si(rate, 'b/s')} (SF{p.lora.sf})"
    return "inf" if p.bitrate_bps is None else _si(p.bitrate_bps, "b/s")


def _access(p: LinkProfile) -> str:
    m = p.medium
    if m.kind == "csma":
        return f"csma DCF, CW {m.cw_min}-{m.cw_max}, {p.retries} retries"
    if m.kind == "csma-ca":
        return f"csma-ca, BE {m.min_be}-{m.max_be}, {p.retries} retries"
    if m.kind == "aloha":
        return f"aloha, {m.channels} ch"
    if m.kind == "ble":
        return f"ble events, CI {m.interval_s * 1e3:g} ms"
    return "none"


def _latency(p: LinkProfile) -> str:
    lat = p.latency
    if lat.kind == "lognormal":
        return f"lognormal {_ms(lat.median_s)}, p99 {_ms(lat.p99_s)}"
    if lat.kind == "uniform":
        return f"U({_ms(lat.low_s)}, {_ms(lat.high_s)})"
    if lat.kind == "connection-interval":
        return f"U(0, CI {p.medium.interval_s * 1e3:g} ms)"
    if lat.kind == "constant":
        return _ms(lat.value_s)
    return "none"


def _loss(p: LinkProfile) -> str:
    loss = p.loss
    if loss.kind == "bernoulli":
        return f"bernoulli {loss.p:.2%}"
    if loss.kind == "gilbert-elliott":
        kh = "" if (loss.k, loss.h) == (1.0, 0.0) else f" k {loss.k:g} h {loss.h:g}"
        return f"GE p {loss.p:g} r {loss.r:g}{kh}: {loss.mean_loss:.2%}"
    return "none"


def _row(p: LinkProfile, payload: int | None) -> dict[str, Any]:
    row: dict[str, Any] = {
        "name": p.name,
        "bitrate": _bitrate(p),
        "overhead_bytes": p.overhead_bytes,
        "max_payload_bytes": p.max_payload_bytes,
        "access": _access(p),
        "latency": _latency(p),
        "loss": _loss(p),
        "mean_loss": p.loss.mean_loss,
        "duty_cycle": p.duty_cycle,
        "time_scale": p.time_scale,
        "seed": p.seed,
    }
    if payload is not None:
        row.update(
            payload_bytes=payload,
            airtime_s=sum(p.airtime(s) for s in p.fragment_sizes(payload)),
            fragments=p.fragments(payload),
            expected_delay_s=p.expected_delay(payload),
            max_rate_per_s=p.max_rate(payload),
            medium_capacity_per_s=p.medium_capacity(payload),
        )
    return row


def _rate(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:.4g}"


def _print_table(rows: list[dict[str, Any]], payload: int | None, *, show_real: bool) -> None:
    """Narrow tables (80 columns): the radios, their channels, and with a payload its costs.

    Names and numbers never wrap; long descriptions wrap between words.
    """
    from rich import box
    from rich.table import Table

    from qswarm_net.cli._flags import console as make_console

    def table(title: str, headers: tuple[str, ...], wrap: tuple[str, ...] = ()) -> Table:
        t = Table(title=title, box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
        for header in headers:
            numeric = header not in ("profile", "bitrate", *wrap)
            t.add_column(header, justify="right" if numeric else "left",
                         no_wrap=header not in wrap)
        return t

    console = make_console()
    radio = table("Link profiles: the radios",
                  ("profile", "bitrate", "max payload", "overhead", "duty cycle"))
    channel = table("Link profiles: access, latency and loss",
                    ("profile", "access", "latency", "loss"), wrap=("access", "latency", "loss"))
    for row in rows:
        radio.add_row(
            row["name"], row["bitrate"],
            "none" if row["max_payload_bytes"] is None else f"{row['max_payload_bytes']} B",
            f"{row['overhead_bytes']} B",
            "none" if row["duty_cycle"] is None else f"{row['duty_cycle']:.3g}",
        )
        channel.add_row(row["name"], row["access"], row["latency"], row["loss"])
    console.print(radio)
    console.print(channel)
    if payload is None:
        return
    headers = ("profile", "frags", "airtime", "delay", "msgs/s", "channel/s")
    costs = table(f"A {payload}-byte payload", (*headers, "real delay") if show_real else headers)
    for row in rows:
        cells = [
            row["name"], str(row["fragments"]), _ms(row["airtime_s"]),
            _ms(row["expected_delay_s"]), _rate(row["max_rate_per_s"]),
            _rate(row["medium_capacity_per_s"]),
        ]
        if show_real:
            cells.append(_ms(row["expected_delay_s"] / row["time_scale"]))
        costs.add_row(*cells)
    console.print(costs)
    console.print(
        "frags: fragments; airtime: all fragments on air; delay: typical one-way on an idle "
        "channel (access + airtime + ACK + duty-cycle waits between fragments + latency); "
        "msgs/s: one sender alone; channel/s: messages per second of the whole shared channel "
        "(ALOHA at its optimum load G = 0.5). Times are modelled"
        + ("; real delay: divided by the time scale." if show_real else ".")
    )
