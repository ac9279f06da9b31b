"""A toolkit for integration tests against a swarm (usable with or without pytest).

`SwarmHandle` runs a coordinator and N agents on a private loopback endpoint; the leak
helpers count threads, tasks, file descriptors and sessions before and after. The
`qswarm` pytest plugin (`qswarm_net.testing.pytest_plugin`) wraps them in fixtures.
docs/testing.md shows how to use both.

The names are re-exported lazily: pytest loads the plugin, and so this package, in every
run wherever qswarm-net is installed, and should not pay for the launcher until a test
uses it.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from qswarm_net.testing._errors import ResourceLeakError, SwarmTimeoutError
    from qswarm_net.testing._handle import DEFAULT_ITERATIONS, SwarmHandle
    from qswarm_net.testing._leaks import (
        LeakCheck,
        ResourceSnapshot,
        wait_released,
        warm_up_zenoh,
    )
    from qswarm_net.testing._naming import free_endpoint, swarm_key, unique_swarm_name
    from qswarm_net.testing._processes import ProcessSwarm
    from qswarm_net.testing._secure import SecureProcessSwarm

_EXPORTS = {
    "DEFAULT_ITERATIONS": "_handle",
    "LeakCheck": "_leaks",
    "ProcessSwarm": "_processes",
    "ResourceLeakError": "_errors",
    "ResourceSnapshot": "_leaks",
    "SecureProcessSwarm": "_secure",
    "SwarmHandle": "_handle",
    "SwarmTimeoutError": "_errors",
    "free_endpoint": "_naming",
    "swarm_key": "_naming",
    "unique_swarm_name": "_naming",
    "wait_released": "_leaks",
    "warm_up_zenoh": "_leaks",
}

__all__ = [
    "DEFAULT_ITERATIONS",
    "LeakCheck",
    "ProcessSwarm",
    "ResourceLeakError",
    "ResourceSnapshot",
    "SecureProcessSwarm",
    "SwarmHandle",
    "SwarmTimeoutError",
    "free_endpoint",
    "swarm_key",
    "unique_swarm_name",
    "wait_released",
    "warm_up_zenoh",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return list(__all__)
