"""A robot written from docs/protocol.md alone: only zenoh, msgpack and numpy, no qswarm-net.

    qswarm coordinator --robots 5 --strategy cptp -l tcp/127.0.0.1:7447 &
    qswarm agents --ids 1-4 --strategy cptp -e tcp/127.0.0.1:7447 &
    python examples/foreign_robot.py tcp/127.0.0.1:7447 5

It declares its liveliness token, answers every MixingUpdate addressed to it with a
StateReport of its mixed state (step C of the paper's loop), and exits at MissionComplete.
It stays put and leaves out the optional traffic (status, positions, tasks): the wire
contract needs none of it. It speaks the ideal link's frames (no fragments; docs/protocol.md,
"Fragments", for links with an MTU).
"""

from __future__ import annotations

import argparse
import queue
import time

import msgpack
import numpy as np
import zenoh

PROTOCOL = 1  # major version 1, minor 0
MISSION_START, MISSION_COMPLETE, STATE_REPORT, MIXING_UPDATE = 60, 63, 70, 71
PLANE_S = 2  # the encoding's code: x, y and success qubits, d = 8


def frame(kind: int, sender: int, seq: int, body: list) -> bytes:
    """The envelope [version, kind, sender, seq, stamp_ns, body]."""
    return msgpack.packb([PROTOCOL, kind, sender, seq, time.time_ns(), body])


def amplitudes_bin(psi: np.ndarray) -> bytes:
    """Tag 1 and complex64 pairs, little-endian (tag 0 when every imaginary part is 0)."""
    if not np.any(psi.imag.astype("<f4")):
        return b"\x00" + psi.real.astype("<f4").tobytes()
    return b"\x01" + psi.astype("<c8").tobytes()


def read_amplitudes(blob: bytes) -> np.ndarray:
    psi = np.frombuffer(blob, {0: "<f4", 1: "<c8"}[blob[0]], offset=1).astype(complex)
    return psi / np.linalg.norm(psi)  # receivers renormalise


def my_gamma(body: list, me: int) -> float | None:
    """This robot's gamma in a MixingUpdate [round, target, robot_ids, gammas], or None."""
    ids = np.frombuffer(body[2], {2: "<u2", 4: "<u4"}[body[2][0]], offset=1)
    gammas = np.frombuffer(body[3], "<f4")
    where = np.flatnonzero(ids == me)
    return float(gammas[where[0]]) if where.size else None


def mix(psi: np.ndarray, gamma: float, target: np.ndarray) -> np.ndarray:
    """psi <- normalize(psi + gamma (psi_T - psi)), psi_T in the phase of psi."""
    overlap = np.vdot(target, psi)
    if abs(overlap) > 0:
        target = target * (overlap / abs(overlap))
    new = psi + gamma * (target - psi)
    return new / np.linalg.norm(new)


def _open(config: zenoh.Config, timeout: float) -> zenoh.Session:
    """A session, retried until the endpoint listens (it may start after this script)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(config)
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("endpoint", help="a router or coordinator, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("robot_id", type=int)
    parser.add_argument("--swarm", default="default")
    parser.add_argument("--timeout", type=float, default=120.0, help="give up after this, s")
    args = parser.parse_args()
    me, prefix = args.robot_id, f"qswarm/{args.swarm}"

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", f'["{args.endpoint}"]')
    config.insert_json5("scouting/multicast/enabled", "false")
    inbox: queue.Queue = queue.Queue()  # Zenoh calls back on its own threads
    psi = np.full(8, 1 / np.sqrt(8), dtype=complex)  # an even superposition to start
    seq = 0
    with _open(config, args.timeout) as session:
        subscribers = [session.declare_subscriber(key, lambda s: inbox.put(s.payload.to_bytes()))
                       for key in (f"{prefix}/global", f"{prefix}/update/all",
                                   f"{prefix}/update/{me}")]
        reports = session.declare_publisher(f"{prefix}/quantum/{me}")
        token = session.liveliness().declare_token(f"{prefix}/alive/robot/{me}")
        deadline = time.monotonic() + args.timeout
        answered = 0
        while time.monotonic() < deadline:
            try:
                version, kind, _sender, _seq, _stamp, body = msgpack.unpackb(
                    inbox.get(timeout=1.0))[:6]
            except queue.Empty:
                continue
            if version & 0xFF != PROTOCOL:
                continue
            if kind == MISSION_START and seq == 0:  # round 0: report the state we start in
                seq += 1
                reports.put(frame(STATE_REPORT, me, seq,
                                  [0, PLANE_S, amplitudes_bin(psi), 0.0, 0.0, 0.0]))
            elif kind == MIXING_UPDATE:
                gamma = my_gamma(body, me)
                if gamma is None:
                    continue
                psi = mix(psi, gamma, read_amplitudes(body[1]))
                seq += 1
                answered += 1
                reports.put(frame(STATE_REPORT, me, seq,
                                  [body[0] + 1, PLANE_S, amplitudes_bin(psi), 0.0, 0.0, 0.0]))
            elif kind == MISSION_COMPLETE:
                print(f"robot {me}: mission complete after {answered} updates")
                break
        token.undeclare()
        for sub in subscribers:
            sub.undeclare()


if __name__ == "__main__":
    main()
