"""The simulator behind a serial link: a pyserial-compatible object in simulated time, or a TCP socket.

:class:`SimSerial` is what tests hand to the sender instead of ``serial.serial_for_url(...)``: its
``read`` waits in *simulated* time (the controller's clock runs while the host waits), so a test of
a ten-minute job takes well under a second and is deterministic. Bytes written travel over a
modelled wire at ``baud`` (10 bits per byte), and replies reach the host ``reply_latency_s`` later (USB-serial
adapters add 1-16 ms), so the host's streaming strategy shows in the throughput. ``clock()`` is the simulated time the sender should use for its 5 Hz status polling.

:class:`SimServer` serves the same simulator on ``socket://127.0.0.1:PORT`` (real time, optionally
sped up by ``time_scale``) so ``egg machine stream --port socket://...`` runs end to end.
"""

from __future__ import annotations

import collections
import math
import select
import socket
import threading
import time

import serial

from .grbl_sim import GrblSim


class SimSerial:
    """A pyserial-like port wired to a :class:`GrblSim`, in simulated time."""

    def __init__(self, sim: GrblSim | None = None, baud: int | None = 115200, timeout: float | None = 0.05,
                 reply_latency_s: float = 0.002):
        self.sim = sim or GrblSim()
        self.baud = baud
        self.latency = reply_latency_s
        self._outbox = collections.deque()  # (time visible to the host, bytes)
        self.timeout = timeout
        self.write_timeout = None
        self._wire = collections.deque()  # (arrival time, bytes)
        self._wire_free = 0.0
        self._inbox = bytearray()
        self.is_open = True
        self.port = "sim://"
        self.written = bytearray()

    # pyserial API ----------------------------------------------------------
    def clock(self) -> float:
        return self.sim.t

    def _check(self) -> None:
        if not self.is_open:
            raise serial.PortNotOpenError()
        if self.sim.disconnected:
            raise serial.SerialException("device reports readiness to read but returned no data (device disconnected?)")

    def write(self, data: bytes) -> int:
        self._check()
        data = bytes(data)
        self.written += data
        if self.baud:
            start = max(self.sim.t, self._wire_free)
            # deliver byte groups as they arrive, so the controller drains the buffer meanwhile
            step = 16
            for i in range(0, len(data), step):
                chunk = data[i:i + step]
                start += len(chunk) * 10.0 / self.baud
                self._wire.append((start, chunk))
            self._wire_free = start
        else:
            self.sim.feed(data)
        self._pull()
        return len(data)

    def _deliver(self) -> None:
        while self._wire and self._wire[0][0] <= self.sim.t + 1e-12:
            self.sim.feed(self._wire.popleft()[1])

    def _pull(self) -> None:
        self._deliver()
        out = self.sim.take_output()
        if out:
            self._outbox.append((self.sim.t + self.latency, out))
        while self._outbox and self._outbox[0][0] <= self.sim.t + 1e-12:
            self._inbox += self._outbox.popleft()[1]

    def _run(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass, stopping early when a reply reaches the host."""
        end = self.sim.t + seconds
        while self.sim.t < end - 1e-12 and not self._inbox:
            nxt = min(self._wire[0][0] if self._wire else math.inf, self._outbox[0][0] if self._outbox else math.inf)
            self.sim.advance(max(0.0, min(end, nxt) - self.sim.t), until_output=True)
            self._pull()
            if self.sim.disconnected:
                break

    @property
    def in_waiting(self) -> int:
        self._check()
        self._pull()
        return len(self._inbox)

    def read(self, size: int = 1) -> bytes:
        self._check()
        self._pull()
        if not self._inbox:
            self._run(self.timeout if self.timeout is not None else 3600.0)
            self._check()
        data = bytes(self._inbox[:size])
        del self._inbox[:size]
        return data

    def readline(self) -> bytes:
        out = bytearray()
        while not out.endswith(b"\n"):
            c = self.read(1)
            if not c:
                break
            out += c
        return bytes(out)

    def reset_input_buffer(self) -> None:
        self._pull()
        self._inbox.clear()
        self._outbox.clear()

    def reset_output_buffer(self) -> None:
        self._wire.clear()

    def flush(self) -> None:
        if self._wire:
            self._run(max(0.0, self._wire[-1][0] - self.sim.t))

    def close(self) -> None:
        self.is_open = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SimServer:
    """Serve a :class:`GrblSim` on a local TCP port, one client at a time, in (scaled) real time.

    ``time_scale`` > 1 runs the machine faster than real time. A ``disconnect`` fault closes the
    client's socket. Use as a context manager or call :meth:`start` / :meth:`stop`.
    """

    def __init__(self, sim: GrblSim | None = None, port: int = 0, time_scale: float = 1.0, host: str = "127.0.0.1"):
        self.sim = sim or GrblSim()
        self.time_scale = time_scale
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, port))
        self._sock.listen(1)
        self.host, self.port = self._sock.getsockname()
        self.url = f"socket://{self.host}:{self.port}"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="grbl-sim-server", daemon=True)
        self.lock = threading.Lock()
        self.clients = 0

    def start(self) -> "SimServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._sock.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._sock], [], [], 0.05)
            if not ready:
                continue
            conn, _ = self._sock.accept()
            self.clients += 1
            with self.lock:
                self.sim.disconnected = False
            try:
                self._client(conn)
            finally:
                conn.close()

    def _client(self, conn: socket.socket) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        last = time.monotonic()
        while not self._stop.is_set():
            ready, _, _ = select.select([conn], [], [], 0.002)
            now = time.monotonic()
            with self.lock:
                self.sim.advance((now - last) * self.time_scale)
                last = now
                if ready:
                    try:
                        data = conn.recv(4096)
                    except OSError:
                        return
                    if not data:
                        return
                    self.sim.feed(data)
                out = self.sim.take_output()
                gone = self.sim.disconnected
            if out:
                try:
                    conn.sendall(out)
                except OSError:
                    return
            if gone:
                return


def serve(port: int = 0, faults=(), buffer_report: bool = False, time_scale: float = 1.0,
          duration_s: float | None = None, ready=None) -> None:
    """``egg machine simulate --serve``: serve a fresh simulator on ``socket://127.0.0.1:port`` for
    ``duration_s`` seconds (None: until Ctrl-C); ``ready(url)`` is called once it listens."""
    server = SimServer(GrblSim(faults=faults, report_buffer=buffer_report or None), port=port,
                       time_scale=time_scale).start()
    if ready is not None:
        ready(server.url)
    try:
        end = time.monotonic() + (duration_s if duration_s else math.inf)
        while time.monotonic() < end:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
