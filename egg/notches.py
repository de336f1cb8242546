"""Notches: slots where a member's partial lengths differ between plane and surface.

At an inner connection a lamella slides from where its hole is when the grid is flat (the planar
position) to where the connection sits on the surface (TOG 2020, Section 4.5; SCF 2020, Section
3.3). Boundary members satisfy condition (ii) and carry no notch.
"""

from __future__ import annotations

from dataclasses import dataclass

from .connections import Connection
from .members import Member


@dataclass
class Notch:
    """Slot on lamella ``member`` at ``connection``, from the planar arc length ``start`` to the
    surface arc length ``end`` (m, from the member's start)."""

    connection: int
    member: int
    start: float
    end: float

    @property
    def travel(self) -> float:
        return abs(self.end - self.start)


def notches(connections: list[Connection], members: dict[int, Member], tolerance: float) -> list[Notch]:
    """One notch per inner connection and inner member whose sliding exceeds ``tolerance`` (m)."""
    found = []
    for c in connections:
        if c.boundary:
            continue
        for k, mid in enumerate((c.g, c.h)):
            if members[mid].boundary:
                continue
            if abs(c.s[k] - c.s_plane[k]) > tolerance:
                found.append(Notch(c.id, mid, float(c.s_plane[k]), float(c.s[k])))
    return found
