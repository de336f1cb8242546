"""A G-code program as the sender sees it: clean lines, modal state, positions and path boundaries.

Any G-code file can be read, not only ours. Comments (``;...`` and ``(...)``) and blank lines are
dropped before sending: GRBL acknowledges them, other firmwares do not, and they cost buffer bytes.
A *path boundary* is a ``G0`` travel. A job resumes at the first line not known to have run to its
end, anywhere in a path: the modal state (units, distance mode, laser mode, feed, power) is
restored and a ``G0`` with the beam off goes to where the line begins -- or to where the head
stopped on it, so the rest of a line cut short by a feed hold is cut once, not twice.
Coordinates in mm (``G20`` inches are converted for positions only).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from egg.errors import EggFileError, EggValueError

_COMMENT = re.compile(r"\([^)]*\)|;.*$")
_WORD = re.compile(r"([A-Z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
#: header comment our generator writes: the S value of full power the file was made for
_SMAX = re.compile(r"egg\s+s_max\s*=\s*([0-9.]+)", re.I)
#: header comment our generator writes: the machine profile the file was made for
_MACHINE = re.compile(r"egg machine gcode:.*\bmachine\s+([A-Za-z0-9_.-]+)")


def clean(line: str) -> str:
    """Upper-case, comment-free, whitespace-free form of one G-code line (GRBL's own normalisation)."""
    if ";" in line or "(" in line:
        line = _COMMENT.sub("", line)
    return "".join(line.split()).upper()


def words(line: str) -> list[tuple[str, float]]:
    """The (letter, value) words of a clean line."""
    return [(k, float(v)) for k, v in _WORD.findall(line)]


@dataclass
class Modal:
    """Modal state after a line: units, distance mode, spindle (laser) mode, feed mm/min, S, motion,
    coolant (air assist: M7/M8 on, M9 off)."""

    units: str = "G21"
    distance: str = "G90"
    spindle: str = "M5"
    feed: float | None = None
    s: float = 0.0
    motion: int = 0
    coolant: str = "M9"

    def copy(self) -> "Modal":
        return Modal(self.units, self.distance, self.spindle, self.feed, self.s, self.motion, self.coolant)


class Line(NamedTuple):
    """One line to send. ``source`` is the 1-based line number in the file; positions in mm;
    ``modal`` the modal state after the line (shared by consecutive lines that leave it as it is:
    read it, do not change it)."""

    text: str
    source: int
    motion: bool
    start: tuple
    end: tuple
    beam: bool
    modal: Modal


@dataclass
class Program:
    """Clean lines of a G-code program, with ``boundaries`` (indices of G0 travels) and metadata."""

    lines: list
    boundaries: list
    sha256: str
    s_max: float | None = None
    path: str | None = None
    machine: str | None = None  # the machine profile id named in the header (our files), else None
    _prefix: tuple = field(default=(0, None), init=False, repr=False, compare=False)  # (n, hasher of lines[:n])

    def prefix_sha256(self, n: int) -> str:
        """sha256 of the clean lines ``lines[:n]``, each followed by a newline: the checksum of what
        ran before a resume point (edits after it do not change it; comments and blank lines never
        count). Extending the previous n costs only the new lines."""
        n = max(0, min(n, len(self.lines)))
        done, hasher = self._prefix
        if hasher is None or n < done:
            done, hasher = 0, hashlib.sha256()
        for line in self.lines[done:n]:
            hasher.update(line.text.encode() + b"\n")
        self._prefix = (n, hasher)
        return hasher.copy().hexdigest()

    @property
    def max_s(self) -> float:
        return max((l.modal.s for l in self.lines if l.motion), default=0.0)

    def bounds(self, beam_only: bool = True) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) in mm of beam-on moves (or of all moves)."""
        pts = [p for l in self.lines if l.motion and (l.beam or not beam_only) for p in (l.start, l.end)]
        if not pts:
            raise EggValueError("the program has no laser moves to frame; pass a cutting job")
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        return (min(xs), min(ys), max(xs), max(ys))

    def resume_point(self, executed_index: int) -> int:
        """The first line not known to have run (``executed_index`` = the last line run to its end)."""
        return max(0, min(executed_index + 1, len(self.lines)))

    def stop_on(self, index: int, at: tuple | None, tol_mm: float) -> bool:
        """True when the work position ``at`` (mm) lies on the straight move ``lines[index]``: the
        head stopped part way along it."""
        if at is None or not 0 <= index < len(self.lines):
            return False
        line = self.lines[index]
        if not line.motion or line.modal.motion not in (0, 1) or line.modal.distance != "G90":
            return False  # an arc or an incremental move must start where it began
        a, b = line.start, line.end
        d = [q - p for p, q in zip(a, b)]
        dd = sum(v * v for v in d)
        t = 0.0 if dd == 0 else max(0.0, min(1.0, sum((x - p) * v for x, p, v in zip(at, a, d)) / dd))
        return sum((x - p - t * v) ** 2 for x, p, v in zip(at, a, d)) ** 0.5 <= tol_mm

    def index_of_line(self, source: int) -> int:
        """The program index of the first clean line at or after file line ``source`` (1-based)."""
        for i, line in enumerate(self.lines):
            if line.source >= source:
                return i
        raise EggValueError(f"the file has no G-code line at or after line {source} (its last is line "
                            f"{self.lines[-1].source if self.lines else 0}); give a smaller --start-line")

    def resume_lines(self, start: int, at: tuple | None = None) -> list[tuple[str, int | None, int | None]]:
        """(text, source line, program index) to send to resume at ``start``: modal preamble, then lines.

        The preamble restores units and distance mode, the laser mode with S0 (beam stays off) and the
        air assist; when ``start`` is not a travel (a start in the middle of a path) a ``G0`` with the
        beam off first goes to where that line begins, or to ``at`` (work position, mm) when the
        head stopped part way along that straight line (see :meth:`stop_on`). Feed and power are
        put on the first cutting move (never a bare S line).
        """
        if start <= 0:
            return [(l.text, l.source, i) for i, l in enumerate(self.lines)]
        m = self.lines[start - 1].modal
        pre = []
        first = self.lines[start] if start < len(self.lines) else None
        if first is not None and not (first.motion and first.modal.motion == 0):
            x, y, z = at if at is not None else first.start
            pre += ["M5S0", "G21G90", f"G0X{x:.4f}Y{y:.4f}" + (f"Z{z:.4f}" if z or first.start[2] else "")]
        pre += [f"{m.units}{m.distance}", f"{m.spindle}S0" if m.spindle in ("M3", "M4") else "M5"]
        if m.coolant != "M9":
            pre.append(m.coolant)  # the air assist back on before the first cut
        out = [(t, None, None) for t in pre]
        injected = False
        for i in range(start, len(self.lines)):
            line = self.lines[i]
            text = line.text
            if i == start and line.motion and not any(k == "G" and v in (0, 1, 2, 3) for k, v in words(text)):
                text = f"G{line.modal.motion}{text}"  # the preamble's G0 changed the motion mode
            if not injected and line.motion and line.modal.motion in (1, 2, 3):
                letters = {k for k, _ in words(text)}
                if "F" not in letters and m.feed is not None:
                    text += f"F{m.feed:g}"
                if "S" not in letters:
                    text += f"S{line.modal.s:g}"
                injected = True
            out.append((text, line.source, i))
        return out


def parse(text: str, path: str | None = None) -> Program:
    """Parse G-code text into a :class:`Program` (positions tracked in mm, absolute machine frame)."""
    modal = Modal()
    snapshot = modal.copy()  # shared by the lines after which the modal state is the same
    pos = (0.0, 0.0, 0.0)
    lines, boundaries = [], []
    s_max = machine = None
    for n, raw in enumerate(text.splitlines(), start=1):
        if s_max is None and (m := _SMAX.search(raw)):
            s_max = float(m.group(1))
        if machine is None and n <= 5 and (m := _MACHINE.search(raw)):
            machine = m.group(1)
        c = clean(raw)
        if not c or c.startswith("%"):
            continue
        if c.startswith("$"):
            lines.append(Line(c, n, False, pos, pos, False, snapshot))
            continue
        ws = words(c)
        axes = {}
        explicit_motion = None
        changed = False
        for k, v in ws:
            if k in "XYZ":
                axes[k] = v
                continue
            old = (modal.units, modal.distance, modal.spindle, modal.coolant, modal.feed, modal.s)
            if k == "G":
                g = int(round(v)) if abs(v - round(v)) < 1e-9 else v
                if g in (0, 1, 2, 3):
                    explicit_motion = g
                elif g in (20, 21):
                    modal.units = f"G{g}"
                elif g in (90, 91):
                    modal.distance = f"G{g}"
            elif k == "M" and int(v) in (3, 4, 5):
                modal.spindle = f"M{int(v)}"
            elif k == "M" and int(v) in (7, 8, 9):
                modal.coolant = f"M{int(v)}"
            elif k == "M" and int(v) in (2, 30):
                modal.spindle, modal.coolant = "M5", "M9"
            elif k == "F":
                modal.feed = v
            elif k == "S":
                modal.s = v
            changed = changed or old != (modal.units, modal.distance, modal.spindle, modal.coolant, modal.feed, modal.s)
        if explicit_motion is not None and explicit_motion != modal.motion:
            modal.motion = explicit_motion
            changed = True
        motion = bool(axes) and modal.motion in (0, 1, 2, 3)
        start = pos
        if motion:
            scale = 25.4 if modal.units == "G20" else 1.0
            new = list(pos)
            for i, k in enumerate("XYZ"):
                if k in axes:
                    new[i] = (pos[i] if modal.distance == "G91" else 0.0) + axes[k] * scale
            pos = tuple(new)
        beam = motion and modal.motion != 0 and modal.spindle in ("M3", "M4") and modal.s > 0
        if motion and modal.motion == 0:
            boundaries.append(len(lines))
        if changed:
            snapshot = modal.copy()
        lines.append(Line(c, n, motion, start, pos, beam, snapshot))
    digest = hashlib.sha256(text.encode()).hexdigest()
    return Program(lines=lines, boundaries=boundaries, sha256=digest, s_max=s_max, path=path, machine=machine)


def read(path: str | Path) -> Program:
    """Read a G-code file into a :class:`Program`."""
    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such G-code file; check the path or run `egg machine gcode` first")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise EggFileError(f"{path}: not a text G-code file") from None
    prog = parse(text, path=str(path))
    if not prog.lines:
        raise EggValueError(f"{path}: no G-code lines in the file")
    return prog
