"""Analysis of a recording alone: latency per family, delivery and loss, convergence.

Latency is log_time - publish_time: the recorder's receive clock minus the sender's stamp
(meaningful when both run on one host or on synchronised clocks), in wall-clock ms, and in
modelled ms (wall x the run's time scale) when the recording says the time scale.

A sender numbers its frames with one sequence across all its keys, so a sequence number
missing between a sender's first and last recorded frame (a gap) is a frame that did not
reach the recorder. The link model drops frames after Zenoh at each receiver, so a
recording lacks only the frames a transmitter dropped itself (`links.TX_DROP_CAUSES`):
those gaps are link loss (`lost`). The others (`not_sent`) were never put on Zenoh or never
reached the recorder's session (Zenoh drops latest-value families under congestion; a
subscription is learnt a moment late), and are no loss of the link's. Which gaps are which
is told by the recorded drop reasons (the `qswarm.link_drops` record of `qswarm run
--record`), else by the link (an ideal link drops nothing), else not at all: on an unknown
or lossy link without drop reasons every gap counts as lost, and a note says so.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping

import msgpack
import numpy as np

from protocol import MESSAGE_CLASSES, Family, RoundSummary, decode, keys
from qswarm_net.recording._file import LINK_DROPS_METADATA_NAME, MISSION_METADATA_NAME
from qswarm_net.recording._reader import iter_frames, read_metadata

_FAMILIES = [f.value for f in Family]
_FAMILY_INDEX = {kind: _FAMILIES.index(cls.FAMILY.value) for kind, cls in MESSAGE_CLASSES.items()}
_PERCENTILES = (50, 90, 99)
_MISSION_KINDS = {60: "start", 61: "pause", 62: "resume", 63: "complete"}


def _latency_table(lat_ms: np.ndarray, fam: np.ndarray, scale: float = 1.0) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for index in np.unique(fam):
        values = lat_ms[fam == index] * scale
        p = np.percentile(values, _PERCENTILES)
        out[_FAMILIES[int(index)]] = {
            "count": int(values.size),
            **{f"p{q}": float(v) for q, v in zip(_PERCENTILES, p, strict=True)},
            "mean": float(values.mean()),
            "min": float(values.min()),
            "max": float(values.max()),
        }
    return out


def _delivery(sender: np.ndarray, seq: np.ndarray, link_loss: Mapping[int, int] | None
              ) -> dict:
    """Per sender and in all: `expected` (the seq span), `received` (distinct seqs),
    `gaps`, `lost` (the gaps that are link loss: at most `link_loss[sender]` of them when
    it is given, else every gap), `not_sent` (the other gaps), `duplicates`,
    `delivery_ratio` = received / (received + lost)."""
    if sender.size == 0:
        return {"senders": 0, "expected": 0, "received": 0, "gaps": 0, "lost": 0,
                "not_sent": 0, "duplicates": 0, "delivery_ratio": None, "per_sender": []}
    order = np.lexsort((seq, sender))
    s, q = sender[order], seq[order]
    fresh = np.ones(s.size, dtype=bool)
    fresh[1:] = (s[1:] != s[:-1]) | (q[1:] != q[:-1])
    ids, starts, counts = np.unique(s, return_index=True, return_counts=True)
    unique = np.add.reduceat(fresh.astype(np.int64), starts)
    first = q[starts]
    last = q[starts + counts - 1]
    expected = last - first + 1
    gaps = expected - unique
    if link_loss is None:
        lost = gaps
    else:
        dropped = np.asarray([int(link_loss.get(int(i), 0)) for i in ids], dtype=np.int64)
        lost = np.minimum(gaps, dropped)
    not_sent = gaps - lost
    per_sender = [
        {
            "sender": int(ids[i]),
            "messages": int(counts[i]),
            "first_seq": int(first[i]),
            "last_seq": int(last[i]),
            "expected": int(expected[i]),
            "gaps": int(gaps[i]),
            "lost": int(lost[i]),
            "not_sent": int(not_sent[i]),
            "duplicates": int(counts[i] - unique[i]),
            "delivery_ratio": float(unique[i] / (unique[i] + lost[i])),
        }
        for i in range(ids.size)
    ]
    received = int(unique.sum())
    return {
        "senders": int(ids.size),
        "expected": int(expected.sum()),
        "received": received,
        "gaps": int(gaps.sum()),
        "lost": int(lost.sum()),
        "not_sent": int(not_sent.sum()),
        "duplicates": int((counts - unique).sum()),
        "delivery_ratio": float(received / (received + int(lost.sum()))),
        "per_sender": per_sender,
    }


def _per_key(
    topics: list[str], topic: np.ndarray, sender: np.ndarray, seq: np.ndarray
) -> list[dict]:
    """Per key: messages, distinct senders, and frames that came no later in a sender's
    sequence than the one before them on that key (reordered or repeated)."""
    if topic.size == 0:
        return []
    order = np.lexsort((np.arange(topic.size), sender, topic))  # arrival order within groups
    t, s, q = topic[order], sender[order], seq[order]
    same = np.zeros(t.size, dtype=bool)
    same[1:] = (t[1:] == t[:-1]) & (s[1:] == s[:-1])
    backwards = np.zeros(t.size, dtype=bool)
    backwards[1:] = same[1:] & (q[1:] <= q[:-1])
    messages = np.bincount(t, minlength=len(topics))
    out_of_order = np.bincount(t, weights=backwards, minlength=len(topics))
    new_sender = ~same
    senders = np.bincount(t, weights=new_sender, minlength=len(topics))
    return [
        {"topic": topics[i], "messages": int(messages[i]), "senders": int(senders[i]),
         "out_of_order": int(out_of_order[i])}
        for i in sorted(range(len(topics)), key=topics.__getitem__)
        if messages[i]
    ]


def _convergence(rounds: Iterable[tuple[int, RoundSummary]], start: int | None) -> dict:
    curve: dict[int, dict] = {}
    for log_time, summary in rounds:
        if summary.round in curve:
            continue
        curve[summary.round] = {
            "round": summary.round,
            "trace_distance": summary.trace_distance,
            "reports": summary.reports,
            "missing": summary.missing,
            "t_s": (log_time - start) / 1e9 if start is not None else 0.0,
        }
    points = [curve[r] for r in sorted(curve)]
    return {
        "rounds": len(points),
        "final_trace_distance": points[-1]["trace_distance"] if points else None,
        "curve": points,
    }


def analyze(path: str | os.PathLike[str]) -> dict:
    """Latency, delivery and convergence of the recording `path`, as JSON-able data.

    Keys: path, messages, duration_s, latency_ms (per family: count, p50, p90, p99, mean,
    min, max; milliseconds of wall clock), latency_modelled_ms (the same times the run's
    time_scale, when the metadata has one other than 1), delivery (per sender: expected,
    received, lost, duplicates, delivery_ratio; and totals), keys (per key: messages,
    senders, out_of_order), convergence (RoundSummary per round: trace_distance, reports,
    missing, t_s since the first frame), mission (MissionStart/Complete times), recorder
    (its counters), notes. Raises RecordingError for a file that cannot be read.
    """
    metadata = read_metadata(path)
    topics: list[str] = []
    topic_index: dict[str, int] = {}
    fam: list[int] = []
    senders: list[int] = []
    seqs: list[int] = []
    log_times: list[int] = []
    pub_times: list[int] = []
    tix: list[int] = []
    rounds: list[tuple[int, RoundSummary]] = []
    mission: list[dict] = []
    unpack = msgpack.unpackb
    for frame in iter_frames(path):
        kind = frame.kind
        family = _FAMILY_INDEX.get(kind)
        if family is None:
            continue
        try:
            sender = unpack(frame.data, use_list=False, raw=False)[2]
        except Exception:
            continue
        index = topic_index.get(frame.topic)
        if index is None:
            index = topic_index[frame.topic] = len(topics)
            topics.append(frame.topic)
        fam.append(family)
        senders.append(sender)
        seqs.append(frame.sequence)
        log_times.append(frame.log_time)
        pub_times.append(frame.publish_time)
        tix.append(index)
        if kind == RoundSummary.KIND or kind in _MISSION_KINDS:
            message = decode(frame.data).message
            if kind == RoundSummary.KIND:
                rounds.append((frame.log_time, message))
            else:
                mission.append({"event": _MISSION_KINDS[kind], "log_time": frame.log_time,
                                "mission_id": message.mission_id,
                                **({"success": message.success} if kind == 63 else {})})
    log_ns = np.asarray(log_times, dtype=np.int64)
    pub_ns = np.asarray(pub_times, dtype=np.int64)
    fam_a = np.asarray(fam, dtype=np.int64)
    sender_a = np.asarray(senders, dtype=np.int64)
    seq_a = np.asarray(seqs, dtype=np.int64)
    topic_a = np.asarray(tix, dtype=np.int64)
    start = int(log_ns.min()) if log_ns.size else None
    lat_ms = (log_ns - pub_ns) / 1e6
    run = metadata.get("qswarm", {})
    # a recording by `qswarm record` of another process: the mission its coordinator
    # announced, with the link and time scale as resolved
    announced = metadata.get(MISSION_METADATA_NAME, {})
    notes = []
    link = _link(run) or announced.get("link")
    scale = _time_scale(run, link)
    if scale is None:
        scale = _float(announced.get("time_scale"))
    wall = _latency_table(lat_ms, fam_a)
    result = {
        "path": str(path),
        "messages": int(log_ns.size),
        "duration_s": float((log_ns.max() - log_ns.min()) / 1e9) if log_ns.size else 0.0,
        "link": link,
        "time_scale": scale,
        "latency_ms": None if scale is None else _latency_table(lat_ms, fam_a, scale),
        "latency_wall_ms": wall,
    }
    if scale is None:
        notes.append("time scale unknown (the recording has no run description): latency in "
                     "wall-clock ms only")
    link_loss, loss_from = _link_loss(metadata, link)
    result["delivery"] = _delivery(sender_a, seq_a, link_loss)
    result["delivery"]["loss_from"] = loss_from
    if loss_from == "sequence gaps" and result["delivery"]["gaps"]:
        notes.append(("link unknown" if link is None else f"link {link}") + " and no recorded "
                     "drop reasons: every sequence gap counts as lost, though some may be "
                     "frames Zenoh never carried to the recorder")
    result["keys"] = _per_key(topics, topic_a, sender_a, seq_a)
    result["convergence"] = _convergence(rounds, start)
    for event in mission:
        event["t_s"] = (event.pop("log_time") - start) / 1e9 if start is not None else 0.0
    result["mission"] = mission
    result["recorder"] = metadata.get("qswarm.recorder", {})
    recorded_keys = run.get("keys")
    swarm = run.get("swarm")
    if recorded_keys and swarm and recorded_keys != keys.swarm_pattern(swarm):
        notes.append(f"recorded with keys {recorded_keys}: sequence gaps include frames on "
                     "keys that were not recorded")
    if not result["recorder"]:
        notes.append("no recorder counters: the file was not finished (a crash?)")
    if (lat_ms < 0).any():
        notes.append("negative latencies: the sender's and the recorder's clocks disagree")
    result["notes"] = notes
    return result


def _float(text: object) -> float | None:
    try:
        return float(text) if text is not None else None  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None


def _mission(run: Mapping[str, str]) -> dict:
    try:
        mission = json.loads(run.get("mission", "{}"))
    except ValueError:
        return {}
    return mission if isinstance(mission, dict) else {}


def _link(run: Mapping[str, str]) -> str | None:
    """The link profile's name from the run description (`profile`, else the mission's)."""
    name = run.get("profile") or _mission(run).get("link")
    return str(name) if name else None


def _profile(link: str | None) -> object | None:
    if link is None:
        return None
    from qswarm_net.links import profile

    try:
        return profile(link)
    except Exception:  # a profile file that is not here, a name this version lacks
        return None


def _time_scale(run: Mapping[str, str], link: str | None) -> float | None:
    """The run's time scale: as the recording says it, else the mission's, else its link
    profile's when the mission leaves it to the profile; None when the recording says
    nothing of the run."""
    scale = _float(run.get("time_scale"))
    if scale is not None:
        return scale
    mission = _mission(run)
    scale = _float(mission.get("time_scale"))
    if scale is not None or not mission:
        return scale
    made = _profile(link)
    return None if made is None else float(made.time_scale)  # type: ignore[attr-defined]


def _link_loss(metadata: Mapping[str, Mapping[str, str]], link: str | None
               ) -> tuple[dict[int, int] | None, str]:
    """How many frames each sender's link dropped before Zenoh, and where that is known
    from: the recorded drop reasons, an ideal link (none), or not at all (None: every gap
    counts as lost)."""
    from qswarm_net.links import TX_DROP_CAUSES

    record = metadata.get(LINK_DROPS_METADATA_NAME)
    if record is not None:
        out: dict[int, int] = {}
        for node, causes in record.items():
            try:
                counts = json.loads(causes)
                out[int(node)] = sum(int(counts.get(c, 0)) for c in TX_DROP_CAUSES)
            except (ValueError, AttributeError):
                continue
        return out, "drop reasons"
    made = _profile(link)
    if made is not None and made.is_ideal:  # type: ignore[attr-defined]
        return {}, "ideal link"
    return None, "sequence gaps"
