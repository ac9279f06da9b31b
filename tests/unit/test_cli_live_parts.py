"""The live verbs' pure parts: the JSON form of messages, field descriptions, rates, the
fragment tap's reassembly and the cleaned Zenoh error text. No network."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import msgspec
import numpy as np
import pytest

from protocol import decode, keys
from qswarm_net.cli._interface import (
    field_infos,
    json_schema,
    message_from_json,
    resolve_kind,
)
from qswarm_net.cli._live import Tap, envelope_json, zenoh_reason
from qswarm_net.cli._rates import RateMeter
from qswarm_net.errors import ConfigError
from qswarm_net.links import pack_header, split

GOLDEN = json.loads((Path(__file__).parent / "golden" / "frames.json").read_text())


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_the_json_form_of_every_golden_frame_builds_the_same_message(name):
    env = decode(bytes.fromhex(GOLDEN[name]))
    obj = json.loads(json.dumps(envelope_json("k", env)))  # through real JSON text
    assert obj["kind"] == type(env.message).__name__ and obj["sender"] == 1000
    assert message_from_json(type(env.message), obj["message"]) == env.message


def test_complex_vectors_are_re_im_pairs_and_enums_codes():
    env = decode(bytes.fromhex(GOLDEN["70-complex"]))
    message = envelope_json("k", env)["message"]
    pairs = np.asarray(message["amplitudes"])
    assert pairs.shape == (env.message.amplitudes.size, 2)
    assert np.allclose(pairs[:, 0] + 1j * pairs[:, 1], env.message.amplitudes)
    assert np.any(pairs[:, 1] != 0)
    assert message["encoding"] == int(env.message.encoding)


def test_a_bad_json_message_names_the_field():
    cls = resolve_kind("statusupdate")
    with pytest.raises(ConfigError, match="battery"):
        message_from_json(cls, {"battery": 2.0, "mode": 1, "error_code": 0})
    with pytest.raises(ConfigError, match="no field colour"):
        message_from_json(cls, {"battery": 0.5, "mode": 1, "error_code": 0, "colour": 1})
    with pytest.raises(ConfigError, match=r"StatusUpdate.mode: .walking. is not one of IDLE"):
        message_from_json(cls, {"battery": 0.5, "mode": "walking", "error_code": 0})
    assert message_from_json(cls, {"battery": 0.5, "mode": "fault", "error_code": 3}).mode == 4
    with pytest.raises(ConfigError, match="kinds: StatusUpdate"):
        resolve_kind("Nope")
    assert resolve_kind("70").__name__ == "StateReport"


def test_descriptions_come_from_the_docstring_of_a_dataclass_message():
    infos = {i.name: i for i in field_infos(resolve_kind("PositionUpdate"))}
    assert list(infos) == ["x", "y", "heading", "covariance"]
    assert "m" in infos["x"].description.split(", ")[1] and infos["y"].description
    assert infos["heading"].description.startswith("yaw, rad")
    schema = json_schema(resolve_kind("StateReport"))
    assert schema["properties"]["amplitudes"]["items"]["maxItems"] == 2
    assert "position, m" in schema["properties"]["x"]["description"]


class _Reading(msgspec.Struct, frozen=True):
    """A reading. level: from the docstring."""

    KIND = 999
    level: Annotated[float, msgspec.Meta(ge=0, le=1, description="fill level, fraction 0..1")]
    depth: Annotated[float, msgspec.Meta(description="depth below the surface",
                                         extra={"unit": "m"})] = 0.0


def test_descriptions_units_and_ranges_come_from_msgspec_meta_when_present():
    level, depth = field_infos(_Reading)
    assert (level.description, level.constraints) == ("fill level, fraction 0..1",
                                                      {"ge": 0, "le": 1})
    assert (depth.description, depth.unit) == ("depth below the surface", "m")


def test_rates_per_key_and_in_all_over_the_window():
    meter = RateMeter(window=2.0, start=100.0)
    for i in range(10):  # 10 Hz on a, 80 B in 4 samples each; 5 Hz on b
        meter.add("a", 100.0 + i * 0.1, 80, 4)
        if i % 2 == 0:
            meter.add("b", 100.0 + i * 0.1, 20)
    report = meter.report(101.0)
    assert report["keys"]["a"] == pytest.approx(
        {"messages": 10, "hz": 10.0, "bytes": 800, "bytes_per_s": 800.0, "mean_bytes": 80.0,
         "samples": 40})
    assert report["all"]["messages"] == 15 and report["all"]["hz"] == pytest.approx(15.0)
    later = meter.report(103.05)  # the window has moved past everything
    assert later["keys"]["a"]["messages"] == 0 and later["window_s"] == 2.0


@pytest.fixture
def local_zenoh():
    """A real Zenoh session that talks to no one (no endpoints, no scouting)."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    yield session
    session.close()


def test_the_tap_reassembles_fragments_out_of_order_and_passes_whole_frames(local_zenoh):
    tap = Tap(local_zenoh, keys.swarm_pattern("s"))
    frame = bytes(range(200))
    chunks = split(frame, 64)
    for i in (2, 0, 3, 1):
        local_zenoh.put(keys.update_key("s", None), chunks[i], attachment=pack_header(9, i, 4))
    local_zenoh.put(keys.robot_key("s", "status", 1), b"whole")
    frames = tap.frames()
    got = [next(frames) for _ in range(2)]
    tap.close()
    assert [(f.key, f.data, f.samples, f.wire_bytes) for f in got] == [
        (keys.update_key("s", None), frame, 4, 200),
        (keys.robot_key("s", "status", 1), b"whole", 1, 5)]
    assert tap.fragments == 4 and tap.incomplete == 0


def test_zenoh_errors_lose_their_rust_source_paths():
    text = ("Can not create a new TCP link bound to tcp/127.0.0.1:7999: [127.0.0.1:7999: "
            "Connection refused (os error 111) at /build/.cargo/git/checkouts/zenoh-1a/2b3/io/"
            "zenoh-link-commons/src/tcp.rs:105.] at /build/.cargo/x/src/tcp.rs:133. at "
            "/build/.cargo/y/unicast.rs:287.")
    cleaned = zenoh_reason(Exception(text))
    assert ".rs" not in cleaned and ".cargo" not in cleaned
    assert cleaned.startswith("Can not create a new TCP link") and "os error 111" in cleaned


def test_a_class_the_recording_cannot_describe_gets_msgspec_s_schema_with_descriptions():
    schema = json_schema(_Reading)
    assert schema["properties"]["level"]["description"] == "fill level, fraction 0..1"
    assert schema["properties"]["level"]["maximum"] == 1
    assert schema["required"] == ["level"]


class _Pose(msgspec.Struct, frozen=True):
    """A pose."""

    KIND = 998
    x: Annotated[float, msgspec.Meta(ge=-sys.float_info.max, le=sys.float_info.max)]
    sigma: Annotated[float, msgspec.Meta(gt=0.0, le=sys.float_info.max)]
    level: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]


def test_floats_bounded_only_by_the_largest_float_show_as_finite():
    x, sigma, level = field_infos(_Pose)
    assert (x.type, x.constraints) == ("float (finite)", {})
    assert (sigma.type, sigma.constraints) == ("float (finite)", {"gt": 0.0})
    assert (level.type, level.constraints) == ("float", {"ge": 0.0, "le": 1.0})
