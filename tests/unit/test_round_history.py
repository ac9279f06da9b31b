"""A mission's round records in bounded memory: every round of a short mission, the first
and the latest of a long one, and every round counted."""

from __future__ import annotations

import pytest

from coordinator import RoundHistory, RoundRecord


def _record(k: int) -> RoundRecord:
    return RoundRecord(round=k, trace_distance=1.0 / (k + 1), predicted_distance=None,
                       reports=3, missing=0, stale=0, wall_s=0.01, modelled_s=0.25,
                       deadline_s=1.0)


def test_a_short_mission_keeps_every_round_as_a_list_would():
    history = RoundHistory(first=4, last=3)
    assert history == [] and not history
    for k in range(7):
        history.append(_record(k))
    assert [r.round for r in history] == list(range(7)) and len(history) == 7
    assert history[0].round == 0 and history[-1].round == 6 and history[-2].round == 5
    assert [r.round for r in history[2:4]] == [2, 3]
    assert history.finished == 7 and history.dropped == 0
    assert [history.record(i).round for i in range(7)] == list(range(7))
    assert history == [_record(k) for k in range(7)] != [_record(0)]


def test_a_long_mission_keeps_its_first_and_latest_rounds_and_counts_them_all():
    history = RoundHistory(first=4, last=3)
    for k in range(1000):
        history.append(_record(k))
    assert [r.round for r in history] == [0, 1, 2, 3, 997, 998, 999]
    assert history.finished == 1000 and history.dropped == 993 and len(history) == 7
    assert history.modelled_s == pytest.approx(250.0)  # dropped rounds included
    assert history.record(3).round == 3 and history.record(998).round == 998
    assert history.record(-1).round == 999 and history[-1].round == 999
    with pytest.raises(IndexError, match="no longer kept"):
        history.record(500)
    with pytest.raises(IndexError):
        history.record(1000)
    with pytest.raises(IndexError):
        history[7]


def test_the_coordinator_keeps_two_thousand_rounds_by_default():
    history = RoundHistory()
    assert (history.first, history.last) == (1000, 1000)
    with pytest.raises(ValueError):
        RoundHistory(first=0)
