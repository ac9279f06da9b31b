"""The small settings objects a link profile is made of: medium access, latency, loss, LoRa PHY."""

from __future__ import annotations

import math
from dataclasses import dataclass

from qswarm_net.checks import check_number, check_one_of, check_whole
from qswarm_net.errors import ConfigError

__all__ = [
    "LATENCY_KINDS",
    "LOSS_KINDS",
    "MEDIUM_KINDS",
    "LatencyConfig",
    "LoraConfig",
    "LossConfig",
    "MediumConfig",
]

MEDIUM_KINDS: tuple[str, ...] = ("none", "csma", "csma-ca", "aloha", "ble")
LATENCY_KINDS: tuple[str, ...] = ("none", "constant", "lognormal", "uniform", "connection-interval")
LOSS_KINDS: tuple[str, ...] = ("none", "bernoulli", "gilbert-elliott")

# z such that Phi(z) = 0.99 (standard normal quantile), to turn a p99 into a log-normal sigma.
_Z99 = 2.3263478740408408


def _require(ok: bool, field: str, reason: str) -> None:
    if not ok:
        raise ConfigError(field, reason)


@dataclass(frozen=True, slots=True)
class MediumConfig:
    """How a node gets the shared channel; times in seconds, only the fields of `kind` apply.

    kind: none | csma (802.11 DCF) | csma-ca (802.15.4 unslotted) | aloha | ble.
    """

    kind: str = "none"
    # 802.11 DCF (ns-3 wifi-phy.cc): slot, SIFS, DIFS, contention window in slots.
    slot_s: float = 9e-6
    sifs_s: float = 16e-6
    difs_s: float = 34e-6
    cw_min: int = 15
    cw_max: int = 1023
    # 802.15.4 unslotted CSMA-CA (ns-3 lr-wpan): backoff exponents, backoffs, unit times.
    min_be: int = 3
    max_be: int = 5
    max_backoffs: int = 4
    unit_backoff_s: float = 320e-6
    cca_s: float = 128e-6
    turnaround_s: float = 192e-6
    # Acknowledgement: channel time after a good frame (ack_s), wait for a missing ACK.
    ack_s: float = 0.0
    ack_wait_s: float = 0.0
    # BLE: connection interval, the part of it one connection event may use, and the
    # probability that a packet is corrupted and resent one interval later.
    interval_s: float = 0.030
    event_length_s: float = 0.0075
    retransmit_p: float = 0.0
    # ALOHA: independent channels a frame picks from at random.
    channels: int = 1

    def __post_init__(self) -> None:
        check_one_of("medium.kind", self.kind, MEDIUM_KINDS)
        for name in ("slot_s", "sifs_s", "difs_s", "unit_backoff_s", "cca_s", "turnaround_s",
                     "ack_s", "ack_wait_s", "event_length_s"):
            check_number(f"medium.{name}", getattr(self, name), lo=0.0)
        check_number("medium.interval_s", self.interval_s, lo=0.0, lo_open=True)
        check_whole("medium.cw_min", self.cw_min, 0)
        check_whole("medium.cw_max", self.cw_max, self.cw_min)
        _require(0 <= self.min_be <= self.max_be <= 15, "medium.min_be",
                 f"need 0 <= min_be ({self.min_be}) <= max_be ({self.max_be}) <= 15")
        check_whole("medium.max_backoffs", self.max_backoffs, 0)
        check_number("medium.retransmit_p", self.retransmit_p, lo=0.0, hi=1.0, hi_open=True,
                     what="probability")
        check_whole("medium.channels", self.channels, 1)

    def mean_access_s(self) -> float:
        """Mean channel-access time on an idle channel (modelled seconds), ACK excluded."""
        if self.kind == "csma":
            return self.difs_s + 0.5 * self.cw_min * self.slot_s
        if self.kind == "csma-ca":
            mean_slots = 0.5 * ((1 << self.min_be) - 1)
            return mean_slots * self.unit_backoff_s + self.cca_s + self.turnaround_s
        if self.kind == "ble":
            # Waiting for the next connection event of a random arrival, plus the expected
            # number of resends (geometric) times one interval each.
            resend = self.retransmit_p / (1.0 - self.retransmit_p)
            return 0.5 * self.interval_s + resend * self.interval_s
        return 0.0


