"""GRBL's look-ahead motion planner: junction deviation and trapezoidal speed profiles.

After GRBL 1.1 ``planner.c`` (Sonny Jeon, Simen Svale Skogsrud): each line is a block with a
nominal speed and an acceleration limited per axis; the speed at the junction of two blocks is
bounded by the junction deviation ``delta`` ($11): v_j^2 = a * delta * sin(theta/2) / (1 - sin(theta/2)),
theta the angle between the moves. The planner re-plans on every new block: backward from the last
block, which must stop (v = 0), then forward from the executing block's current speed, so that
every block's entry speed is reachable. Speeds in mm/s, lengths mm, accelerations mm/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: a block shorter than this (mm) is dropped, as GRBL drops zero-step blocks
MIN_LENGTH_MM = 1e-6


@dataclass
class Block:
    """One planned straight move from ``start`` to ``target`` (mm)."""

    start: tuple
    target: tuple
    length: float
    unit: tuple
    nominal: float  # mm/s
    accel: float  # mm/s^2
    max_entry: float  # mm/s
    entry: float = 0.0  # mm/s, planned
    line: int = 0  # sim line number that made it
    beam: bool = False
    s: float = 0.0
    feed_mm_min: float = 0.0


def limit_by_axes(limit: float, unit: tuple) -> float:
    """GRBL ``limit_value_by_axis_maximum``: the largest value along ``unit`` within the per-axis ``limit``."""
    m = max(abs(u) for u in unit)
    return limit / m if m > 0 else limit


def junction_speed(prev_unit: tuple, unit: tuple, accel: float, deviation_mm: float) -> float:
    """Maximum speed (mm/s) through the corner between two unit moves (GRBL 1.1 junction deviation)."""
    cos_theta = -sum(a * b for a, b in zip(prev_unit, unit))
    if cos_theta > 0.999999:  # a full reversal: stop
        return 0.0
    if cos_theta < -0.999999:  # straight on
        return math.inf
    ju = [b - a for a, b in zip(prev_unit, unit)]
    norm = math.sqrt(sum(x * x for x in ju))
    a_j = limit_by_axes(accel, tuple(x / norm for x in ju)) if norm > 0 else accel
    sin_half = math.sqrt(0.5 * (1.0 - cos_theta))
    return math.sqrt(max(0.0, a_j * deviation_mm * sin_half / (1.0 - sin_half)))


def profile(d: float, v0: float, v_nom: float, v1: float, a: float) -> list[tuple[float, float, float]]:
    """Trapezoid (or triangle) over distance ``d`` from speed ``v0`` to ``v1``: [(duration s, v_start, accel)]."""
    if d <= 0.0:
        return []
    v1 = min(v1, math.sqrt(v0 * v0 + 2.0 * a * d))
    if v0 * v0 - v1 * v1 >= 2.0 * a * d:  # must brake the whole way (possibly harder than a)
        a_b = (v0 * v0 - v1 * v1) / (2.0 * d)
        return [((v0 - v1) / a_b if a_b > 0 else d / max(v0, 1e-12), v0, -a_b)]
    vp = min(max(v_nom, v0, v1), math.sqrt((2.0 * a * d + v0 * v0 + v1 * v1) / 2.0))
    vp = max(vp, v0, v1)
    d_acc = (vp * vp - v0 * v0) / (2.0 * a)
    d_dec = (vp * vp - v1 * v1) / (2.0 * a)
    d_cru = max(0.0, d - d_acc - d_dec)
    out = []
    if vp > v0:
        out.append(((vp - v0) / a, v0, a))
    if d_cru > 0:
        out.append((d_cru / vp, vp, 0.0))
    if vp > v1:
        out.append(((vp - v1) / a, vp, -a))
    return out


def profile_time(phases) -> float:
    return sum(p[0] for p in phases)


def walk(phases, dt: float) -> tuple[float, float, float]:
    """Advance ``dt`` seconds along ``phases``: (distance mm, speed mm/s, time used s)."""
    s = used = 0.0
    v = phases[0][1] if phases else 0.0
    for dur, v_start, acc in phases:
        take = min(dur, dt - used)
        s += v_start * take + 0.5 * acc * take * take
        v = v_start + acc * take
        used += take
        if used >= dt:
            break
    return s, max(v, 0.0), used


@dataclass
class Planner:
    """The planner queue: ``blocks[0]`` is executing. Kinematics from the controller's settings."""

    accel: float = 1000.0  # mm/s^2 per axis ($120/$121)
    max_rate: float = 100.0  # mm/s per axis ($110/$111 / 60)
    deviation: float = 0.01  # mm ($11)
    size: int = 15
    blocks: list = field(default_factory=list)
    position: tuple = (0.0, 0.0, 0.0)  # end of the last planned block

    @property
    def full(self) -> bool:
        return len(self.blocks) >= self.size

    def add(self, target: tuple, feed_mm_min: float | None, line: int = 0, beam: bool = False, s: float = 0.0) -> Block | None:
        """Queue a move to ``target``; ``feed_mm_min`` None means rapid (G0). Zero-length moves are dropped."""
        delta = [t - p for t, p in zip(target, self.position)]
        length = math.sqrt(sum(x * x for x in delta))
        if length < MIN_LENGTH_MM:
            self.position = tuple(target)
            return None
        unit = tuple(x / length for x in delta)
        rate = limit_by_axes(self.max_rate, unit)
        nominal = rate if feed_mm_min is None else min(feed_mm_min / 60.0, rate)
        accel = limit_by_axes(self.accel, unit)
        if self.blocks:
            prev = self.blocks[-1]
            vj = junction_speed(prev.unit, unit, min(accel, prev.accel), self.deviation)
            max_entry = min(vj, nominal, prev.nominal)
        else:
            max_entry = 0.0
        block = Block(self.position, tuple(target), length, unit, nominal, accel, max_entry, line=line, beam=beam,
                      s=s, feed_mm_min=(feed_mm_min or nominal * 60.0))
        self.blocks.append(block)
        self.position = tuple(target)
        return block

    def replan(self, v_now: float, remaining: float) -> None:
        """Entry speeds of blocks[1:], given the executing block's current speed and remaining mm."""
        bs = self.blocks
        if len(bs) < 2:
            return
        nxt = 0.0
        for b in reversed(bs[1:]):
            b.entry = min(b.max_entry, math.sqrt(nxt * nxt + 2.0 * b.accel * b.length))
            nxt = b.entry
        reach = math.sqrt(v_now * v_now + 2.0 * bs[0].accel * max(remaining, 0.0))
        bs[1].entry = min(bs[1].entry, reach)
        for i in range(1, len(bs) - 1):
            reach = math.sqrt(bs[i].entry ** 2 + 2.0 * bs[i].accel * bs[i].length)
            bs[i + 1].entry = min(bs[i + 1].entry, reach)

    def exit_speed(self) -> float:
        """Planned exit speed of the executing block (the next block's entry, or 0)."""
        return self.blocks[1].entry if len(self.blocks) > 1 else 0.0

    def clear(self, position: tuple) -> None:
        self.blocks.clear()
        self.position = tuple(position)
