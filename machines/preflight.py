"""Before a job moves anything: does it fit the machine, and will the controller read it as meant?

Read from the controller (GRBL 1.1): ``$$`` settings, ``$G`` the parser's modal state
(``[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]``) and ``$#`` the offsets (``[G54:x,y,z]`` ..
``[G92:x,y,z]``, ``[TLO:z]``). A program position p (work coordinates, mm) lands at machine
position p + WCO, WCO = the active system's offset (G54..G59) + G92 (+ TLO on Z).

Checks, each a refusal with its reason:

- extent: the job's size along X/Y (all moves, travels too) against the travel ``$130``/``$131``;
  with soft limits on (``$20=1``) every machine position against GRBL's travel window
  ``-$13x <= MPos <= 0`` (stock GRBL 1.1h ``system_check_travel_limits``) -- otherwise the
  firmware raises ALARM:2 in the middle of the job;
- modal state: inches (G20), incremental distance (G91) or inverse-time feed (G93) active on the
  controller when the program does not set units, distance or feed mode before its first move;
  a plane other than G17 when the program has arcs;
- laser mode ``$32`` and full power ``$30`` against the S values (:func:`machines.link.check_settings`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .link import Link, check_settings
from .program import Program

_OFFSET = re.compile(r"^\[(G5[4-9]|G28|G30|G92|TLO):([^\]:]*)")
#: GRBL's default parser state, assumed for a controller that does not answer $G
DEFAULT_MODAL = ("G0", "G54", "G17", "G21", "G90", "G94", "M5", "M9")


@dataclass(frozen=True)
class ControllerSetup:
    """What the controller will apply to the program: its modal words (``$G``), offsets (``$#``:
    name -> (x, y, z) mm, ``TLO`` -> (z,)) and settings (``$$``)."""

    modal: tuple = DEFAULT_MODAL
    offsets: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    @property
    def system(self) -> str:
        return next((w for w in self.modal if w.startswith("G5") and len(w) == 3), "G54")

    @property
    def work_offset(self) -> tuple:
        """WCO (mm): the active coordinate system + G92 + the tool length offset on Z."""
        base = self.offsets.get(self.system, (0.0, 0.0, 0.0))
        g92 = self.offsets.get("G92", (0.0, 0.0, 0.0))
        tlo = self.offsets.get("TLO", (0.0,))[0]
        return (base[0] + g92[0], base[1] + g92[1], base[2] + g92[2] + tlo)

    def to_dict(self) -> dict:
        return {"modal": " ".join(self.modal), "system": self.system, "work_offset_mm": list(self.work_offset),
                "g92_mm": list(self.offsets.get("G92", (0.0, 0.0, 0.0)))}


def parse_modal(lines) -> tuple:
    for line in lines:
        if line.startswith("[GC:"):
            return tuple(line[4:].rstrip("]").split())
    return DEFAULT_MODAL


def parse_offsets(lines) -> dict:
    out = {}
    for line in lines:
        m = _OFFSET.match(line)
        if m:
            try:
                out[m.group(1)] = tuple(float(v) for v in m.group(2).split(","))
            except ValueError:
                pass
    return out


def read_setup(link: Link, settings: dict) -> ControllerSetup:
    """``$G`` and ``$#`` from the controller (send-response); a controller that refuses them is
    taken to be in GRBL's default state with no offsets."""
    status, lines = link.command("$G", timeout=5.0)
    modal = parse_modal(lines) if status == "ok" else DEFAULT_MODAL
    status, lines = link.command("$#", timeout=5.0)
    offsets = parse_offsets(lines) if status == "ok" else {}
    return ControllerSetup(modal=modal, offsets=offsets, settings=dict(settings))


def _set_before_first_move(program: Program, letters) -> bool:
    for line in program.lines:
        if line.motion:
            return False
        if any(w in line.text for w in letters):
            return True
    return False


def modal_problems(program: Program, setup: ControllerSetup) -> list[str]:
    """The controller's modal words that would change how ``program`` is read."""
    problems = []
    modal = set(setup.modal)
    checks = (("G20", ("G20", "G21"), "inches (G20)", "G21"), ("G91", ("G90", "G91"), "incremental distance (G91)", "G90"),
              ("G93", ("G93", "G94"), "inverse-time feed (G93)", "G94"))
    for word, letters, what, fix in checks:
        if word in modal and not _set_before_first_move(program, letters):
            problems.append(f"the controller is in {what} and the program does not set it before its first move: "
                            f"add {fix} at the top of the file, or reset the controller")
    if "G17" not in modal and any(line.motion and line.modal.motion in (2, 3) for line in program.lines):
        plane = next((w for w in setup.modal if w in ("G18", "G19")), "?")
        problems.append(f"the controller's plane is {plane}, not G17, and the program has arcs: add G17 to the file")
    return problems


def extent_problems(program: Program, setup: ControllerSetup) -> list[str]:
    """The job's extent (mm) against the machine's travel and soft limits (see the module docstring)."""
    moves = [line for line in program.lines if line.motion]
    if not moves:
        return []
    s = setup.settings
    wco = setup.work_offset
    ends = [line.end for line in moves]  # the first move starts wherever the head is: ends only
    axes = [0, 1] + ([2] if any(p[2] != 0.0 for p in ends) else [])
    problems = []
    for ax in axes:
        name = "XYZ"[ax]
        lo = min(p[ax] for p in ends)
        hi = max(p[ax] for p in ends)
        travel = s.get(130 + ax)
        if travel is not None and hi - lo > travel + 1e-6:
            problems.append(f"the job spans {hi - lo:.1f} mm along {name} but the machine travels ${130 + ax}={travel:g} mm")
            continue
        if travel is not None and int(s.get(20, 0)) == 1:
            m_lo, m_hi = lo + wco[ax], hi + wco[ax]
            if m_lo < -travel - 1e-6 or m_hi > 1e-6:
                problems.append(f"soft limits are on ($20=1) and the job reaches machine {name} {m_lo:.3f}..{m_hi:.3f} mm "
                                f"(work offset {wco[ax]:.3f} mm), outside GRBL's travel -{travel:g}..0 mm: GRBL would "
                                "stop the job with ALARM:2; set the work zero (G10 L20 P1 or set-zero) so the job lies "
                                "on the bed")
    return problems


def problems(program: Program, setup: ControllerSetup) -> list[str]:
    """Every reason to refuse ``program`` on this controller (empty: go)."""
    return (check_settings(setup.settings, program.max_s, program.s_max) + modal_problems(program, setup)
            + extent_problems(program, setup))


def notes(setup: ControllerSetup) -> list[str]:
    """Things worth saying that are no reason to refuse: a G92 offset, a system other than G54."""
    out = []
    g92 = setup.offsets.get("G92", (0.0, 0.0, 0.0))
    if any(abs(v) > 0 for v in g92):
        out.append(f"a G92 offset {', '.join(f'{v:g}' for v in g92)} mm is active (a reset clears it in GRBL 1.1): "
                   "the job runs shifted by it")
    if setup.system != "G54":
        out.append(f"the work coordinate system is {setup.system}, not G54")
    return out

