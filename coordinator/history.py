"""The records of a mission's rounds in bounded memory: a mission of any length keeps at
most `first + last` of them (docs/cli.md: `qswarm run --json FILE` streams every round to
`FILE.rounds.jsonl`, which holds them all)."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Sequence
from typing import overload

from coordinator.rounds import RoundRecord

__all__ = ["KEPT_FIRST", "KEPT_LAST", "RoundHistory"]

KEPT_FIRST = 1000
"""Rounds a mission keeps from its start: every round of a mission up to this long."""

KEPT_LAST = 1000
"""Rounds a longer mission keeps from its end (the latest), beside the first ones."""


class RoundHistory(Sequence[RoundRecord]):
    """The first `first` records of a mission and its latest `last`, oldest first.

    A mission of up to `first + last` rounds keeps every record, so the history reads as
    the list of its rounds; a longer one forgets the rounds in between as new ones come
    (`dropped` counts them), in memory that does not grow. `finished` counts every round
    appended, `modelled_s` adds up every round's modelled duration, dropped ones included.
    `len()`, indexing and iteration are over the records kept; `record(i)` is the i-th
    round finished (0 the first), when it is kept.
    """

    __slots__ = ("_head", "_tail", "finished", "first", "last", "modelled_s")

    def __init__(self, *, first: int = KEPT_FIRST, last: int = KEPT_LAST) -> None:
        if first < 1 or last < 1:
            raise ValueError(f"first {first!r} and last {last!r} must be >= 1")
        self.first = first
        self.last = last
        self._head: list[RoundRecord] = []
        self._tail: deque[RoundRecord] = deque(maxlen=last)
        self.finished = 0
        self.modelled_s = 0.0

    def append(self, record: RoundRecord) -> None:
        """Add the record of the round that just finished (the oldest of the latest ones
        beyond `first + last` is forgotten)."""
        if len(self._head) < self.first:
            self._head.append(record)
        else:
            self._tail.append(record)
        self.finished += 1
        self.modelled_s += float(record.modelled_s)

    @property
    def dropped(self) -> int:
        """Rounds finished whose records are no longer kept."""
        return self.finished - len(self)

    def record(self, i: int) -> RoundRecord:
        """The record of the i-th round finished (0: the first; negative from the latest).

        Raises IndexError when no such round finished, or when its record is no longer kept
        (a round between the first `first` and the latest `last`).
        """
        if i < 0:
            i += self.finished
        if not 0 <= i < self.finished:
            raise IndexError(f"round position {i} of {self.finished} rounds finished")
        if i < len(self._head):
            return self._head[i]
        tail_start = self.finished - len(self._tail)
        if i < tail_start:
            raise IndexError(
                f"the record of round position {i} is no longer kept (a mission keeps its "
                f"first {self.first} rounds and its latest {self.last})")
        return self._tail[i - tail_start]

    def __len__(self) -> int:
        return len(self._head) + len(self._tail)

    def __iter__(self) -> Iterator[RoundRecord]:
        yield from self._head
        yield from self._tail

    @overload
    def __getitem__(self, index: int) -> RoundRecord: ...
    @overload
    def __getitem__(self, index: slice) -> list[RoundRecord]: ...

    def __getitem__(self, index: int | slice) -> RoundRecord | list[RoundRecord]:
        if isinstance(index, slice):
            return list(self)[index]
        n = len(self)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError(f"record {index} of {n} kept")
        head = len(self._head)
        return self._head[index] if index < head else self._tail[index - head]

    def __eq__(self, other: object) -> bool:
        """Equal to a list or tuple of the same records (as the list it replaces was), or
        to a history that finished as many rounds and kept the same records."""
        if isinstance(other, RoundHistory):
            return self.finished == other.finished and list(self) == list(other)
        if isinstance(other, list | tuple):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, as a list

    def __repr__(self) -> str:
        return (f"RoundHistory(finished={self.finished}, kept={len(self)}, "
                f"dropped={self.dropped})")
