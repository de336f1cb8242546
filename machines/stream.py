"""Streaming G-code to GRBL: character counting, status polling, faults, hold/resume/abort, check mode.

Character counting (GRBL streaming guide, ``stream.py`` in gnea/grbl): the bytes of every line sent
and not yet answered, newline included, never exceed the controller's RX buffer (``$I``), so no byte
is ever dropped while the buffer is kept as full as possible. Each ``ok``/``error:N`` answers the
oldest line in flight. Faults:

- ``error:N``: feed hold, then soft reset (``0x18``: buffered moves stop, beam off), report the
  line and the meaning of N; or, with ``on_error="skip"``, note it and go on;
- ``ALARM:N``: the controller has stopped and switched the beam off; reset it (flushes what is
  queued), report, explain ``$X``/``$H``;
- a banner mid-job: the controller reset by itself: stop, say so;
- a lost connection: report the last acknowledged and the last executed line;
- a frozen controller (the progress watchdog): state ``Run`` but the reported position has not
  changed for longer than any line of the job keeps the head still (its longest dwell,
  :func:`machines.timing.longest_still_s`) plus WATCHDOG_MARGIN_S: feed hold, soft reset, report;
  a controller silent for ``stall_timeout_s`` gets the hold and reset bytes too before the link
  is given up;
- abort (a user request): feed hold, wait until stopped, soft reset.

Every reset is confirmed by the banner and followed by a status query
(:func:`machines.recovery.reset`), and the result says what the controller is in afterwards.

The last *executed* line is worked out from status reports: ``Bf:`` (free planner blocks) when the
controller reports it, else the machine position matched against the moves in flight, else the
conservative bound (acknowledged moves minus a full planner). The job's end is when every line is
acknowledged (the last is a ``G4 P0``, whose ``ok`` comes only after all motion) and the controller
reports ``Idle``.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

from egg.contracts import journal as journal_mod
from egg.errors import EggValueError

from . import protocol, recovery
from .console import OVERRIDES
from .link import STATUS_INTERVAL_S, Link, LinkLost
from .preflight import ControllerSetup
from .program import Program
from .timing import longest_still_s

SYNC_LINE = "G4P0"
#: the progress watchdog fires when the head stands still in Run this long beyond the job's longest dwell (s)
WATCHDOG_MARGIN_S = 0.15  # s: two status reports (>= 0.2 s apart) at one position while Run trip it
#: status queries during a stop's feed hold (s): the reset follows within this of the head standing
HOLD_POLL_S = 0.05
#: a controller still in Run this long after the feed hold, or holding without moving, has not taken
#: it or is frozen (s); GRBL takes a hold within a millisecond, grbl-sim on a loaded host in about 0.1 s
HOLD_IGNORED_S = 1.0


@dataclass
class StreamOptions:
    on_error: str = "stop"  # stop | skip
    poll_hz: float = 5.0
    check_mode: bool = False
    stall_timeout_s: float = 10.0
    watchdog_s: float | None = None  # None: the job's longest dwell + WATCHDOG_MARGIN_S
    journal: str | None = None
    journal_interval_s: float = 1.0
    port_name: str = ""


@dataclass
class StreamResult:
    """Outcome of a stream: ``status`` in done, error, alarm, reset, lost, aborted, checked."""

    status: str
    message: str
    lines_total: int
    acked: int = 0
    last_acked_line: int | None = None
    last_executed_line: int | None = None
    last_executed_index: int = -1
    resume_index: int = 0
    error: dict | None = None
    alarm: int | None = None
    skipped: list = field(default_factory=list)
    elapsed_s: float = 0.0
    beam_off: bool = True
    controller: str = ""  # what the controller is in after the stream (recovery.ControllerState.describe)

    @property
    def ok(self) -> bool:
        """Finished with every line run (a skipped line is a problem: exit code 1)."""
        return self.status in ("done", "checked") and not self.skipped


class _Stop(Exception):
    pass


def _seg_dist(p, a, b) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    L2 = ax * ax + ay * ay
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / L2))
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


class Streamer:
    """Stream ``program`` (from program index ``start``) over ``link``; see the module docstring.

    ``control()`` is polled every loop and may return "hold", "resume", "abort" or an override of
    :data:`machines.console.OVERRIDES` ("feed+10", "power-10", "feed-reset", ...). ``at``: the work
    position (mm) where the head stopped on line ``start`` (see :meth:`Program.resume_lines`).
    ``progress(step, done, total)`` is an :mod:`egg.progress` callback; ``eta_s`` holds the
    remaining time from ``estimate`` (completion time in s of each program line, planner-ideal).
    """

    def __init__(self, link: Link, program: Program, options: StreamOptions = StreamOptions(), start: int = 0,
                 progress=None, control=None, estimate: list[float] | None = None,
                 setup: ControllerSetup | None = None, at: tuple | None = None):
        self.link, self.program, self.opt = link, program, options
        self.setup = setup or ControllerSetup()
        self.watchdog_s = (options.watchdog_s if options.watchdog_s is not None
                           else longest_still_s(program) + WATCHDOG_MARGIN_S)
        self._still = (None, 0.0)  # (position, since when) while Run
        self.after: recovery.ControllerState | None = None
        self.entries = program.resume_lines(start, at) + [(SYNC_LINE, None, None)]
        self.start_index = start
        self.restarts = 0
        # the RX ring buffer stores one byte less than its size: count against size - 1 to stay safe on
        # strict controllers (classic GRBL: 127 of 128)
        self.rx = link.info.rx_buffer - 1
        self.blocks = link.info.planner_blocks
        self.progress, self.control, self.estimate = progress, control, estimate
        self.sent = collections.deque()
        self.inflight = 0
        self.next = 0
        self.acked = 0
        self.acked_motion: list[int] = []
        self.last_acked_index = self.last_sent_index = start - 1
        self.last_acked_line = None
        self.executed_index = start - 1
        self.skipped: list[dict] = []
        self.outcome: StreamResult | None = None
        self.stopping = False
        # work coordinate offset (mm): program positions are WPos = MPos - WCO; None until known (a
        # setup without $# offsets, e.g. --no-settings-check: then from the first report with WCO:)
        self._wco = self.setup.work_offset if self.setup.offsets else None
        self.frozen = False  # after a reset or alarm the planner is flushed, not executed: stop estimating
        self.expect_banner = False
        self.all_acked = False
        self.status: protocol.Status | None = None
        self.eta_s: float | None = None
        self._eta_index, self._eta_since = None, 0.0
        self._last_journal = -math.inf
        self._last_progress = -math.inf
        self.poll_interval = max(1.0 / max(options.poll_hz, 0.1), STATUS_INTERVAL_S)  # never faster than 5 Hz
        self._last_poll = -math.inf
        for text, src, _ in self.entries:
            if len(text) + 1 > self.rx:
                raise EggValueError(f"line {src} is {len(text) + 1} bytes, longer than the controller's {self.rx}-byte buffer; split it")

    # ------------------------------------------------------------- bookkeeping
    def _entry_line(self, e: int) -> int | None:
        return self.entries[e][1]

    def _acked_entry(self, e: int, executed: bool = True) -> None:
        self.acked += 1
        idx = self.entries[e][2]
        if idx is not None:
            self.last_acked_index = idx
            self.last_acked_line = self.entries[e][1]
            if executed and self.program.lines[idx].motion:
                self.acked_motion.append(idx)
        if self.next == len(self.entries) and not self.sent:
            self.all_acked = True

    def _update_executed(self, st: protocol.Status) -> None:
        if st.wco is not None:
            self._wco = st.wco  # reported every few status reports only
        if self.frozen:
            return
        n = len(self.acked_motion)
        if st.base_state in ("Idle", "Check") and not self.stopping:
            self.executed_index = max(self.executed_index, self.last_acked_index)
            return
        if st.bf is not None:
            k = n - (self.blocks - st.bf[0])
        elif st.wpos is not None or (st.mpos is not None and self._wco is not None):
            pos = st.wpos if st.wpos is not None else tuple(m - w for m, w in zip(st.mpos, self._wco))
            window = self.acked_motion[-(self.blocks + 1):]
            k = n - self.blocks
            for j, idx in enumerate(window):
                line = self.program.lines[idx]
                if _seg_dist(pos, line.start, line.end) < 0.05:
                    k = n - len(window) + j
                    break
        else:
            k = n - self.blocks
        if k > 0:
            self.executed_index = max(self.executed_index, self.acked_motion[k - 1])

    def _line_of(self, idx: int) -> int | None:
        return self.program.lines[idx].source if 0 <= idx < len(self.program.lines) else None

    def _result(self, status: str, message: str, **kw) -> StreamResult:
        return StreamResult(status=status, message=message, lines_total=len(self.program.lines), acked=self.acked,
                            last_acked_line=self.last_acked_line, last_executed_line=self._line_of(self.executed_index),
                            last_executed_index=self.executed_index,
                            resume_index=(len(self.program.lines) if status in ("done",) else
                                          self.program.resume_point(self.executed_index)),
                            skipped=list(self.skipped), controller=self.after.describe() if self.after else "", **kw)

    def _machine_position(self) -> tuple | None:
        """The last machine position reported (mm): MPos, or WPos + WCO."""
        st = self.after.status if self.after is not None and self.after.status is not None else self.status
        if st is None:
            return None
        if st.mpos is not None:
            return st.mpos
        if st.wpos is None or self._wco is None:
            return None
        return tuple(w + o for w, o in zip(st.wpos, self._wco))

    def _journal(self, force: bool = False, state: str = "running", message: str = "") -> None:
        if not self.opt.journal:
            return
        now = self.link.clock()
        if not force and now - self._last_journal < self.opt.journal_interval_s:
            return
        self._last_journal = now
        resume = len(self.program.lines) if state == "done" else self.program.resume_point(self.executed_index)
        rec = journal_mod.JournalRecord(
            program=self.program.path or "", sha256=self.program.sha256, lines=len(self.program.lines),
            port=self.opt.port_name, state=state, last_acked_index=self.last_acked_index,
            last_executed_index=self.executed_index, last_sent_index=self.last_sent_index,
            last_acked_line=self.last_acked_line,
            last_executed_line=self._line_of(self.executed_index), resume_index=resume, message=message,
            machine_position_mm=self._machine_position(), work_offset_mm=None if self._wco is None else tuple(self._wco),
            modal=" ".join(self.setup.modal), homed=self.link.homed, prefix_sha256=self.program.prefix_sha256(resume),
            skipped_lines=tuple(s["line"] for s in self.skipped if s["line"] is not None))
        journal_mod.write(self.opt.journal, rec)

    def _report_progress(self, force: bool = False) -> None:
        now = self.link.clock()
        if self.estimate and self.executed_index < len(self.estimate):
            if self.executed_index != self._eta_index:
                self._eta_index, self._eta_since = self.executed_index, now
            done_t = self.estimate[self.executed_index] if self.executed_index >= 0 else 0.0
            nxt = self.estimate[min(self.executed_index + 1, len(self.estimate) - 1)]
            # count down through the executing line, never below what the lines after it need
            self.eta_s = max(self.estimate[-1] - nxt, self.estimate[-1] - done_t - (now - self._eta_since), 0.0)
        if self.progress and (force or now - self._last_progress >= 0.2):
            self._last_progress = now
            self.progress("check" if self.opt.check_mode else "stream", min(self.acked, len(self.entries)), len(self.entries))

    # ------------------------------------------------------------- replies
    def _handle(self, line: str) -> None:
        k = protocol.kind(line)
        if k == "ok":
            if not self.sent:
                if self.stopping:
                    return
                self._finish_stop("error", "the controller acknowledged more lines than were sent (counters out of "
                                  "step); check that no other program talks to the port")
                return
            n, e = self.sent.popleft()
            self.inflight -= n
            self._acked_entry(e)
        elif k == "error":
            if not self.sent:
                return
            n, e = self.sent.popleft()
            self.inflight -= n
            code = protocol.code(line)
            info = {"line": self._entry_line(e), "text": self.entries[e][0], "code": code, "meaning": protocol.error_text(code)}
            if self.stopping:
                return
            if self.opt.on_error == "skip" or self.opt.check_mode:
                self.skipped.append(info)
                self._acked_entry(e, executed=False)
                return
            self._safe_stop()
            msg = (f"error:{code} on line {info['line']} ({info['text']}): {info['meaning']}; the job was stopped with the "
                   f"beam off (feed hold + reset); {self.after.describe()}; fix the line (an edit after the resume "
                   "point keeps the journal) and --resume, or stream with --on-error skip")
            self._finish_stop("error", msg, error=info)
        elif k == "alarm":
            code = protocol.code(line)
            if self.stopping and code == 3:
                return
            self.stopping = self.frozen = True
            self._reset_and_wait()
            msg = (f"ALARM:{code}: {protocol.alarm_text(code)}; the controller stopped and switched the beam off; "
                   f"{self.after.describe()}; last executed line {self._line_of(self.executed_index)}: resume with "
                   "--resume after --home (or --unlock)")
            self._finish_stop("alarm", msg, alarm=code)
        elif k == "banner":
            if self.expect_banner:
                self.expect_banner = False
                return
            if not self.acked_motion and not self.stopping and self.start_index == 0 and self.restarts < 2:
                # a late boot banner (an Arduino resets when the port opens) before any move was
                # acknowledged: resynchronise and start the program again from its first line
                if self._resync():
                    return
            self.stopping = self.frozen = True
            msg = (f"the controller reset during the job (banner '{line}' after line {self.last_acked_line} was acknowledged); "
                   f"everything buffered is lost and the beam is off; the last executed line was "
                   f"{self._line_of(self.executed_index)}: check the head position (home with $H), then --resume")
            self._finish_stop("reset", msg)
        elif k == "status":
            self.status = protocol.parse_status(line)
            self._update_executed(self.status)
            self._watch(self.status)
            if self.all_acked and self.status.base_state in ("Idle", "Check") and not self.stopping:
                self.executed_index = self.last_acked_index
                what = "checked" if self.opt.check_mode else "done"
                n_err = len(self.skipped)
                msg = (f"{len(self.program.lines)} lines {'checked' if self.opt.check_mode else 'streamed'}"
                       + (f", {n_err} error(s)" if n_err else ""))
                if n_err and not self.opt.check_mode:
                    msg += ("; skipped (not run): " + "; ".join(f"line {s['line']} ({s['text']}): error:{s['code']} "
                                                               f"{s['meaning']}" for s in self.skipped[:10])
                            + (f"; and {n_err - 10} more" if n_err > 10 else ""))
                self.outcome = self._result(what, msg)

    def _watch(self, st: protocol.Status) -> None:
        """The progress watchdog: Run without a position change for longer than ``watchdog_s``."""
        if st.base_state != "Run" or st.position is None or self.stopping:
            self._still = (None, 0.0)
            return
        now = self.link.clock()
        if st.position != self._still[0]:
            self._still = (st.position, now)
            return
        if now - self._still[1] > self.watchdog_s:
            still = now - self._still[1]
            self._safe_stop(hold_s=0.0)  # a frozen stepper never ends its hold: reset at once (beam off now)
            self._finish_stop("stalled", f"the controller reports Run but the head has not moved for {still:.1f} s (no line "
                              f"of this job keeps it still that long): held and reset, beam off; "
                              f"{self.after.describe()}; last executed line {self._line_of(self.executed_index)}; "
                              "check the machine (motor power, a jammed axis), then --resume")

    def _finish_stop(self, status: str, message: str, **kw) -> None:
        if self.outcome is None:
            self.outcome = self._result(status, message, **kw)
        raise _Stop()

    def _poll(self) -> None:
        now = self.link.clock()
        if now - self._last_poll >= self.poll_interval and self.link.poll():
            self._last_poll = now

    # ------------------------------------------------------------- stopping
    def _answered(self, kind: str) -> None:
        """While stopping: an ``ok``/``error`` answers the oldest line in flight (an ok: it ran)."""
        if kind in ("ok", "error") and self.sent:
            n, e = self.sent.popleft()
            self.inflight -= n
            if kind == "ok":
                self._acked_entry(e)

    def _drain(self, seconds: float, until) -> bool:
        """Read replies for up to ``seconds``, polling status; True when ``until(line)`` matched."""
        end = self.link.clock() + seconds
        while self.link.clock() < end:
            self._poll()
            for line in self.link.read_lines(0.02):
                k = protocol.kind(line)
                if k == "status":
                    self.status = protocol.parse_status(line)
                    self._update_executed(self.status)
                self._answered(k)
                if until(line):
                    return True
        return False

    def _wait_for(self, seconds: float, until) -> bool:
        """Read (and drop) replies for up to ``seconds`` until ``until(line)``; polls status meanwhile."""
        end = self.link.clock() + seconds
        while self.link.clock() < end:
            self._poll()
            for line in self.link.read_lines(0.02):
                if until(line):
                    return True
        return False

    def _resync(self) -> bool:
        """Hold, soft reset (flushes bytes still arriving from before the reset), flush, restart at line 0.

        Bytes already on the wire when the controller reset reach the rebooted controller; the reset
        we send travels behind them and clears them. True if the controller came back unlocked."""
        self.link.write(b"!")
        self._wait_for(5.0, lambda l: protocol.kind(l) == "status" and protocol.parse_status(l).state in ("Hold:0", "Idle", "Alarm"))
        self.link.write(b"\x18")
        self._wait_for(5.0, lambda l: protocol.kind(l) == "banner")
        self.link.flush_input()
        self.sent.clear()
        self.inflight = self.next = self.acked = 0
        self.all_acked = False
        self.restarts += 1
        ok = self._wait_for(2.0, lambda l: protocol.kind(l) == "status" and protocol.parse_status(l).base_state == "Idle")
        return ok

    def _reset_and_wait(self) -> None:
        """Soft reset (flushes planner and RX buffer, beam off) confirmed by the banner
        (:func:`machines.recovery.reset`: sent again if the firmware discarded it); ``after`` is the
        controller's state then. A reset that never took is reported as such (beam maybe on)."""
        self.frozen = True
        self.expect_banner = True
        try:
            self.after = recovery.reset(self.link)
        except recovery.ResetFailed as exc:
            self.sent.clear()
            self.inflight = 0
            self.outcome = self._result("lost", f"{exc}; last executed line {self._line_of(self.executed_index)}",
                                        beam_off=False)
            raise _Stop() from None
        self.expect_banner = False
        self.sent.clear()
        self.inflight = 0
        if not self.after.locked:  # belt and braces: spindle/laser off in the parser state too
            self.link.command("M5", timeout=2.0)

    def _safe_stop(self, hold_s: float = 10.0) -> None:
        """Feed hold at once, then soft reset as soon as the head stands (decelerating keeps the
        position; in laser mode GRBL switches the beam off when the hold completes, and M4's power
        falls with the speed meanwhile). The hold is watched with status queries every
        HOLD_POLL_S; a controller that ignores the hold (still in Run) or whose head does not move
        while holding (frozen), for HOLD_IGNORED_S, is reset then, and any after ``hold_s``: a
        reset while moving makes GRBL raise ALARM:3 (position maybe lost), which the report says."""
        self.stopping = True
        self.link.write(b"!")
        now = self.link.clock()
        end, still = now + hold_s, (None, now)
        while self.link.clock() < end:
            self.link.poll(HOLD_POLL_S)
            for line in self.link.read_lines(0.01):
                k = protocol.kind(line)
                self._answered(k)
                if k != "status":
                    continue
                self.status = st = protocol.parse_status(line)
                self._update_executed(st)
                if st.state in ("Hold:0", "Idle", "Alarm", "Check") or st.base_state not in ("Hold", "Run"):
                    end = -math.inf  # it stands
                elif st.base_state == "Run" and self.link.clock() - now > HOLD_IGNORED_S:
                    end = -math.inf  # still running: the hold was not taken
                elif st.position != still[0]:
                    still = (st.position, self.link.clock())
                elif self.link.clock() - still[1] > HOLD_IGNORED_S:
                    end = -math.inf  # holding but not moving: frozen
        self._reset_and_wait()

    def _lost(self, exc: LinkLost) -> StreamResult:
        """The link broke: the controller may run on with its buffered moves, beam on. Open the
        port again at once (a socket or a device that is still there) and stop it (hold, reset:
        beam off); when that fails, the operator must stop it at the machine."""
        where = (f"last acknowledged line {self.last_acked_line}, last executed line "
                 f"{self._line_of(self.executed_index)}")
        self.frozen = True  # what ran from here on is found from the head's position at --resume
        before = self.status
        if self.link.reopen():
            try:
                self.sent.clear()
                self.inflight = 0
                self._safe_stop()
            except (LinkLost, _Stop):
                self.after = None
            if self.after is not None and self.outcome is None and not self._fresh_boot(before):
                return self._result("lost", f"{exc}: {where}; opened the port again at once and stopped the controller "
                                    f"(hold, reset: beam off); {self.after.describe()}; then --resume")
            self.after, self.status = None, before  # not the controller that ran the job: keep what it last said
        if self.outcome is not None:  # the reset failed (ResetFailed): its report stands
            return self.outcome
        return self._result("lost", f"{exc}: {where}; the controller may still run up to {self.blocks} buffered "
                            "moves: stop it at the machine (reset/e-stop) if it is moving, then --resume", beam_off=False)

    def _fresh_boot(self, before: protocol.Status | None) -> bool:
        """After reconnecting: the controller that answered stands at machine zero although the
        last report before the loss was elsewhere -- a board that reset when the port opened, or
        a server that started a new controller for the new connection (the old one may run on)."""
        st = self.after.status if self.after is not None else None
        last = before.mpos if before is not None else None
        return (st is not None and st.mpos is not None and last is not None
                and max(map(abs, st.mpos)) == 0.0 and max(map(abs, last)) > 0.01)

    def abort(self) -> None:
        self._safe_stop()
        self._finish_stop("aborted", f"aborted by the operator: held, then reset (beam off); {self.after.describe()}; "
                          f"last executed line {self._line_of(self.executed_index)}; continue later with --resume")

    # ------------------------------------------------------------- main loop
    def run(self) -> StreamResult:
        t0 = self.link.clock()
        self._journal(force=True)
        try:
            if self.opt.check_mode:
                status, _ = self.link.command("$C", timeout=5.0)
                if status != "ok":
                    raise LinkLost(f"the controller refused check mode ($C: {status}); it must be idle and unlocked")
            last_heard = self.link.clock()
            while self.outcome is None:
                if self.control:
                    cmd = self.control()
                    if cmd == "hold":
                        self.link.write(b"!")
                    elif cmd == "resume":
                        self.link.write(b"~")
                    elif cmd == "abort":
                        self.abort()
                    elif cmd in OVERRIDES:  # feed / laser power overrides, realtime bytes
                        self.link.write(bytes([OVERRIDES[cmd]]))
                chunk = bytearray()
                while self.next < len(self.entries):
                    n = len(self.entries[self.next][0]) + 1
                    if self.inflight + n > self.rx:
                        break
                    chunk += self.entries[self.next][0].encode() + b"\n"
                    if self.entries[self.next][2] is not None:
                        self.last_sent_index = self.entries[self.next][2]
                    self.sent.append((n, self.next))
                    self.inflight += n
                    self.next += 1
                if chunk:
                    self.link.write(bytes(chunk))
                self._poll()
                # a read returns as soon as a reply arrives, so waiting up to the next poll costs no latency
                wait = self._last_poll + self.poll_interval - self.link.clock()
                lines = self.link.read_lines(min(0.05, max(0.002, wait)))
                if lines:
                    last_heard = self.link.clock()
                for line in lines:
                    self._handle(line)
                    if self.outcome is not None:
                        break
                if self.link.clock() - last_heard > self.opt.stall_timeout_s:
                    self.link.write(b"!")  # it may still listen: hold, then reset, beam off
                    self.link.wait(0.5)
                    self.link.write(b"\x18")
                    raise LinkLost(f"no reply from the controller for {self.opt.stall_timeout_s:g} s (hold and reset "
                                   "sent blindly)")
                self._report_progress()
                self._journal()
        except _Stop:
            pass
        except LinkLost as exc:
            self.outcome = self._lost(exc)
        if self.opt.check_mode and self.outcome.status == "checked":
            self.expect_banner = True
            try:
                self.link.command("$C", timeout=5.0)
                self._drain(3.0, lambda l: protocol.kind(l) == "banner")
            except LinkLost:
                pass
            if self.skipped:
                self.outcome.message += "; " + "; ".join(f"line {s['line']}: error:{s['code']} {s['meaning']}" for s in self.skipped[:5])
        self.outcome.elapsed_s = self.link.clock() - t0
        self._report_progress(force=True)
        self._journal(force=True, state=self.outcome.status, message=self.outcome.message)
        return self.outcome