@dataclass(frozen=True, slots=True)
class LatencyConfig:
    """Delay beyond airtime applied per receiver, in modelled seconds.

    kind: none | constant(value_s) | lognormal(median_s, sigma) | uniform(low_s, high_s) |
    connection-interval (U(0, medium.interval_s)).
    """

    kind: str = "none"
    value_s: float = 0.0
    median_s: float = 0.0
    sigma: float = 0.0
    low_s: float = 0.0
    high_s: float = 0.0

    def __post_init__(self) -> None:
        check_one_of("latency.kind", self.kind, LATENCY_KINDS)
        for name in ("value_s", "median_s", "sigma", "low_s", "high_s"):
            check_number(f"latency.{name}", getattr(self, name), lo=0.0)
        if self.kind == "lognormal":
            check_number("latency.median_s", self.median_s, lo=0.0, lo_open=True)
        if self.kind == "uniform":
            _require(self.high_s >= self.low_s, "latency.high_s",
                     f"{self.high_s!r} must be >= low_s ({self.low_s!r})")

    @classmethod
    def lognormal(
        cls, median_s: float, *, p99_s: float | None = None, sigma: float | None = None
    ) -> LatencyConfig:
        """A log-normal delay from its median and either its 99th percentile or its sigma.

        Raises ConfigError unless exactly one of p99_s and sigma is given, p99_s > median_s.
        """
        if (p99_s is None) == (sigma is None):
            raise ConfigError("latency.p99_s", "give exactly one of p99_s and sigma")
        if p99_s is not None:
            check_number("latency.median_s", median_s, lo=0.0, lo_open=True)
            _require(p99_s > median_s, "latency.p99_s",
                     f"{p99_s!r} must be > median_s ({median_s!r})")
            sigma = math.log(p99_s / median_s) / _Z99
        return cls(kind="lognormal", median_s=median_s, sigma=float(sigma))

    def mean_s(self, interval_s: float) -> float:
        """Mean delay (modelled seconds); `interval_s` is the BLE connection interval."""
        if self.kind == "constant":
            return self.value_s
        if self.kind == "lognormal":
            return self.median_s * math.exp(0.5 * self.sigma * self.sigma)
        if self.kind == "uniform":
            return 0.5 * (self.low_s + self.high_s)
        if self.kind == "connection-interval":
            return 0.5 * interval_s
        return 0.0

    def quantile_s(self, q: float, interval_s: float) -> float:
        """The q-quantile of the delay (modelled seconds), 0 < q < 1; `interval_s` as in
        `mean_s`."""
        if self.kind == "constant":
            return self.value_s
        if self.kind == "lognormal":
            from statistics import NormalDist

            return self.median_s * math.exp(self.sigma * NormalDist().inv_cdf(q))
        if self.kind == "uniform":
            return self.low_s + q * (self.high_s - self.low_s)
        if self.kind == "connection-interval":
            return q * interval_s
        return 0.0

    @property
    def p99_s(self) -> float:
        """99th percentile of a log-normal delay (0 for other kinds)."""
        if self.kind != "lognormal":
            return 0.0
        return self.median_s * math.exp(self.sigma * _Z99)


@dataclass(frozen=True, slots=True)
class LossConfig:
    """Loss decided per receiver: none | bernoulli(p = loss probability) |
    gilbert-elliott(p = P(G->B), r = P(B->G), k / h = delivery probability in G / B)."""

    kind: str = "none"
    p: float = 0.0
    r: float = 1.0
    k: float = 1.0
    h: float = 0.0

    def __post_init__(self) -> None:
        check_one_of("loss.kind", self.kind, LOSS_KINDS)
        for name in ("p", "r", "k", "h"):
            check_number(f"loss.{name}", getattr(self, name), lo=0.0, hi=1.0, what="probability")
        if self.kind == "gilbert-elliott":
            _require(self.p + self.r > 0.0, "loss.r", "p + r must be > 0")

    @property
    def mean_loss(self) -> float:
        """Long-run fraction of frames lost (GE: P(G)(1 - k) + P(B)(1 - h))."""
        if self.kind == "bernoulli":
            return self.p
        if self.kind == "gilbert-elliott":
            bad = self.p / (self.p + self.r)
            return (1.0 - bad) * (1.0 - self.k) + bad * (1.0 - self.h)
        return 0.0


@dataclass(frozen=True, slots=True)
class LoraConfig:
    """LoRa PHY settings for the Semtech time-on-air formula.

    sf 7..12, bw_hz 125/250/500 kHz, cr 1..4 (4/5..4/8), preamble symbols, CRC on/off,
    implicit header, low-data-rate optimisation (None = auto: on when Tsym > 16 ms).
    """

    sf: int = 7
    bw_hz: float = 125_000.0
    cr: int = 1
    preamble: int = 8
    crc: bool = True
    implicit_header: bool = False
    low_data_rate: bool | None = None

    def __post_init__(self) -> None:
        check_whole("lora.sf", self.sf, 7, 12)
        _require(self.bw_hz in (125_000.0, 250_000.0, 500_000.0), "lora.bw_hz",
                 f"{self.bw_hz!r} is not allowed; allowed: 125000, 250000, 500000")
        _require(self.cr in (1, 2, 3, 4), "lora.cr",
                 f"{self.cr!r} is not allowed; allowed: 1, 2, 3, 4 (4/5..4/8)")
        check_whole("lora.preamble", self.preamble, 6)
