"""Measured against target: deviations, verdicts, wrong-way bumps and the crew's actions.

Per node (all in the target frame, metres): deviation d = measured - target; its normal part
d_n = d . n (n = target surface normal, positive = too high) and tangential part
|d - d_n n|; distance |d|; verdict "off" when |d| > tolerance, else "ok"; "unmeasured" when no
measurement. The uncertainty is the node's 1-sigma 3D position uncertainty from the
reconstruction combined with the registration RMS on the supports.

A bump in the wrong direction is a connected group (neighbours along members) of two or more
nodes whose normal deviations exceed the tolerance with the same sign - the failure the paper's
crew checked by eye ("all bumps that are supposed to go up actually go up").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.report import NodeRecord


@dataclass
class NodeResult:
    connection: int
    tag: int
    target: np.ndarray
    normal: np.ndarray
    measured: np.ndarray | None = None
    uncertainty: float | None = None
    views: int = 0
    reason: str = ""

    @property
    def deviation(self) -> np.ndarray | None:
        return None if self.measured is None else self.measured - self.target

    @property
    def distance(self) -> float | None:
        d = self.deviation
        return None if d is None else float(np.linalg.norm(d))

    @property
    def normal_deviation(self) -> float | None:
        d = self.deviation
        return None if d is None else float(d @ self.normal)

    @property
    def tangential_deviation(self) -> np.ndarray | None:
        d = self.deviation
        return None if d is None else d - (d @ self.normal) * self.normal

    def verdict(self, tolerance: float) -> str:
        if self.measured is None:
            return "unmeasured"
        return "off" if self.distance > tolerance else "ok"

    def record(self, tolerance: float) -> NodeRecord:
        """The report's entry for this node (:class:`egg.contracts.report.NodeRecord`)."""
        tan = self.tangential_deviation
        measured = self.measured is not None
        return NodeRecord(int(self.connection), int(self.tag), self.target, self.verdict(tolerance), self.measured,
                          self.deviation, self.distance, self.normal_deviation,
                          None if tan is None else float(np.linalg.norm(tan)), self.uncertainty, int(self.views),
                          reason="" if measured else self.reason, note=self.reason if measured else "")


def bumps(nodes: dict[int, NodeResult], neighbours: dict[int, set[int]], tolerance: float) -> list[dict]:
    """Connected groups (>= 2 nodes) of neighbours whose normal deviations pass the tolerance
    with the same sign. Each: {"nodes", "direction": "too high"|"too low", "peak", "peak_mm"}."""
    out = []
    for sign, word in ((1, "too high"), (-1, "too low")):
        members = {c for c, r in nodes.items() if r.measured is not None and sign * r.normal_deviation > tolerance}
        seen: set[int] = set()
        for start in sorted(members):
            if start in seen:
                continue
            group, stack = [], [start]
            seen.add(start)
            while stack:
                u = stack.pop()
                group.append(u)
                for v in neighbours.get(u, ()):
                    if v in members and v not in seen:
                        seen.add(v)
                        stack.append(v)
            if len(group) >= 2:
                peak = max(group, key=lambda c: abs(nodes[c].normal_deviation))
                out.append({"nodes": sorted(int(g) for g in group), "direction": word, "peak": int(peak),
                            "peak_mm": round(abs(nodes[peak].normal_deviation) * 1000, 1)})
    out.sort(key=lambda b: -b["peak_mm"])
    return out


def _sideways(node: NodeResult, nodes: dict[int, NodeResult], neighbours: dict[int, set[int]]) -> str:
    """Which way to move a node sideways, named by the neighbour it should move towards."""
    tan = node.tangential_deviation
    if tan is None or np.linalg.norm(tan) == 0:
        return ""
    fix = -tan / np.linalg.norm(tan)
    best, score = None, 0.3
    for v in neighbours.get(node.connection, ()):
        if v in nodes:
            d = nodes[v].target - node.target
            d = d - (d @ node.normal) * node.normal
            if np.linalg.norm(d) > 0:
                s = float(fix @ d / np.linalg.norm(d))
                if s > score:
                    best, score = v, s
    return f" towards node {best}" if best is not None else ""


def actions(nodes: dict[int, NodeResult], neighbours: dict[int, set[int]], tolerance: float,
            bump_groups: list[dict] | None = None) -> list[dict]:
    """The crew's list, largest deviation first: {"connection", "distance", "text"}."""
    out = []
    for c, r in nodes.items():
        if r.verdict(tolerance) != "off":
            continue
        dn = r.normal_deviation
        tan = float(np.linalg.norm(r.tangential_deviation))
        parts = []
        if abs(dn) >= tan or abs(dn) > tolerance:
            parts.append(f"{abs(dn) * 1000:.0f} mm too {'high' if dn > 0 else 'low'}, push {'down' if dn > 0 else 'up'}")
        if tan > abs(dn) or tan > tolerance:
            parts.append(f"{tan * 1000:.0f} mm off sideways, move it{_sideways(r, nodes, neighbours)}")
        out.append({"kind": "node", "connection": int(c), "distance": r.distance, "text": f"node {c}: " + "; ".join(parts)})
    out.sort(key=lambda a: -a["distance"])
    first = []
    for b in bump_groups or []:  # already largest first; a wrong-way bump is fixed before single nodes
        fix = "push down" if b["direction"] == "too high" else "push up"
        first.append({"kind": "bump", "connection": b["peak"], "distance": b["peak_mm"] / 1000,
                       "text": f"bump in the wrong direction: nodes {', '.join(map(str, b['nodes']))} are "
                               f"{b['direction']} together (up to {b['peak_mm']:.0f} mm at node {b['peak']}); "
                               f"{fix} around node {b['peak']} first"})
    return first + out
