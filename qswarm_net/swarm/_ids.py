"""Robot id sets as users write them: `1-10,15,20-30`."""

from __future__ import annotations

from qswarm_net.errors import ConfigError

MAX_ROBOT_ID = 2**32 - 1


def parse_ids(text: str, *, field: str = "ids") -> tuple[int, ...]:
    """The sorted ids of a list of ids and inclusive ranges, e.g. "1-10,15,20-30".

    Raises ConfigError naming `field` for an empty list, a malformed part, a reversed range,
    an id outside 1..2**32-1 or an id given twice.
    """
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(field, f"{text!r} is not a list of robot ids such as 1-10,15,20-30")
    seen: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        lo_text, dash, hi_text = part.partition("-")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if dash else lo
        except ValueError:
            raise ConfigError(
                field, f"{part!r} is not an id or a range lo-hi (e.g. 1-10,15,20-30)"
            ) from None
        if lo > hi:
            raise ConfigError(field, f"{part!r} is a reversed range; write {hi}-{lo}")
        if lo < 1 or hi > MAX_ROBOT_ID:
            raise ConfigError(field, f"{part!r}: robot ids are 1..{MAX_ROBOT_ID} (0 is the "
                                     "coordinator)")
        span = range(lo, hi + 1)
        if len(span) > 1_000_000:
            raise ConfigError(field, f"{part!r} names more than a million robots")
        twice = seen.intersection(span)
        if twice:
            raise ConfigError(field, f"robot {min(twice)} is given twice")
        seen.update(span)
    return tuple(sorted(seen))


def format_ids(ids: tuple[int, ...] | list[int]) -> str:
    """The shortest `parse_ids` text of `ids`: runs as ranges ("1-10,15")."""
    ordered = sorted(set(ids))
    parts: list[str] = []
    i = 0
    while i < len(ordered):
        j = i
        while j + 1 < len(ordered) and ordered[j + 1] == ordered[j] + 1:
            j += 1
        parts.append(str(ordered[i]) if i == j else f"{ordered[i]}-{ordered[j]}")
        i = j + 1
    return ",".join(parts)


def split_ids(robots: int, processes: int) -> list[tuple[int, ...]]:
    """Robots 1..robots dealt into `processes` contiguous, near-equal blocks.

    Contiguous, because a robot's radio neighbours are its nearest ids on the ring
    (`ring_neighbours`): a block keeps every neighbour pair inside its process but those
    across its two ends, k/2 (k/2 + 1) / 2 pairs per end for k neighbours, the fewest any
    split of the ring into `processes` parts cuts. Each process then hears only those few
    neighbours from other processes over Zenoh (docs/transport.md).
    """
    if processes < 1:
        raise ConfigError("processes", f"{processes!r} is not a whole number >= 1")
    if processes > robots:
        raise ConfigError("processes", f"{processes} processes for {robots} robots: at most "
                                       "one process per robot")
    base, extra = divmod(robots, processes)
    blocks, start = [], 1
    for k in range(processes):
        size = base + (1 if k < extra else 0)
        blocks.append(tuple(range(start, start + size)))
        start += size
    return blocks
