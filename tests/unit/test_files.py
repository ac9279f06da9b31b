"""Atomic writes: the final name holds the whole file or nothing, with normal permissions."""

from __future__ import annotations

import os
import stat

import pytest

from qswarm_net.errors import ConfigError
from qswarm_net.files import JsonLinesWriter, write_json_atomic, write_text_atomic


def test_the_file_appears_whole_with_the_umask_permissions(tmp_path):
    path = write_json_atomic(tmp_path / "out.json", {"a": [1, 2]})
    assert path.read_text() == '{\n  "a": [\n    1,\n    2\n  ]\n}\n'
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]  # no temp file left


def test_a_failed_write_leaves_nothing_under_the_final_name(tmp_path):
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(TypeError):  # fails while writing, after the temp file exists
        write_text_atomic(tmp_path / "keep.txt", 123)  # type: ignore[arg-type]
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    assert (tmp_path / "keep.txt").read_text() == "old"  # the old content is untouched
    with pytest.raises(ValueError):
        write_json_atomic(tmp_path / "bad.json", {"x": float("nan")})
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    with pytest.raises(ConfigError, match="does not exist"):
        write_text_atomic(tmp_path / "missing" / "x.txt", "hi")


def test_json_lines_appear_under_the_final_name_once_closed(tmp_path):
    path = tmp_path / "run.rounds.jsonl"
    with JsonLinesWriter(path) as stream:
        stream.write({"round": 0})
        stream.write({"round": 1, "d": 0.5})
        assert not path.exists()  # the lines so far are in the temp file beside it
        (tmp,) = tmp_path.iterdir()
        assert tmp.read_text() == '{"round": 0}\n{"round": 1, "d": 0.5}\n'  # flushed
        with pytest.raises(ValueError):
            stream.write({"d": float("nan")})
    assert path.read_text() == '{"round": 0}\n{"round": 1, "d": 0.5}\n'
    assert [p.name for p in tmp_path.iterdir()] == [path.name] and stream.lines == 2
    assert stream.close() == path  # idempotent
    with pytest.raises(ValueError):
        stream.write({"round": 2})
    with pytest.raises(ConfigError, match="does not exist"):
        JsonLinesWriter(tmp_path / "missing" / "x.jsonl")
