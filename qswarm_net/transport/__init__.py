"""Zenoh transport for asyncio: sessions, per-node buses, presence, QoS per family."""

from qswarm_net.transport._auth import (
    AUTH_CAUSES,
    CHANNEL_SIGNER,
    FrameAuth,
    ReplayWindow,
    mac_key_for,
)
from qswarm_net.transport._bridge import ThreadBridge
from qswarm_net.transport._bus import Bus, Listener, Subscription
from qswarm_net.transport._channel import (
    ChannelClient,
    ChannelError,
    ChannelInfo,
    ChannelTimeoutError,
    connect_channel,
    decode_grants,
    decode_jobs,
    encode_grants,
    encode_jobs,
)
from qswarm_net.transport._config import (
    CONNECT_ENV,
    DEFAULT_ENDPOINT,
    DEFAULT_PORT,
    DEFAULT_SWARM,
    SWARM_ENV,
    SessionConfig,
    add_zenoh_arguments,
    config_from_args,
    embedded_config,
    endpoints_from_args,
    env_endpoints,
    env_swarm,
    free_port,
    swarm_from_args,
)
from qswarm_net.transport._freshness import FrameOrder, expected_sender
from qswarm_net.transport._latency import (
    EDGES_MS,
    LatencyHistogram,
    bucket_percentiles,
    buckets_of,
)
from qswarm_net.transport._loop import PreciseEventLoopPolicy, new_event_loop, run, run_modelled
from qswarm_net.transport._membership import Membership, MembershipEvent
from qswarm_net.transport._presence import (
    alive_robots,
    coordinator_alive,
    live_swarms,
    live_tokens,
    query_live_swarms,
    query_live_tokens,
)
from qswarm_net.transport._qos import FAMILY_QOS, FamilyQos
from qswarm_net.transport._session import SwarmSession, open_bus, open_session
from qswarm_net.transport._stats import REJECTION_CAUSES, BusStats

__all__ = [
    "AUTH_CAUSES",
    "CHANNEL_SIGNER",
    "CONNECT_ENV",
    "DEFAULT_ENDPOINT",
    "DEFAULT_PORT",
    "DEFAULT_SWARM",
    "EDGES_MS",
    "FAMILY_QOS",
    "REJECTION_CAUSES",
    "SWARM_ENV",
    "Bus",
    "BusStats",
    "ChannelClient",
    "ChannelError",
    "ChannelInfo",
    "ChannelTimeoutError",
    "FamilyQos",
    "FrameAuth",
    "FrameOrder",
    "LatencyHistogram",
    "Listener",
    "Membership",
    "MembershipEvent",
    "PreciseEventLoopPolicy",
    "ReplayWindow",
    "SessionConfig",
    "Subscription",
    "SwarmSession",
    "ThreadBridge",
    "add_zenoh_arguments",
    "alive_robots",
    "bucket_percentiles",
    "buckets_of",
    "config_from_args",
    "connect_channel",
    "coordinator_alive",
    "decode_grants",
    "decode_jobs",
    "embedded_config",
    "encode_grants",
    "encode_jobs",
    "endpoints_from_args",
    "env_endpoints",
    "env_swarm",
    "expected_sender",
    "free_port",
    "live_swarms",
    "live_tokens",
    "mac_key_for",
    "new_event_loop",
    "open_bus",
    "open_session",
    "query_live_swarms",
    "query_live_tokens",
    "run",
    "run_modelled",
    "swarm_from_args",
]
