"""Writing files so that nothing half-written is ever left under the final name."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from qswarm_net.errors import ConfigError


def write_text_atomic(path: str | os.PathLike, text: str, *, field: str = "path") -> Path:
    """Write `text` to `path` through a temp file in the same folder and `os.replace`.

    Raises ConfigError naming `field` when the folder does not exist.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(field, f"folder {str(folder)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; a normal file is 0666 - umask
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json_atomic(path: str | os.PathLike, data: Any, *, field: str = "json") -> Path:
    """`write_text_atomic` of `data` as indented JSON (NaN and infinities refused)."""
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text, field=field)


class JsonLinesWriter:
    """One JSON document per line, appended as they come, under `path` once closed.

    The lines go to a temp file beside `path` (flushed after each line, so a reader of the
    temp file or a crash loses at most the line being written); `close()` moves it to
    `path` (`os.replace`), so `path` never holds a half-written stream. Raises ConfigError
    naming `field` when the folder does not exist; `write` raises ValueError for NaN or an
    infinity, TypeError for what JSON cannot hold, and ValueError once closed.
    """

    def __init__(self, path: str | os.PathLike, *, field: str = "path") -> None:
        self.path = Path(path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise ConfigError(field, f"folder {str(folder)!r} does not exist")
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{self.path.name}.", suffix=".tmp")
        os.fchmod(fd, 0o666 & ~_umask())
        self._tmp = Path(tmp)
        self._handle = os.fdopen(fd, "w", encoding="utf-8")
        self.lines = 0

    def write(self, data: Any) -> None:
        """Append `data` as one line of JSON."""
        line = json.dumps(data, allow_nan=False)
        self._handle.write(line + "\n")
        self._handle.flush()
        self.lines += 1

    def close(self) -> Path:
        """Sync the lines written so far and move them to `path` (idempotent)."""
        if not self._handle.closed:
            try:
                os.fsync(self._handle.fileno())
            finally:
                self._handle.close()
            os.replace(self._tmp, self.path)
        return self.path

    def __enter__(self) -> JsonLinesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
