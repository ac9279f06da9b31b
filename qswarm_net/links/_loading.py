"""Getting a profile: a built-in name, or a TOML file that overrides a built-in's fields."""

from __future__ import annotations

import dataclasses
import os
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from qswarm_net.errors import ConfigError
from qswarm_net.links._builtins import LORA_EU868_MAX_PAYLOAD, builtin_profiles
from qswarm_net.links._config import LatencyConfig, LoraConfig, LossConfig, MediumConfig
from qswarm_net.links._profile import LinkProfile

__all__ = [
    "load_profile",
    "profile",
    "profile_from_dict",
    "profile_names",
    "shipped_profile_names",
]

_SHIPPED = Path(__file__).parent / "profiles"

_NESTED: dict[str, type] = {
    "medium": MediumConfig,
    "latency": LatencyConfig,
    "loss": LossConfig,
    "lora": LoraConfig,
}
# Keys a TOML table may hold that are not dataclass fields.
_EXTRA_KEYS: dict[str, tuple[str, ...]] = {"latency": ("p99_s",)}


def profile_names() -> list[str]:
    """Names of the built-in profiles, in display order."""
    return list(builtin_profiles())


def shipped_profile_names() -> list[str]:
    """Names of the example profiles shipped as TOML files (`zigbee-noisy`, ...), sorted."""
    return sorted(path.stem for path in _SHIPPED.glob("*.toml"))


def profile(name_or_path: str | os.PathLike[str]) -> LinkProfile:
    """The profile with this built-in or shipped name, or the one a TOML file describes.

    Raises ConfigError("link", ...) listing the names if it is none of them, and
    ConfigError(field, reason) for a bad field in a TOML file.
    """
    table = builtin_profiles()
    if isinstance(name_or_path, str) and name_or_path in table:
        return table[name_or_path]
    shipped = shipped_profile_names()
    if isinstance(name_or_path, str) and name_or_path in shipped:
        return load_profile(_SHIPPED / f"{name_or_path}.toml")
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.is_file():
        return load_profile(path)
    installed = _installed_profile(str(name_or_path))
    if installed is not None:
        return installed
    raise ConfigError(
        "link",
        f"unknown profile {str(name_or_path)!r}; allowed: {', '.join([*table, *shipped])}, "
        "or the path of a .toml file (or an installed profile's name: qswarm plugins)",
    )


