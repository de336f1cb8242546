"""A GRBL 1.1 controller simulator: the mocked machine for tests, dry runs and benchmarks.

It behaves like the firmware where a sender can go wrong (gnea/grbl 1.1 ``serial.c``,
``protocol.c``, ``gcode.c``, ``planner.c``; the "Grbl v1.1 Interface" wiki page):
- a 128-byte RX ring buffer (127 bytes usable) that DROPS bytes arriving when it is full, and
  while an EEPROM setting is being written (so a sender that does not count characters, or
  streams ``$x=`` writes, is caught: ``dropped`` counts the lost bytes);
- a line buffer of 80 characters, ``ok``/``error:N`` per line (empty lines get ``ok`` too);
- a planner queue of 15 blocks with GRBL's look-ahead (:mod:`machines.planner`) on a simulated
  clock; motion lines wait while the queue is full, spindle/laser changes, ``G4`` and ``$`` commands
  wait for the queue to empty (buffer sync), as in the firmware;
- realtime bytes ``?`` (status report), ``!`` (feed hold, decelerating), ``~`` (resume), ``0x18``
  (soft reset: flushes everything, ``ALARM:3`` if reset while moving), ``0x85`` (jog cancel),
  overrides ``0x90``-``0x9D`` (accepted, ignored);
- the banner at start and after every reset, ``ALARM:N`` with lock-out (``error:9``) until ``$X`` or
  ``$H``, check mode ``$C`` (leaving it resets), faults injected on request (:class:`Fault`).
It records the executed toolpath (beam on/off per move) and its duration. Units: mm, mm/s, s.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .grbl_system import VERSION, WAIT, system_command
from .planner import Planner, profile, profile_time, walk
from .program import clean

BANNER = f"Grbl {VERSION} ['$' for help]"
REALTIME = {0x3F, 0x21, 0x7E, 0x18, 0x85}
LINE_BUFFER = 80
DEFAULT_SETTINGS = {
    0: 10, 1: 25, 2: 0, 3: 0, 4: 0, 5: 0, 6: 0, 10: 1, 11: 0.010, 12: 0.002, 13: 0, 20: 0, 21: 0, 22: 0, 23: 0,
    24: 25.0, 25: 500.0, 26: 250, 27: 1.0, 30: 1000, 31: 0, 32: 1, 100: 80.0, 101: 80.0, 102: 80.0,
    110: 6000.0, 111: 6000.0, 112: 500.0, 120: 1000.0, 121: 1000.0, 122: 10.0, 130: 400.0, 131: 400.0, 132: 50.0,
}
_WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")
_G_OK = {0, 1, 4, 17, 20, 21, 54, 90, 91, 94}
_M_OK = {2, 3, 4, 5, 7, 8, 9, 30}
NO_REPLY = object()


@dataclass
class Fault:
    """A fault to inject: ``kind`` in error, alarm, reset, disconnect, freeze (the steppers stop while
    the controller still reports Run and answers; a reset clears it); on the ``line``-th G-code line
    received (1-based, counted over the simulator's life) or at simulated time ``time_s``."""

    kind: str
    line: int | None = None
    time_s: float | None = None
    code: int = 0
    fired: bool = False
    fired_s: float | None = None  # the simulated time it fired


@dataclass
class Move:
    """An executed (or cut short) straight move, mm; ``s`` the power word, ``line`` the sim line number."""

    start: tuple
    end: tuple
    beam: bool
    s: float
    feed_mm_min: float
    line: int
    t_end: float


@dataclass
class _Modal:
    units: int = 21
    distance: int = 90
    motion: int = 0
    spindle: int = 5
    coolant: int = 9
    feed: float = 0.0
    s: float = 0.0


class GrblSim:
    """The controller. Feed bytes with :meth:`feed`, move the clock with :meth:`advance`, take replies
    from :meth:`take_output`. ``t`` is the simulated time in seconds."""

    def __init__(self, rx_size: int = 128, planner_blocks: int = 15, settings: dict | None = None,
                 faults=(), report_buffer: bool | None = None):
        self.settings = dict(DEFAULT_SETTINGS)
        if settings:
            self.settings.update(settings)
        if report_buffer is not None:
            self.settings[10] = 3 if report_buffer else 1
        self.rx_size, self.planner_blocks = rx_size, planner_blocks
        self.faults = [f if isinstance(f, Fault) else Fault(**f) for f in faults]
        self.t = 0.0
        self.out = bytearray()
        self.rx = bytearray()
        self.line_buf = bytearray()
        self.pending = None
        self.planner = Planner(size=planner_blocks)
        self.apply_kinematics()
        self.v = 0.0
        self.s_done = 0.0
        self.hold = None  # None, "decel", "done"
        self.alarm = 0
        self.locked = bool(self.settings[22])
        self.wait_reset = False
        self.check = False
        self.modal = _Modal()
        self.busy_until = None  # dwell or homing end time
        self.eeprom_until = -1.0
        self.lines_taken = 0  # non-empty lines taken from the RX buffer
        self.gcode_lines = 0  # of which G-code (not $) lines, for faults
        self.disconnected = False
        self.stepper_frozen = False
        self.ran_dry = 0  # times the planner ran empty at the end of a move (starved, or a sync, or the end)
        self.toolpath: list[Move] = []
        self.dropped = 0
        self.max_rx = 0
        self.status_times: list[float] = []
        self.received: list[str] = []  # every non-empty line taken, in order
        self.resets = 0
        self.reset_times: list[float] = []  # simulated time of every soft reset (0x18), s
        self.block_done: dict[int, float] = {}
        self.reset_after_ok = False
        self.check_position = (0.0, 0.0, 0.0)
        self._boot()

    # ---------------------------------------------------------------- helpers
    def apply_kinematics(self) -> None:
        s = self.settings
        self.planner.accel = float(min(s[120], s[121]))
        self.planner.max_rate = float(min(s[110], s[111])) / 60.0
        self.planner.deviation = float(s[11])

    def say(self, text: str) -> None:
        self.out += (text + "\r\n").encode()

    def _boot(self) -> None:
        self.out += b"\r\n"
        self.say(BANNER)
        if self.locked:
            self.say("[MSG:'$H'|'$X' to unlock]")

    def take_output(self) -> bytes:
        data = bytes(self.out)
        self.out.clear()
        return data

    @property
    def position(self) -> tuple:
        """Current machine position (mm)."""
        if self.planner.blocks:
            b = self.planner.blocks[0]
            return tuple(p + u * self.s_done for p, u in zip(b.start, b.unit))
        return self.planner.position

    @property
    def state(self) -> str:
        if self.wait_reset or self.locked:
            return "Alarm"
        if self.busy_until is not None and self.pending == "$H":
            return "Home"
        if self.check:
            return "Check"
        if self.hold == "decel":
            return "Hold:1"
        if self.hold == "done":
            return "Hold:0"
        if self.planner.blocks or self.busy_until is not None:
            return "Run"
        return "Idle"

    @property
    def laser_on(self) -> bool:
        """True while the beam fires: laser mode, M3/M4, a G1 block with S > 0 executing, not held."""
        if not self.planner.blocks or self.hold == "done" or self.wait_reset:
            return False
        b = self.planner.blocks[0]
        return b.beam and self.modal.spindle in (3, 4) and (self.modal.spindle == 3 or self.v > 0)

    def status_report(self) -> str:
        x, y, z = self.position
        parts = [self.state, f"MPos:{x:.3f},{y:.3f},{z:.3f}" if self.settings[10] & 1 else f"WPos:{x:.3f},{y:.3f},{z:.3f}"]
        if int(self.settings[10]) & 2:
            parts.append(f"Bf:{self.planner.size - len(self.planner.blocks)},{self.rx_size - len(self.rx)}")
        s = self.planner.blocks[0].s if self.laser_on else 0.0
        parts.append(f"FS:{self.v * 60:.0f},{s:.0f}")
        return "<" + "|".join(parts) + ">"

    # ---------------------------------------------------------------- input
    def feed(self, data: bytes) -> None:
        """Bytes arriving from the host. Realtime bytes act at once; others go to the RX buffer."""
        for c in data:
            if c in REALTIME or c >= 0x80:
                self._realtime(c)
                continue
            if self.t < self.eeprom_until:
                self.dropped += 1  # interrupts are off while the EEPROM is written
                continue
            if len(self.rx) >= self.rx_size - 1:
                self._process_input()
            if len(self.rx) >= self.rx_size - 1:
                self.dropped += 1
                continue
            self.rx.append(c)
            self.max_rx = max(self.max_rx, len(self.rx))
            if c in (10, 13):
                self._process_input()
        self._process_input()

    def _realtime(self, c: int) -> None:
        if c == 0x3F:
            self.status_times.append(self.t)
            self.say(self.status_report())
        elif c == 0x21:
            if self.state in ("Alarm", "Check"):
                return
            if self.planner.blocks and self.hold is None:
                self.hold = "decel" if self.v > 0 else "done"
            elif not self.planner.blocks:
                self.hold = "done"
        elif c == 0x7E:
            if self.hold is not None:
                self.hold = None
        elif c == 0x18:
            self.soft_reset()

    def _take_line(self) -> bool:
        while self.rx:
            c = self.rx.pop(0)
            if c in (10, 13):
                text = self.line_buf.decode(errors="replace")
                self.line_buf.clear()
                line = clean(text)
                self.pending = "\x00OVF" if len(line) >= LINE_BUFFER else line
                if line:
                    self.lines_taken += 1
                    self.received.append(line)
                    if not line.startswith("$"):
                        self.gcode_lines += 1
                        return self._line_faults()
                return True
            if len(self.line_buf) < 255:
                self.line_buf.append(c)
        return False

    def _line_faults(self) -> bool:
        for f in self.faults:
            if not f.fired and f.line is not None and f.line == self.gcode_lines:
                f.fired, f.fired_s = True, self.t
                if f.kind == "error":
                    self.pending = ("\x00ERR", f.code or 20)
                elif f.kind == "alarm":
                    self.pending = None
                    self.trigger_alarm(f.code or 1)
                    return False
                elif f.kind == "reset":
                    self.pending = None
                    self.hard_reset()
                    return False
                elif f.kind == "disconnect":
                    self.disconnected = True
                elif f.kind == "freeze":
                    self.stepper_frozen = True
        return True

    def _process_input(self) -> None:
        while not self.wait_reset:
            if self.pending is None and not self._take_line():
                break
            if self.pending is None:
                continue
            res = self._execute(self.pending)
            if res is WAIT:
                break
            self.pending = None
            if res is NO_REPLY:
                continue
            self.say("ok" if res == 0 else f"error:{res}")
            if res == 0 and self.reset_after_ok:
                self.reset_after_ok = False
                self.soft_reset()

    # ---------------------------------------------------------------- execution
    def busy(self) -> bool:
        return bool(self.planner.blocks) or self.hold is not None or self.busy_until is not None

    def wait_busy(self):
        """Common wait for dwell/homing: WAIT until the timer ends, then clear it."""
        if self.busy_until is not None:
            if self.t + 1e-12 < self.busy_until:
                return WAIT
            self.busy_until = None
            return 0
        return None

    def _execute(self, line):
        if isinstance(line, tuple):
            return line[1]
        if line == "\x00OVF":
            return 11
        if not line:
            return 0
        if line.startswith("$"):
            return self._system(line)
        return self._gcode(line)

    def _system(self, line: str):
        return system_command(self, line)

    def _gcode(self, line: str):
        if self.locked:
            return 9
        r = self.wait_busy()
        if r is not None:
            return r
        ws = _WORD.findall(line)
        rest = _WORD.sub("", line)
        if rest:
            return 2 if re.search(r"[A-Z]", rest) else 1
        g, mcodes, vals = [], [], {}
        for k, v in ws:
            val = float(v)
            if k == "G":
                if not val.is_integer() or int(val) not in _G_OK:
                    return 20
                g.append(int(val))
            elif k == "M":
                if not val.is_integer() or int(val) not in _M_OK:
                    return 20
                mcodes.append(int(val))
            elif k in "XYZFSPNT":
                if k in vals:
                    return 25
                vals[k] = val
            else:
                return 20
        motions = [x for x in g if x in (0, 1)]
        spindles = [x for x in mcodes if x in (3, 4, 5)]
        coolants = [x for x in mcodes if x in (7, 8, 9)]
        if len(motions) > 1 or len(spindles) > 1 or len(coolants) > 1 or len(set(x for x in g if x in (20, 21))) > 1:
            return 21
        m = _Modal(**vars(self.modal))
        for x in g:
            if x in (20, 21):
                m.units = x
            elif x in (90, 91):
                m.distance = x
        if motions:
            m.motion = motions[0]
        if "F" in vals:
            if vals["F"] < 0:
                return 4
            m.feed = vals["F"] * (25.4 if m.units == 20 else 1.0)
        if "S" in vals:
            if vals["S"] < 0:
                return 4
            m.s = vals["S"]
        if spindles:
            m.spindle = spindles[0]
        if coolants:
            m.coolant = coolants[0]
        end = any(x in (2, 30) for x in mcodes)
        if end:
            m.spindle, m.coolant = 5, 9
        axes = {k: vals[k] for k in "XYZ" if k in vals}
        if 4 in g:
            if "P" not in vals:
                return 28
            if axes:
                return 24
        if axes and m.motion == 1 and m.feed <= 0:
            return 22
        laser = bool(self.settings[32])
        # gcode.c: a spindle or coolant change waits for the planner to empty (spindle_sync,
        # coolant_sync); so does a new S while the spindle is on, unless laser mode passes it on
        # with a motion that has axis words (GC_PARSER_LASER_ISMOTION)
        spindle_change = m.spindle != self.modal.spindle
        coolant_change = m.coolant != self.modal.coolant
        s_change = m.s != self.modal.s and self.modal.spindle in (3, 4) and not (laser and axes and m.motion in (0, 1))
        sync = spindle_change or coolant_change or (4 in g) or end or s_change
        if sync and self.planner.blocks and not self.check:
            return WAIT
        if axes and self.planner.full and not self.check:
            return WAIT
        target = None
        if axes:
            scale = 25.4 if m.units == 20 else 1.0
            base = self.check_position if self.check else self.planner.position
            target = tuple((base[i] if m.distance == 91 else 0.0) + axes[k] * scale if k in axes else base[i]
                           for i, k in enumerate("XYZ"))
            if self.settings[20] and not all(0.0 <= target[i] <= self.settings[130 + i] for i in range(2)):
                self.modal = m
                self.trigger_alarm(2)
                return NO_REPLY
        self.modal = m
        if self.check:
            if target is not None:
                self.check_position = target
            return 0
        if 4 in g and vals["P"] > 0:
            self.busy_until = self.t + vals["P"]
            return WAIT
        if target is not None:
            # laser mode: G0 is beam off; without it the spindle output stays on whatever the motion
            beam = m.spindle in (3, 4) and m.s > 0 and (m.motion == 1 or not laser)
            self.planner.add(target, None if m.motion == 0 else m.feed, line=self.lines_taken, beam=beam, s=m.s)
            self._replan()
        return 0

    def _replan(self) -> None:
        if self.planner.blocks:
            b = self.planner.blocks[0]
            self.planner.replan(self.v, b.length - self.s_done)

    # ---------------------------------------------------------------- faults and resets
    def _record_partial(self) -> None:
        if self.planner.blocks and self.s_done > 0:
            b = self.planner.blocks[0]
            self.toolpath.append(Move(b.start, self.position, b.beam, b.s, b.feed_mm_min, b.line, self.t))

    def _flush(self, position) -> None:
        self.planner.clear(position)
        self.v = self.s_done = 0.0
        self.hold = None
        self.pending = None
        self.busy_until = None
        self.modal.spindle, self.modal.s, self.modal.coolant = 5, 0.0, 9

    def trigger_alarm(self, code: int) -> None:
        """Stop at once, beam off, lock; limits (1, 2) also wait for a reset, as the firmware does."""
        pos = self.position
        self._record_partial()
        self._flush(pos)
        self.alarm, self.locked = code, True
        self.say(f"ALARM:{code}")
        if code in (1, 2):
            self.wait_reset = True
            self.say("[MSG:Reset to continue]")

    def soft_reset(self) -> None:
        """0x18: flush planner, RX and line buffers, beam off; ALARM:3 if reset while moving."""
        moving = bool(self.planner.blocks) and self.hold != "done" and not self.check
        homing = self.busy_until is not None and self.pending == "$H"
        pos = self.position
        self._record_partial()
        self._flush(pos)
        self.rx.clear()
        self.line_buf.clear()
        self.wait_reset = False
        self.check = False
        self.stepper_frozen = False
        self.modal = _Modal()
        self.resets += 1
        self.reset_times.append(self.t)
        if moving or homing:
            self.alarm, self.locked = 3, True
            self.say("ALARM:3")
        self._boot()

    def hard_reset(self) -> None:
        """A controller reset from outside (power glitch, DTR): everything lost, position 0."""
        self._record_partial()
        self._flush((0.0, 0.0, 0.0))
        self.rx.clear()
        self.line_buf.clear()
        self.wait_reset = self.check = False
        self.modal = _Modal()
        self.locked = bool(self.settings[22])
        self.resets += 1
        self._boot()

    # ---------------------------------------------------------------- clock
    def next_event_in(self) -> float:
        """Seconds until the next thing happens by itself (a block ends, a hold stops, a timer ends)."""
        ev = math.inf
        if self.busy_until is not None:
            ev = max(0.0, self.busy_until - self.t)
        if self.planner.blocks and self.hold != "done" and not self.wait_reset and not self.stepper_frozen:
            b = self.planner.blocks[0]
            rem = max(0.0, b.length - self.s_done)
            if self.hold == "decel":
                a = b.accel
                if self.v * self.v / (2 * a) <= rem:
                    ev = min(ev, self.v / a)
                else:
                    ev = min(ev, (self.v - math.sqrt(max(0.0, self.v ** 2 - 2 * a * rem))) / a)
            else:
                ev = min(ev, profile_time(profile(rem, self.v, b.nominal, self.planner.exit_speed(), b.accel)))
        for f in self.faults:
            if not f.fired and f.time_s is not None:
                ev = min(ev, max(0.0, f.time_s - self.t))
        return ev

    def _time_faults(self) -> None:
        for f in self.faults:
            if not f.fired and f.time_s is not None and self.t >= f.time_s - 1e-12:
                f.fired, f.fired_s = True, self.t
                if f.kind == "alarm":
                    self.trigger_alarm(f.code or 1)
                elif f.kind == "reset":
                    self.hard_reset()
                elif f.kind == "disconnect":
                    self.disconnected = True
                elif f.kind == "freeze":
                    self.stepper_frozen = True

    def _move(self, dt: float) -> None:
        if self.planner.blocks and self.hold != "done" and not self.wait_reset and not self.stepper_frozen:
            b = self.planner.blocks[0]
            rem = b.length - self.s_done
            if self.hold == "decel":
                a = b.accel
                t_stop = self.v / a
                if dt >= t_stop - 1e-12 and self.v * self.v / (2 * a) <= rem + 1e-9:
                    ds, self.v = self.v * self.v / (2 * a), 0.0
                    self.hold = "done"
                else:
                    ds = self.v * dt - 0.5 * a * dt * dt
                    self.v = max(0.0, self.v - a * dt)
                done = ds >= rem - 1e-9
            else:
                phases = profile(rem, self.v, b.nominal, self.planner.exit_speed(), b.accel)
                ds, v_new, used = walk(phases, dt)
                done = not phases or used < dt - 1e-12 or ds >= rem - 1e-9
                self.v = v_new
            self.s_done = min(b.length, self.s_done + ds)
            if done:
                self.toolpath.append(Move(b.start, b.target, b.beam, b.s, b.feed_mm_min, b.line, self.t + dt))
                self.block_done[b.line] = self.t + dt
                self.planner.blocks.pop(0)
                self.s_done = 0.0
                if not self.planner.blocks:
                    self.v = 0.0
                    self.ran_dry += 1
                self._replan()
        self.t += dt

    def advance(self, dt: float, until_output: bool = False) -> float:
        """Run the clock ``dt`` seconds (or until there is output, if ``until_output``); returns time run."""
        t0, end = self.t, self.t + dt
        while True:
            self._time_faults()
            self._process_input()
            if until_output and self.out:
                break
            if self.t >= end - 1e-12:
                break
            step = min(end - self.t, self.next_event_in())
            if math.isinf(step):
                self.t = end
                break
            self._move(max(step, 0.0))
        return self.t - t0

    def run_until_idle(self, max_s: float = 1e6) -> float:
        """Advance until nothing is queued or moving; returns the simulated time."""
        limit = self.t + max_s
        while (self.busy() or self.pending is not None or self.rx) and self.t < limit and not self.wait_reset:
            if self.hold == "done":
                break
            ev = self.next_event_in()
            self.advance(min(ev if not math.isinf(ev) else 0.01, limit - self.t) + 1e-9)
        return self.t


def ideal_time(lines: list[str], settings: dict | None = None, planner_blocks: int = 15) -> tuple[float, list[float]]:
    """Planner-ideal run time (s) of ``lines`` and the completion time of each line.

    The lines are fed with no transmission delay into an unbounded RX buffer, so the planner queue
    is never starved: the time is set by the controller's planner alone (the throughput ideal).
    """
    sim = GrblSim(rx_size=1 << 30, planner_blocks=planner_blocks, settings=settings)
    for line in lines:
        sim.feed((line + "\n").encode())
        while sim.pending is not None or sim.rx:
            ev = sim.next_event_in()
            sim.advance(0.01 if math.isinf(ev) else ev + 1e-12)
        sim.out.clear()
    total = sim.run_until_idle()
    done, last = [], 0.0
    for k in range(1, len(lines) + 1):
        last = sim.block_done.get(k, last)
        done.append(last)
    return total, done
