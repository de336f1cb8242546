"""GRBL 1.1 ``$`` system commands for the simulator (gnea/grbl ``system.c``, "Grbl v1.1 Commands").

``$$`` settings, ``$I`` build info with ``[OPT:...]``, ``$G`` parser state, ``$#``, ``$N``, ``$C``
check mode (leaving it resets), ``$X`` unlock, ``$H`` homing (2 s), ``$n=value`` EEPROM writes
(the firmware answers after the write and drops serial input meanwhile).
"""

from __future__ import annotations

import re

_SETTING = re.compile(r"^\$(\d+)=([-+]?(?:\d+\.?\d*|\.\d+))$")
EEPROM_WRITE_S = 0.025
WAIT = object()


def system_command(sim, line: str):
    """Run one ``$`` line on ``sim``; returns 0 (ok), an error code, or WAIT (not finished yet)."""
    from .grbl_sim import VERSION

    if sim.busy_until is not None:  # this very line ($H or $n=) is still running
        r = sim.wait_busy()
        if r == 0 and line == "$H":
            sim.planner.clear((0.0, 0.0, 0.0))
            sim.locked, sim.alarm = False, 0
        return r
    idle = not sim.busy() or (sim.check and not sim.planner.blocks)
    if line == "$":
        sim.say("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]")
        return 0
    if line == "$G":
        m = sim.modal
        sim.say(f"[GC:G{m.motion} G54 G17 G{m.units} G{m.distance} G94 M{m.spindle} M{m.coolant} T0 F{m.feed:g} S{m.s:g}]")
        return 0
    if line == "$X":
        if sim.locked:
            sim.locked, sim.alarm = False, 0
            sim.say("[MSG:Caution: Unlocked]")
        return 0
    if not idle:
        return 8
    if line == "$$":
        for k, v in sim.settings.items():
            v = float(v)
            sim.say(f"${k}={int(v)}" if v.is_integer() else f"${k}={v:.3f}")
        return 0
    if line == "$I":
        sim.say(f"[VER:{VERSION}.20190830:]")
        sim.say(f"[OPT:V,{sim.planner_blocks},{sim.rx_size}]")
        return 0
    if line == "$#":
        for name in ("G54", "G55", "G56", "G57", "G58", "G59", "G28", "G30", "G92"):
            sim.say(f"[{name}:0.000,0.000,0.000]")
        return 0
    if line == "$N":
        sim.say("$N0=")
        sim.say("$N1=")
        return 0
    if line == "$C":
        if sim.check:
            sim.say("[MSG:Disabled]")
            sim.reset_after_ok = True
        else:
            if sim.locked:
                return 9
            sim.check = True
            sim.check_position = sim.planner.position
            sim.say("[MSG:Enabled]")
        return 0
    if line == "$H":
        if not sim.settings[22]:
            return 5
        sim.busy_until = sim.t + 2.0
        return WAIT
    m = _SETTING.match(line)
    if m:
        key, value = int(m.group(1)), float(m.group(2))
        if key not in sim.settings:
            return 3
        if value < 0:
            return 4
        sim.settings[key] = value
        sim.apply_kinematics()
        sim.eeprom_until = sim.busy_until = sim.t + EEPROM_WRITE_S  # ok comes after the write
        return WAIT
    return 3

