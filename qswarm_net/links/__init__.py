"""Radio link profiles (airtime, MTU, medium access, duty cycle, latency, loss) and the
shapers that apply them to frames between an agent and Zenoh."""

from __future__ import annotations

from qswarm_net.links._airtime import frame_airtime, lora_nominal_bitrate, lora_time_on_air
from qswarm_net.links._builtins import LORA_EU868_MAX_PAYLOAD
from qswarm_net.links._channel import ChannelModel
from qswarm_net.links._config import (
    LATENCY_KINDS,
    LOSS_KINDS,
    MEDIUM_KINDS,
    LatencyConfig,
    LoraConfig,
    LossConfig,
    MediumConfig,
)
from qswarm_net.links._fragment import (
    FRAGMENT_HEADER_BYTES,
    Fragmenter,
    Reassembler,
    check_fragment,
    fragment_room,
    pack_header,
    split,
    unpack_header,
)
from qswarm_net.links._loading import (
    load_profile,
    profile,
    profile_from_dict,
    profile_names,
    shipped_profile_names,
)
from qswarm_net.links._medium import Access, Medium
from qswarm_net.links._profile import (
    MIN_DUTY_CYCLE,
    TIME_SCALE_RANGE,
    LinkProfile,
    with_options,
)
from qswarm_net.links._shaper import RxShaper, TxShaper
from qswarm_net.links._stats import DROP_CAUSES, TX_DROP_CAUSES, DelayHistogram, LinkStats
from qswarm_net.links._timer import ON_TIME_S, TimerSlack
from qswarm_net.links._virtual import (
    IN_FLIGHT_WAIT_S,
    HorizonClockLoop,
    VirtualClockLoop,
    model_clock_loop,
)

__all__ = [
    "DROP_CAUSES",
    "FRAGMENT_HEADER_BYTES",
    "IN_FLIGHT_WAIT_S",
    "LATENCY_KINDS",
    "LORA_EU868_MAX_PAYLOAD",
    "LOSS_KINDS",
    "MEDIUM_KINDS",
    "MIN_DUTY_CYCLE",
    "ON_TIME_S",
    "TIME_SCALE_RANGE",
    "TX_DROP_CAUSES",
    "Access",
    "ChannelModel",
    "DelayHistogram",
    "Fragmenter",
    "HorizonClockLoop",
    "LatencyConfig",
    "LinkProfile",
    "LinkStats",
    "LoraConfig",
    "LossConfig",
    "Medium",
    "MediumConfig",
    "Reassembler",
    "RxShaper",
    "TimerSlack",
    "TxShaper",
    "VirtualClockLoop",
    "check_fragment",
    "fragment_room",
    "frame_airtime",
    "load_profile",
    "lora_nominal_bitrate",
    "lora_time_on_air",
    "model_clock_loop",
    "pack_header",
    "profile",
    "profile_from_dict",
    "profile_names",
    "shipped_profile_names",
    "split",
    "unpack_header",
    "with_options",
]
