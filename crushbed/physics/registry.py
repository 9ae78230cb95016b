"""What the registries of crushbed share (the failure criteria, failure.CRITERIA; the contact
laws, contact_laws.LAWS): adding an entry, and looking a name up, with a one-line error that
lists the names."""

from __future__ import annotations

import difflib
from typing import Any

from crushbed.errors import SceneError


def add(registry: dict[str, Any], entry: Any, kind: type, what: str, *,
        replace: bool = False) -> Any:
    """registry[entry.name] = entry, entry a `kind`; a name already registered is an error
    unless `replace`. Returns `entry`."""
    if not isinstance(entry, kind):
        raise TypeError(f"register takes a {kind.__name__}, got {type(entry).__name__}")
    if entry.name in registry and not replace:
        raise ValueError(f"{what} {entry.name!r} is already registered")
    registry[entry.name] = entry
    return entry


def look_up(registry: dict[str, Any], name: Any, key: str) -> Any:
    """registry[name].

    Raises:
        SceneError: no entry has that name: "`key` must be one of ...; got ...", with the
            closest name if one is close.
    """
    try:
        return registry[name]
    except (KeyError, TypeError):
        close = difflib.get_close_matches(str(name), list(registry), n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise SceneError(f"{key} must be one of {', '.join(registry)}; got {name!r}"
                         f"{hint}") from None
