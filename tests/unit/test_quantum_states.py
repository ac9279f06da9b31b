"""Encodings and the position <-> state maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qswarm_net.errors import ConfigError, InvalidStateError
from qswarm_net.quantum import (
    DEFAULT_ENCODING,
    ENCODINGS,
    Position,
    encoding_dim,
    position_from_state,
    state_from_position,
)


def qubit(v: float) -> np.ndarray:
    return np.array([math.sqrt(1 - v), math.sqrt(v)])


def test_encodings_table() -> None:
    assert {name: enc.qubit_labels for name, enc in ENCODINGS.items()} == {
        "line": ("x", "s"),
        "plane": ("x", "y"),
        "plane+s": ("x", "y", "s"),
    }
    assert {name: enc.qubits for name, enc in ENCODINGS.items()} == {
        "line": 2,
        "plane": 2,
        "plane+s": 3,
    }
    assert [encoding_dim(n) for n in ("line", "plane", "plane+s")] == [4, 4, 8]
    assert DEFAULT_ENCODING == "plane+s"


def test_unknown_encoding() -> None:
    with pytest.raises(ConfigError, match="line, plane, plane\\+s") as info:
        encoding_dim("cube")
    assert info.value.field == "encoding"


@pytest.mark.parametrize(
    ("kwargs", "factors"),
    [
        ({"x": 0.3, "s": 0.8}, (0.3, 0.8)),
        ({"x": 0.3, "y": 0.6}, (0.3, 0.6)),
        ({"x": 0.3, "y": 0.6, "s": 0.9}, (0.3, 0.6, 0.9)),
    ],
)
def test_product_state(kwargs: dict, factors: tuple) -> None:
    expected = qubit(factors[0])
    for v in factors[1:]:
        expected = np.kron(expected, qubit(v))  # first qubit most significant
    psi = state_from_position(**kwargs)
    assert psi.dtype == np.complex128
    np.testing.assert_allclose(psi, expected, atol=1e-15)


def test_basis_ordering() -> None:
    # x = 1, y = 0 is |10>, index 2; x = 0, y = 1 is |01>, index 1
    np.testing.assert_allclose(state_from_position(1.0, 0.0), [0, 0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(state_from_position(0.0, 1.0), [0, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(state_from_position(1, 1, 1), np.eye(8)[7], atol=1e-15)


def test_vectorised_and_broadcast() -> None:
    x = np.array([0.0, 0.25, 1.0])
    psi = state_from_position(x, s=0.5)
    assert psi.shape == (3, 4)
    for i, xi in enumerate(x):
        np.testing.assert_allclose(psi[i], np.kron(qubit(xi), qubit(0.5)), atol=1e-15)


def test_rounding_outside_unit_interval_is_clipped() -> None:
    np.testing.assert_allclose(state_from_position(1 + 1e-12, 0.0), [0, 0, 1, 0], atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"x": 1.5, "y": 0.2}, "x"),
        ({"x": 0.5, "s": -0.1}, "s"),
        ({"x": 0.5, "y": float("nan")}, "y"),
        ({"x": [0.1, 2.0], "y": 0.5}, "x"),
        ({"x": "left", "y": 0.5}, "x"),
    ],
)
def test_bad_coordinates_are_named(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidStateError, match=f"^{name}:"):
        state_from_position(**kwargs)


def test_x_alone_is_not_an_encoding() -> None:
    with pytest.raises(InvalidStateError, match="besides x"):
        state_from_position(0.5)


def test_shapes_that_do_not_broadcast() -> None:
    with pytest.raises(InvalidStateError, match="broadcast"):
        state_from_position([0.1, 0.2], [0.1, 0.2, 0.3])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, y, s = rng.random((3, 50))
    pos = position_from_state(state_from_position(x, y, s), "plane+s")
    np.testing.assert_allclose(pos.x, x, atol=1e-12)
    np.testing.assert_allclose(pos.y, y, atol=1e-12)
    np.testing.assert_allclose(pos.s, s, atol=1e-12)
    line = position_from_state(state_from_position(x, s=s), "line")
    assert line.y is None
    assert set(line.as_dict()) == {"x", "s"}
    np.testing.assert_allclose(line.as_dict()["s"], s, atol=1e-12)


def test_marginals_of_an_entangled_complex_state() -> None:
    # (|00> + i|11>)/sqrt2 and an unnormalised copy: both qubits are 1 half the time
    psi = np.array([1, 0, 0, 1j])
    pos = position_from_state(psi, "plane")
    assert isinstance(pos, Position)
    assert pos.x == pytest.approx(0.5, abs=1e-15)
    assert pos.y == pytest.approx(0.5, abs=1e-15)


def test_density_matrix_input() -> None:
    # P(x=1) of rho = 0.7 |10><10| + 0.3 |01><01| is 0.7, P(y=1) is 0.3
    rho = np.diag([0, 0.3, 0.7, 0])
    pos = position_from_state(rho, "plane")
    assert (pos.x, pos.y) == pytest.approx((0.7, 0.3), abs=1e-15)
    stack = np.stack([rho, np.diag([1.0, 0, 0, 0])])
    pos = position_from_state(stack, "plane")
    np.testing.assert_allclose(pos.x, [0.7, 0.0], atol=1e-15)


def test_four_robots_in_a_4d_encoding_are_states_not_a_matrix() -> None:
    # A (4, 4) array of unit-norm states can never be a density matrix (Tr rho^2 = 4 > 1).
    xs = np.array([0.1, 0.4, 0.6, 0.9])
    psis = state_from_position(xs, 1 - xs)
    pos = position_from_state(psis, "plane")
    np.testing.assert_allclose(pos.x, xs, atol=1e-12)
    np.testing.assert_allclose(pos.y, 1 - xs, atol=1e-12)
    # kind= overrides the guess
    mixed = np.eye(4) / 4  # a density matrix, or four basis states scaled by 1/4
    assert position_from_state(mixed, "plane").x == pytest.approx(0.5, abs=1e-15)
    np.testing.assert_allclose(position_from_state(mixed, "plane", kind="state").x, [0, 0, 1, 1])


def test_dimension_must_match_the_encoding() -> None:
    with pytest.raises(InvalidStateError, match="needs d = 8"):
        position_from_state(np.ones(4), "plane+s")
    with pytest.raises(InvalidStateError, match="zero norm"):
        position_from_state(np.zeros(4), "plane")
    with pytest.raises(ConfigError):
        position_from_state(np.ones(4), "plane", kind="guess")  # type: ignore[arg-type]
