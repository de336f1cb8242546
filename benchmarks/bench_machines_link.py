"""Benchmark: the sender's throughput against a textbook character-counting client, same run.

Run: python benchmarks/bench_machines_link.py [LINES]  (about a minute on 2 cores)

A strict stand-in controller (a separate process) acknowledges every line the moment its newline
arrives -- the planner is never the limit, so only the host's streaming loop is measured -- and
checks the protocol as the chip does: it holds at most 128 bytes (bytes beyond are dropped and
counted), answers ``?`` with a status report, ``$I``/``$$``/``$G``/``$#`` like GRBL 1.1h. It is
served over TCP (``socket://``) and over a pseudo-terminal (a serial port path). Each client runs
in a fresh process and reports the time from its first G-code byte to the last ``ok``:

- textbook: the character-counting loop of gnea/grbl's ``doc/script/stream.py`` (pyserial
  ``readline``; count bytes in flight, send when the next line fits);
- egg: :func:`machines.session.stream` (the sender of ``egg machine stream``: character counting,
  5 Hz status polls, journal, progress).

Throughput = textbook time / egg time (target >= 0.97). The job: dense engraving of short
segments (``bench_machines.fine_engrave_job``), the case where a slow host starves the planner.
"""

from __future__ import annotations

import json
import os
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RX = 128
SETTINGS = {0: 10, 1: 25, 10: 1, 11: 0.01, 20: 0, 22: 0, 30: 1000, 32: 1, 110: 6000, 111: 6000, 120: 1000,
            121: 1000, 130: 400, 131: 400, 132: 50}


# ---------------------------------------------------------------------------- the stand-in
def _replies(line: bytes) -> bytes:
    text = line.strip().decode(errors="replace")
    if text == "$I":
        return b"[VER:1.1h.20190830:]\r\n[OPT:V,15,128]\r\nok\r\n"
    if text == "$$":
        return b"".join(f"${k}={v}\r\n".encode() for k, v in SETTINGS.items()) + b"ok\r\n"
    if text == "$G":
        return b"[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]\r\nok\r\n"
    if text == "$#":
        return b"".join(f"[{n}:0.000,0.000,0.000]\r\n".encode() for n in ("G54", "G92")) + b"ok\r\n"
    return b"ok\r\n"


def serve(read, write, log):
    """The instant-ack stand-in on a byte stream; writes its counters to ``log`` (JSON) at the end."""
    write(b"\r\nGrbl 1.1h ['$' for help]\r\n")
    held, dropped, lines, peak = bytearray(), 0, 0, 0
    last = 0.0
    while True:
        data = read()
        if not data:
            break
        out = bytearray()
        for c in data:
            if c == 0x3F:
                out += b"<Idle|MPos:0.000,0.000,0.000|FS:0,0>\r\n"
                continue
            if c in (0x21, 0x7E, 0x18) or c >= 0x80:
                continue
            if len(held) >= RX - 1:
                dropped += 1  # the ring is full: the chip drops the byte
                continue
            held.append(c)
            peak = max(peak, len(held))
            if c == 10:
                lines += 1
                out += _replies(bytes(held))
                held.clear()
        if out:
            write(bytes(out))
        if time.monotonic() - last > 0.1:
            last = time.monotonic()
            Path(log).write_text(json.dumps({"dropped": dropped, "lines": lines, "peak_rx": peak}))
    Path(log).write_text(json.dumps({"dropped": dropped, "lines": lines, "peak_rx": peak}))


def standin_tcp(log):
    srv = socket.socket()
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    print(f"socket://127.0.0.1:{srv.getsockname()[1]}", flush=True)
    while True:
        conn, _ = srv.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        serve(lambda: conn.recv(65536), conn.sendall, log)
        conn.close()


def standin_planner(log):
    """The project's GRBL simulator in real time behind TCP: a line is acknowledged when it enters
    the 15-block planner, moves take their planned time, RX overflow is dropped and counted."""
    sys.path.insert(0, str(ROOT))
    from machines.grbl_sim import GrblSim
    from machines.sim_link import SimServer

    sim = GrblSim(settings={110: 6000, 111: 6000})
    with SimServer(sim, time_scale=1.0) as server:
        print(server.url, flush=True)
        while True:
            time.sleep(0.1)
            with server.lock:
                stats = {"dropped": sim.dropped, "lines": sim.lines_taken, "peak_rx": sim.max_rx, "ran_dry": sim.ran_dry}
            Path(log).write_text(json.dumps(stats))


def standin_pty(log):
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    print(os.ttyname(slave), flush=True)

    def read():
        while True:
            try:
                return os.read(master, 65536)
            except OSError:  # no client has the terminal open: wait for one
                time.sleep(0.01)

    def write(data):
        view = memoryview(data)
        while view:
            select.select([], [master], [])
            view = view[os.write(master, view):]

    serve(read, write, log)


