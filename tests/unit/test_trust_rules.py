"""The pure rules behind a swarm's trust in its input: freshness, round windows, admission,
bounded reassembly and bounded task tables (no network)."""

from __future__ import annotations

import numpy as np
import pytest

from coordinator import Admission, ReportTable
from protocol import MAX_FRAME_BYTES, ProtocolError, keys
from qswarm_net.links import Reassembler, check_fragment
from qswarm_net.transport import FrameOrder, expected_sender
from robot_agent import TaskBoard
from robot_agent._follow import RoundFollower, Verdict

S = 10**9
NOW = 1_700_000_000 * S
KEY = keys.robot_key("s", "status", 9)


# -- freshness -------------------------------------------------------------------------------

def test_a_stamp_beyond_the_window_is_refused_and_not_remembered():
    order = FrameOrder(ahead_s=60.0, max_age_s=600.0)
    assert order.admit(KEY, 9, 1, 2**64 - 1, 0, NOW) == "future_stamp"
    assert order.admit(KEY, 9, 1, NOW + 61 * S, 0, NOW) == "future_stamp"
    assert len(order) == 0
    assert order.admit(KEY, 9, 1, NOW, 1, NOW) is None  # a genuine frame after it is fresh
    assert order.admit(KEY, 9, 1, NOW + 59 * S, 2, NOW) is None  # within the window


def test_a_stamp_older_than_the_age_limit_is_a_replay_of_an_older_run():
    order = FrameOrder(max_age_s=600.0)
    assert order.admit(KEY, 9, 1, NOW - 601 * S, 0, NOW) == "expired_stamp"
    assert order.admit(KEY, 9, 1, NOW - 599 * S, 0, NOW) is None
    assert FrameOrder(max_age_s=None).admit(KEY, 9, 1, 1, 0, NOW) is None


def test_order_is_per_key_sender_and_kind_and_replays_are_stale():
    order = FrameOrder()
    assert order.admit(KEY, 9, 1, NOW, 5, NOW) is None
    assert order.admit(KEY, 9, 1, NOW, 5, NOW) == "stale"
    assert order.admit(KEY, 9, 1, NOW - 1, 9, NOW) == "stale"
    assert order.admit(KEY, 9, 2, NOW - 1, 0, NOW) is None  # another kind
    assert order.admit(KEY, 9, 1, NOW, 6, NOW) is None


def test_senders_must_be_the_node_their_key_names():
    assert expected_sender(keys.robot_key("s", "quantum", 12)) == 12
    assert expected_sender(keys.update_key("s", 12)) == 0
    assert expected_sender(keys.update_key("s", None)) == 0
    assert expected_sender(keys.global_key("s")) == 0
    assert expected_sender("other/s/x") is None
    order = FrameOrder()
    assert order.admit(keys.robot_key("s", "quantum", 3), 4, 70, NOW, 0, NOW) == "sender_mismatch"
    assert order.admit(keys.update_key("s", None), 3, 71, NOW, 0, NOW) == "sender_mismatch"
    assert order.admit(keys.global_key("s"), 0, 63, NOW, 0, NOW) is None


def test_the_order_table_is_bounded_and_forgets_the_least_recently_heard():
    order = FrameOrder(capacity=100)
    for i in range(1_000):
        assert order.admit(keys.robot_key("s", "task", i), i, 21, NOW, 0, NOW) is None
    assert len(order) == 100 and order.evicted == 900
    keep = keys.robot_key("s", "task", 950)
    assert order.admit(keep, 950, 21, NOW, 1, NOW) is None  # heard again: most recent
    for i in range(2_000, 2_099):
        order.admit(keys.robot_key("s", "task", i), i, 21, NOW, 0, NOW)
    assert order.admit(keep, 950, 21, NOW, 1, NOW) == "stale"  # still remembered


# -- round window ------------------------------------------------------------------------------

def test_rounds_far_from_the_latest_are_rejected_and_do_not_move_it():
    f = RoundFollower(window=100, confirmations=3)
    assert f.judge(0) is Verdict.ACCEPT
    assert f.judge(5) is Verdict.ACCEPT and f.latest == 5
    assert f.judge(2**32 - 2) is Verdict.REJECT
    assert f.judge(2**32 - 1) is Verdict.REJECT
    assert f.latest == 5
    assert f.judge(6) is Verdict.ACCEPT  # the genuine coordinator goes on


def test_a_coordinator_that_really_is_elsewhere_is_followed_after_confirmations():
    f = RoundFollower(window=10, confirmations=3)
    f.judge(500)
    assert [f.judge(r) for r in (3, 3, 4, 5)] == [Verdict.REJECT, Verdict.REJECT,
                                                  Verdict.REJECT, Verdict.JUMP]
    assert f.latest == 5 and f.judge(6) is Verdict.ACCEPT


