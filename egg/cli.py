"""The ``egg`` command: a thin layer over the library (the vpype pattern).

Each subcommand parses its flags (units at the edge), calls one library function and writes
its files. Commands of the other packages are registered from their own ``cli`` modules, which
are imported lazily: a package whose optional dependency is missing disables its commands
instead of breaking ``egg --help``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

from . import __version__
from .errors import EggError

#: modules that add subcommands with ``register(subparsers)``; missing ones are skipped.
PLUGINS = ("egg.layout_cli", "egg.sim.cli", "fab.cli", "machines.cli", "deploy_assist.cli")


def _load_plugins():
    loaded = []
    for name in PLUGINS:
        try:
            loaded.append(importlib.import_module(name))
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                continue  # that package is not part of this build
            loaded.append(_disabled(name, exc))
    return loaded


class _disabled:
    """Stands in for a plugin whose dependency is missing: its commands say so."""

    def __init__(self, name: str, exc: Exception):
        self.name, self.exc = name, exc

    def register(self, subparsers) -> None:
        group = self.name.split(".")[0] if not self.name.startswith("egg.") else self.name.split(".")[1]
        parser = subparsers.add_parser(group, help=f"(disabled: {self.exc})")
        parser.set_defaults(func=self._fail)

    def _fail(self, args) -> int:
        raise EggError(f"this command is disabled because {self.exc}; reinstall with `make test` or pip")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="egg",
        description="Elastic geodesic grids: from a design surface to a verified layout, "
        "simulation, fabrication files, machine jobs and deployment checks.",
    )
    parser.add_argument("-V", "--version", action="version", version=f"egg {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for plugin in _load_plugins():
        plugin.register(subparsers)
    return parser


_NUMBER_LIST = re.compile(r"^-\.?\d[\d.]*(e[-+]?\d+)?([a-z°]*|(,[-+]?[\d.]+(e[-+]?\d+)?)+)$", re.IGNORECASE)


def _protect_negative_lists(argv: list[str]) -> list[str]:
    """argparse takes ``-0.4,-0.4,0`` or ``-0.2mm`` for an option; a leading space keeps it a
    value (the parsers strip it), so the value's own check can say what is wrong with it."""
    return [" " + a if _NUMBER_LIST.match(a) else a for a in argv]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_protect_negative_lists(sys.argv[1:] if argv is None else list(argv)))
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except EggError as exc:
        from .progress import end_lines

        end_lines()
        print(f"egg {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"egg {args.command}: interrupted", file=sys.stderr)
        return 130


def output_path(text: str) -> Path:
    """argparse type for an output file or folder."""
    return Path(text)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
