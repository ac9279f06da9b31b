"""Task claiming: nearest task, lowest bid wins (ties: lower id), progress, deadlines."""

from __future__ import annotations

import math

import pytest

from protocol import TaskClaim, TaskComplete, TaskState, TaskStatus
from robot_agent.tasks import TaskBoard


def test_claims_the_nearest_open_task_with_its_distance_as_cost():
    book = TaskBoard(5)
    book.announce(1, 10.0, 0.0, 0.0, now=0.0)
    book.announce(2, 3.0, 4.0, 0.0, now=0.0)
    claim = book.choose(0.0, 0.0, now=0.0)
    assert claim == TaskClaim(2, 5.0)
    assert book.current == 2
    assert book.choose(0.0, 0.0, now=0.0) is None  # busy


def test_yields_to_a_lower_cost_and_takes_the_next_task():
    book = TaskBoard(5)
    book.announce(1, 3.0, 4.0, 0.0, now=0.0)
    book.announce(2, 6.0, 8.0, 0.0, now=0.0)
    assert book.choose(0.0, 0.0, now=0.0) == TaskClaim(1, 5.0)
    assert not book.hear_claim(1, 7.0, 9)  # a worse bid: keep it
    assert book.current == 1
    assert book.hear_claim(1, 2.0, 9)  # a better one: yield
    assert book.current is None
    assert book.choose(0.0, 0.0, now=0.0) == TaskClaim(2, 10.0)


@pytest.mark.parametrize(("mine", "other", "keeps"), [(4, 7, True), (7, 4, False)])
def test_equal_costs_go_to_the_lower_id(mine, other, keeps):
    book = TaskBoard(mine)
    book.announce(1, 3.0, 4.0, 0.0, now=0.0)
    book.choose(0.0, 0.0, now=0.0)
    yielded = book.hear_claim(1, 5.0, other)
    assert yielded is not keeps
    assert (book.current == 1) is keeps


def test_does_not_bid_against_a_better_bid_already_heard():
    book = TaskBoard(5)
    book.hear_claim(1, 1.0, 9)  # the bid arrives before the announcement
    book.announce(1, 3.0, 4.0, 0.0, now=0.0)
    assert book.choose(0.0, 0.0, now=0.0) is None
    book.announce(2, 30.0, 40.0, 0.0, now=0.0)
    assert book.choose(0.0, 0.0, now=0.0) == TaskClaim(2, 50.0)


def test_own_bids_echoed_back_are_ignored():
    book = TaskBoard(5)
    book.announce(1, 3.0, 4.0, 0.0, now=0.0)
    book.choose(0.0, 0.0, now=0.0)
    assert not book.hear_claim(1, 0.0, 5)
    assert book.current == 1


def test_progress_each_step_then_complete():
    book = TaskBoard(5, rate=0.4)
    book.announce(1, 1.0, 0.0, 0.0, now=0.0)
    book.choose(0.0, 0.0, now=0.0)
    assert book.step(now=1.0) == [TaskStatus(1, TaskState.IN_PROGRESS, 0.4)]
    assert book.step(now=2.0) == [TaskStatus(1, TaskState.IN_PROGRESS, 0.8)]
    assert book.step(now=3.0) == [TaskStatus(1, TaskState.DONE, 1.0), TaskComplete(1, True)]
    assert book.current is None and book.step(now=4.0) == []
    assert book.choose(0.0, 0.0, now=4.0) is None  # the task is closed
    assert book.known == frozenset()


def test_a_task_past_its_deadline_fails_and_is_not_claimed():
    book = TaskBoard(5, rate=0.25)
    book.announce(1, 1.0, 0.0, 10.0, now=100.0)
    book.choose(0.0, 0.0, now=100.0)
    assert book.step(now=105.0)[0].state is TaskState.IN_PROGRESS
    assert book.step(now=110.0) == [
        TaskStatus(1, TaskState.FAILED, 0.25), TaskComplete(1, False)
    ]
    book.announce(2, 1.0, 0.0, 1.0, now=0.0)
    assert book.choose(0.0, 0.0, now=5.0) is None


def test_someone_elses_completion_closes_the_task():
    book = TaskBoard(5)
    book.announce(1, 1.0, 0.0, 0.0, now=0.0)
    book.choose(0.0, 0.0, now=0.0)
    assert book.hear_complete(1)
    assert book.current is None and book.choose(0.0, 0.0, now=0.0) is None
    book.hear_complete(7)  # before its announcement: a late announcement stays closed
    book.announce(7, 1.0, 0.0, 0.0, now=0.0)
    assert book.choose(0.0, 0.0, now=0.0) is None


def test_claim_cost_is_the_euclidean_distance():
    book = TaskBoard(1)
    book.announce(3, -2.0, 7.5, 0.0, now=0.0)
    claim = book.choose(1.0, 1.5, now=0.0)
    assert claim.cost == pytest.approx(math.sqrt(9.0 + 36.0))
