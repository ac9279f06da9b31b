"""The shared radio channel of a swarm split over processes: what `qswarm channel` runs.

One service per swarm holds the swarm's `ChannelModel` (one `Medium`, a `TxShaper` per
sending node) on a `HorizonClockLoop` that trails the real clock by `lag_s`: every
frame a process submits within that lag is decided in modelled time, in order, as if all
senders lived in one process (docs/links.md). The service answers on `info` with the
swarm's clock (modelled t = 0 is its start), so that every process stamps frames on one
clock. In a secure swarm it is the node `channel`, and a client may submit only for its
own node (robot-ID for robot ID, coordinator for node 0), or a host (host-K) for the robots
the secure folder gives it.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from protocol import ProtocolError, gateway_id, keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._assembly import mission_link
from qswarm_net.swarm._join import join_session
from qswarm_net.swarm._mission import Mission
from qswarm_net.transport import SessionConfig

if TYPE_CHECKING:
    from qswarm_net.links import ChannelModel, LinkProfile
    from qswarm_net.transport import SwarmSession

T = TypeVar("T")

DEFAULT_LAG_S = 0.05
"""Real seconds the channel's decisions trail the real clock: longer than a frame's trip
from any process to the service (~0.1-5 ms on one machine) plus the stalls of a busy
process's event loop (tens of ms on a loaded 2-core machine)."""
LAG_RANGE = (1e-3, 10.0)
COORDINATOR_NODE = 0


