"""Round bookkeeping: the deadline of a round, the table of reports, the per-round record."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from qswarm_net.checks import check_number, check_whole

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile

__all__ = ["DEADLINE_MARGIN", "ReportTable", "RoundRecord", "relay_leg", "round_deadline"]

DEADLINE_MARGIN = 2.0
"""Factor on the expected round time: a round should rarely cut off a report that is only
slow (Wi-Fi's latency tail, CSMA backoffs, an ALOHA collision's neighbour)."""


TAIL_QUANTILE = 0.99
"""The latency quantile a round deadline allows for on each leg (update down, report up)."""


def round_deadline(
    profile: LinkProfile,
    robots: int,
    *,
    report_bytes: int,
    update_bytes: int,
    updates: int = 1,
    margin: float = DEADLINE_MARGIN,
    relays: int = 0,
    relay_bytes: int = 0,
    relay_profile: LinkProfile | None = None,
) -> float:
    """Modelled seconds a round waits for its reports on `profile` with `robots` robots.

    margin * (downlink + uplink), where
    downlink = (updates - 1) / max_rate(update_bytes) + expected_delay(update_bytes):
    the coordinator's `updates` messages of `update_bytes` (1 broadcast, or one per robot),
    each holding its radio for access + airtime (or its duty-cycle period when longer);
    uplink = max(robots / medium_capacity(report_bytes), 1 / max_rate(report_bytes)):
    every robot's report shares one medium (CSMA: access + airtime + ACK each; pure ALOHA:
    2e airtimes per report per channel at the optimal load G = 0.5), and no robot reports
    faster than its own duty cycle lets it; plus the latency tail of both legs,
    2 * the link's 99th-percentile latency beyond airtime (a mean-based deadline would cut
    off the slow reports of a long-tailed link such as Wi-Fi, whose p99 is ~80x its
    median). Gateway mode adds a third leg, `relay_leg`: `relays` partials (one a site) of
    `relay_bytes` that the gateways send once their sites' reports are in, over
    `relay_profile` (the backhaul; default `profile`). 0 on the ideal link. The real wait
    is this divided by `profile.time_scale`. Raises ConfigError for a bad count or size.
    """
    for name, value, low in (("robots", robots, 0), ("report_bytes", report_bytes, 0),
                             ("update_bytes", update_bytes, 0), ("updates", updates, 1),
                             ("relays", relays, 0), ("relay_bytes", relay_bytes, 0)):
        check_whole(name, value, low)
    check_number("margin", margin, lo=1.0)
    down_rate = profile.max_rate(update_bytes)
    downlink = profile.expected_delay(update_bytes)
    if updates > 1 and math.isfinite(down_rate):
        downlink += (updates - 1) / down_rate
    capacity = profile.medium_capacity(report_bytes)
    own_rate = profile.max_rate(report_bytes)
    uplink = 0.0
    if robots and math.isfinite(capacity):
        uplink = robots / capacity
    if robots and math.isfinite(own_rate):
        uplink = max(uplink, 1.0 / own_rate)
    deadline = margin * (downlink + uplink) + 2.0 * profile.latency_quantile(TAIL_QUANTILE)
    if relays:
        deadline += relay_leg(relay_profile or profile, relays, relay_bytes, margin=margin)
    return deadline


def relay_leg(profile: LinkProfile, relays: int, relay_bytes: int, *,
              margin: float = DEADLINE_MARGIN) -> float:
    """Modelled seconds the gateways' `relays` partials of `relay_bytes` take on `profile`
    (their backhaul), with `margin`: margin * (max(relays / medium_capacity, 1 / max_rate)
    + expected_delay) + the link's 99th-percentile latency; their share of a gateway-mode
    round deadline, which a gateway keeps free at the end of the round for its partial."""
    capacity = profile.medium_capacity(relay_bytes)
    rate = profile.max_rate(relay_bytes)
    leg = 0.0
    if math.isfinite(capacity):
        leg = relays / capacity
    if math.isfinite(rate):
        leg = max(leg, 1.0 / rate)
    leg += profile.expected_delay(relay_bytes)
    return margin * leg + profile.latency_quantile(TAIL_QUANTILE)


@dataclass(frozen=True, slots=True)
class RoundRecord:
    """What the coordinator saw in round k.

    trace_distance: D_k of the fresh reports' rho_swarm (psi's for the density-matrix
    strategies; for a strategy without quantum states the position-encoded one, the same as
    position_distance). predicted_distance: D of the strategy's one-step prediction made in
    round k - 1 (None in round 0, and for a strategy without a model). reports: fresh
    reports used; missing: expected members without one; stale: reports of other rounds
    received while collecting; wall_s: wall-clock seconds of the round (collection and
    sending); modelled_s: the round's modelled duration, its link time (wall_s *
    time_scale) plus, after round 0, the robots' motion step (`step_s`; a paced run's wall
    time includes it already: docs/agents.md, "The modelled clock"); deadline_s:
    the modelled deadline it had. The score of every strategy, from the fresh reports'
    positions and proximities (`coordinator.scoring`; None in a round without one):
    position_distance, the trace distance of the position-encoded swarm state to the
    target state; mean_distance_m and p90_distance_m, the mean and 90th percentile of the
    robots' distances to the target, m. bytes_sent and airtime_s: the bytes and modelled
    seconds of airtime spent on the air from the mission's start until the round closed,
    as the runner counts them (every node of a run; the coordinator's own otherwise).
    partials: the PartialDensity frames summed (gateway mode; 0 otherwise), whose reporters
    `reports` counts. Also readable as `record["trace_distance"]`.
    """

    round: int
    trace_distance: float
    predicted_distance: float | None
    reports: int
    missing: int
    stale: int
    wall_s: float
    modelled_s: float
    deadline_s: float
    position_distance: float | None = None
    mean_distance_m: float | None = None
    p90_distance_m: float | None = None
    bytes_sent: int = 0
    airtime_s: float = 0.0
    partials: int = 0

    def __getitem__(self, name: str) -> Any:
        return getattr(self, name)

    def as_dict(self) -> dict[str, Any]:
        """The record as a plain JSON-able dict."""
        return asdict(self)


class ReportTable:
    """Every known robot's latest report, in preallocated rows (one slot per robot id).

    A robot gets a slot when it joins and keeps it when it leaves (a returning robot reuses
    it). Per slot: id, member flag, last amplitudes, the round they answered (-1: none
    yet), position (m) and proximity. A round's bookkeeping is a handful of boolean arrays,
    so the per-round math is vectorised over robots. `waiting` counts the expected members
    without a report of the round; `due` those of them that also reported the last round
    they were expected in (`missed` marks the others: a robot that stopped, or never
    started, reporting), i.e. the reports that are only late if they have not come yet.
    """

    def __init__(self, dim: int, *, capacity: int = 64) -> None:
        self.dim = dim
        self.size = 0
        self._slot: dict[int, int] = {}
        self._alloc(max(int(capacity), 1))
        self.round_k = -1
        self.waiting = 0
        self.due = 0

    def _alloc(self, capacity: int) -> None:
        columns = {
            "ids": ((), np.uint32, 0),
            "member": ((), bool, False),
            "amps": ((self.dim,), np.complex128, 0),
            "answered": ((), np.int64, -1),
            "xy": ((2,), np.float64, 0.0),
            "proximity": ((), np.float64, 0.0),
            "expected": ((), bool, False),
            "got": ((), bool, False),
            "missed": ((), bool, False),
        }
        for name, (tail, dtype, fill) in columns.items():
            column = np.full((capacity, *tail), fill, dtype=dtype)
            old = getattr(self, name, None)
            if old is not None:
                column[: self.size] = old[: self.size]
            setattr(self, name, column)

    @property
    def capacity(self) -> int:
        return self.ids.shape[0]

    def slot_of(self, robot_id: int) -> int | None:
        """The slot of `robot_id`, or None if it never joined."""
        return self._slot.get(robot_id)

    # -- membership (one call per liveliness event) ----------------------------------------

    def join(self, robot_id: int) -> int:
        """Mark `robot_id` a member (allocating its slot); returns the slot."""
        slot = self._slot.get(robot_id)
        if slot is None:
            if self.size == self.capacity:
                self._alloc(2 * self.capacity)
            slot = self.size
            self.size += 1
            self._slot[robot_id] = slot
            self.ids[slot] = robot_id
        elif not self.member[slot] and self.expected[slot] and not self.got[slot]:
            self.waiting += 1  # back within the round it was expected in
            self.due += not self.missed[slot]
        self.member[slot] = True
        return slot

    def leave(self, robot_id: int) -> None:
        """`robot_id`'s token went: no longer a member, no longer awaited this round."""
        slot = self._slot.get(robot_id)
        if slot is None or not self.member[slot]:
            return
        self.member[slot] = False
        if self.expected[slot] and not self.got[slot]:
            self.waiting -= 1
            self.due -= not self.missed[slot]

    def members(self) -> NDArray[np.uint32]:
        """The member ids, in slot order (join order)."""
        n = self.size
        return self.ids[:n][self.member[:n]]

    # -- rounds ----------------------------------------------------------------------------

    def start_round(self, k: int, expected: NDArray[np.bool_] | None = None) -> None:
        """Begin collecting round k from the `expected` slots (default: every member).

        The slots the last round expected and did not hear from become `missed`; those
        it heard from stop being so."""
        n = self.size
        self.round_k = k
        last_expected, last_got = self.expected[:n], self.got[:n]
        self.missed[:n] = (self.missed[:n] | last_expected) & ~last_got
        self.got[:] = False
        self.expected[:] = False
        mask = self.member[:n] if expected is None else (expected[:n] & self.member[:n])
        self.expected[:n] = mask
        self.waiting = int(np.count_nonzero(mask))
        self.due = int(np.count_nonzero(mask & ~self.missed[:n]))

    def store(self, slot: int, k: int, amplitudes: NDArray[np.complex128] | None, x: float,
              y: float, proximity: float) -> bool:
        """Keep a fresh report of the current round (`amplitudes` None: a report without a
        state, whose slot keeps none); False if the slot already has one."""
        if self.got[slot]:
            return False
        self.got[slot] = True
        self.answered[slot] = k
        if amplitudes is not None:
            self.amps[slot] = amplitudes
        self.xy[slot, 0] = x
        self.xy[slot, 1] = y
        self.proximity[slot] = proximity
        if self.expected[slot] and self.member[slot]:
            self.waiting -= 1
            self.due -= not self.missed[slot]
        return True

    def same_report(self, slot: int, amplitudes: NDArray[np.complex128], x: float, y: float,
                    proximity: float) -> bool:
        """Whether the report kept in `slot` this round says what these values say."""
        return (bool(np.array_equal(self.amps[slot], amplitudes)) and self.xy[slot, 0] == x
                and self.xy[slot, 1] == y and self.proximity[slot] == proximity)

    def slots_of(self, robot_ids: NDArray[np.uint32]) -> NDArray[np.int64]:
        """The slots of `robot_ids` (-1 for an id that never joined), vectorised."""
        n = self.size
        ids = self.ids[:n]
        order = np.argsort(ids, kind="stable")
        ranked = ids[order]
        pos = np.minimum(np.searchsorted(ranked, robot_ids), max(n - 1, 0))
        if not n:
            return np.full(robot_ids.shape[0], -1, dtype=np.int64)
        return np.where(ranked[pos] == robot_ids, order[pos], -1).astype(np.int64)

    def store_covered(self, slots: NDArray[np.int64], k: int) -> None:
        """Mark `slots` (distinct, not yet in this round) as having reported round k without
        a state of their own in the table (a gateway summed it), vectorised."""
        self.got[slots] = True
        self.answered[slots] = k
        awaited = slots[self.expected[slots] & self.member[slots]]
        self.waiting -= int(awaited.shape[0])
        self.due -= int(np.count_nonzero(~self.missed[awaited]))

    def fresh(self) -> NDArray[np.bool_]:
        """Slots (first `size`) of members with a report of the current round."""
        n = self.size
        return self.got[:n] & self.member[:n]

    def missing(self) -> int:
        """Expected members without a report of the current round."""
        n = self.size
        return int(np.count_nonzero(self.expected[:n] & self.member[:n] & ~self.got[:n]))
