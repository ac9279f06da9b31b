"""The sizes of the frames a round waits for, and gateway mode's round deadline: what the
coordinator's deadline and a gateway's wait are both made of (one place, so that the two
agree)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coordinator.rounds import relay_leg, round_deadline
from protocol import (
    Encoding,
    PartialDensity,
    PositionReport,
    RoundUpdate,
    StateReport,
    complex_bytes,
    encode,
)

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile

__all__ = ["GatewayTiming", "gateway_timing", "partial_bytes", "report_bytes",
           "round_update_bytes"]


def report_bytes(encoding: Encoding, psi: NDArray[np.complex128] | None) -> int:
    """Frame size of one report: a StateReport of `psi` with complex amplitudes (the larger
    wire form), or, with `psi` None, the PositionReport of a strategy without states."""
    if psi is None:
        return len(encode(PositionReport(0, 0.5, 0.5, 0.5), 1, 0, time.time_ns()))
    msg = StateReport(0, encoding, psi * np.exp(0.25j), 0.0, 0.0, 0.0)
    return len(encode(msg, 1, 0, time.time_ns()))


def round_update_bytes(target_psi: NDArray[np.complex128]) -> int:
    """Frame size of a RoundUpdate (gateway mode) with nobody unheard or excluded."""
    none = np.zeros(0, dtype=np.uint32)
    msg = RoundUpdate(0, 0.5, complex_bytes(target_psi), 0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0,
                      none, none)
    return len(encode(msg, 0, 0, time.time_ns()))


def partial_bytes(encoding: Encoding, reporters: int) -> int:
    """Frame size of a site's PartialDensity covering `reporters` robots (ids in the wider,
    32-bit form)."""
    d = encoding.dim
    zeros = complex_bytes(np.zeros((d, d), dtype=np.complex128))
    ids = np.arange(2**16, 2**16 + reporters, dtype=np.uint32)
    msg = PartialDensity(0, 0, encoding, zeros, float(reporters), ids, 0.0, 0.0, 0.0, zeros,
                         0.0, 0, 0.0, 0)
    return len(encode(msg, 2**32 - 1, 0, time.time_ns()))


@dataclass(frozen=True, slots=True)
class GatewayTiming:
    """A gateway-mode round, in modelled seconds: `deadline`, the coordinator's wait for
    its partials; `relay`, the share of it that the partials' leg over the backhaul takes,
    which a gateway leaves free: it sends its partial `collect` = deadline - relay after
    the round began, if its site's reports are not all in by then. `downlink` and
    `report`: the expected delays of the coordinator's RoundUpdate and of a robot's report
    on the radio, from which a gateway reckons back to when the round began."""

    deadline: float
    relay: float
    downlink: float = 0.0
    report: float = 0.0

    @property
    def collect(self) -> float:
        return max(self.deadline - self.relay, 0.0)


def gateway_timing(link: LinkProfile, backhaul: LinkProfile, robots: int, sites: int, *,
                   encoding: Encoding, target_psi: NDArray[np.complex128]) -> GatewayTiming:
    """The timing of a round of `robots` robots in `sites` sites: their reports and the
    coordinator's RoundUpdate (and MissionComplete or TargetCloud beside it) on the radio
    `link`, the sites' partials on `backhaul` (`round_deadline`, `relay_leg`)."""
    relay_bytes = partial_bytes(encoding, -(-robots // max(sites, 1)))
    report = report_bytes(encoding, target_psi)
    update = round_update_bytes(target_psi)
    deadline = round_deadline(link, robots, report_bytes=report, update_bytes=update,
                              updates=2, relays=sites, relay_bytes=relay_bytes,
                              relay_profile=backhaul)
    relay = relay_leg(backhaul, sites, relay_bytes) if sites else 0.0
    return GatewayTiming(deadline, relay, link.expected_delay(update),
                         link.expected_delay(report))
