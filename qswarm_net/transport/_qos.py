"""Zenoh quality of service per message family: the one table that decides it."""

from __future__ import annotations

import functools
from dataclasses import dataclass

from protocol import Family


@dataclass(frozen=True, slots=True)
class FamilyQos:
    """Priority, congestion control and express flag for one family's publications.

    `block` means CongestionControl.BLOCK (Zenoh never drops; the publisher waits);
    otherwise DROP (Zenoh may drop under congestion, latest value wins).
    """

    priority: str  # a zenoh.Priority member name
    block: bool
    express: bool
    per_round: bool = False
    """Sent by every robot every round (reports, intents): a client session declares a
    Zenoh publisher for each such key (`CLIENT_PUBLISHER_LIMIT`)."""

    def publisher_options(self) -> dict:
        """Keyword arguments for `Session.declare_publisher` (one dict for each QoS, shared
        by the senders of its keys: do not change it)."""
        return _options(self)


@functools.cache
def _options(qos: FamilyQos) -> dict:
    import zenoh

    return {
        "priority": getattr(zenoh.Priority, qos.priority),
        "congestion_control": (
            zenoh.CongestionControl.BLOCK if qos.block else zenoh.CongestionControl.DROP
        ),
        "express": qos.express,
    }


# Highest first. Global coordination is the most urgent and never dropped; the algorithm's
# own traffic (updates, state reports) is never dropped either, because a lost report costs a
# robot a round; motion intents are urgent but only the latest matters; status is lowest.
FAMILY_QOS: dict[Family, FamilyQos] = {
    Family.GLOBAL: FamilyQos("REAL_TIME", block=True, express=True),
    Family.UPDATE: FamilyQos("INTERACTIVE_HIGH", block=True, express=True),
    Family.MOTION: FamilyQos("INTERACTIVE_HIGH", block=False, express=True, per_round=True),
    Family.QUANTUM: FamilyQos("INTERACTIVE_LOW", block=True, express=False, per_round=True),
    Family.TASK: FamilyQos("DATA_HIGH", block=True, express=False),
    Family.ROLES: FamilyQos("DATA_HIGH", block=True, express=False),
    Family.INFO: FamilyQos("DATA", block=False, express=False),
    Family.LOCALIZATION: FamilyQos("DATA", block=False, express=False),
    Family.STATUS: FamilyQos("DATA_LOW", block=False, express=False),
}

# Raw frames (injected bytes, replayed recordings) whose family is not known.
RAW_QOS = FamilyQos("DATA", block=True, express=False)
