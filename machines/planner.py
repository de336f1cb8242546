"""GRBL's look-ahead motion planner: junction deviation and trapezoidal speed profiles.

After GRBL 1.1 ``planner.c`` (Sonny Jeon, Simen Svale Skogsrud): each line is a block with a
nominal speed and an acceleration limited per axis; the speed at the junction of two blocks is
bounded by the junction deviation ``delta`` ($11): v_j^2 = a * delta * sin(theta/2) / (1 - sin(theta/2)),
theta the angle between the moves. The planner re-plans on every new block: backward from the last
block, which must stop (v = 0), then forward from the executing block's current speed, so that
every block's entry speed is reachable. Speeds in mm/s, lengths mm, accelerations mm/s^2.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

#: a block shorter than this (mm) is dropped, as GRBL drops zero-step blocks
MIN_LENGTH_MM = 1e-6


@dataclass(slots=True)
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
    limit: float = 0.0  # mm/s, the backward pass's bound on the entry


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
    a_j = accel / (max(abs(x) for x in ju) / norm) if norm > 0 else accel  # limit_by_axes along ju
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
        target = tuple(target)
        delta = [t - p for t, p in zip(target, self.position)]
        length = math.sqrt(sum(x * x for x in delta))
        if length < MIN_LENGTH_MM:
            self.position = target
            return None
        unit = tuple(x / length for x in delta)
        axis = max(abs(u) for u in unit)  # limit_by_axes: the per-axis limits along ``unit``
        rate = self.max_rate / axis
        nominal = rate if feed_mm_min is None else min(feed_mm_min / 60.0, rate)
        accel = self.accel / axis
        if self.blocks:
            prev = self.blocks[-1]
            vj = junction_speed(prev.unit, unit, min(accel, prev.accel), self.deviation)
            max_entry = min(vj, nominal, prev.nominal)
        else:
            max_entry = 0.0
        block = Block(self.position, target, length, unit, nominal, accel, max_entry, 0.0, line, beam, s,
                      feed_mm_min or nominal * 60.0)
        self.blocks.append(block)
        self.position = target
        return block

    def replan(self, v_now: float, remaining: float, appended: bool = False) -> None:
        """Entry speeds of blocks[1:], given the executing block's current speed and remaining mm:
        backward from the last block (which must be able to stop), then forward from ``v_now``.

        ``appended``: one block was appended to a queue whose plan was complete, so the backward
        pass stops at the first block whose bound did not change and the forward pass starts there
        (GRBL ``planner.c`` keeps a ``block_buffer_planned`` pointer for the same saving); every
        earlier entry is what the full pass would give again."""
        bs = self.blocks
        n = len(bs)
        if n < 2:
            return
        sqrt = math.sqrt
        nxt = 0.0
        i = n - 1
        while i >= 1:
            b = bs[i]
            reach = sqrt(nxt * nxt + 2.0 * b.accel * b.length)
            bound = b.max_entry if b.max_entry < reach else reach
            if appended and i < n - 1 and bound == b.limit:
                break
            b.limit = b.entry = nxt = bound
            i -= 1
        if i == 0:
            i = 1
            reach = sqrt(v_now * v_now + 2.0 * bs[0].accel * max(remaining, 0.0))
            if reach < bs[1].entry:
                bs[1].entry = reach
        for k in range(i, n - 1):
            b, c = bs[k], bs[k + 1]
            reach = sqrt(b.entry * b.entry + 2.0 * b.accel * b.length)
            c.entry = c.limit if c.limit < reach else reach

    def exit_speed(self) -> float:
        """Planned exit speed of the executing block (the next block's entry, or 0)."""
        return self.blocks[1].entry if len(self.blocks) > 1 else 0.0

    def clear(self, position: tuple) -> None:
        self.blocks.clear()
        self.position = tuple(position)


def timeline(steps, accel: float, max_rate: float, deviation: float, size: int = 15) -> tuple[float, list[float]]:
    """Run time (s) of ``steps`` through the planner with its queue never starved, and the
    completion time (s) of each step.

    ``steps``: (target (x, y, z) mm or None, feed mm/min or None for a rapid, sync, dwell s) per
    line: a line with ``sync`` waits until the queue has emptied (a spindle or coolant change,
    ``G4``), then ``dwell`` seconds pass. This is the same model as the simulator
    (:class:`machines.grbl_sim.GrblSim` fed with no transmission delay, ``ideal_time``): a new block
    enters when a slot frees, that is when the executing block ends, and the planner re-plans then;
    each block runs its trapezoid from its actual entry speed to the planned exit speed. Computed
    block by block instead of event by event. ``accel`` mm/s^2, ``max_rate`` mm/s, ``deviation`` mm.
    A step without a block of its own completes when the step before it does.
    """
    pl = Planner(accel=accel, max_rate=max_rate, deviation=deviation, size=size)
    blocks, owner = pl.blocks, collections.deque()
    done: list[float | None] = []
    t = v = 0.0

    def run_first() -> None:
        nonlocal t, v
        b = blocks[0]
        exit_v = blocks[1].entry if len(blocks) > 1 else 0.0
        t += profile_time(profile(b.length, v, b.nominal, exit_v, b.accel))
        v = min(exit_v, math.sqrt(v * v + 2.0 * b.accel * b.length))
        blocks.pop(0)
        done[owner.popleft()] = t
        if not blocks:
            v = 0.0
        # no re-plan here: the forward pass already made the next entry reachable from this exit,
        # so the plan after the pop is the plan before it; the next block added re-plans

    for k, (target, feed, sync, dwell) in enumerate(steps):
        done.append(None)
        if sync:
            while blocks:
                run_first()
            t += dwell
        if target is not None:
            if len(blocks) >= size:
                run_first()
            if pl.add(target, feed) is not None:
                owner.append(k)
                pl.replan(v, blocks[0].length, appended=True)
    while blocks:
        run_first()
    out, last = [], 0.0
    for d in done:
        last = last if d is None else d
        out.append(last)
    return t, out
