"""Message vectors: kept without a copy only when nothing can change them, checked whatever
array they come in, and encoded alike whether or not they keep their wire bin."""

from __future__ import annotations

import numpy as np
import pytest

import protocol as p

PSI4 = np.array([0.5, 0.5, 0.5, 0.5])
PSI8 = np.exp(1j * np.arange(8)) / np.sqrt(8)


def test_an_array_over_immutable_bytes_is_still_checked():
    bad = np.frombuffer((2 * PSI4).astype(np.complex128).tobytes(), np.complex128)
    with pytest.raises(p.ProtocolError) as info:
        p.StateReport(0, p.Encoding.PLANE, bad, 0, 0, 0)
    assert info.value.field == "StateReport.amplitudes"
    ids = np.frombuffer(np.array([-1], np.int64).tobytes(), np.int64)
    with pytest.raises(p.ProtocolError) as info:
        p.MixingUpdate(0, PSI4, ids, [0.5])
    assert info.value.field == "MixingUpdate.robot_ids"


def test_a_message_s_own_vectors_are_kept_and_cannot_be_made_writable():
    m = p.MixingUpdate(1, PSI8, [3, 70_000], [0.25, 0.5])
    again = p.MixingUpdate(2, m.target, m.robot_ids, m.gammas)
    assert again.target is m.target and again.robot_ids is m.robot_ids
    assert again.gammas is m.gammas
    decoded = p.decode(p.encode(m, 0, 1, 2)).message
    for a in (m.target, m.robot_ids, m.gammas, decoded.target, decoded.robot_ids):
        with pytest.raises(ValueError):
            a.setflags(write=True)


@pytest.mark.parametrize("psi", [PSI4, PSI4.astype(np.complex128), PSI8, list(PSI8)])
def test_built_and_decoded_vectors_encode_to_the_same_frame(psi):
    dim = p.Encoding.PLANE_S if len(psi) == 8 else p.Encoding.PLANE
    built = p.StateReport(3, dim, psi, 1.0, 2.0, 0.5)
    frame = p.encode(built, 7, 8, 9)
    decoded = p.decode(frame).message
    assert p.encode(decoded, 7, 8, 9) == frame  # decoded vectors carry no bin: packed again
    rebuilt = p.StateReport(3, dim, np.array(decoded.amplitudes), 1.0, 2.0, 0.5)
    assert p.encode(rebuilt, 7, 8, 9) == frame
    mix = p.MixingUpdate(1, psi, np.arange(70), np.linspace(0, 1, 70))  # ids: long path
    assert p.encode(p.decode(p.encode(mix, 0, 1, 2)).message, 0, 1, 2) == p.encode(mix, 0, 1, 2)


@pytest.mark.parametrize("n", [3, 100])
def test_gammas_in_zero_one_short_and_long(n):
    ids = np.arange(n)
    ok = np.linspace(0.0, 1.0, n)
    ok[0] = -0.0  # -0.0 is in [0, 1]
    p.MixingUpdate(0, PSI4, ids, ok)
    for bad_value in (np.nan, np.nextafter(1.0, 2.0), -1e-300, np.inf):
        bad = ok.copy()
        bad[n // 2] = bad_value  # not first: min and max alone would skip a NaN
        with pytest.raises(p.ProtocolError) as info:
            p.MixingUpdate(0, PSI4, ids, bad)
        assert info.value.field == "MixingUpdate.gammas"


def test_a_shorter_array_over_a_message_s_buffer_is_checked_and_packed_afresh():
    m = p.StateReport(0, p.Encoding.PLANE_S, PSI8, 0, 0, 0)
    half = np.frombuffer(m.amplitudes.base, np.complex128, 4)
    with pytest.raises(p.ProtocolError, match="norm"):
        p.StateReport(0, p.Encoding.PLANE, half, 0, 0, 0)
    ids = p.MixingUpdate(0, PSI8, [3, 4], [0.1, 0.2]).robot_ids
    first = np.frombuffer(ids.base, np.uint32, 1)
    mix = p.MixingUpdate(0, PSI8, first, [0.1])
    assert p.encode(mix, 0, 1, 2) == p.encode(p.MixingUpdate(0, PSI8, [3], [0.1]), 0, 1, 2)
