"""The channel service's lockstep clock, without a network: when it moves the permit, and
how it takes clients that restart, lose a batch or fall silent."""

from __future__ import annotations

import math

from qswarm_net.swarm import LockstepClock


class _Loop:
    """What the clock uses of the service's loop: its time, real clock and permit."""

    def __init__(self, now: float = 0.0) -> None:
        self.now = now
        self.permit = math.inf

    def time(self) -> float:
        return self.now

    def wall_horizon(self) -> float:
        return 100.0  # the real clock is far ahead: only the participants hold the permit


def _clock(now: float = 0.0):
    loop = _Loop(now)
    sent: list[tuple[str, tuple[int, float]]] = []
    return LockstepClock(loop, lambda client, tick: sent.append((client, tick))), loop, sent


def _answer(clock: LockstepClock, client: str, next_s: float | None) -> None:
    """`client` answers the latest tick with nothing in flight."""
    part = clock.parts[client]
    clock.on_batch(client, (clock.seq, next_s, part.batches_in + 1, part.batches_out, False))


def test_the_permit_moves_to_the_earliest_next_timer_once_all_have_answered() -> None:
    clock, loop, sent = _clock()
    clock.on_batch("a", (0, 0.5, 1, 0, False))
    clock.on_batch("b", (0, 0.3, 1, 0, False))
    assert [c for c, _ in sent] == ["a", "b"]  # newcomers get the current tick at once
    clock.on_idle(1.0)
    assert loop.permit == 0.0                   # no answer to tick 1 yet: held
    _answer(clock, "a", 0.5)
    clock.on_idle(1.0)
    assert clock.permit == 0.0                  # b has not answered
    _answer(clock, "b", 0.3)
    clock.on_idle(1.0)
    clock.on_idle(1.0)
    assert clock.permit == 0.3                  # the earliest of a, b and the service
    assert {c for c, (seq, p) in sent[-2:]} == {"a", "b"} and sent[-1][1] == (clock.seq, 0.3)
    assert loop.permit < 0.3                    # the service itself waits for their answers
    _answer(clock, "a", 0.5)
    _answer(clock, "b", 0.4)
    clock.on_idle(1.0)
    assert loop.permit == 0.3


def test_a_grant_asks_for_one_more_answer_before_the_permit_moves() -> None:
    clock, loop, _ = _clock()
    clock.on_batch("a", (0, 0.5, 1, 0, False))
    _answer(clock, "a", 0.5)
    clock.on_idle(1.0)
    assert clock.permit == 0.5 and loop.permit == 0.0
    _answer(clock, "a", 0.5)
    clock.on_idle(1.0)
    assert loop.permit == 0.5                   # every client is on it: so is the service
    loop.now = 0.5
    clock.on_grants("a")                        # a fragment at 0.5: its receivers must have it
    _answer(clock, "a", 0.7)
    seq = clock.seq
    clock.on_idle(1.0)
    assert clock.seq == seq + 1 and clock.permit == 0.5  # the same permit, asked again
    _answer(clock, "a", 0.7)
    clock.on_idle(1.0)  # its sender put it before answering tick seq + 1: receivers have it
    assert clock.seq == seq + 2 and clock.permit == 0.5  # when they answer seq + 2
    _answer(clock, "a", 0.7)
    clock.on_idle(1.0)
    assert clock.seq == seq + 3 and clock.permit == 0.7  # quiet since the tick before last


def test_a_restarted_client_starts_afresh_and_a_start_before_t0_permits_from_0() -> None:
    clock, _, sent = _clock(now=-0.05)
    clock.on_batch("coordinator", (0, 0.2, 1, 0, False))
    assert clock.permit == 0.0 and sent[-1][1][1] == 0.0  # never a time before t = 0
    _answer(clock, "coordinator", 0.2)
    clock.on_batch("coordinator", (0, 0.2, 1, 0, False))  # its counts went back
    part = clock.parts["coordinator"]
    assert (part.batches_in, part.sent, part.batches_out) == (1, 1, 1)
    assert sent[-1] == ("coordinator", (clock.seq, clock.permit))


def test_a_client_that_leaves_is_not_waited_for() -> None:
    clock, _, _ = _clock()
    clock.on_batch("a", (0, 0.5, 1, 0, False))
    clock.on_batch("b", (0, 0.5, 1, 0, False))
    part = clock.parts["b"]
    clock.on_batch("b", (clock.seq, None, part.batches_in + 1, part.batches_out, True))
    assert set(clock.parts) == {"a"}
    _answer(clock, "a", 0.5)
    clock.on_idle(1.0)
    clock.on_idle(1.0)
    assert clock.permit == 0.5
