"""What a technician does around a job (the LaserGRBL/bCNC/UGS chores), through the same link.

GRBL 1.1 (gnea/grbl wiki "Grbl v1.1 Jogging", "Interface"): a jog is ``$J=G91 G21 X.. Y.. F..``
(incremental, its own motion state: the job's modal state is untouched; refused with ``error:15``
beyond soft limits); ``0x85`` cancels it. Set-zero is ``G10 L20 P1 X0 Y0`` (the current position
becomes G54's work zero, an EEPROM write: send-response). Feed and laser power overrides are
realtime bytes, taken while a job runs. Ports: pyserial's ``list_ports``.
"""

from __future__ import annotations

from egg.errors import EggError

from . import protocol, recovery
from .link import Link

#: realtime override bytes (GRBL 1.1 config.h CMD_*_OVR_*)
OVERRIDES = {"feed-reset": 0x90, "feed+10": 0x91, "feed-10": 0x92, "feed+1": 0x93, "feed-1": 0x94,
             "power-reset": 0x99, "power+10": 0x9A, "power-10": 0x9B, "power+1": 0x9C, "power-1": 0x9D}
JOG_CANCEL = 0x85


def list_ports() -> list[dict]:
    """The serial ports of this computer: [{device, description, hwid}] (USB boards show their VID:PID)."""
    from serial.tools import list_ports as lp

    return [{"device": p.device, "description": p.description, "hwid": p.hwid} for p in lp.comports()]


def jog(link: Link, dx_mm: float = 0.0, dy_mm: float = 0.0, feed_mm_min: float = 1000.0,
        timeout_s: float = 120.0) -> recovery.ControllerState:
    """Move the head by (dx, dy) mm at ``feed_mm_min`` with a GRBL jog, beam off, and wait until it
    stands still; returns the state then. Refused on a locked or busy controller."""
    state = recovery.query(link)
    if state.state != "Idle":
        raise EggError(f"cannot jog: {state.describe()}")
    status, _ = link.command(f"$J=G91G21X{dx_mm:.3f}Y{dy_mm:.3f}F{feed_mm_min:g}", timeout=5.0)
    if status != "ok":
        code = protocol.code(status)
        raise EggError(f"the controller refused the jog ({status}: {protocol.error_text(code)})")
    end = link.clock() + timeout_s
    while link.clock() < end:
        st = link.status()
        if st.base_state == "Idle":
            return recovery.query(link)
        if st.base_state not in ("Jog", "Run"):
            break
    link.write(bytes([JOG_CANCEL]))
    raise EggError(f"the jog did not end within {timeout_s:g} s or was stopped; cancelled (0x85)")


def hold_to_jog(link: Link, dx: float, dy: float, held, feed_mm_min: float = 1000.0, step_s: float = 0.05,
                max_s: float = 30.0, timeout_s: float = 10.0) -> recovery.ControllerState:
    """Continuous jog in the direction (``dx``, ``dy``) (any length) at ``feed_mm_min`` while
    ``held()`` is true, then jog-cancel (0x85): the head decelerates and stops, the queued jog
    blocks are discarded. GRBL wiki "Grbl v1.1 Jogging" (joystick method): short ``$J=`` steps of
    ``v * step_s`` mm sent send-response, so the planner is fed and a release stops the head within
    its deceleration distance ``v**2 / (2 a)`` plus one step. Never longer than ``max_s`` (a
    ``held`` that never turns false), and the cancel is sent whatever happens (an exception, Ctrl-C).
    The beam stays off (a jog never fires the laser). ``held`` may watch a button going up (a
    GUI, a gamepad) or a terminal's key repeats stopping (:class:`KeyRepeats`, :func:`key_jog`).
    Returns the state once the head stands still."""
    norm = (dx * dx + dy * dy) ** 0.5
    if norm == 0 or feed_mm_min <= 0 or step_s <= 0:
        raise EggError("hold-to-jog needs a direction and a positive feed and step time")
    state = recovery.query(link)
    if state.state != "Idle":
        raise EggError(f"cannot jog: {state.describe()}")
    step = feed_mm_min / 60.0 * step_s
    line = f"$J=G91G21X{dx / norm * step:.3f}Y{dy / norm * step:.3f}F{feed_mm_min:g}"
    start = link.clock()
    try:
        while held() and link.clock() - start < max_s:
            status, _ = link.command(line, timeout=5.0)
            if status != "ok":  # error:15 at the soft limits: stop there
                break
    finally:
        link.write(bytes([JOG_CANCEL]))
    end = link.clock() + timeout_s
    while link.clock() < end:
        if link.status().base_state == "Idle":
            return recovery.query(link)
    raise EggError(f"the jog did not stop within {timeout_s:g} s of the cancel (0x85); stop the machine")


