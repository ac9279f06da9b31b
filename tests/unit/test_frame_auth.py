"""Frame tags (qswarm_net.transport._auth): what a receiver takes, and why it refuses the rest."""

from __future__ import annotations

import time

import pytest

from protocol import MissionComplete, RobotMode, StatusUpdate, encode, keys
from qswarm_net.security import init_secure, plan
from qswarm_net.security._tags import frame_auth, write_revoked
from qswarm_net.transport import AUTH_CAUSES

STATUS_1 = keys.robot_key("default", "status", 1)
GLOBAL = keys.global_key("default")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return init_secure(tmp_path_factory.mktemp("keys") / "swarm", plan(robots=3))


def _status(seq: int = 1) -> bytes:
    return encode(StatusUpdate(0.5, RobotMode.ACTIVE, 0), 1, seq, time.time_ns())


def test_a_robots_mac_is_checked_by_the_coordinator_and_no_other_robot(folder):
    robot, coordinator = frame_auth(folder, ["robot-1"]), frame_auth(folder, ["coordinator"])
    frame = _status()
    sealed = robot.seal(1, STATUS_1, frame, None)
    assert len(sealed) == 23  # scheme, 48-bit counter, 16-byte HMAC
    signer, _, _, fragment = coordinator.check(STATUS_1, frame, sealed)
    assert (signer, fragment) == (1, None)
    assert frame_auth(folder, ["robot-2"]).check(STATUS_1, frame, sealed) == "auth_no_key"
    observer = frame_auth(folder, ["observer"])  # watches only: takes it unchecked, counted
    assert observer.check(STATUS_1, frame, sealed)[0] == 1 and observer.unchecked == 1
    with pytest.raises(KeyError):  # robot 1 holds no key to speak for robot 2
        robot.seal(1, keys.robot_key("default", "status", 2), frame, None)


def test_the_tag_covers_the_frame_its_key_and_its_scheme(folder):
    coordinator, robot = frame_auth(folder, ["coordinator"]), frame_auth(folder, ["robot-2"])
    frame = encode(MissionComplete(1, True), 0, 1, time.time_ns())
    sealed = coordinator.seal(0, GLOBAL, frame, None)
    assert len(sealed) == 71  # an Ed25519 signature: every robot can check it
    assert robot.check(GLOBAL, frame, sealed)[0] == 0
    flipped = bytearray(frame)
    flipped[-1] ^= 1
    assert robot.check(GLOBAL, bytes(flipped), sealed) == "auth_bad_tag"
    assert robot.check(keys.update_key("default", None), frame, sealed) == "auth_bad_tag"
    assert robot.check(GLOBAL, frame, None) == "auth_missing"
    assert robot.check(GLOBAL, frame, sealed[:-1]) == "auth_malformed"
    mac_on_a_signed_key = b"\xa5" + sealed[1:23]
    assert robot.check(GLOBAL, frame, mac_on_a_signed_key) == "auth_scheme"
    assert robot.check(keys.mission_key("default"), frame, sealed) == "auth_scheme"  # a reply's key


def test_a_fragment_keeps_its_header_and_is_tagged_with_it(folder):
    robot, coordinator = frame_auth(folder, ["robot-1"]), frame_auth(folder, ["coordinator"])
    header = bytes((0xF1, 7, 0, 0, 0, 1, 0, 3, 0))
    piece = _status()[:10]
    sealed = robot.seal(1, STATUS_1, piece, header)
    assert sealed[:9] == header
    assert coordinator.check(STATUS_1, piece, sealed)[3] == header
    other = bytes((0xF1, 8, 0, 0, 0, 1, 0, 3, 0))
    assert coordinator.check(STATUS_1, piece, other + sealed[9:]) == "auth_bad_tag"


def test_the_window_refuses_copies_and_catches_a_second_key_holder(folder):
    robot, thief = frame_auth(folder, ["robot-1"]), frame_auth(folder, ["robot-1"])
    window = frame_auth(folder, ["coordinator"]).window()

    def sealed(seq: int) -> tuple[bytes, bytes]:  # a frame a second after the one before
        robot._counters[1] = robot._counters.get(1, 0) + 100_000
        frame = _status(seq)
        return frame, robot.seal(1, STATUS_1, frame, None)

    early = [sealed(1), sealed(2)]
    late = [sealed(3), sealed(4)]
    # a late joiner hears kept history first: the window starts at the first counter
    assert window.admit(STATUS_1, *early[0]) == (None,)
    assert window.admit(STATUS_1, *late[0]) == (None,)
    assert window.admit(STATUS_1, *late[0]) == "auth_replay"   # a copy
    assert window.admit(STATUS_1, *early[0]) == "auth_replay"  # a copy, behind
    # the genuine robot's second frame, never seen, behind the counter the receiver has
    # heard since: its key is in two hands
    assert window.admit(STATUS_1, *early[1]) == "auth_equivocation"
    assert window.admit(STATUS_1, *late[1]) == (None,)
    # a thief that jumps the counter ahead locks nobody out: the genuine frames that follow
    # show the key in two hands
    thief._counters[1] = robot._counters[1] + 1_000_000
    stolen = _status(9)
    assert window.admit(STATUS_1, stolen, thief.seal(1, STATUS_1, stolen, None)) == (None,)
    assert window.admit(STATUS_1, *sealed(10)) == "auth_equivocation"
    assert window._auth.equivocations == {1: 2}


def test_a_counter_far_ahead_or_a_revoked_signer_is_refused(folder):
    thief = frame_auth(folder, ["robot-1"])
    coordinator = frame_auth(folder, ["coordinator"])
    frame = _status()
    now = int.from_bytes(thief.seal(1, STATUS_1, frame, None)[1:7], "little")
    thief._counters[1] = now + 120 * 100_000  # two minutes ahead, validly tagged
    assert coordinator.check(STATUS_1, frame, thief.seal(1, STATUS_1, frame, None)) \
        == "auth_future"
    write_revoked(folder, ["robot-1"])
    try:
        fresh = frame_auth(folder, ["coordinator"])
        sealed = frame_auth(folder, ["robot-1"]).seal(1, STATUS_1, frame, None)
        assert fresh.check(STATUS_1, frame, sealed) == "auth_revoked"
    finally:
        write_revoked(folder, [])


def test_every_cause_is_named_once():
    assert len(set(AUTH_CAUSES)) == len(AUTH_CAUSES)
    assert all(c.startswith("auth_") for c in AUTH_CAUSES)


def test_a_link_of_small_frames_takes_a_short_mac_which_no_other_receiver_takes(folder):
    robot, coordinator = frame_auth(folder, ["robot-1"]), frame_auth(folder, ["coordinator"])
    frame = _status()
    sealed = robot.seal(1, STATUS_1, frame, None, short=True)
    assert len(sealed) == 11  # scheme, counter, 4-byte MAC (LoRaWAN's MIC length)
    assert coordinator.window(short=True).admit(STATUS_1, frame, sealed) == (None,)
    assert coordinator.window().admit(STATUS_1, frame, sealed) == "auth_scheme"


def test_a_kept_mac_key_gives_hmac_sha256_of_any_key_length() -> None:
    import hmac
    import random

    from qswarm_net.transport._auth import _Hmac

    rng = random.Random(7)
    for size in (0, 16, 32, 63, 64, 65, 100):
        key = rng.randbytes(size)
        mac = _Hmac(key)
        for n in (0, 1, 55, 56, 64, 200):
            message = rng.randbytes(n)
            assert mac.digest(message) == hmac.digest(key, message, "sha256")
