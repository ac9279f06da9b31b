"""The MCAP file of a recording being written: a `.part` name until it is finished."""

from __future__ import annotations

import io
import os
from pathlib import Path

from protocol import MESSAGE_CLASSES
from qswarm_net.errors import RecordingError
from qswarm_net.recording._schemas import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    schema_bytes,
    schema_name,
)

CHUNK_SIZE = 1 << 20
"""Largest uncompressed chunk, bytes: what a crash can lose, at most (with the time bound)."""
METADATA_NAME = "qswarm"
"""The metadata record with the run's configuration."""
STATS_METADATA_NAME = "qswarm.recorder"
"""The metadata record with the recorder's counters, written when the file is finished."""
LINK_DROPS_METADATA_NAME = "qswarm.link_drops"
"""The metadata record with the frames each node's link dropped, by cause: node id -> JSON
`{cause: count}` (non-zero causes only; a node without drops is left out), written when the
file is finished by a recorder that knows them (`qswarm run --record`)."""

MISSION_METADATA_NAME = "mission"
"""The metadata record with the mission as the swarm's coordinator announced it."""


def part_path(path: Path) -> Path:
    """Where a recording is written until it is finished: `.NAME.part` in the same folder."""
    return path.with_name(f".{path.name}.part")


def _why(err: OSError) -> str:
    return err.strerror or str(err)


class _Unbuffered:
    """A file the MCAP writer cannot wrap in a buffer: each record write reaches the OS at
    once (the writer writes only when a chunk closes), so a crash loses no closed chunk."""

    __slots__ = ("_raw",)

    def __init__(self, raw: io.FileIO) -> None:
        self._raw = raw

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        done = 0
        while done < len(view):
            done += self._raw.write(view[done:])
        return done

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self._raw.fileno()

    def close(self) -> None:
        self._raw.close()


class McapFile:
    """A chunked, zstd-compressed MCAP file under construction.

    Written to `part_path(path)` and renamed to `path` by `finish()` only; a failure leaves
    nothing under the final name. One channel per (key, kind): the topic is the key, the
    schema the kind's. Every OSError is raised as RecordingError naming the file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        metadata: dict[str, str],
        overwrite: bool = False,
        chunk_size: int = CHUNK_SIZE,
    ) -> None:
        from mcap.writer import CompressionType, Writer

        from qswarm_net import __version__

        self.path = Path(path)
        self.part = part_path(self.path)
        if self.path.is_dir():
            raise RecordingError(f"cannot record to {self.path}: it is a folder")
        if self.path.exists() and not overwrite:
            raise RecordingError(
                f"cannot record to {self.path}: the file exists (overwrite it explicitly)"
            )
        if not self.path.parent.is_dir():
            raise RecordingError(f"cannot record to {self.path}: no folder {self.path.parent}")
        if self.part.exists() and not overwrite:
            raise RecordingError(
                f"cannot record to {self.path}: {self.part} is left from a recording that did "
                "not finish (read it with `qswarm info`, move it away, or overwrite it "
                "explicitly)"
            )
        try:
            self._stream = _Unbuffered(open(self.part, "wb", buffering=0))  # noqa: SIM115
        except OSError as err:
            raise RecordingError(f"cannot create {self.part}: {_why(err)}") from err
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._schemas: dict[int, int] = {}
        self._channels: dict[tuple[str, int], int] = {}
        self._dirty = False
        self.closed = False
        try:
            self._writer.start(profile="", library=f"qswarm-net {__version__}")
            self._writer.add_metadata(METADATA_NAME, metadata)
            self._stream.flush()
        except OSError as err:
            self.abort()
            raise RecordingError(f"cannot write {self.part}: {_why(err)}") from err

    def _channel(self, key: str, kind: int) -> int:
        schema_id = self._schemas.get(kind)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                schema_name(kind), SCHEMA_ENCODING, schema_bytes(kind)
            )
            self._schemas[kind] = schema_id
        channel_id = self._writer.register_channel(
            key,
            MESSAGE_ENCODING,
            schema_id,
            {"kind": str(kind), "family": MESSAGE_CLASSES[kind].FAMILY.value},
        )
        self._channels[(key, kind)] = channel_id
        return channel_id

    def write(self, key: str, kind: int, log_time: int, publish_time: int, sequence: int,
              data: bytes) -> None:
        """Add one frame (times in ns since the epoch). Raises RecordingError on a write error."""
        channel_id = self._channels.get((key, kind))
        try:
            if channel_id is None:
                channel_id = self._channel(key, kind)
            self._writer.add_message(channel_id, log_time, data, publish_time, sequence)
        except OSError as err:
            raise RecordingError(f"cannot write {self.part}: {_why(err)}") from err
        self._dirty = True

    def add_metadata(self, name: str, entries: dict[str, str]) -> None:
        """Add a metadata record now. Raises RecordingError on a write error."""
        try:
            self._writer.add_metadata(name, entries)
        except OSError as err:
            raise RecordingError(f"cannot write {self.part}: {_why(err)}") from err
        self._dirty = True

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the OS (no fsync)."""
        if not self._dirty:
            return
        self._dirty = False
        try:
            self._writer.flush()
        except OSError as err:
            raise RecordingError(f"cannot write {self.part}: {_why(err)}") from err

    def finish(self, stats: dict[str, str] | None = None, *,
               extra: dict[str, dict[str, str]] | None = None) -> Path:
        """Write the summary and footer, fsync, close and rename to the final name; `stats`
        is the `qswarm.recorder` record, `extra` more metadata records (name -> entries).

        Raises RecordingError on a write error; the `.part` file is then left as it is.
        """
        try:
            if stats is not None:
                self._writer.add_metadata(STATS_METADATA_NAME, stats)
            for name, entries in (extra or {}).items():
                self._writer.add_metadata(name, entries)
            self._writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            self.closed = True
            os.replace(self.part, self.path)
        except OSError as err:
            self.abort()
            raise RecordingError(
                f"cannot finish {self.path}: {_why(err)} (what was written is in {self.part})"
            ) from err
        return self.path

    def abort(self) -> None:
        """Close the file without finishing it; the `.part` file stays for inspection."""
        if self.closed:
            return
        self.closed = True
        try:
            self._stream.close()
        except OSError:
            pass
