"""One shared radio channel: who may transmit when, and which frames collide.

The core is clock-free: `access(now_s, airtime_s, rng)` is called when a frame reaches the
head of its node's queue, at modelled time `now_s`, and returns when the frame goes on air;
`end(access)` (called once the frame's exchange is over, when every overlapping frame has
registered) says whether it collided. Frames are scheduled as their senders reach the
medium. Two frames collide only where both senders were blind to each other: the same
backoff slot in DCF, a CCA done before the other started in 802.15.4, any overlap in pure
ALOHA. A sender that would have gone first, and been heard, by a frame scheduled earlier
but not yet on air takes its place: that frame is *preempted* (`Access.preempted`) and
its sender calls `resume(access, rng)` (the shapers do), which carries on from the moment
it was preempted with what was left of its DCF backoff count.
"""

from __future__ import annotations

import math
from bisect import insort
from collections.abc import Callable

import numpy as np

from qswarm_net.links._profile import LinkProfile
from qswarm_net.links._random import ROLE_MEDIUM, node_rng
from qswarm_net.links._stats import LinkStats

__all__ = ["CHANNEL_BUSY", "OK", "Access", "Medium"]

OK = "ok"
CHANNEL_BUSY = "channel_busy"

# Frames that ended this long before `now` (modelled seconds) are forgotten, plus the
# modelled equivalent of _LATE_REAL_S: a sender whose timer ran that late in real time
# (a loaded host) still meets every frame it overlapped.
_MARGIN_S = 1e-3
_LATE_REAL_S = 0.005
_EPS = 1e-12
_EPS_T = 1e-9          # 1 ns: times closer than this are the same instant
# A frame gives its slot to an earlier sender at most this many times, then keeps it.
_MAX_PREEMPTIONS = 4


class Access:
    """A frame's grant of the medium: on air over [start_s, end_s) (ACK exchange included).

    `retry_s`: earliest retry if it collides; `attempts`: backoff rounds used; `outcome`:
    "ok" (the frame went on air) or "channel_busy" (no clear channel; nothing was sent).
    `preempted`: another sender took the slot first; call `Medium.resume`. `waker`: set by
    the sender, called when the frame is preempted. `ended`: `Medium.end` was called (the
    exchange is over: it can no longer give way).
    """

    __slots__ = ("_backoff_from", "_slots", "airtime_s", "attempt", "attempts", "channel",
                 "collided", "end_s", "ended", "node", "outcome", "preempted", "preempted_at",
                 "preemptions", "residual", "retry_s", "sense_end_s", "start_s", "waker")

    def __init__(self, start_s: float, end_s: float, *, retry_s: float, attempts: int,
                 outcome: str = OK, channel: int = 0, sense_end_s: float = -math.inf) -> None:
        self.start_s = start_s
        self.end_s = end_s
        self.retry_s = retry_s
        self.attempts = attempts
        self.outcome = outcome
        self.channel = channel
        self.sense_end_s = sense_end_s
        self.collided = False
        self.ended = False
        self.preempted = False
        self.preempted_at = math.inf
        self.preemptions = 0
        self.residual = 0
        self.waker: Callable[[], None] | None = None
        self.airtime_s = 0.0
        self.node = 0
        self.attempt = 0
        self._slots = 0                 # DCF: backoff slots counted in the last gap
        self._backoff_from = start_s    # DCF: where that count began

    def __repr__(self) -> str:
        return (f"Access(start_s={self.start_s!r}, end_s={self.end_s!r}, attempts="
                f"{self.attempts}, outcome={self.outcome!r}, collided={self.collided}, "
                f"preempted={self.preempted})")


class _BleConnection:
    __slots__ = ("anchor", "cursor", "event")

    def __init__(self, anchor: float) -> None:
        self.anchor = anchor
        self.event = -math.inf
        self.cursor = -math.inf


def _start_key(a: Access) -> float:
    return a.start_s


