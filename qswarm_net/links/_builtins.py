"""The built-in link profiles: every default number in one table, each with its source.

Sources (see docs/links.md): ns-3 `wifi-phy.cc` and Sui et al. (MobiSys 2016) for Wi-Fi;
ns-3 `src/lr-wpan`, Zephyr drivers and the Digi XBee 3 manual for 802.15.4 / ZigBee;
TI / Nordic / Novel Bits notes and the Bluetooth Core spec for BLE; Semtech AN1200.13,
LoRaMac-node `RegionEU868.h` and LoRaWAN Regional Parameters 1.0.3 for LoRa; IEEE 802.3
framing for Ethernet. Values marked *default* are our calibration, not measurements.
"""

from __future__ import annotations

import dataclasses
from functools import cache

from qswarm_net.links._config import LatencyConfig, LoraConfig, LossConfig, MediumConfig
from qswarm_net.links._profile import LinkProfile

__all__ = ["builtin_profiles"]

# EU868 max application payload by spreading factor at 125 kHz (DR5..DR0):
# LoRaMac-node RegionEU868.h MaxPayloadOfDatarateEU868, Regional Parameters 1.0.3.
LORA_EU868_MAX_PAYLOAD: dict[int, int] = {7: 242, 8: 242, 9: 115, 10: 51, 11: 51, 12: 51}

# Bytes at 802.15.4 2.4 GHz: 250 kb/s = 32 us per byte (16 us per symbol, 2 symbols/byte).
_ZIGBEE_US_PER_BYTE = 32e-6
# 802.15.4 ACK frame: 5 B MAC (frame control 2, sequence 1, FCS 2) + 6 B PHY header.
_ZIGBEE_ACK_BYTES = 11


def _lora(sf: int) -> LinkProfile:
    return LinkProfile(
        name=f"lora-sf{sf}",
        bitrate_bps=None,                          # airtime from the Semtech formula
        overhead_bytes=13,                         # LoRaWAN MHDR 1 + FHDR 7 + FPort 1 + MIC 4
        max_payload_bytes=LORA_EU868_MAX_PAYLOAD[sf],  # RegionEU868.h, by data rate
        medium=MediumConfig(
            kind="aloha",                          # pure ALOHA, e^(-2G) per channel and SF
            channels=3,                            # EU868 default channels 868.1/.3/.5 (g1)
        ),
        latency=LatencyConfig(kind="none"),        # none beyond airtime; duty-cycle wait
        loss=LossConfig(kind="gilbert-elliott", p=0.01, r=0.5, k=1.0, h=0.0),  # *default*
        duty_cycle=0.01,                           # EU868 g1 sub-band 1 %
        duty_cycle_max_wait_s=60.0,                # *default*
        retries=0,                                 # unconfirmed uplinks
        lora=LoraConfig(sf=sf, bw_hz=125_000.0, cr=1, preamble=8, crc=True,
                        implicit_header=False, low_data_rate=None),  # DE auto: SF11, SF12
    )


def _ble(name: str, max_payload: int) -> LinkProfile:
    return LinkProfile(
        name=name,
        bitrate_bps=1e6,                           # LE 1M PHY (~0.8 Mb/s application)
        overhead_bytes=21,                         # LL 10 + L2CAP 4 + ATT 3 + MIC 4
        max_payload_bytes=max_payload,             # ATT_MTU 23 -> 20 B, or DLE 244 B
        medium=MediumConfig(
            kind="ble",                            # data waits for the next connection event
            interval_s=0.030,                      # CI 30 ms (*default*; 7.5 ms-4 s allowed)
            event_length_s=0.0075,                 # per-connection event budget (*default*)
            ack_s=150e-6 + 80e-6 + 150e-6,         # T_IFS + empty 10 B PDU at 1 Mb/s + T_IFS
            retransmit_p=0.0,                      # LL retransmit costs one CI, not a loss
        ),
        # The central relays to each receiver on that receiver's own event: ~U(0, CI).
        latency=LatencyConfig(kind="connection-interval"),
        loss=LossConfig(kind="none"),
        retries=0,
    )


@cache
def builtin_profiles() -> dict[str, LinkProfile]:
    """The built-in profiles by name, in display order."""
    table: list[LinkProfile] = [
        LinkProfile(name="ideal"),
        LinkProfile(
            name="wifi",
            bitrate_bps=30e6,                      # 802.11n/ac application rate (*default*)
            overhead_bytes=66,                     # MAC/LLC 38 + IP/UDP 28
            max_payload_bytes=1472,                # MTU 1500 - IP/UDP 28
            preamble_s=0.0,                        # folded into the application rate
            medium=MediumConfig(
                kind="csma",                       # 802.11 DCF
                slot_s=9e-6, sifs_s=16e-6, difs_s=34e-6,  # ns-3 wifi-phy.cc
                cw_min=15, cw_max=1023,
                ack_s=16e-6 + 44e-6,               # SIFS + ACK at 6 Mb/s (20 us + 6 x 4 us)
                ack_wait_s=16e-6 + 44e-6,          # ACK timeout (*default*)
            ),
            # Sui et al.: ~3 ms typical, p99 ~250 ms round trip -> one way (*default*).
            latency=LatencyConfig.lognormal(1.5e-3, p99_s=125e-3),
            loss=LossConfig(kind="gilbert-elliott", p=0.002, r=0.4, k=1.0, h=0.0),  # *default*
            retries=7,                             # 802.11 long/short retry limit
        ),
        LinkProfile(
            name="zigbee",
            bitrate_bps=250e3,                     # 802.15.4 2.4 GHz O-QPSK
            overhead_bytes=6 + 11 + 30,            # PHY 6 + MAC 11 + NWK/APS ~30
            max_payload_bytes=84,                  # ZigBee APS payload, unencrypted (XBee 3)
            medium=MediumConfig(
                kind="csma-ca",                    # 802.15.4 unslotted CSMA-CA (ns-3 lr-wpan)
                min_be=3, max_be=5, max_backoffs=4,
                unit_backoff_s=320e-6, cca_s=128e-6, turnaround_s=192e-6,
                ack_s=192e-6 + _ZIGBEE_ACK_BYTES * _ZIGBEE_US_PER_BYTE,  # turnaround + ACK
                ack_wait_s=864e-6,                 # macAckWaitDuration
            ),
            latency=LatencyConfig(kind="none"),    # the 3.2-6.2 ms per hop is the CSMA-CA
            loss=LossConfig(kind="gilbert-elliott", p=0.01, r=0.3, k=1.0, h=0.0),  # *default*
            retries=3,                             # macMaxFrameRetries
        ),
        _ble("ble", 20),
        _ble("ble-dle", 244),
        LinkProfile(
            name="ethernet",                       # a wired backhaul (docs/distributed.md)
            bitrate_bps=100e6,                     # 100BASE-TX (*default*)
            overhead_bytes=66,                     # preamble 8, MAC 14, FCS 4, IFG 12, IP/UDP 28
            max_payload_bytes=None,                # IP fragments a datagram out of sight
            medium=MediumConfig(kind="none"),      # switched, full duplex: no contention
            latency=LatencyConfig(kind="constant", value_s=0.5e-3),  # a few hops (*default*)
            loss=LossConfig(kind="none"),
            retries=0,
        ),
    ]
    table.append(dataclasses.replace(_lora(7), name="lora"))   # `lora` is SF7 (DR5)
    table.extend(_lora(sf) for sf in range(7, 13))
    return {p.name: p for p in table}