def scaled_lag(time_scale: float) -> float:
    """The channel lag `qswarm launch` gives its service: DEFAULT_LAG_S of modelled time
    (real s = modelled / time scale, at least LAG_RANGE[0]), so that the lag adds the same
    modelled time to a round at every time scale; a host too slow for it makes frames
    late (counted), not a different channel."""
    return min(max(DEFAULT_LAG_S / time_scale, LAG_RANGE[0]), LAG_RANGE[1])


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """The channel of `mission`'s link (with its time scale and seed) for the swarm of
    `session`. `secure`: clients are node names and submit for their own node only, a
    host of `hosts` (name -> its robot ids, the secure folder's) for its robots."""

    session: SessionConfig
    mission: Mission
    lag_s: float = DEFAULT_LAG_S
    secure: bool = False
    hosts: Mapping[str, tuple[int, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from qswarm_net.checks import check_number

        check_number("channel-lag", self.lag_s, lo=LAG_RANGE[0], hi=LAG_RANGE[1])

    def profile(self) -> LinkProfile:
        """The link profile with the swarm's time scale and seed; ConfigError for `ideal`
        (nothing on it contends, waits or is lost: there is no channel to share)."""
        link = mission_link(self.mission)
        if link.is_ideal:
            raise ConfigError("link", "the ideal link has no radio channel to share: give a "
                                      "profile with delay, loss or contention")
        return link


@dataclass(slots=True)
class ChannelReport:
    """What the channel carried: frames submitted, late ones, refused or malformed batches,
    batches whose tags did not hold (by cause, a secure swarm), and the senders' link
    counters with the medium's collisions and busy time."""

    link: str
    lag_s: float
    frames: int = 0
    late: int = 0
    malformed: int = 0
    refused: int = 0
    rejected_by_cause: dict = field(default_factory=dict)
    senders: int = 0
    clients: list[str] = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    cpu_s: float = 0.0

    def as_dict(self) -> dict:
        from qswarm_net.provenance import provenance
        from qswarm_net.swarm._result import SCHEMA_VERSION

        return {"schema": SCHEMA_VERSION, "provenance": provenance(), "role": "channel",
                "link": self.link, "lag_s": self.lag_s, "frames": self.frames,
                "late": self.late, "malformed": self.malformed, "refused": self.refused,
                "rejected_by_cause": self.rejected_by_cause,
                "senders": self.senders, "clients": self.clients, "cpu_s": self.cpu_s,
                "link_stats": self.stats}


def _client_nodes(client: str, hosts: Mapping[str, tuple[int, ...]]) -> frozenset[int]:
    """The nodes a secure client may submit for: its own (a robot, the coordinator, a
    gateway), a host's robots (`hosts`, from the secure folder), none for any other name."""
    from qswarm_net.security import parse_node

    try:
        node = parse_node(client)
    except ConfigError:
        return frozenset()
    if node.role == "coordinator":
        return frozenset((COORDINATOR_NODE,))
    if node.role == "host":
        return frozenset(hosts.get(client, ()))
    if node.role == "gateway":
        assert node.site is not None
        return frozenset((gateway_id(node.site),))
    return frozenset(()) if node.robot_id is None else frozenset((node.robot_id,))


class ChannelService:
    """The service's receiver of job batches and sender of answers (on its loop)."""

    off_loop = False

    def __init__(self, session: SwarmSession, model: ChannelModel, *, secure: bool,
                 hosts: Mapping[str, tuple[int, ...]] | None = None) -> None:
        self.session = session
        self.model = model
        self.secure = secure
        self._hosts = dict(hosts or {})
        self._may: dict[str, frozenset[int]] = {}  # client -> the nodes it may submit for
        self.malformed = 0
        self.refused = 0
        self.clients: set[str] = set()
        self._mtu = model.profile.max_payload_bytes
        self._on_air: dict[str, list[Any]] = {}
        self._done: dict[str, list[Any]] = {}
        self._flush_due = False
        self._auth = session.commons.auth
        self._window = None if self._auth is None else self._auth.window()

    @property
    def rejected(self) -> dict[str, int]:
        """Job batches whose tags did not hold, by cause."""
        return dict(sorted(self.session.commons.rejected.items()))

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        from qswarm_net.transport import decode_jobs

        if self._window is not None:
            verdict = self._window.admit(key, payload, attachment)
            if type(verdict) is str:
                self.session.commons.rejected[verdict] += 1
                return
        client = key.rsplit("/", 1)[1]
        try:
            jobs = decode_jobs(payload, mtu=self._mtu)
        except ProtocolError:
            self.malformed += 1
            return
        if self.secure:
            may = self._may.get(client)
            if may is None:
                may = self._may[client] = _client_nodes(client, self._hosts)
            if not all(job[0] in may for job in jobs):
                self.refused += 1
                return
        self.clients.add(client)
        submit = self.model.submit
        for node, job_id, arrival_s, sizes in jobs:
            submit(node, arrival_s, sizes, self._on_air_of(client, node, job_id),
                   self._done_of(client, node, job_id))

    def _on_air_of(self, client: str, node: int, job_id: int) -> Callable[[int, float], None]:
        def on_air(index: int, end_s: float) -> None:
            self._on_air.setdefault(client, []).append((node, job_id, index, end_s))
            self._schedule_flush()
        return on_air

    def _done_of(self, client: str, node: int, job_id: int) -> Callable[[str | None, float],
                                                                          None]:
        def on_done(cause: str | None, airtime_s: float) -> None:
            self._done.setdefault(client, []).append((node, job_id, cause, airtime_s))
            self._schedule_flush()
        return on_done

    def _schedule_flush(self) -> None:
        if not self._flush_due:
            self._flush_due = True
            asyncio.get_running_loop().call_soon(self._flush)

    def _flush(self) -> None:
        """Send each client what was decided at this instant, in one batch."""
        from qswarm_net.transport import encode_grants

        self._flush_due = False
        on_air, done = self._on_air, self._done
        self._on_air, self._done = {}, {}
        if self.session.closed:
            return
        auth = self._auth
        for client in on_air.keys() | done.keys():
            key = keys.channel_grant_key(self.session.swarm, client)
            batch = encode_grants(on_air.get(client, []), done.get(client, []))
            self.session.put_raw(key, batch, attachment=None if auth is None
                                 else auth.seal_named(key, batch))


async def serve_channel(config: ChannelConfig, stop: asyncio.Event, *,
                        on_ready: Callable[[str], None] | None = None) -> ChannelReport:
    """Model the swarm's channel until `stop` is set; what it carried.

    Runs on a `HorizonClockLoop` (`run_channel` makes one); the swarm's modelled t = 0 is
    that loop's time 0. Raises ConfigError for a bad config, JoinError if Zenoh fails.
    """
    from qswarm_net.links import ChannelModel, HorizonClockLoop
    from qswarm_net.transport import ChannelInfo

    loop = asyncio.get_running_loop()
    if not isinstance(loop, HorizonClockLoop):
        raise ConfigError("loop", "the channel service runs on a HorizonClockLoop "
                                  "(use run_channel)")
    link = config.profile()
    epoch_ns = time.time_ns() - round((time.monotonic() - loop.origin) * 1e9)
    info = ChannelInfo(link.name, link.time_scale, link.seed, epoch_ns, loop.lag_s).encode()
    model = ChannelModel(link)
    report = ChannelReport(link=link.name, lag_s=loop.lag_s)
    async with join_session(config.session) as session:
        service = ChannelService(session, model, secure=config.secure, hosts=config.hosts)
        session.add_receiver(keys.channel_job_pattern(session.swarm), service, batched=True)
        session.declare_queryable(keys.channel_info_key(session.swarm), lambda: info)
        if on_ready is not None:
            on_ready(link.name)
        try:
            await stop.wait()
        finally:
            await model.close()
            report.frames, report.late = model.frames, model.late
            report.malformed, report.refused = service.malformed, service.refused
            report.rejected_by_cause = service.rejected
            report.senders = model.senders
            report.clients = sorted(service.clients)
            report.stats = model.node_stats().as_dict()
            report.cpu_s = time.process_time()
    return report


def run_channel(work: Callable[[], Awaitable[T]], *, lag_s: float) -> T:
    """Run the coroutine `work()` on a new `HorizonClockLoop` trailing by `lag_s`."""
    from qswarm_net.links import HorizonClockLoop

    origin = time.monotonic()
    with asyncio.Runner(loop_factory=lambda: HorizonClockLoop(origin, lag_s)) as runner:
        return runner.run(work())  # type: ignore[arg-type]


__all__ = ["DEFAULT_LAG_S", "ChannelConfig", "ChannelReport", "ChannelService",
           "run_channel", "scaled_lag", "serve_channel"]
