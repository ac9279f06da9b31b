"""MCAP recording, reading, replay and analysis of a swarm's traffic."""

from qswarm_net.recording._analyze import analyze
from qswarm_net.recording._export import export_json
from qswarm_net.recording._file import (
    CHUNK_SIZE,
    LINK_DROPS_METADATA_NAME,
    METADATA_NAME,
    STATS_METADATA_NAME,
    McapFile,
    part_path,
)
from qswarm_net.recording._reader import (
    Frame,
    RecordedMessage,
    iter_frames,
    read_metadata,
    read_recording,
    summarize,
)
from qswarm_net.recording._replay import ReplayStats, check_replay_options, replay
from qswarm_net.recording._schemas import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    message_to_json,
    schema_for,
    schema_name,
)
from qswarm_net.recording._writer import FLUSH_INTERVAL_S, Recorder, check_keys, start_recorder

__all__ = [
    "CHUNK_SIZE",
    "FLUSH_INTERVAL_S",
    "LINK_DROPS_METADATA_NAME",
    "MESSAGE_ENCODING",
    "METADATA_NAME",
    "SCHEMA_ENCODING",
    "STATS_METADATA_NAME",
    "Frame",
    "McapFile",
    "RecordedMessage",
    "Recorder",
    "ReplayStats",
    "analyze",
    "check_keys",
    "check_replay_options",
    "export_json",
    "iter_frames",
    "message_to_json",
    "part_path",
    "read_metadata",
    "read_recording",
    "replay",
    "schema_for",
    "schema_name",
    "start_recorder",
    "summarize",
]
