"""Which members a round waits for: those that reported once, and newcomers for a while.

Pure bookkeeping over the `ReportTable`'s slots, no network. A liveliness token makes a
robot a member, but a token is cheap: one that never reports would hold every round until
its deadline. So a member that has never reported is waited for in at most `rounds`
rounds; after that it is no longer waited for (it is still sent updates, so a slow robot
that reports later is admitted then). A member that reported once is admitted for good.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from coordinator.rounds import ReportTable

__all__ = ["DEFAULT_ADMISSION_ROUNDS", "Admission"]

DEFAULT_ADMISSION_ROUNDS = 5
"""Rounds a member that has never reported is waited for."""


class Admission:
    """Counts, per slot, the rounds a never-reporting member was waited for in vain.

    `expected(table, addressed)` is the mask of slots a round waits for; `end_round(table)`
    books the round's outcome and returns how many members stopped being waited for.
    """

    __slots__ = ("_silent", "rounds")

    def __init__(self, rounds: int = DEFAULT_ADMISSION_ROUNDS) -> None:
        if rounds < 1:
            raise ValueError(f"rounds {rounds!r} must be >= 1")
        self.rounds = rounds
        self._silent = np.zeros(0, dtype=np.int64)

    def _fit(self, capacity: int) -> NDArray[np.int64]:
        if self._silent.shape[0] < capacity:
            grown = np.zeros(capacity, dtype=np.int64)
            grown[: self._silent.shape[0]] = self._silent
            self._silent = grown
        return self._silent

    def expected(self, table: ReportTable,
                 addressed: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
        """Slots (all `table.capacity`) to wait for: the members (those `addressed`, if
        given), less those never heard from after `rounds` rounds of waiting."""
        capacity = table.capacity
        silent = self._fit(capacity)[:capacity]
        mask = table.member.copy()
        if addressed is not None:
            mask[: addressed.shape[0]] &= addressed
            mask[addressed.shape[0]:] = False
        newcomer = table.answered < 0
        return mask & ~(newcomer & (silent >= self.rounds))

    def end_round(self, table: ReportTable) -> int:
        """Book a finished round; returns the members no longer waited for from now on."""
        capacity = table.capacity
        silent = self._fit(capacity)[:capacity]
        waited_in_vain = table.expected & table.member & ~table.got & (table.answered < 0)
        silent[waited_in_vain] += 1
        return int(np.count_nonzero(waited_in_vain & (silent == self.rounds)))

    def admitted(self, table: ReportTable) -> int:
        """Members that reported at least once."""
        n = table.size
        return int(np.count_nonzero(table.member[:n] & (table.answered[:n] >= 0)))
