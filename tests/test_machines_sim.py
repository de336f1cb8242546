"""The GRBL simulator against closed forms and the firmware's documented behaviour."""

import math

import pytest

from machines import planner, protocol
from machines.grbl_sim import GrblSim, ideal_time


def _lines(sim):
    return [l for l in sim.take_output().decode().split("\r\n") if l]


def test_single_move_times_closed_form():
    a, v = 1000.0, 100.0  # mm/s^2, mm/s (F6000)
    t, _ = ideal_time(["G1X100F6000"])
    assert t == pytest.approx(100.0 / v + v / a, rel=1e-6)  # trapezoid: L/v + v/a
    t, _ = ideal_time(["G1X4F6000"])
    assert t == pytest.approx(2 * math.sqrt(4.0 / a), rel=1e-6)  # triangle: 2 sqrt(L/a)


def test_junction_speed_closed_form():
    a, d = 1000.0, 0.01
    s = math.sin(math.pi / 4)
    # straight on: unlimited; reversal: stop
    assert planner.junction_speed((1, 0, 0), (1, 0, 0), a, d) == math.inf
    assert planner.junction_speed((1, 0, 0), (-1, 0, 0), a, d) == 0.0
    v90 = planner.junction_speed((1, 0, 0), (0, 1, 0), a, d)
    # junction unit vector (-1, 1)/sqrt2 -> per-axis limited accel a*sqrt2
    assert v90 == pytest.approx(math.sqrt(a * math.sqrt(2) * d * s / (1 - s)), rel=1e-9)


def test_banner_ok_per_line_and_empty_lines():
    sim = GrblSim()
    assert _lines(sim) == ["Grbl 1.1h ['$' for help]"]
    sim.feed(b"\r\n\r\nG21\n")
    assert _lines(sim) == ["ok"] * 5


def test_naive_sender_loses_bytes():
    sim = GrblSim()
    sim.take_output()
    lines = [f"G1X{i % 50 + 1}Y{i % 7}F3000" for i in range(200)]
    sim.feed("".join(l + "\n" for l in lines).encode())  # no character counting
    sim.run_until_idle()
    replies = _lines(sim)
    assert sim.dropped > 0
    assert len([r for r in replies if r == "ok" or r.startswith("error")]) < len(lines)
    assert sim.max_rx <= 127


def test_alarm_lock_and_unlock():
    sim = GrblSim(settings={22: 1})
    assert "[MSG:'$H'|'$X' to unlock]" in _lines(sim)
    sim.feed(b"G0X10\n")
    assert _lines(sim) == ["error:9"]
    sim.feed(b"$X\n")
    assert _lines(sim) == ["[MSG:Caution: Unlocked]", "ok"]
    sim.feed(b"G0X10\n")
    sim.run_until_idle()
    assert _lines(sim) == ["ok"] and sim.position[0] == pytest.approx(10.0)
    sim2 = GrblSim()
    sim2.take_output()
    sim2.feed(b"$H\n")
    assert _lines(sim2) == ["error:5"]


def test_check_mode_moves_nothing_and_resets_on_exit():
    sim = GrblSim()
    sim.take_output()
    sim.feed(b"$C\nG1X50F100\nG1Y50\n")
    sim.run_until_idle()
    assert _lines(sim) == ["[MSG:Enabled]", "ok", "ok", "ok"]
    assert sim.position == (0.0, 0.0, 0.0) and not sim.toolpath
    sim.feed(b"$C\n")
    assert _lines(sim) == ["[MSG:Disabled]", "ok", "Grbl 1.1h ['$' for help]"]


def test_settings_write_drops_bytes_streamed_behind_it():
    sim = GrblSim()
    sim.take_output()
    sim.feed(b"$30=255\nG0X1\n")  # the controller is deaf during the EEPROM write
    assert sim.settings[30] == 255 and sim.dropped == len(b"G0X1\n")
    assert _lines(sim) == []  # the ok comes after the write
    sim.advance(0.05)
    assert _lines(sim) == ["ok"]
    sim.feed(b"G0X1\n")  # send-response: the next line after the ok arrives intact
    sim.run_until_idle()
    assert _lines(sim) == ["ok"] and sim.position[0] == 1.0


def test_feed_hold_decelerates_then_resumes():
    sim = GrblSim()
    sim.take_output()
    sim.feed(b"G1X100F6000\n")
    sim.advance(0.5)  # cruising at 100 mm/s
    x0 = sim.position[0]
    sim.feed(b"!")
    sim.advance(1.0)
    st = protocol.parse_status(sim.status_report())
    assert st.state == "Hold:0"
    assert sim.position[0] - x0 == pytest.approx(100.0 ** 2 / (2 * 1000.0), rel=1e-6)  # v^2 / 2a
    sim.feed(b"~")
    sim.run_until_idle()
    assert sim.position[0] == pytest.approx(100.0) and sim.state == "Idle"


def test_soft_reset_while_moving_is_alarm_3_and_beam_off():
    sim = GrblSim()
    sim.take_output()
    sim.feed(b"M4S0\nG1X100F3000S800\nG1Y50\n")
    sim.advance(0.5)
    assert sim.laser_on
    sim.feed(b"\x18")
    out = _lines(sim)
    assert out[-3:] == ["ALARM:3", "Grbl 1.1h ['$' for help]", "[MSG:'$H'|'$X' to unlock]"]
    assert not sim.laser_on and not sim.planner.blocks and sim.state == "Alarm"
    sim.advance(5.0)
    assert sim.position[1] == 0.0  # the buffered move did not run


def test_status_report_fields():
    sim = GrblSim(report_buffer=True)
    sim.take_output()
    sim.feed(b"G1X10F600\n?")
    st = protocol.parse_status(_lines(sim)[-1])
    assert st.state == "Run" and st.bf == (14, 128) and st.mpos == (0.0, 0.0, 0.0)
    sim.feed(b"$I\n")
    assert _lines(sim)[-1] == "error:8"  # '$' commands need an idle controller
    sim.run_until_idle()
    sim.feed(b"$I\n")
    assert protocol.parse_opt(_lines(sim)[1]) == (15, 128)