def test_inconsistent_far_rounds_never_move_the_window():
    f = RoundFollower(window=10, confirmations=2)
    f.judge(0)
    assert all(f.judge(r) is Verdict.REJECT for r in (1000, 5000, 900, 20000, 100))
    assert f.latest == 0


def test_after_reset_the_first_round_is_followed():
    f = RoundFollower(window=10)
    f.judge(3)
    f.reset()
    assert f.judge(7_000) is Verdict.ACCEPT and f.latest == 7_000


# -- admission ---------------------------------------------------------------------------------

def test_a_member_that_never_reports_is_waited_for_only_so_many_rounds():
    table = ReportTable(4)
    admission = Admission(rounds=2)
    for robot in (1, 2, 500):
        table.join(robot)
    psi = np.array([1, 0, 0, 0], dtype=complex)
    dropped = []
    for k in range(4):
        table.start_round(k, admission.expected(table))
        for robot in (1, 2):
            table.store(table.slot_of(robot), k, psi, 0.0, 0.0, 0.0)
        dropped.append(admission.end_round(table))
        waiting = table.waiting
        assert waiting == (1 if k < 2 else 0), k
    assert dropped == [0, 1, 0, 0]
    assert admission.admitted(table) == 2
    # a report admits it after all
    table.start_round(4, admission.expected(table))
    table.store(table.slot_of(500), 4, psi, 0.0, 0.0, 0.0)
    admission.end_round(table)
    table.start_round(5, admission.expected(table))
    assert table.waiting == 3


# -- reassembly --------------------------------------------------------------------------------

def test_fragment_headers_beyond_the_frame_limit_are_refused_before_any_allocation():
    with pytest.raises(ProtocolError):
        check_fragment(0, 65_535, b"x" * 1472, mtu=1472)
    with pytest.raises(ProtocolError):
        check_fragment(0, 65_535, b"x" * 1472)  # MTU unknown: the chunk tells
    with pytest.raises(ProtocolError):
        check_fragment(0, 2, b"x" * 100, mtu=64)
    check_fragment(0, 178, b"x" * 1472, mtu=1472)
    r = Reassembler(mtu=1472)
    for i in range(300):
        with pytest.raises(ProtocolError):
            r.add(("src", i), 0, 65_535, b"x" * 1472)
    assert len(r) == 0 and r.bytes == 0


def test_reassembly_is_bounded_in_messages_and_bytes():
    r = Reassembler(mtu=1000, max_partials=8, max_bytes=20_000)
    for i in range(100):
        assert r.add(("src", i), 0, 200, b"x" * 1000) is None
        assert len(r) <= 8 and r.bytes <= 20_000
    assert r.evicted == 92
    frame = bytes(range(256)) * 10
    pieces = [frame[i : i + 1000] for i in range(0, len(frame), 1000)]
    for index in (2, 0, 1):
        out = r.add(("good", 1), index, 3, pieces[index])
    assert out == frame
    with pytest.raises(ProtocolError):  # a message that would grow over the frame limit
        big = Reassembler()
        for index in range(3):
            big.add("k", index, 3, b"x" * (MAX_FRAME_BYTES // 2))


def test_a_robot_remembers_a_bounded_number_of_tasks_it_only_heard_of():
    board = TaskBoard(1, max_unannounced=16)
    for task in range(1_000):
        board.hear_claim(task, 1.0, 2)
    assert len(board) == 16
    board.announce(5_000, 1.0, 1.0, 0.0, now=0.0)
    for task in range(1_000, 1_100):
        board.hear_claim(task, 1.0, 2)
    assert 5_000 in board.known and len(board) == 17


def test_a_flood_of_tokens_costs_the_coordinator_a_bounded_table():
    from coordinator import Coordinator, CoordinatorConfig
    from qswarm_net.transport import MembershipEvent

    coordinator = Coordinator(None, CoordinatorConfig(max_members=4))  # no bus needed here
    for robot in range(1, 101):
        coordinator._on_member(MembershipEvent("robot", robot, True))
    assert coordinator.table.size == 4 and coordinator.members() == {1, 2, 3, 4}
    assert coordinator.counters["members_refused"] == 96
    coordinator._on_member(MembershipEvent("robot", 2, False))
    coordinator._on_member(MembershipEvent("robot", 2, True))  # a member coming back keeps its slot
    assert coordinator.members() == {1, 2, 3, 4}