def _installed_profile(name: str) -> LinkProfile | None:
    """The profile an installed package offers under `name` (entry point group
    `qswarm.links`): a LinkProfile, or the path of a TOML profile; None if none does."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="qswarm.links"):
        if ep.name != name:
            continue
        try:
            offered = ep.load()
        except Exception as err:
            raise ConfigError("link", f"{name}: its entry point fails to load: "
                                      f"{type(err).__name__}: {err}") from None
        if isinstance(offered, LinkProfile):
            return offered
        if isinstance(offered, str | os.PathLike):
            return load_profile(offered)
        raise ConfigError("link", f"{name}: the entry point gives {offered!r}, not a "
                                  "LinkProfile or the path of a TOML profile")
    return None


def load_profile(path: str | os.PathLike[str]) -> LinkProfile:
    """Read a profile from a TOML file (`base = "<built-in>"` plus any fields to override).

    The name defaults to the file's stem. Raises ConfigError on an unreadable file, an
    unknown field or a bad value (the error names the field and what is allowed).
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except OSError as err:
        raise ConfigError("link", f"cannot read {str(path)!r}: {err.strerror or err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("link", f"{str(path)!r} is not valid TOML: {err}") from err
    except UnicodeDecodeError as err:
        raise ConfigError(
            "link", f"{str(path)!r} is not UTF-8 text (byte {err.start}): TOML files are UTF-8"
        ) from err
    return profile_from_dict(data, name=path.stem)


def profile_from_dict(data: dict[str, Any], *, name: str) -> LinkProfile:
    """A profile from parsed TOML: `base` (a built-in, default none) overridden by the rest.

    Optional fields take the string "none"; `lora.low_data_rate` takes "auto"; `latency`
    may give `p99_s` instead of `sigma`. Raises ConfigError naming the field.
    """
    data = dict(data)
    builtins = builtin_profiles()
    base_name = data.pop("base", None)
    if base_name is None:
        base = LinkProfile(name=name)
    elif not isinstance(base_name, str) or base_name not in builtins:
        raise ConfigError(
            "base", f"unknown profile {base_name!r}; allowed: {', '.join(builtins)}"
        )
    else:
        base = builtins[base_name]
    hints = typing.get_type_hints(LinkProfile)
    allowed = sorted(["base", *(f for f in LinkProfile.__dataclass_fields__)])
    changes: dict[str, Any] = {"name": data.pop("name", name)}
    for key, value in data.items():
        if key not in LinkProfile.__dataclass_fields__:
            raise ConfigError(key, f"unknown field; allowed: {', '.join(allowed)}")
        if key in _NESTED:
            changes[key] = _nested(key, value, getattr(base, key))
        else:
            changes[key] = _coerce(value, hints[key], key)
    lora_table = data.get("lora")
    if (isinstance(lora_table, dict) and "sf" in lora_table
            and "max_payload_bytes" not in data and changes["lora"].bw_hz == 125_000.0):
        # The EU868 MTU follows the spreading factor unless the file says otherwise.
        changes["max_payload_bytes"] = LORA_EU868_MAX_PAYLOAD[changes["lora"].sf]
    if not isinstance(changes["name"], str):
        raise ConfigError("name", f"{changes['name']!r} must be a string")
    made = dataclasses.replace(base, **changes)
    if base_name is None and made.is_ideal:
        raise ConfigError(
            "base", "the file describes no link (no base, and nothing that delays, limits or "
            "loses a frame): set base = one of " + ", ".join(builtins)
            + ", or the link's fields (bitrate_bps, latency, ...); --link ideal is the ideal one")
    return made


def _nested(key: str, value: Any, current: Any) -> Any:
    cls = _NESTED[key]
    if not isinstance(value, dict):
        raise ConfigError(key, f"must be a table ([{key}]) of: {', '.join(_field_names(cls))}")
    hints = typing.get_type_hints(cls)
    fields = _field_names(cls)
    extra = _EXTRA_KEYS.get(key, ())
    coerced: dict[str, Any] = {}
    for sub, sub_value in value.items():
        dotted = f"{key}.{sub}"
        if sub not in fields and sub not in extra:
            raise ConfigError(dotted, f"unknown field; allowed: {', '.join((*fields, *extra))}")
        if sub == "p99_s":
            coerced[sub] = _coerce(sub_value, float, dotted)
        elif key == "lora" and sub == "low_data_rate" and sub_value == "auto":
            coerced[sub] = None
        else:
            coerced[sub] = _coerce(sub_value, hints[sub], dotted)
    if "p99_s" in coerced:
        p99 = coerced.pop("p99_s")
        if "sigma" in coerced:
            raise ConfigError("latency.p99_s", "give p99_s or sigma, not both")
        median = coerced.get("median_s", getattr(current, "median_s", 0.0))
        kind = coerced.get("kind", "lognormal")
        if kind != "lognormal":
            raise ConfigError("latency.p99_s", f"only for kind 'lognormal', not {kind!r}")
        lognormal = LatencyConfig.lognormal(median, p99_s=p99)
        coerced.update(kind="lognormal", median_s=lognormal.median_s, sigma=lognormal.sigma)
    if current is None:
        return cls(**coerced)
    return dataclasses.replace(current, **coerced)


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _coerce(value: Any, hint: Any, field: str) -> Any:
    """Check a TOML value against a field's type; "none" stands for None where allowed."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = typing.get_args(hint)
    else:
        args = (hint,)
    nullable = type(None) in args
    kinds = [a for a in args if a is not type(None)]
    if nullable and value == "none":
        return None
    target = kinds[0]
    if target in _NESTED.values():
        raise ConfigError(field, "must be a table")
    ok: bool
    if target is bool:
        ok = isinstance(value, bool)
        want = "true or false"
    elif target is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        want = "an integer"
    elif target is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        want = "a number"
        value = float(value) if ok else value
    elif target is str:
        ok = isinstance(value, str)
        want = "a string"
    else:  # pragma: no cover - every field has one of the types above
        ok, want = False, str(target)
    if not ok:
        extra = ' or "none"' if nullable else ""
        if field == "lora.low_data_rate":
            extra = ' or "auto"'
        raise ConfigError(field, f"{value!r} is not allowed; expected {want}{extra}")
    return value
