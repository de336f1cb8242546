"""The ``egg`` command: a thin layer over the library (the vpype pattern).

Each subcommand parses its flags (units at the edge), calls one library function and writes
its files. Commands of the other packages are registered from their own ``cli`` modules, which
are imported lazily: a package whose optional dependency is missing disables its commands
instead of breaking ``egg --help``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys

from . import __version__
from .errors import EggError

#: modules that add subcommands with ``register(subparsers)``; missing ones are skipped.
PLUGINS = ("egg.layout_cli", "egg.sim.cli", "egg.optimize_cli", "fab.cli", "machines.cli", "deploy_assist.cli",
           "egg.view_cli")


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


EXIT_CODES = """exit codes (every command):
  0  the job ran and all is good
  1  the job ran and found problems (nodes off or unmeasured, checks failed, no convergence,
     a stream stopped on a fault)
  2  bad input or usage: one line on stderr names the problem and the fix; nothing half-written
  3  internal error (a bug: please report it; EGG_DEBUG=1 shows the traceback)
  130, 143  interrupted (Ctrl-C, SIGTERM); files already written are complete

units: a length flag takes a unit (10mm, 0.01m, 2.5cm, 1in); a bare number is millimetres.
An angle takes deg or rad; a bare number is degrees."""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line (and exit 2, as argparse does)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}; see `{self.prog} --help`\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="egg",
        description="Elastic geodesic grids: from a design surface to a verified layout, "
        "simulation, fabrication files, machine jobs and deployment checks.",
        epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-V", "--version", action="version", version=f"egg {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for plugin in _load_plugins():
        plugin.register(subparsers)
    return parser


_NUMBER = r"(?:\.?\d[\d.]*(?:e[-+]?\d+)?|inf|nan)"
_NUMBER_LIST = re.compile(rf"^-{_NUMBER}(?:[a-z°/]*|(?:,[-+]?{_NUMBER})+)$", re.IGNORECASE)


def _protect_negative_lists(argv: list[str]) -> list[str]:
    """argparse takes ``-0.4,-0.4,0`` or ``-0.2mm`` for an option; a leading space keeps it a
    value (the parsers strip it), so the value's own check can say what is wrong with it."""
    return [" " + a if _NUMBER_LIST.match(a) else a for a in argv]


def main(argv: list[str] | None = None) -> int:
    """Run one ``egg`` command and return its exit code (see :data:`EXIT_CODES`)."""
    parser = build_parser()
    args = parser.parse_args(_protect_negative_lists(sys.argv[1:] if argv is None else list(argv)))
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    name = f"egg {args.command}"
    previous = signal.signal(signal.SIGTERM, _terminate) if argv is None else None
    try:
        return int(args.func(args) or 0)
    except EggError as exc:
        return _fail(name, f"error: {exc}", 2)
    except KeyboardInterrupt:
        return _fail(name, "interrupted; files already written are complete, re-run to finish", 130)
    except _Terminated:
        return _fail(name, "terminated; files already written are complete, re-run to finish", 143)
    except BrokenPipeError:
        return 0  # the reader of our output went away (e.g. `| head`)
    except OSError as exc:  # a file system refusal the command did not foresee: still the user's to fix
        where = f"{exc.filename}: " if exc.filename else ""
        return _fail(name, f"error: {where}{exc.strerror or exc}; check the path and its permissions", 2)
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, not a traceback
        if os.environ.get("EGG_DEBUG"):
            raise
        return _fail(name, f"internal error: {type(exc).__name__}: {exc}; please report it "
                           "(EGG_DEBUG=1 shows the traceback)", 3)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class _Terminated(Exception):
    """SIGTERM, raised in the main thread so that ``finally`` blocks and atomic writes clean up."""


def _terminate(signum, frame):
    raise _Terminated()


def _fail(name: str, message: str, code: int) -> int:
    from .progress import end_lines

    end_lines()
    print(f"{name}: {' '.join(str(message).split())}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