# ---------------------------------------------------------------------------- the clients
def textbook(url, lines):
    """gnea/grbl doc/script/stream.py, its character-counting branch; returns seconds."""
    import serial

    s = serial.serial_for_url(url, 115200, timeout=1)
    s.write(b"\r\n\r\n")
    time.sleep(0.5)
    s.reset_input_buffer()
    c_line = []
    t0 = time.perf_counter()
    for line in lines:
        c_line.append(len(line) + 1)
        while sum(c_line) >= RX - 1 or s.in_waiting:
            out = s.readline().strip()
            if out.find(b"ok") >= 0 or out.find(b"error") >= 0:
                del c_line[0]
        s.write(line.encode() + b"\n")
    while c_line:
        out = s.readline().strip()
        if out.find(b"ok") >= 0 or out.find(b"error") >= 0:
            del c_line[0]
    dt = time.perf_counter() - t0
    s.close()
    return dt


def egg(url, path):
    sys.path.insert(0, str(ROOT))
    from machines import program, session
    from machines.stream import StreamOptions

    prog = program.read(path)
    link = session.connect(url, wake_s=0.5)
    res, _ = session.stream(link, prog, StreamOptions(journal=str(path) + ".journal.json"), with_estimate=False)
    link.close()
    assert res.status == "done", res.message
    return res.elapsed_s


# ---------------------------------------------------------------------------- the run
def job_file(folder: Path, n: int) -> Path:
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_machines import fine_engrave_job

    from egg.contracts import vectorjob
    from machines import gcode, presets

    job = vectorjob.from_dict(fine_engrave_job(n=n))
    text = gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"))
    path = folder / "fine.gcode"
    path.write_text(text)
    return path


def run_client(kind, url, path):
    code = ("import sys, json; sys.path.insert(0, %r); import bench_machines_link as b; "
            "from machines import program; " % str(ROOT / "benchmarks"))
    if kind == "textbook":
        code += f"lines = [l.text for l in program.read({str(path)!r}).lines] + ['G4P0']; "
        code += f"print(json.dumps(b.textbook({url!r}, lines)))"
    else:
        code += f"print(json.dumps(b.egg({url!r}, {str(path)!r})))"
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=900)
    if done.returncode != 0:
        raise SystemExit(f"{kind} client failed: {done.stderr[-500:]}")
    return float(done.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def main(n_paths: int = 40):
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="egg-bench-link-"))
    path = job_file(folder, n_paths)
    n_lines = sum(1 for l in path.read_text().splitlines() if l and not l.startswith(";"))
    print(f"egg machine link benchmark: {n_lines} lines of short-segment engraving, instant-ack stand-in, 128 B RX")
    worst = float("inf")
    for transport in ("tcp", "pty"):
        log = folder / f"standin-{transport}.json"
        proc = subprocess.Popen([sys.executable, __file__, "--standin", transport, str(log)], stdout=subprocess.PIPE,
                                text=True)
        url = proc.stdout.readline().strip()
        try:
            times = {}
            for kind in ("textbook", "egg", "textbook", "egg"):  # interleaved: the host's load hits both
                t, wall = run_client(kind, url, path)
                time.sleep(0.3)
                stats = json.loads(log.read_text())
                assert stats["dropped"] == 0 and stats["peak_rx"] <= RX - 1, stats
                times.setdefault(kind, []).append((t, wall))
        finally:
            proc.terminate()
            proc.wait(timeout=10)
        tb = min(t for t, _ in times["textbook"])
        ours = min(t for t, _ in times["egg"])
        ratio = tb / ours
        worst = min(worst, ratio)
        print(f"  {transport}: textbook {tb:6.3f} s ({n_lines / tb:8.0f} lines/s), egg {ours:6.3f} s "
              f"({n_lines / ours:8.0f} lines/s): throughput {ratio:.3f} of the textbook client; "
              f"whole command (fresh process) textbook {min(w for _, w in times['textbook']):.2f} s, "
              f"egg {min(w for _, w in times['egg']):.2f} s; dropped 0, peak RX <= {RX - 1} B")
    # the planner stand-in: both clients must keep the planner fed (it only runs dry at syncs and the end)
    log = folder / "standin-planner.json"
    proc = subprocess.Popen([sys.executable, __file__, "--standin", "planner", str(log)], stdout=subprocess.PIPE,
                            text=True)
    url = proc.stdout.readline().strip()
    try:
        dry, times = {}, {}
        for kind in ("textbook", "egg"):
            before = json.loads(log.read_text())["ran_dry"] if log.is_file() else 0
            t, _ = run_client(kind, url, path)
            time.sleep(0.3)
            stats = json.loads(log.read_text())
            assert stats["dropped"] == 0, stats
            dry[kind], times[kind] = stats["ran_dry"] - before, t
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    ratio = times["textbook"] / times["egg"]
    worst = min(worst, ratio)
    print(f"  planner stand-in (GRBL simulator in real time, same job): textbook {times['textbook']:.2f} s, planner ran dry "
          f"{dry['textbook']}x; egg {times['egg']:.2f} s, ran dry {dry['egg']}x: throughput {ratio:.3f}")
    print(f"worst throughput {worst:.3f} of the textbook client (target >= 0.97)")
    return worst


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--standin":
        {"tcp": standin_tcp, "pty": standin_pty, "planner": standin_planner}[sys.argv[2]](sys.argv[3])
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
