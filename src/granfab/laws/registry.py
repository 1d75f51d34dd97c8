"""Discovery of evolution laws through the entry-point group ``granfab.laws``.

Discovery is lazy and cached; :func:`refresh_laws` forgets the cache (after installing a plugin
in a running session). A plugin that fails to load, or a name claimed twice, produces a warning
and is skipped, never a crash. Strings are resolved to law objects here, at the user boundary.
"""

from __future__ import annotations

import warnings
from functools import cache, lru_cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from granfab.errors import InputError
from granfab.laws.protocol import EvolutionLaw

GROUP = "granfab.laws"


@lru_cache(maxsize=1)
def _entry_points() -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=GROUP):
        if ep.name in found and found[ep.name].value != ep.value:
            warnings.warn(
                f"two plugins claim the law name {ep.name!r} ({found[ep.name].value} and "
                f"{ep.value}); keeping the first",
                RuntimeWarning,
                stacklevel=3,
            )
            continue
        found[ep.name] = ep
    return found


@cache
def _load(name: str) -> type[EvolutionLaw] | None:
    ep = _entry_points()[name]
    try:
        obj = ep.load()
    except Exception as exc:  # a broken plugin must not take granfab down
        warnings.warn(
            f"law plugin {name!r} ({ep.value}) failed to load and is skipped: {exc}",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    if not (isinstance(obj, type) and issubclass(obj, EvolutionLaw)):
        warnings.warn(
            f"law plugin {name!r} ({ep.value}) is not an EvolutionLaw subclass and is skipped",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    return obj


def refresh_laws() -> None:
    """Forget what was discovered, so newly installed plugins are seen."""
    _entry_points.cache_clear()
    _load.cache_clear()


def registered_names() -> list[str]:
    """Sorted names of every registered law, without loading any plugin (cheap: for choices
    on the command line; a name whose plugin is broken is still listed)."""
    return sorted(_entry_points())


def available_laws() -> dict[str, type[EvolutionLaw]]:
    """Name → law class for every plugin that loads (broken ones warn and are left out)."""
    out = {}
    for name in sorted(_entry_points()):
        cls = _load(name)
        if cls is not None:
            out[name] = cls
    return out


def get_law(law: str | type[EvolutionLaw] | EvolutionLaw, **options: Any) -> EvolutionLaw:
    """A law instance from a registered name, a law class or an instance.

    ``options`` are the law's structural options (for example the number of angular bins) and
    are only allowed with a name or a class.
    """
    if isinstance(law, EvolutionLaw):
        if options:
            raise InputError(
                "options can only be given with a law name or class", key="options",
                value=sorted(options), allowed="no options with a law instance",
            )
        return law
    if isinstance(law, type) and issubclass(law, EvolutionLaw):
        return law(**options)
    if isinstance(law, str):
        names = _entry_points()
        if law not in names:
            raise InputError(
                "unknown law", key="law", value=law,
                allowed=", ".join(sorted(names)) or "no laws installed",
            )
        cls = _load(law)
        if cls is None:
            raise InputError(
                "this law's plugin failed to load (see the warning above)", key="law", value=law,
                allowed=", ".join(sorted(available_laws())),
            )
        return cls(**options)
    raise InputError(
        "not a law", key="law", value=law,
        allowed="a registered name, an EvolutionLaw subclass or instance",
    )
