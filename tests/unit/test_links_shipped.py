"""The profiles shipped as TOML files can be named like the built-in ones."""

from __future__ import annotations

from pathlib import Path

import pytest

import qswarm_net.links as links
from qswarm_net.errors import ConfigError

SHIPPED = Path(links.__file__).parent / "profiles"


def test_every_shipped_file_is_a_name():
    assert links.shipped_profile_names() == sorted(p.stem for p in SHIPPED.glob("*.toml"))
    assert "zigbee-noisy" in links.shipped_profile_names()
    assert not set(links.shipped_profile_names()) & set(links.profile_names())


@pytest.mark.parametrize("name", links.shipped_profile_names())
def test_a_shipped_name_gives_the_file_profile(name):
    by_name = links.profile(name)
    assert by_name == links.load_profile(SHIPPED / f"{name}.toml")
    assert by_name.name == name


def test_an_unknown_name_lists_the_shipped_names_too():
    with pytest.raises(ConfigError, match="zigbee-noisy, or the path"):
        links.profile("zigbee-nosiy")
