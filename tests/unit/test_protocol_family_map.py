"""The static kind-to-family map of protocol.registry."""

from __future__ import annotations

from types import MappingProxyType

from protocol import Family, MixingUpdate, StateReport, StatusUpdate
from protocol.registry import FAMILY_OF_KIND, MESSAGE_CLASSES


def test_the_kind_to_family_map_is_read_only_and_covers_every_kind():
    assert isinstance(FAMILY_OF_KIND, MappingProxyType)
    assert set(FAMILY_OF_KIND) == set(MESSAGE_CLASSES)
    # The families docs/protocol.md gives these kinds:
    assert FAMILY_OF_KIND[StateReport.KIND] is Family.QUANTUM
    assert FAMILY_OF_KIND[MixingUpdate.KIND] is Family.UPDATE
    assert FAMILY_OF_KIND[StatusUpdate.KIND] is Family.STATUS
