"""``recna study <name> ...``: studies over many root seeds, one module each in ``app/commands/_studies``.

A study module defines ``NAME``, ``HELP``, ``add_arguments(parser)``, ``run(args) -> int`` and
optionally ``ERRORS``, like a top-level command; this group discovers them, so adding a study is
adding a file there.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from types import ModuleType

import app.commands._studies as _studies_pkg

NAME = "study"
HELP = "Studies over many root seeds (recna study ablation ...)."


def _study_modules() -> list[ModuleType]:
    return [importlib.import_module(f"{_studies_pkg.__name__}.{info.name}")
            for info in sorted(pkgutil.iter_modules(_studies_pkg.__path__), key=lambda i: i.name)
            if not info.name.startswith("_")]


STUDIES = {module.NAME: module for module in _study_modules()}
ERRORS = tuple(err for module in STUDIES.values() for err in getattr(module, "ERRORS", ()))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="study", metavar="STUDY", parser_class=type(parser))
    for name, module in STUDIES.items():
        p = sub.add_parser(name, help=module.HELP.replace("%", "%%"), description=module.HELP)  # argparse %-formats help
        module.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    if args.study is None:
        from app.errors import UsageError

        raise UsageError(f"name a study: {', '.join(STUDIES)}")
    return STUDIES[args.study].run(args)
