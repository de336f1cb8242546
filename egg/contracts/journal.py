"""The stream journal (``egg.streamjournal/1``): how far ``egg machine stream`` got with one G-code
file, so an interrupted job resumes from a path boundary (docs/machines.md, "Journal").

Written atomically by the sender at most once a second and at every event, so a crash leaves the
last complete record; read back by ``--resume``. ``resume_index`` is the index (in the program's
clean lines, comments and blank lines dropped) of the first line not known to have run to its end
-- not the line after the last ``ok``: an ``ok`` means queued in the planner, which runs ahead of
the machine. ``last_sent_index`` is the last line written to the port (the controller may have
run up to it when the link was lost). Line numbers (``*_line``) are 1-based lines of the G-code file.

Where the head is, so a resume can be checked against the controller before anything moves:
``machine_position_mm`` the last machine position reported (MPos, mm), ``work_offset_mm`` the work
coordinate offset in force (WCO = G54..G59 + G92 + TLO, mm), ``modal`` the controller's ``$G``
words at the start, ``homed`` whether the sender homed the controller ($H) on the link that ran
the job. ``prefix_sha256`` is the checksum of the clean lines before ``resume_index`` (joined by
newlines): a file edited only after the resume point still resumes; ``sha256`` is the whole
file's. ``skipped_lines`` the file lines skipped with ``--on-error skip``.
"""

from __future__ import annotations

import datetime
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from ..errors import EggValueError
from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, load

SCHEMA = "egg.streamjournal/1"
FIX = "delete it and stream the job from the start"
#: the states a journal records: running, then the stream's outcome
STATES = ("running", "done", "checked", "error", "alarm", "reset", "lost", "aborted", "stalled")


@dataclass(frozen=True)
class JournalRecord:
    """One stream's progress. ``program`` the G-code file, ``sha256`` of its text, ``lines`` its
    clean line count; ``*_index`` program line indices (-1: none yet), ``*_line`` file lines."""

    program: str
    sha256: str
    lines: int
    port: str = ""
    state: str = "running"
    last_acked_index: int = -1
    last_executed_index: int = -1
    last_sent_index: int = -1
    last_acked_line: int | None = None
    last_executed_line: int | None = None
    resume_index: int = 0
    message: str = ""
    updated: str = ""
    machine_position_mm: tuple | None = None
    work_offset_mm: tuple | None = None
    modal: str = ""
    homed: bool = False
    prefix_sha256: str = ""
    skipped_lines: tuple = ()

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "toolkit": TOOLKIT, **asdict(self)}


def default_path(program_path: str | Path) -> Path:
    """The journal next to the G-code file: ``job.gcode`` -> ``job.gcode.journal.json``."""
    p = Path(program_path)
    return p.with_name(p.name + ".journal.json")


def write(path: str | Path, record: JournalRecord) -> Path:
    """Write ``record`` atomically, stamped with the current UTC time in ``updated``."""
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return write_json(path, replace(record, updated=now).to_dict())


def from_dict(doc: dict, where: str = "journal") -> JournalRecord:
    """Check an ``egg.streamjournal/1`` dict (every problem at once) and return its record."""
    a = Audit(where, FIX)

    def optional_line(key):
        value = doc.get(key)
        return None if value is None else a.integer(value, key)

    def optional_point(key):
        value = doc.get(key)
        if value is None:
            return None
        ok = isinstance(value, list) and len(value) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        a.require(ok, f"{key} must be a list of 3 numbers (mm), not {value!r}")
        return tuple(float(v) for v in value) if ok else None

    skipped = doc.get("skipped_lines", [])
    skipped_ok = isinstance(skipped, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in skipped)
    a.require(skipped_ok, f"skipped_lines must be a list of line numbers, not {skipped!r}")
    homed = doc.get("homed", False)
    a.require(isinstance(homed, bool), f"homed must be true or false, not {homed!r}")

    rec = JournalRecord(
        program=a.text(doc.get("program"), "program"), sha256=a.text(doc.get("sha256"), "sha256"),
        lines=a.integer(doc.get("lines"), "lines"), port=a.text(doc.get("port", ""), "port"),
        state=a.text(doc.get("state", "running"), "state"),
        last_acked_index=a.integer(doc.get("last_acked_index", -1), "last_acked_index"),
        last_executed_index=a.integer(doc.get("last_executed_index", -1), "last_executed_index"),
        last_sent_index=a.integer(doc.get("last_sent_index", -1), "last_sent_index"),
        last_acked_line=optional_line("last_acked_line"), last_executed_line=optional_line("last_executed_line"),
        resume_index=a.integer(doc.get("resume_index", 0), "resume_index"),
        message=a.text(doc.get("message", ""), "message"), updated=a.text(doc.get("updated", ""), "updated"),
        machine_position_mm=optional_point("machine_position_mm"), work_offset_mm=optional_point("work_offset_mm"),
        modal=a.text(doc.get("modal", ""), "modal"), homed=homed is True,
        prefix_sha256=a.text(doc.get("prefix_sha256", ""), "prefix_sha256"),
        skipped_lines=tuple(skipped) if skipped_ok else ())
    a.require(rec.state in STATES, f"state is {rec.state!r}, not one of {', '.join(STATES)}")
    if isinstance(doc.get("lines"), int):
        a.require(rec.lines >= 0, f"lines is {rec.lines}, must not be negative")
        a.require(0 <= rec.resume_index <= rec.lines, f"resume_index {rec.resume_index} lies outside 0..{rec.lines}")
    a.raise_if_any()
    return rec


def read(path: str | Path, sha256: str | None = None) -> JournalRecord:
    """Read a journal; with ``sha256``, refuse one written for a different program text."""
    doc, _ = load(path, SCHEMA, "pass the .journal.json written by `egg machine stream`")
    rec = from_dict(doc, where=str(path))
    if sha256 is not None and rec.sha256 != sha256:
        raise EggValueError(f"{path}: the journal belongs to a different version of {rec.program} (checksum differs); "
                            "stream the job from the start or restore the original file")
    return rec
