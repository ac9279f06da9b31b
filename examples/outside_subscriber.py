"""Watch a running qswarm-net swarm from outside: only zenoh, msgpack and numpy, no qswarm-net.

    qswarm run --link zigbee --iterations 2000 &          # listens on tcp/127.0.0.1:7447
    python examples/outside_subscriber.py tcp/127.0.0.1:7447 --count 20

Subscribes to every key of the swarm, puts fragmented frames back together from their
fragment header (the sample's attachment), decodes each frame with plain msgpack, and
finally asks the coordinator's queryable for its state. Prints one JSON object a line.
docs/protocol.md describes the frame, the fragment header and the state payload.
"""

from __future__ import annotations

import argparse
import json
import queue
import struct
import time

import msgpack
import numpy as np
import zenoh

FRAGMENT = struct.Struct("<BIHH")  # tag 0xF1, message id (u32), index (u16), count (u16)
FRAGMENT_TAG = 0xF1

# The fields of a few kinds, in wire order (docs/protocol.md has them all).
FIELDS = {
    1: ("StatusUpdate", ["battery", "mode", "error_code"]),
    10: ("PositionUpdate", ["x", "y", "heading", "covariance"]),
    30: ("MoveIntent", ["x", "y", "vx", "vy", "horizon_s"]),
    60: ("MissionStart", ["mission_id", "target_x", "target_y"]),
    63: ("MissionComplete", ["mission_id", "success"]),
    70: ("StateReport", ["round", "encoding", "amplitudes", "x", "y", "proximity"]),
    71: ("MixingUpdate", ["round", "target", "robot_ids", "gammas"]),
    72: ("TargetCloud", ["round", "x", "y", "sigma"]),
    73: ("RoundSummary", ["round", "trace_distance", "reports", "missing"]),
}


def amplitudes(blob: bytes) -> list[list[float]]:
    """A tagged amplitude bin: tag 0 = float32 real parts, 1 = complex64; as [re, im] pairs."""
    dtype = {0: "<f4", 1: "<c8"}[blob[0]]
    psi = np.frombuffer(blob, dtype, offset=1).astype(complex)
    return [[z.real, z.imag] for z in psi]


def robot_ids(blob: bytes) -> list[int]:
    """A tagged id bin: the tag is the width of an id, 2 (uint16) or 4 (uint32)."""
    return np.frombuffer(blob, {2: "<u2", 4: "<u4"}[blob[0]], offset=1).tolist()


def floats(blob: bytes | None) -> list[float] | None:
    return None if blob is None else np.frombuffer(blob, "<f4").tolist()


VECTORS = {"amplitudes": amplitudes, "target": amplitudes, "robot_ids": robot_ids,
           "gammas": floats, "covariance": floats}


def decode(frame: bytes) -> dict:
    version, kind, sender, seq, stamp_ns, body = msgpack.unpackb(frame)[:6]
    if version & 0xFF != 1:
        raise ValueError(f"protocol major version {version & 0xFF}, this script reads 1")
    name, fields = FIELDS.get(kind, (f"kind {kind}", []))
    message = {field: VECTORS.get(field, lambda v: v)(value)
               for field, value in zip(fields, body, strict=False)}
    return {"kind": name, "sender": sender, "seq": seq, "stamp_ns": stamp_ns,
            "message": message if fields else body}


class Reassembler:
    """Fragments by (key, message id) until all `count` are in."""

    def __init__(self) -> None:
        self.partial: dict[tuple[str, int], dict[int, bytes]] = {}

    def add(self, key: str, payload: bytes, attachment: bytes | None) -> bytes | None:
        if attachment is None or len(attachment) != FRAGMENT.size:
            return payload
        tag, message_id, index, count = FRAGMENT.unpack(attachment)
        if tag != FRAGMENT_TAG:
            return payload
        chunks = self.partial.setdefault((key, message_id), {})
        chunks[index] = payload
        if len(chunks) < count:
            return None
        del self.partial[(key, message_id)]
        return b"".join(chunks[i] for i in range(count))


def coordinator_state(session: zenoh.Session, swarm: str) -> dict | None:
    """The coordinator's queryable: a msgpack map; rho_swarm is d rows of d [re, im] pairs."""
    for reply in session.get(f"qswarm/{swarm}/coordinator/state", timeout=5.0):
        if reply.ok is not None:
            return msgpack.unpackb(reply.ok.payload.to_bytes())
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("endpoint", help="where the swarm listens, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--swarm", default="default")
    parser.add_argument("--count", type=int, default=20, help="messages to print")
    parser.add_argument("--timeout", type=float, default=30.0, help="give up after S seconds")
    args = parser.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.endpoint]))
    samples: queue.SimpleQueue = queue.SimpleQueue()
    reassembler = Reassembler()
    with zenoh.open(conf) as session:
        def on_sample(sample: zenoh.Sample) -> None:  # on a Zenoh thread: copy, hand over
            attachment = sample.attachment
            samples.put((str(sample.key_expr), sample.payload.to_bytes(),
                         None if attachment is None else attachment.to_bytes()))

        subscriber = session.declare_subscriber(f"qswarm/{args.swarm}/**", on_sample)
        printed, deadline = 0, time.monotonic() + args.timeout
        while printed < args.count and time.monotonic() < deadline:
            try:
                key, payload, attachment = samples.get(timeout=0.5)
            except queue.Empty:
                continue
            frame = reassembler.add(key, payload, attachment)
            if frame is not None:
                print(json.dumps({"key": key, **decode(frame)}), flush=True)
                printed += 1
        subscriber.undeclare()
        state = coordinator_state(session, args.swarm)
        print(json.dumps({"key": f"qswarm/{args.swarm}/coordinator/state", "state": state}))


if __name__ == "__main__":
    main()
