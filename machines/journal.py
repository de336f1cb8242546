"""The streaming journal: progress on disk so an interrupted job can resume from a path boundary.

Written atomically (temporary file + rename, :func:`egg.files.write_json`) at most once a second
and at every event, so a crash leaves the last complete record. ``resume_index`` is the index (in
the program's clean lines) of the last path boundary before which every line is known executed —
not the last ``ok``: an ``ok`` means queued in the planner, which runs ahead of the machine.
"""

from __future__ import annotations

import datetime
from dataclasses import asdict, dataclass
from pathlib import Path

from egg.errors import EggValueError
from egg.files import read_json, write_json

SCHEMA = "egg.streamjournal/1"


@dataclass
class JournalRecord:
    program: str
    sha256: str
    lines: int
    port: str = ""
    state: str = "running"
    last_acked_index: int = -1
    last_executed_index: int = -1
    last_acked_line: int | None = None
    last_executed_line: int | None = None
    resume_index: int = 0
    message: str = ""
    updated: str = ""


def default_path(program_path: str | Path) -> Path:
    """The journal next to the G-code file: ``job.gcode`` -> ``job.gcode.journal.json``."""
    p = Path(program_path)
    return p.with_name(p.name + ".journal.json")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("egg-toolkit")
    except PackageNotFoundError:
        return "unknown"


def write(path: str | Path, record: JournalRecord) -> None:
    record.updated = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    write_json(path, {"schema": SCHEMA, "version": _version(), **asdict(record)})


def read(path: str | Path, sha256: str | None = None) -> JournalRecord:
    """Read a journal; with ``sha256``, refuse one written for a different program."""
    doc = read_json(path)
    if doc.get("schema") != SCHEMA:
        raise EggValueError(f"{path}: not a streaming journal ({SCHEMA}); pass the .journal.json written by `egg machine stream`")
    fields = {k: doc[k] for k in JournalRecord.__dataclass_fields__ if k in doc}
    rec = JournalRecord(**fields)
    if sha256 is not None and rec.sha256 != sha256:
        raise EggValueError(f"{path}: the journal belongs to a different version of {rec.program} (checksum differs); "
                            "stream the job from the start or restore the original file")
    return rec
