"""Getting a GRBL controller back after a fault, and saying exactly what it is in.

Measured on GRBL 1.1h (gnea/grbl, grbl-sim): after a hard or soft limit alarm (``ALARM:1``/``2``)
the firmware clears any pending reset, prints ``[MSG:Reset to continue]`` about half a second
later and then answers nothing (not even ``?``) until a reset arrives; a reset sent before that
message is discarded. So a reset is only believed when the banner ``Grbl 1.1h ['$' for help]``
comes back: :func:`reset` sends ``0x18``, waits for the banner, sends it again at once when the
"Reset to continue" message shows that the first one was thrown away, and gives up after a bound.
What follows the banner tells the state: ``[MSG:'$H'|'$X' to unlock]`` means locked (Alarm),
``[MSG:Check Limits]`` a limit switch reads as pressed. A status report confirms it.

A soft reset keeps the machine position (MPos) when the axes were stopped (feed hold first); a
reset while moving raises ``ALARM:3`` (position may be lost). GRBL 1.1h also clears G92 offsets on
a reset; G54..G59 live in EEPROM and stay.
"""

from __future__ import annotations

from dataclasses import dataclass

from egg.errors import EggError

from . import protocol
from .link import Link

#: how long to wait for the banner after one reset byte (s); the firmware answers within milliseconds
RESET_WAIT_S = 1.0
#: resets sent before giving up (the first may be discarded while an alarm is being raised)
RESET_TRIES = 4
#: quiet time after the banner during which its follow-up messages are collected (s)
SETTLE_S = 0.25
HALTED_MSG = "[MSG:Reset to continue]"
LOCKED_MSG = "[MSG:'$H'|'$X' to unlock]"
LIMITS_MSG = "[MSG:Check Limits]"


class ResetFailed(EggError):
    """The controller did not restart after the reset bytes: the beam may still be on."""


@dataclass(frozen=True)
class ControllerState:
    """What the controller is in: its ``state`` (Idle, Alarm, Run, Hold:0, ...), the status report
    it came from, the last ``ALARM:N`` seen on this link (or None), and the messages received."""

    state: str
    status: protocol.Status | None = None
    alarm: int | None = None
    messages: tuple = ()

    @property
    def locked(self) -> bool:
        return self.state.split(":")[0] == "Alarm"

    @property
    def limits(self) -> bool:
        """A limit switch reads as pressed (``[MSG:Check Limits]`` after the reset)."""
        return LIMITS_MSG in self.messages

    def describe(self) -> str:
        """One sentence: the state, the position (mm) and, when locked, why and what to do."""
        pos = self.status.mpos if self.status is not None else None
        where = f" at machine position {', '.join(f'{v:.3f}' for v in pos)} mm" if pos else ""
        if not self.locked:
            return f"the controller is {self.state}{where}"
        return f"the controller is in Alarm (locked){where}: {alarm_reason(self)}"


def alarm_reason(cs: ControllerState) -> str:
    """Why a controller is locked and the way out, from the last alarm and the boot messages."""
    parts = []
    if cs.alarm:
        parts.append(f"ALARM:{cs.alarm} {protocol.alarm_text(cs.alarm)}")
    elif LOCKED_MSG in cs.messages:
        parts.append("homing is enabled ($22=1), so GRBL locks at power-up and after a reset until it is homed "
                     "(`egg machine home --port URL` or --home) or unlocked after checking the head "
                     "(`egg machine unlock --port URL` or --unlock)")
    else:
        parts.append("home it ($H, --home) or unlock it ($X, --unlock) after checking the head position")
    if cs.limits:
        parts.append("a limit switch reads as pressed ([MSG:Check Limits]): free the axis or check the wiring "
                     "before unlocking")
    return "; ".join(parts)


def _collect(link: Link, seconds: float, until) -> tuple[bool, list[str]]:
    """Lines read for up to ``seconds`` of link time, stopping after the first that ``until`` accepts."""
    end = link.clock() + seconds
    got = []
    while link.clock() < end:
        for line in link.read_lines(0.02):
            got.append(line)
            if until(line):
                return True, got
    return False, got


def _settle(link: Link) -> list[str]:
    """Lines arriving until the link has been quiet for SETTLE_S (at most 2 s)."""
    got, end = [], link.clock() + 2.0
    quiet_until = link.clock() + SETTLE_S
    while link.clock() < min(quiet_until, end):
        lines = link.read_lines(0.02)
        if lines:
            got += lines
            quiet_until = link.clock() + SETTLE_S
    return got


def query(link: Link) -> ControllerState:
    """The controller's state now, from a status report, with the last alarm and the messages since
    the last banner seen on ``link``."""
    st = link.status()
    return ControllerState(st.state, st, link.last_alarm if st.base_state == "Alarm" else None,
                           tuple(link.info.messages))


def reset(link: Link, tries: int = RESET_TRIES, wait_s: float = RESET_WAIT_S) -> ControllerState:
    """Soft reset (``0x18``: planner and buffers flushed, beam off) confirmed by the banner.

    Sends the reset again when no banner came within ``wait_s`` or at once when the firmware says
    it was discarded (``[MSG:Reset to continue]``), up to ``tries`` resets; raises
    :class:`ResetFailed` when none took. Returns the state after the banner's messages."""
    seen: list[str] = []
    for _ in range(tries):
        link.write(b"\x18")
        ok, got = _collect(link, wait_s, lambda l: protocol.kind(l) == "banner" or l == HALTED_MSG)
        seen += got
        if ok and protocol.kind(got[-1]) == "banner":
            _settle(link)
            return query(link)
    raise ResetFailed(f"sent {tries} resets in {tries * wait_s:g} s and the controller never restarted (no banner; "
                      f"last lines {seen[-3:]}): it may be frozen; switch the laser off at the machine (e-stop or "
                      "power), then reconnect")


def unlock(link: Link) -> ControllerState:
    """``$X``: clear the alarm lock. Returns the state after it; raises when the controller refuses."""
    status, _ = link.command("$X", timeout=5.0)
    if status != "ok":
        raise EggError(f"the controller refused to unlock ($X: {status}); "
                       f"{reset_hint(status)}")
    link.last_alarm = None
    link.info.messages = []
    return query(link)


def home(link: Link, timeout_s: float = 120.0) -> ControllerState:
    """``$H``: run the homing cycle; returns the state after it (Idle when it worked, Alarm with the
    homing alarm when not: the firmware then resets itself, so its banner is waited for)."""
    status, _ = link.command("$H", timeout=timeout_s)
    if status == "ok":
        link.last_alarm = None
        link.info.messages = []
        link.homed = True
        return query(link)
    if status.startswith("ALARM:"):
        # a failed homing cycle resets the firmware: its ok and banner follow the alarm
        _collect(link, 5.0, lambda line: protocol.kind(line) == "banner")
        _settle(link)
        return query(link)
    if status == "timeout":
        raise EggError(f"homing ($H) did not finish within {timeout_s:g} s; stop the machine (reset), check the "
                       "switches and $130-$132")
    raise EggError(f"the controller refused to home ($H: {status}): "
                   + (protocol.error_text(protocol.code(status)) if status.startswith("error:") else status))


def reset_hint(status: str) -> str:
    if status == "timeout":
        return ("no reply: it may be halted after a limit alarm (it then answers nothing until reset): "
                "`egg machine reset --port URL`")
    if status.startswith("error:"):
        return protocol.error_text(protocol.code(status))
    return status