class Medium:
    """One shared radio channel; every node on this profile in one process shares one.

    `stats.collisions` counts collided transmissions, `stats.busy_s` the modelled channel
    time used. `epoch` is the event-loop time of modelled t = 0, set by the first shaper.
    `seed` (default the profile's) places each BLE node's connection events.
    """

    def __init__(self, profile: LinkProfile, *, seed: int | None = None) -> None:
        self.profile = profile
        self.stats = LinkStats()
        self.epoch: float | None = None
        self._cfg = profile.medium
        self._seed = profile.seed if seed is None else seed
        self._air: list[list[Access]] = [[] for _ in range(self._cfg.channels)]
        self._ble: dict[int, _BleConnection] = {}
        self._resumed: Access | None = None
        kind = self._cfg.kind
        self._lookback = _MARGIN_S + _LATE_REAL_S * profile.time_scale + (
            self._cfg.difs_s + self._cfg.slot_s if kind == "csma"
                                      else self._cfg.cca_s + self._cfg.unit_backoff_s)
        self._access = {
            "none": self._access_none,
            "aloha": self._access_aloha,
            "csma": self._access_dcf,
            "csma-ca": self._access_csma_ca,
            "ble": self._access_ble,
        }[kind]

    def access(self, now_s: float, airtime_s: float, rng: np.random.Generator, *,
               node: int = 0, attempt: int = 0) -> Access:
        """Take the channel for a frame of `airtime_s` that is ready at `now_s` (modelled).

        `attempt` counts earlier collided tries of this frame (the 802.11 window doubles).
        The result's `outcome` is "channel_busy" when 802.15.4 CSMA-CA gave up.
        """
        self._resumed = None
        acc = self._access(now_s, airtime_s, rng, node, attempt)
        acc.airtime_s, acc.node, acc.attempt = airtime_s, node, attempt
        return acc

    def resume(self, access: Access, rng: np.random.Generator) -> Access:
        """A new grant for a preempted frame, from where it heard the earlier sender.

        A DCF sender keeps the backoff slots it had left. Raises ValueError if the
        access was not preempted.
        """
        if not access.preempted:
            raise ValueError("resume() is for a preempted access")
        self._resumed = access
        acc = self._access(access.preempted_at, access.airtime_s, rng, access.node,
                           access.attempt)
        self._resumed = None
        acc.airtime_s, acc.node, acc.attempt = access.airtime_s, access.node, access.attempt
        acc.preemptions = access.preemptions
        return acc

    def end(self, access: Access) -> bool:
        """True if the frame collided (decided at its end: every overlap has registered)."""
        access.ended = True
        if access.collided:
            self.stats.collisions += 1
            return True
        return False

    # -- helpers ---------------------------------------------------------------------------

    def _prune(self, txs: list[Access], now: float) -> None:
        """Forget frames that ended well before `now`. Not while resuming: a resumed
        frame carries on from when it was preempted, which may be ahead of the present,
        and frames that a sender of the present still meets must stay."""
        if self._resumed is not None:
            return
        cutoff = now - self._lookback
        n = 0
        for tx in txs:
            if tx.end_s >= cutoff:
                break
            n += 1
        if n:
            del txs[:n]

    @staticmethod
    def _preemptable(txs: list[Access], victims: list[Access]) -> bool:
        """Whether the victims may all give way: none has ended (a sender that reaches the
        medium late cannot undo a frame already carried), none has given way too often, and
        a collided one collided only with other victims (they all defer, so none collides)."""
        if not victims or any(v.ended or v.preemptions >= _MAX_PREEMPTIONS for v in victims):
            return False
        for v in victims:
            if v.collided:
                for tx in txs:
                    if tx.start_s >= v.end_s:
                        break
                    if tx is not v and tx.end_s > v.start_s and tx not in victims:
                        return False
        return True

    def _preempt(self, txs: list[Access], victims: list[Access], first_start: float) -> None:
        """Take the victims' slots for a frame starting at `first_start`: a DCF victim
        hears it there, freezes what is left of its count and goes on after it; an
        802.15.4 victim finds its CCA busy and goes on from there."""
        slot = self._cfg.slot_s
        dcf = self._cfg.kind == "csma"
        for v in victims:
            txs.remove(v)
            v.preempted = True
            v.collided = False
            v.preemptions += 1
            if dcf:
                v.preempted_at = first_start
                elapsed = int((first_start - v._backoff_from) / slot + 1e-9)
                v.residual = max(v._slots - max(elapsed, 0), 0)
            else:
                v.preempted_at = v.sense_end_s
            self.stats.busy_s -= v.end_s - v.start_s
            if v.waker is not None:
                v.waker()

    def _register(self, txs: list[Access], acc: Access, *, blind: bool) -> Access:
        if blind:
            for tx in txs:
                if tx.start_s >= acc.end_s:
                    break
                if tx.end_s > acc.start_s:
                    tx.collided = True
                    acc.collided = True
        insort(txs, acc, key=_start_key)
        self.stats.busy_s += acc.end_s - acc.start_s
        return acc

    @staticmethod
    def _periods(txs: list[Access], after: float) -> list[tuple[float, float]]:
        """Merged busy periods [start, end) of the frames that end after `after`."""
        out: list[tuple[float, float]] = []
        ps = pe = 0.0
        have = False
        for tx in txs:
            if tx.end_s <= after:
                continue
            if not have:
                ps, pe, have = tx.start_s, tx.end_s, True
            elif tx.start_s <= pe:
                pe = max(pe, tx.end_s)
            else:
                out.append((ps, pe))
                ps, pe = tx.start_s, tx.end_s
        if have:
            out.append((ps, pe))
        return out

    # -- the access methods ----------------------------------------------------------------

    def _access_none(self, now: float, air: float, rng: np.random.Generator, node: int,
                     attempt: int) -> Access:
        end = now + air + self._cfg.ack_s
        self.stats.busy_s += end - now
        return Access(now, end, retry_s=end + self._cfg.ack_wait_s, attempts=1)

    def _access_aloha(self, now: float, air: float, rng: np.random.Generator, node: int,
                      attempt: int) -> Access:
        ch = int(rng.random() * len(self._air)) if len(self._air) > 1 else 0
        txs = self._air[ch]
        self._prune(txs, now)
        end = now + air + self._cfg.ack_s
        acc = Access(now, end, retry_s=end + self._cfg.ack_wait_s, attempts=1, channel=ch)
        return self._register(txs, acc, blind=True)

    def _access_dcf(self, now: float, air: float, rng: np.random.Generator, node: int,
                    attempt: int) -> Access:
        """802.11 DCF: idle for DIFS -> send; else wait for idle + DIFS + U{0..CW} slots,
        the count frozen while the channel is busy; CW doubles per collided try."""
        c = self._cfg
        slot, difs, total = c.slot_s, c.difs_s, air + c.ack_s
        half = 0.5 * slot                      # starts closer than this share one slot
        txs = self._air[0]
        self._prune(txs, now)
        periods = self._periods(txs, now - difs)
        resumed = self._resumed
        deferrals = 1

        def grant(x: float, k: int, c0: float, blind: bool) -> Access:
            acc = Access(x, x + total, retry_s=x + air + c.ack_wait_s, attempts=deferrals)
            acc._slots, acc._backoff_from = k, c0
            return self._register(txs, acc, blind=blind)

        if resumed is None and attempt == 0 and all(
            pe <= now - difs or ps >= now + total for ps, pe in periods
        ):
            return grant(now, 0, now, False)
        if resumed is not None:
            k = resumed.residual
        else:
            cw = min((c.cw_min + 1) << attempt, c.cw_max + 1) - 1
            k = int(rng.random() * (cw + 1))
        cursor = now
        idle_since = -math.inf
        for ps, pe in periods:
            if pe <= cursor:
                idle_since = max(idle_since, pe)
                continue
            if ps <= cursor:
                cursor = idle_since = pe
                continue
            c0 = max(cursor, idle_since + difs)
            if c0 < ps + half:
                x = c0 + k * slot
                if x + total <= ps + _EPS:
                    return grant(x, k, c0, False)
                if ps - half < x < ps + half:
                    return grant(x, k, c0, True)   # the same slot as the frame ahead
                if x <= ps - half:
                    # we would have gone first and been heard: the frames ahead defer
                    victims = [tx for tx in txs if x + half < tx.start_s < x + total + difs]
                    if self._preemptable(txs, victims):
                        self._preempt(txs, victims, x)
                        return grant(x, k, c0, False)
                    # (frames that cannot give way keep their slot: count again after)
                elif c0 < ps:
                    k -= min(k, int((ps - c0) / slot + 1e-9))
            deferrals += 1
            cursor = idle_since = pe
        c0 = max(cursor, idle_since + difs)
        return grant(c0 + k * slot, k, c0, False)

    def _access_csma_ca(self, now: float, air: float, rng: np.random.Generator, node: int,
                        attempt: int) -> Access:
        """802.15.4 unslotted CSMA-CA: random(2^BE - 1) unit backoffs, CCA, turnaround;
        a busy CCA raises BE (up to macMaxBE); more than macMaxCSMABackoffs: channel busy."""
        c = self._cfg
        total = air + c.ack_s
        txs = self._air[0]
        self._prune(txs, now)
        t = now
        be = c.min_be
        nb = 0
        while True:
            t += int(rng.random() * (1 << be)) * c.unit_backoff_s
            cca_end = t + c.cca_s
            start = cca_end + c.turnaround_s
            busy = blind = False
            victims: list[Access] = []
            for tx in txs:
                if tx.start_s >= start + total - _EPS_T:
                    break
                if tx.end_s <= t + _EPS_T:
                    continue
                if tx.start_s < cca_end - _EPS_T:
                    busy = True                # on air during our CCA
                    break
                if tx.end_s <= start + _EPS_T:
                    continue
                if start < tx.sense_end_s:
                    victims.append(tx)         # its CCA would have heard us
                else:
                    blind = True               # it started after our CCA, we after its CCA
            if victims and not busy:
                if self._preemptable(txs, victims):
                    self._preempt(txs, victims, start)
                else:
                    busy = True                # a frame that gave way too often keeps it
            if not busy:
                acc = Access(start, start + total, retry_s=start + air + c.ack_wait_s,
                             attempts=nb + 1, sense_end_s=cca_end)
                return self._register(txs, acc, blind=blind)
            nb += 1
            be = min(be + 1, c.max_be)
            if nb > c.max_backoffs:
                return Access(cca_end, cca_end, retry_s=cca_end, attempts=nb,
                              outcome=CHANNEL_BUSY)
            t = cca_end

    def _access_ble(self, now: float, air: float, rng: np.random.Generator, node: int,
                    attempt: int) -> Access:
        """BLE: a packet goes out in its connection's next event (anchor + j * CI); packets
        queued back to back share an event up to its length; a corrupted one waits one CI."""
        c = self._cfg
        ci = c.interval_s
        conn = self._ble.get(node)
        if conn is None:
            conn = _BleConnection(float(node_rng(self._seed, node, ROLE_MEDIUM).random()) * ci)
            self._ble[node] = conn
        cost = air + c.ack_s
        if now <= conn.cursor + _EPS and conn.cursor + cost <= conn.event + c.event_length_s:
            start = conn.cursor
        else:
            t = max(now, conn.cursor)
            event = conn.anchor + math.ceil((t - conn.anchor) / ci - 1e-9) * ci
            if event < t - _EPS:
                event += ci
            conn.event = start = event
        if c.retransmit_p > 0.0:
            while rng.random() < c.retransmit_p:
                conn.event += ci
                start = conn.event
        conn.cursor = start + cost
        self.stats.busy_s += cost
        return Access(start, start + cost, retry_s=start + cost, attempts=1)
