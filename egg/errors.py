"""One family of exceptions for the whole toolkit (the ezdxf pattern).

Every error a user can cause is an :class:`EggError`; its message is one sentence naming the
problem and the fix. The command line prints it and exits with code 2. The subclasses also
subclass the matching builtin, so callers may catch either.
"""


class EggError(Exception):
    """Root of all toolkit errors caused by input (exit code 2 on the command line)."""


class EggValueError(EggError, ValueError):
    """A value, flag or document field is out of range or malformed."""


class EggFileError(EggError, OSError):
    """A file is missing, unreadable or of the wrong kind."""


class MeshError(EggValueError):
    """The surface mesh is broken (NaN, degenerate faces, non-manifold, several pieces...)."""


class InfeasiblePatchError(EggValueError):
    """The chosen patch cannot carry an elastic geodesic grid; the message says why."""
