"""The command line's shared flags, parsed without running anything."""

from __future__ import annotations

import argparse
import json

import pytest

from qswarm_net.cli import COMMANDS, build_parser
from qswarm_net.cli._live import JsonLines


def _parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def _subparsers(parser: argparse.ArgumentParser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                yield from _subparsers(child)


def test_no_parser_accepts_abbreviations():
    assert all(not p.allow_abbrev for p in _subparsers(build_parser()))


def test_every_command_with_json_takes_it_with_or_without_a_file():
    parser = build_parser()
    choices = next(a for a in parser._actions
                   if isinstance(a, argparse._SubParsersAction)).choices
    with_json = [name for name, _, _ in COMMANDS
                 if "--json" in choices[name]._option_string_actions]
    assert {"run", "launch", "coordinator", "agents", "channel", "paper", "links", "info",
            "analyze", "nodes", "echo", "hz", "bw", "state", "pub", "interface"} <= set(with_json)
    for name in with_json:
        action = choices[name]._option_string_actions["--json"]
        assert (action.nargs, action.const, action.default) == ("?", "-", None), name


def test_json_flag_keeps_a_file_and_means_stdout_alone():
    assert _parse("run", "--json", "out.json").json == "out.json"
    assert _parse("run", "--json").json == "-"
    assert _parse("run", "--json", "-").json == "-"
    assert _parse("info", "rec.mcap", "--json").json == "-"
    assert _parse("echo", "status", "--json").json == "-"
    assert _parse("links").json is None


def test_as_is_the_secure_identity_everywhere_and_pub_s_sender_is_sender():
    args = _parse("pub", "StatusUpdate", "{}", "--sender", "5", "--as", "robot-1")
    assert (args.sender, args.as_node) == (5, "robot-1")
    assert _parse("pub", "StatusUpdate", "{}", "--node", "coordinator").as_node == "coordinator"
    assert _parse("state", "--as", "robot-2").as_node == "robot-2"


def test_experiment_latency_takes_singular_and_plural_flags():
    one = _parse("experiment", "latency", "--link", "ideal", "--robots", "2",
                 "--strategy", "cptp", "--out", "x")
    many = _parse("experiment", "latency", "--links", "ideal", "--robots", "2",
                  "--strategies", "cptp", "--out", "x")
    assert (one.links, one.strategies) == (many.links, many.strategies) == ("ideal", "cptp")


def test_log_flags_are_on_the_top_level_parser():
    from qswarm_net.cli._logging import log_level

    assert log_level(_parse("links")) is None
    assert log_level(_parse("-v", "links")) == "info"
    assert log_level(_parse("-vv", "links")) == "debug"
    assert log_level(_parse("--log-level", "trace", "links")) == "trace"
    with pytest.raises(SystemExit):
        _parse("--log-level", "loud", "links")


def test_json_lines_to_stdout_replace_the_text(capsys):
    out = JsonLines("-")
    out.emit({"a": 1}, "text a")
    out.close()
    assert capsys.readouterr().out == '{"a":1}\n'


def test_json_lines_to_a_file_keep_the_text_on_stdout(capsys, tmp_path):
    path = tmp_path / "lines.jsonl"
    out = JsonLines(str(path))
    out.emit({"a": 1}, "text a")
    out.emit({"b": 2}, lambda: "text b")
    out.close()
    assert capsys.readouterr().out == "text a\ntext b\n"
    assert [json.loads(line) for line in path.read_text().splitlines()] == [{"a": 1}, {"b": 2}]


def test_without_json_only_the_text(capsys):
    out = JsonLines(None)
    out.emit({"a": 1}, "text a")
    assert capsys.readouterr().out == "text a\n" and out.text
