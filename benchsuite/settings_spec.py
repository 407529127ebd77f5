"""Declared settings of a plugin (:class:`Setting`): coercion of given values, the resolved settings,
and the settings a stored unit's key holds.  Re-exported by :mod:`benchsuite.api`, where plugins
import them from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from benchsuite.errors import SettingsError

__all__ = ["Setting", "keyed_settings", "resolve_settings", "stored_settings"]


@dataclass(frozen=True)
class Setting:
    """One declared, typed setting of a plugin (a flow solver's ``time_order``, say).

    ``keyed_at_default=False`` marks a setting added after results were stored whose default
    reproduces the earlier code's numerics bit for bit: stored configurations leave it out while it
    is at its default (:func:`stored_settings`), so the units stored before it keep their keys."""

    default: Any
    doc: str = ""
    choices: tuple | None = None
    keyed_at_default: bool = True

    def coerce(self, key: str, value: Any) -> Any:
        """Turn ``value`` (possibly a string from ``--set``) into the type of the default."""
        kind = type(self.default)
        try:
            if kind is bool and isinstance(value, str):
                low = value.strip().lower()
                if low not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                    raise ValueError(value)
                out: Any = low in ("1", "true", "yes", "on")
            elif self.default is None:
                out = value
            else:
                out = kind(value)
        except (TypeError, ValueError):
            raise SettingsError(
                f"setting {key!r}: expected {kind.__name__}, got {value!r}"
            ) from None
        if self.choices is not None and out not in self.choices:
            raise SettingsError(f"setting {key!r}: {out!r} is not one of {list(self.choices)}")
        return out


def resolve_settings(owner: str, declared: dict[str, Setting], given: dict[str, Any]) -> dict[str, Any]:
    """Defaults of ``declared`` overridden by ``given``; unknown keys are an error naming the known ones."""
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise SettingsError(
            f"{owner} has no setting {unknown[0]!r}; known: {', '.join(sorted(declared)) or '(none)'}"
        )
    out = {k: s.default for k, s in declared.items()}
    for k, v in given.items():
        out[k] = declared[k].coerce(k, v)
    return out


def stored_settings(declared: dict[str, Setting], settings: dict[str, Any]) -> dict[str, Any]:
    """``settings`` as a stored configuration (and so a store key) holds them: without those declared
    ``keyed_at_default=False`` that are at their default."""
    return {k: v for k, v in settings.items()
            if k not in declared or declared[k].keyed_at_default or v != declared[k].default}


def keyed_settings(owner: str, declared: dict[str, Setting], given: dict[str, Any]) -> dict[str, Any]:
    """A stored unit's settings for ``given``: :func:`resolve_settings`, then :func:`stored_settings`."""
    return stored_settings(declared, resolve_settings(owner, declared, given))