#: arrow keys as a terminal sends them (ANSI/VT100 cursor keys), and the jog direction of each
ARROWS = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left",
          "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left"}
DIRECTIONS = {"up": (0.0, 1.0), "down": (0.0, -1.0), "right": (1.0, 0.0), "left": (-1.0, 0.0)}
#: a terminal's key auto-repeat interval assumed until two repeats have been measured (s): X11's
#: and Windows' defaults are 25-33 repeats a second
REPEAT_S = 0.04


class KeyRepeats:
    """Whether a key is still held, from a terminal's key stream: terminals report presses and
    auto-repeats, never releases, so the key counts as released when no repeat came for
    ``1.5 x`` the repeat interval (measured from the repeats themselves, ``REPEAT_S`` until then;
    the delay before the first repeat, 250-600 ms, is not an interval; repeats read together count
    as one, so a caller slower than the repeats gets a release time of its own pace). ``next_key(timeout)``
    returns a key name (``up``, ``down``, ``left``, ``right``, ``quit``, ...) or None after
    ``timeout`` seconds. Another key ends the hold and is kept in ``pending``."""

    def __init__(self, next_key, key: str, clock, repeat_s: float = REPEAT_S):
        self.next_key, self.key, self.clock = next_key, key, clock
        self.last = clock()
        self.intervals: list[float] = []
        self.repeat_s = repeat_s
        self.pending: str | None = None
        self.repeats = 0

    @property
    def release_s(self) -> float:
        """No repeat for this long (s) means the key went up."""
        measured = sorted(self.intervals[-5:])
        interval = measured[len(measured) // 2] if measured else self.repeat_s
        return 1.5 * min(max(interval, 0.01), 0.2)

    def held(self) -> bool:
        got = 0
        while self.pending is None:
            key = self.next_key(0.0)
            if key is None:
                break
            if key != self.key:
                self.pending = key
                return False
            got += 1
        now = self.clock()
        if got:  # one interval per look: repeats read together came while the caller was busy
            if self.repeats:
                self.intervals.append(now - self.last)
            self.repeats += got
            self.last = now
        return self.pending is None and now - self.last <= self.release_s


def key_jog(link: Link, next_key, feed_mm_min: float = 1000.0, repeat_s: float = REPEAT_S,
            on_stop=None) -> recovery.ControllerState:
    """Jog with the arrow keys of a terminal until ``quit`` (or ``next_key`` returns ``"quit"``):
    while an arrow key is held (its auto-repeats keep coming, :class:`KeyRepeats`) the head runs
    that way in short ``$J=`` increments of one repeat interval each (:func:`hold_to_jog`, the
    GRBL wiki's method), and when the repeats stop it is cancelled (0x85): it stops within its
    deceleration distance plus what it runs in 1.5 repeat intervals. A tap moves one increment
    (the terminal's delay before auto-repeat is longer than the release time); holding on then
    runs on after that delay. ``on_stop(state)`` is told where it stood after each jog."""
    state = recovery.query(link)
    key = next_key(None)
    while key not in (None, "quit"):
        if key in DIRECTIONS:
            keys = KeyRepeats(next_key, key, link.clock, repeat_s)
            state = hold_to_jog(link, *DIRECTIONS[key], keys.held, feed_mm_min=feed_mm_min, step_s=repeat_s)
            if on_stop:
                on_stop(state)
            key = keys.pending if keys.pending is not None else next_key(None)
        else:
            key = next_key(None)
    return state


def set_zero(link: Link, axes: str = "XY") -> tuple:
    """Make the head's position the work zero of G54 on ``axes`` (``G10 L20 P1``, send-response);
    returns the new work offset (mm) from ``$#``."""
    words = "".join(f"{a}0" for a in axes.upper() if a in "XYZ")
    if not words:
        raise EggError(f"set-zero axes {axes!r}: give some of X, Y, Z")
    status, _ = link.command(f"G10L20P1{words}", timeout=5.0)
    if status != "ok":
        raise EggError(f"the controller refused set-zero ({status}); it must be idle and unlocked")
    from .preflight import read_setup

    return read_setup(link, {}).work_offset
