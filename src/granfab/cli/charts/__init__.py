"""``granfab chart``: the charts, found as the modules of this package.

A chart is one module here declaring ``NAME`` (the subcommand), ``HELP`` (its line in
``granfab chart --help``), ``add_arguments(parser)`` and ``run(args) -> exit status``; it may
set ``DESCRIPTION``. Dropping a module in is all it takes: :func:`chart_modules` finds it and
:func:`register` gives it its subcommand.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType

from granfab.errors import InputError

#: what a chart module declares
CHART_PROTOCOL = ("NAME", "HELP", "add_arguments", "run")


def chart_modules() -> list[ModuleType]:
    """Every chart module of this package, by chart name (ValueError for a module that does
    not declare the protocol: a bug of that module, named)."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        missing = [n for n in CHART_PROTOCOL if not hasattr(module, n)]
        if missing:
            raise ValueError(f"chart module {module.__name__} lacks {', '.join(missing)} "
                             f"(a chart declares {', '.join(CHART_PROTOCOL)})")
        found.append(module)
    return sorted(found, key=lambda m: m.NAME)


def register(sub) -> None:
    """Add ``chart`` and one subcommand per chart module."""
    p = sub.add_parser("chart", help="speed-against-accuracy charts")
    chart = p.add_subparsers(dest="chart", metavar="CHART", parser_class=sub._parser_class)
    names = []
    for module in chart_modules():
        c = chart.add_parser(module.NAME, help=module.HELP,
                             description=getattr(module, "DESCRIPTION", None))
        module.add_arguments(c)
        c.set_defaults(func=module.run)
        names.append(module.NAME)

    def missing_chart(args) -> int:
        raise InputError("say which chart", key="chart", value=None, allowed=", ".join(names))

    p.set_defaults(func=missing_chart)
