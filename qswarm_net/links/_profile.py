"""`LinkProfile`: what one radio link does to a frame (airtime, MTU, access, loss, latency)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from qswarm_net.checks import check_number, check_whole
from qswarm_net.errors import ConfigError
from qswarm_net.links._airtime import frame_airtime, lora_time_on_air
from qswarm_net.links._config import LatencyConfig, LoraConfig, LossConfig, MediumConfig

__all__ = ["MIN_DUTY_CYCLE", "TIME_SCALE_RANGE", "LinkProfile", "with_options"]

# Every fragment's header travels as a Zenoh attachment; a fragment count must fit in 16 bits.
MAX_FRAGMENTS = 65_535

TIME_SCALE_RANGE = (1e-3, 1e4)
"""Allowed `time_scale`: beyond 1e4 the real waits fall below the event loop's timer
resolution (a busy loop), below 1e-3 a one-second round takes longer than a quarter hour."""

MIN_DUTY_CYCLE = 1e-3
"""The smallest duty cycle a profile may have: 0.1 %, the strictest EU868 sub-band."""


@dataclass(frozen=True, slots=True)
class LinkProfile:
    """A radio link: sizes in bytes, times in modelled seconds, bit rates in bit/s.

    bitrate_bps None = infinite (and must be None when `lora` is set: the Semtech formula
    gives the airtime). max_payload_bytes None = no MTU. duty_cycle None = unrestricted;
    a frame whose duty-cycle wait would exceed `duty_cycle_max_wait_s` is dropped.
    reassembly_timeout_s None = automatic (see `reassembly_timeout`). `time_scale` divides
    every modelled delay to give the real wait. Raises ConfigError on a bad value.
    """

    name: str
    bitrate_bps: float | None = None
    overhead_bytes: int = 0
    max_payload_bytes: int | None = None
    preamble_s: float = 0.0
    medium: MediumConfig = field(default_factory=MediumConfig)
    latency: LatencyConfig = field(default_factory=LatencyConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    duty_cycle: float | None = None
    duty_cycle_max_wait_s: float = 60.0
    retries: int = 0
    lora: LoraConfig | None = None
    reassembly_timeout_s: float | None = None
    time_scale: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        def require(ok: bool, name: str, reason: str) -> None:
            if not ok:
                raise ConfigError(name, reason)

        require(isinstance(self.name, str) and bool(self.name), "name",
                "must be a non-empty string")
        if self.bitrate_bps is not None:
            check_number("bitrate_bps", self.bitrate_bps, lo=0.0, lo_open=True,
                         alternative="none for an infinite bit rate")
            require(self.lora is None, "bitrate_bps",
                    "must be none for a LoRa profile (the Semtech formula gives the airtime)")
        check_whole("overhead_bytes", self.overhead_bytes, 0)
        if self.max_payload_bytes is not None:
            check_whole("max_payload_bytes", self.max_payload_bytes, 1,
                        alternative="none for no MTU")
        check_number("preamble_s", self.preamble_s, lo=0.0)
        if self.duty_cycle is not None:
            check_number("duty_cycle", self.duty_cycle, lo=MIN_DUTY_CYCLE, hi=1.0,
                         what="fraction", alternative="none for no duty cycle")
        check_number("duty_cycle_max_wait_s", self.duty_cycle_max_wait_s, lo=0.0)
        check_whole("retries", self.retries, 0)
        if self.reassembly_timeout_s is not None:
            check_number("reassembly_timeout_s", self.reassembly_timeout_s, lo=0.0, lo_open=True,
                         alternative="none for automatic")
        check_number("time_scale", self.time_scale, lo=TIME_SCALE_RANGE[0],
                     hi=TIME_SCALE_RANGE[1])
        check_whole("seed", self.seed, 0)

    @property
    def access(self) -> str:
        """The medium access method: none, csma, csma-ca, aloha or ble."""
        return self.medium.kind

    @property
    def is_ideal(self) -> bool:
        """No delay, no loss, no MTU: the shapers take their synchronous fast path."""
        return (
            self.bitrate_bps is None
            and self.lora is None
            and self.preamble_s == 0.0
            and self.max_payload_bytes is None
            and self.medium.kind == "none"
            and self.latency.kind == "none"
            and self.loss.kind == "none"
            and self.duty_cycle is None
        )

    def airtime(self, payload_bytes: int) -> float:
        """Seconds on air of one frame carrying `payload_bytes` of application payload.

        The profile's own overhead is added; LoRa uses the Semtech formula on
        PL = payload + overhead (13 B LoRaWAN). A frame above the MTU is NOT split here.
        """
        if self.lora is not None:
            lo = self.lora
            return lora_time_on_air(
                payload_bytes + self.overhead_bytes, sf=lo.sf, bw_hz=lo.bw_hz, cr=lo.cr,
                preamble=lo.preamble, crc=lo.crc, implicit_header=lo.implicit_header,
                low_data_rate=lo.low_data_rate,
            )
        return frame_airtime(payload_bytes, bitrate_bps=self.bitrate_bps,
                             overhead_bytes=self.overhead_bytes, preamble_s=self.preamble_s)

    def fragments(self, payload_bytes: int) -> int:
        """How many frames a message of `payload_bytes` takes (1 without an MTU)."""
        mtu = self.max_payload_bytes
        if mtu is None or payload_bytes <= mtu:
            return 1
        return -(-payload_bytes // mtu)

    def fragment_sizes(self, payload_bytes: int) -> list[int]:
        """Payload bytes of each fragment of a message (all full but the last)."""
        n = self.fragments(payload_bytes)
        if n == 1:
            return [payload_bytes]
        mtu = self.max_payload_bytes
        assert mtu is not None
        return [mtu] * (n - 1) + [payload_bytes - mtu * (n - 1)]

    def off_time(self, airtime_s: float) -> float:
        """Duty-cycle silence after a frame of `airtime_s`: T * (1/DC - 1) (0 without one)."""
        if self.duty_cycle is None:
            return 0.0
        return airtime_s * (1.0 / self.duty_cycle - 1.0)

    def _frame_service(self, payload_bytes: int) -> float:
        """Mean seconds one frame holds its sender's radio: access + airtime + ACK, or the
        duty-cycle period T / DC when that is longer."""
        air = self.airtime(payload_bytes)
        busy = self.medium.mean_access_s() + air + self.medium.ack_s
        return max(busy, air + self.off_time(air))

    def expected_delay(self, payload_bytes: int) -> float:
        """Typical one-way delay of a message (modelled seconds) on an idle channel.

        Sum over fragments of mean access + airtime + ACK, the duty-cycle waits between
        fragments, and the mean latency beyond airtime. Queueing under load is not included.
        """
        sizes = self.fragment_sizes(payload_bytes)
        if self.medium.kind == "ble":
            return self._ble_delay(sizes) + self.latency.mean_s(self.medium.interval_s)
        total = 0.0
        for i, size in enumerate(sizes):
            air = self.airtime(size)
            total += self.medium.mean_access_s() + air + self.medium.ack_s
            if i + 1 < len(sizes):
                total += self.off_time(air)
        return total + self.latency.mean_s(self.medium.interval_s)

    def latency_quantile(self, q: float) -> float:
        """The q-quantile of the latency beyond airtime (modelled seconds), 0 < q < 1."""
        return self.latency.quantile_s(q, self.medium.interval_s)

    def _ble_delay(self, sizes: list[int]) -> float:
        """BLE: wait for the next connection event, then packets back to back, a new event
        (one interval later) whenever the event length is used up."""
        m = self.medium
        events, used = 1, 0.0
        for size in sizes:
            cost = self.airtime(size) + m.ack_s
            if used > 0.0 and used + cost > m.event_length_s:
                events, used = events + 1, 0.0
            used += cost
        return m.mean_access_s() + (events - 1) * m.interval_s + used

    def max_rate(self, payload_bytes: int) -> float:
        """Most messages per second one sender can push for this size (inf when ideal).

        Per message: every fragment's mean access + airtime + ACK, or its duty-cycle period
        when longer; a BLE connection carries at most one event length per interval.
        """
        sizes = self.fragment_sizes(payload_bytes)
        if self.medium.kind == "ble":
            m = self.medium
            per_event = max(m.event_length_s, 1e-12)
            time_on_air = sum(self.airtime(s) + m.ack_s for s in sizes)
            busy = time_on_air * m.interval_s / per_event
            busy = max(busy, sum(self.airtime(s) + self.off_time(self.airtime(s)) for s in sizes))
        else:
            busy = sum(self._frame_service(s) for s in sizes)
        return math.inf if busy <= 0.0 else 1.0 / busy

    def medium_capacity(self, payload_bytes: int) -> float:
        """Most messages per second the whole shared channel delivers for this size.

        CSMA and BLE: one frame at a time (`max_rate` without the duty cycle); pure ALOHA:
        throughput G e^(-2G) at its optimum G = 0.5 on each channel, i.e. 1/(2e) per airtime.
        """
        sizes = self.fragment_sizes(payload_bytes)
        air = sum(self.airtime(s) for s in sizes)
        if air <= 0.0:
            return math.inf
        if self.medium.kind == "aloha":
            return self.medium.channels / (2.0 * math.e * air)
        if self.medium.kind == "ble":
            return 1.0 / sum(self.airtime(s) + self.medium.ack_s for s in sizes)
        return 1.0 / sum(self.medium.mean_access_s() + self.airtime(s) + self.medium.ack_s
                         for s in sizes)

    def reassembly_timeout(self) -> float:
        """Modelled seconds a receiver waits for the next fragment before dropping a message.

        Automatic (*default* calibration): 1 s + 4 x the longest per-fragment service of a
        full fragment (access, airtime, ACK, duty-cycle silence and all retries).
        """
        if self.reassembly_timeout_s is not None:
            return self.reassembly_timeout_s
        size = self.max_payload_bytes if self.max_payload_bytes is not None else 0
        per_try = self._frame_service(size) + self.medium.ack_wait_s
        return 1.0 + 4.0 * per_try * (self.retries + 1)

    def modelled_to_real(self, modelled_s: float) -> float:
        """Real seconds waited for `modelled_s` modelled seconds (divides by time_scale).

        The one place the conversion is written: the shaper, the agents and the coordinator
        all wait through it."""
        return modelled_s / self.time_scale

    def real_to_modelled(self, real_s: float) -> float:
        """Modelled seconds that `real_s` real (loop) seconds stand for (x time_scale)."""
        return real_s * self.time_scale


def with_options(
    profile: LinkProfile, *, time_scale: float | None = None, seed: int | None = None
) -> LinkProfile:
    """The same profile with a new time_scale and/or seed (None keeps the current one).

    Raises ConfigError if a value is not allowed.
    """
    changes: dict[str, object] = {}
    if time_scale is not None:
        changes["time_scale"] = float(time_scale)
    if seed is not None:
        changes["seed"] = seed
    return dataclasses.replace(profile, **changes) if changes else profile
