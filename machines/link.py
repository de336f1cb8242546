"""The serial link to a GRBL controller: open any pyserial URL, wake it up, learn its buffers.

``serial.serial_for_url`` takes ``/dev/ttyUSB0``, ``COM3``, ``socket://host:port``, ``rfc2217://``,
``loop://`` and ``spy://``. Wake-up after the GRBL streaming guide: send ``\\r\\n\\r\\n``, wait about 2 s
(an Arduino resets when the port opens and prints its banner), flush. ``$I`` gives the RX buffer
size (last field of ``[OPT:...]``; 128 on classic GRBL when absent). Settings writes use
send-response: one line, then wait for its ``ok`` (the firmware stops listening during EEPROM writes).
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field

from egg.errors import EggError, EggValueError

from . import protocol

#: the shortest time between two status queries: GRBL documents 5 Hz as the useful maximum; the margin
#: keeps the controller-side spacing >= 0.2 s when line bytes queued ahead of a ``?`` delay it on the wire
STATUS_INTERVAL_S = 0.22


def build_info_line(line: str) -> bool:
    """A line of the answer to ``$I``: ``[VER:..]``/``[OPT:..]`` (GRBL 1.1), ``[0.9j.20160303:]``
    (0.9): in brackets, and not one of the ``[MSG:..]`` a boot or an alarm pushes."""
    return line.startswith("[") and not line.startswith("[MSG:")


class LinkLost(EggError):
    """The serial connection broke (cable pulled, controller off, socket closed)."""


@dataclass
class ControllerInfo:
    version: str | None = None
    banner: str | None = None
    rx_buffer: int = 128
    planner_blocks: int = 15
    options: str = ""
    messages: list = field(default_factory=list)  # the [MSG:...] lines since the last banner


class Link:
    """Line-oriented access to a pyserial-compatible ``port``. ``clock`` defaults to the port's own
    ``clock()`` (the simulator's time) or ``time.monotonic``."""

    def __init__(self, port, clock=None):
        self.port = port
        self.clock = clock or getattr(port, "clock", None) or time.monotonic
        self._buf = bytearray()
        self._last_query = -math.inf
        self._timeout = None
        self.info = ControllerInfo()
        self.log = collections.deque(maxlen=2000)  # the last lines received, for diagnostics
        self.last_alarm: int | None = None  # N of the last ALARM:N received (cleared by a good $X/$H)
        self.halted = False  # "[MSG:Reset to continue]" seen and no banner since: deaf until a reset
        self.homed = False  # a homing cycle ($H) succeeded on this link
        self._unanswered = 0  # status queries sent and not answered yet
        self._last_report = ""  # the last status report received

    # raw I/O ---------------------------------------------------------------
    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except OSError as exc:  # serial.SerialException subclasses IOError
            raise LinkLost(f"lost the connection while writing ({exc})") from None

    def read_lines(self, timeout: float = 0.01) -> list[str]:
        """Complete lines received within ``timeout`` seconds (stripped, without empty lines)."""
        try:
            if self._timeout != timeout:  # setting it reconfigures a real port: only when it changes
                self.port.timeout = self._timeout = timeout
            data = self.port.read(1)  # waits up to ``timeout`` for the first byte
            if data:
                # then take everything already there without waiting (pyserial's socket:// reports
                # in_waiting as 0/1 only, so read a large block with a zero timeout instead)
                self.port.timeout = self._timeout = 0
                data += self.port.read(65536)
        except OSError as exc:
            raise LinkLost(f"lost the connection while reading ({exc})") from None
        self._buf += data
        out = []
        while b"\n" in self._buf:
            raw, _, rest = bytes(self._buf).partition(b"\n")
            self._buf = bytearray(rest)
            text = raw.decode(errors="replace").strip()
            if text:
                out.append(text)
                self.log.append(text)
                if text[0] == "<":
                    self._unanswered = max(0, self._unanswered - 1)
                    self._last_report = text
                elif text[0] in "AG[":
                    self._note(text)
        return out

    def _note(self, text: str) -> None:
        if text.startswith("ALARM:"):
            self.last_alarm = protocol.code(text)
        elif text.startswith("[MSG:"):
            self.halted = self.halted or text == "[MSG:Reset to continue]"
            self.info.messages.append(text)
        elif protocol.kind(text) == "banner":
            self.halted = False
            self.info.messages = []
            self._unanswered = 0  # queries sent before a reset are never answered

    def flush_input(self) -> None:
        try:
            self.port.reset_input_buffer()
        except OSError as exc:
            raise LinkLost(f"lost the connection ({exc})") from None
        self._buf.clear()

    def wait(self, seconds: float) -> list[str]:
        """Collect lines for ``seconds`` of link time."""
        end = self.clock() + seconds
        out = []
        while self.clock() < end:
            out += self.read_lines(min(0.05, max(0.001, end - self.clock())))
        return out

    # protocol --------------------------------------------------------------
    def wake(self, wait_s: float = 2.0, boot_s: float = 5.0) -> ControllerInfo:
        """Wake the controller, detect its banner, flush, then ask ``$I`` for its buffer sizes.

        The wake-up lines are answered ``ok`` (GRBL acknowledges empty lines). A controller still
        booting after ``wait_s`` (a fresh EEPROM is written and dumped first: ``error:7`` and ``$$``)
        answers late, and its ``ok`` would be taken for the reply to the next command: so until the
        banner or an ``ok`` has come, the wait goes on up to ``boot_s`` more seconds, and after it
        until the line has been quiet for a moment."""
        self.write(b"\r\n\r\n")
        start = self.clock()
        answered = False
        quiet_since = start
        while True:
            now = self.clock()
            if now >= start + wait_s and (answered or now >= start + wait_s + boot_s) and now - quiet_since >= 0.25:
                break
            lines = self.read_lines(0.05)
            if lines:
                quiet_since = self.clock()
            for line in lines:
                kind = protocol.kind(line)
                if kind == "banner":
                    self.info.banner, self.info.version = line, protocol.banner_version(line)
                answered = answered or kind in ("banner", "ok")
        self.flush_input()
        status, lines = self.command("$I", timeout=5.0, reply=build_info_line)
        for line in lines:
            opt = protocol.parse_opt(line)
            if opt:
                self.info.planner_blocks, self.info.rx_buffer = opt
                self.info.options = line
            if line.startswith("[VER:"):
                self.info.version = self.info.version or line[5:].split(":")[0]
        if status == "timeout" and not self.info.banner:
            if self.halted or self.last_alarm:
                raise EggError(f"the controller is halted after ALARM:{self.last_alarm or '?'} and answers nothing until it "
                               "is reset: run `egg machine reset --port URL`")
            raise EggError("no reply from the controller to $I: it may be halted after a limit alarm (GRBL then answers "
                           "nothing until reset: try `egg machine reset --port URL`), or check the port URL, baud rate "
                           "and that it runs GRBL")
        return self.info

    def command(self, line: str, timeout: float = 5.0, reply=None) -> tuple[str, list[str]]:
        """Send-response: send one line, wait for its ``ok``/``error:N``; returns (status, other lines).

        ``reply(line)``: true for a line of the command's own answer, which comes before its ``ok``
        (``$I``: :func:`build_info_line`). An ``ok`` before such a line answers something sent earlier
        -- the wake-up's empty lines of a controller that booted late -- and is skipped, so that
        every ``ok`` after this command is counted against the right line."""
        self.write((line + "\n").encode())
        end = self.clock() + timeout
        got = []
        while self.clock() < end:
            for r in self.read_lines(0.02):
                k = protocol.kind(r)
                if k == "ok" and reply is not None and not any(map(reply, got)):
                    continue  # not the answer to this command
                if k == "ok":
                    return "ok", got
                if k == "error":
                    return r, got
                if k == "alarm":
                    return r, got
                got.append(r)
        return "timeout", got

    def poll(self, interval: float = STATUS_INTERVAL_S) -> bool:
        """Send ``?`` unless one went out less than ``interval`` ago (GRBL: at most 5 Hz while
        streaming; faster only for the moments of a stop); True if sent."""
        now = self.clock()
        if now - self._last_query < interval:
            return False
        self._last_query = now
        self.write(b"?")
        self._unanswered += 1
        return True

    def status(self, timeout: float = 2.0) -> protocol.Status:
        """Ask ``?`` (respecting the 5 Hz limit) and return the answer to it: the report that comes
        when every query sent so far is answered (an earlier query's reply still on the way is not
        taken for the state now). The query is repeated every half second within ``timeout`` (one
        sent while the controller resets is lost)."""
        while not self.poll():
            self.read_lines(0.02)
        end = self.clock() + timeout
        while self.clock() < end:
            self.read_lines(0.02)
            if self._unanswered == 0:
                return protocol.parse_status(self._last_report)
            if self.clock() - self._last_query >= 0.5:
                self._unanswered = 0  # taken as lost
                self.poll()
        if self.halted:
            raise EggError("the controller is halted after an alarm and answers nothing until it is reset: "
                           "`egg machine reset --port URL`")
        raise EggError("the controller sent no status report; check the connection")

    def settings(self) -> dict[int, float]:
        """``$$`` as {number: value}."""
        status, lines = self.command("$$", timeout=5.0)
        if status != "ok":
            raise EggError(f"the controller refused $$ ({status}); unlock it ($X) or wait until it is idle")
        out = {}
        for line in lines:
            if protocol.kind(line) == "setting":
                k, v = line[1:].split("=", 1)
                try:
                    out[int(k)] = float(v.split()[0])
                except ValueError:
                    pass
        return out

    def write_setting(self, key: int, value: float) -> None:
        """Write ``$key=value`` with send-response (an EEPROM write: the controller is deaf meanwhile)."""
        status, _ = self.command(f"${key}={value:g}", timeout=5.0)
        if status != "ok":
            raise EggError(f"the controller refused ${key}={value:g} ({status}); it must be idle and unlocked")

    def reopen(self) -> bool:
        """Open the port again after the connection broke (the same device path or socket);
        True when it is open again. Ports without ``open()`` (the simulator's) cannot be."""
        if getattr(self.port, "open", None) is None:
            return False
        self.close()
        try:
            self.port.open()
        except (OSError, ValueError):  # serial.SerialException subclasses IOError
            return False
        self._buf.clear()
        self._timeout = None  # the next read sets it again
        self._unanswered = 0
        return True

    def close(self) -> None:
        try:
            self.port.close()
        except OSError:
            pass


def open_port(url: str, baud: int = 115200, timeout: float = 0.05):
    """A pyserial port for ``url`` (device path, socket://, rfc2217://, loop://), opened exclusively:
    a second sender cannot open the same device and interleave bytes with a running laser job
    (pyserial ``exclusive=True``: ``flock`` on POSIX devices, always exclusive on Windows; socket
    URLs have no lock, the server decides)."""
    import serial

    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=timeout, exclusive=True)
    except (serial.SerialException, ValueError) as exc:
        if "exclusively lock" in str(exc):
            raise EggValueError(f"{url} is in use by another program (it holds the port's lock); stop the other "
                                "sender first: two programs streaming to one laser interleave their bytes") from None
        raise EggValueError(f"cannot open {url!r} ({exc}); give a serial device like /dev/ttyUSB0 or socket://HOST:PORT") from None


def check_settings(settings: dict, max_s: float, s_max_file: float | None = None) -> list[str]:
    """Problems that make a laser job unsafe on this controller, as fix-it sentences (empty = fine).

    A setting the controller does not list is not judged (grblHAL and stand-ins may omit some)."""
    problems = []
    if 32 in settings and int(settings[32]) != 1:
        problems.append("laser mode is off ($32=0): the beam would not follow the speed (M4 burns at every stop and "
                        "corner) and travels of files without S0 on G0 would fire; "
                        "enable it with `egg machine status --port URL --set 32=1`")
    s30 = settings.get(30)
    if s30 is not None and max_s > s30 + 1e-9:
        problems.append(f"the job uses S up to {max_s:g} but the controller's full power is $30={s30:g}; "
                        f"regenerate the G-code with --s-max {s30:g} or set $30 to {max_s:g}")
    if s30 is not None and s_max_file is not None and abs(s_max_file - s30) > 1e-9:
        problems.append(f"the file was made for S full power {s_max_file:g} but $30={s30:g}: every power would be off "
                        f"by {s30 / s_max_file:.2f}x; regenerate with --s-max {s30:g}")
    return problems
