"""Measured against target: deviations, verdicts, wrong-way bumps and the crew's actions.

Per node (all in the target frame, metres): deviation d = measured - target; its normal part
d_n = d . n (n = target surface normal, positive = too high) and tangential part
|d - d_n n|; distance |d|. The uncertainty sigma is the node's 1-sigma 3D position uncertainty,
sqrt(trace) of the reconstruction's covariance plus the registration's covariance at the node
(:mod:`registration`). Verdict, with k = ``tol.deploy_verdict_sigmas`` and the tolerance T:
"uncertain" when sigma > ``tol.deploy_uncertain_fraction`` T (never "ok" or "off" then), "off"
when |d| - k sigma > T, "ok" when |d| + k sigma < T, else "borderline"; "unmeasured" without
a measurement. sqrt(trace) bounds the 1-sigma error of |d| in every direction, so the rule is
conservative.

The crew's instructions are in the **site frame**: the target's frame, which the registration on
the supports ties to the site: z up (plumb), x east, y north (``north_hint`` names a pair of
supports that points north). The push of an off node is -d: its vertical part ("push up 26 mm",
plumb) and its horizontal part, named by the neighbour it points towards (within 30 deg) and the
compass direction ("push 11 mm north-east, towards node 12"), larger part first.

A bump in the wrong direction is a connected group (neighbours along members) of two or more
off nodes whose normal deviations exceed the tolerance with the same sign - the failure the
paper's crew checked by eye ("all bumps that are supposed to go up actually go up"). It is one
instruction, "lift here first" (too low: the region buckled down) or "press down here first",
at its peak, instead of many small pushes; its nodes' own pushes stay in the report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.report import NodeRecord
from egg.tolerances import tol

#: the site frame: x east, y north, z up (plumb) - the target's frame
UP = np.array([0.0, 0.0, 1.0])
#: compass names of the horizontal directions, counter-clockwise from east (45 deg apart)
COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")
#: a neighbour names a horizontal push when it lies within this angle of it (cosine)
TOWARDS_COS = float(np.cos(np.radians(30)))


def classify(distance: float | None, sigma: float | None, tolerance: float) -> str:
    """The verdict of a node at ``distance`` (m) from its target, known to ``sigma`` (m, 1 sigma)."""
    if distance is None:
        return "unmeasured"
    if sigma is not None and not np.isfinite(sigma):
        return "uncertain"  # the views could not tell how well they fix the node
    sigma = 0.0 if sigma is None else sigma
    if sigma > tol.deploy_uncertain_fraction * tolerance:
        return "uncertain"
    k = tol.deploy_verdict_sigmas
    if distance - k * sigma > tolerance:
        return "off"
    if distance + k * sigma < tolerance:
        return "ok"
    return "borderline"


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

    @property
    def push(self) -> np.ndarray | None:
        """The move onto the target in the site frame (m): -deviation."""
        d = self.deviation
        return None if d is None else -d

    def verdict(self, tolerance: float) -> str:
        return classify(self.distance, self.uncertainty, tolerance)

    def record(self, tolerance: float, with_push: bool = True) -> NodeRecord:
        """The report's entry for this node (:class:`egg.contracts.report.NodeRecord`); off nodes
        carry their push (unless ``with_push`` is False)."""
        tan = self.tangential_deviation
        measured = self.measured is not None
        verdict = self.verdict(tolerance)
        return NodeRecord(int(self.connection), int(self.tag), self.target, verdict, self.measured,
                          self.deviation, self.distance, self.normal_deviation,
                          None if tan is None else float(np.linalg.norm(tan)), self.uncertainty, int(self.views),
                          reason="" if measured else self.reason, note=self.reason if measured else "",
                          push=self.push if verdict == "off" and with_push else None)


def bumps(nodes: dict[int, NodeResult], neighbours: dict[int, set[int]], tolerance: float) -> list[dict]:
    """Connected groups (>= 2 nodes) of off neighbours whose normal deviations pass the tolerance
    with the same sign. Each: {"nodes", "direction": "too high"|"too low", "peak", "peak_mm"}."""
    out = []
    for sign, word in ((1, "too high"), (-1, "too low")):
        members = {c for c, r in nodes.items()
                   if r.verdict(tolerance) == "off" and sign * r.normal_deviation > tolerance}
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


def compass(vector: np.ndarray) -> str:
    """The compass name (8 points, x east, y north) of a horizontal ``vector``."""
    angle = np.arctan2(vector[1], vector[0])
    return COMPASS[int(np.round(angle / (np.pi / 4))) % 8]


def _towards(node: NodeResult, move: np.ndarray, nodes: dict[int, NodeResult],
             neighbours: dict[int, set[int]]) -> int | None:
    """The neighbour whose horizontal direction from ``node`` is closest to ``move`` (within 30 deg)."""
    best, score = None, TOWARDS_COS
    for v in sorted(neighbours.get(node.connection, ())):
        if v in nodes:
            d = nodes[v].target - node.target
            d = d - (d @ UP) * UP
            if np.linalg.norm(d) > 0:
                s = float(move @ d / (np.linalg.norm(d) * np.linalg.norm(move)))
                if s > score:
                    best, score = v, s
    return best


def push_text(node: NodeResult, nodes: dict[int, NodeResult], neighbours: dict[int, set[int]],
              min_part: float = 0.001) -> str:
    """"push up 26 mm (plumb); push 11 mm north-east, towards node 12": the vertical and the
    horizontal part of the push in the site frame, larger first; parts under ``min_part`` (m) left out."""
    p = node.push
    up = float(p @ UP)
    hor = p - up * UP
    h = float(np.linalg.norm(hor))
    parts = []
    if abs(up) >= min_part:
        parts.append((abs(up), f"push {'up' if up > 0 else 'down'} {abs(up) * 1000:.0f} mm (plumb)"))
    if h >= min_part:
        near = _towards(node, hor, nodes, neighbours)
        parts.append((h, f"push {h * 1000:.0f} mm {compass(hor)}" + (f", towards node {near}" if near is not None else "")))
    parts.sort(key=lambda x: -x[0])
    return "; ".join(t for _, t in parts)


def actions(nodes: dict[int, NodeResult], neighbours: dict[int, set[int]], tolerance: float,
            bump_groups: list[dict] | None = None) -> list[dict]:
    """The crew's list: wrong-way bumps first ("lift here first"), then the other off nodes,
    largest deviation first: {"kind", "connection", "distance" (m), "push" (3,) m, "text"}."""
    in_bump = {c for b in bump_groups or [] for c in b["nodes"]}
    out = []
    for c, r in nodes.items():
        if r.verdict(tolerance) != "off" or c in in_bump:
            continue
        out.append({"kind": "node", "connection": int(c), "distance": r.distance, "push": r.push.tolist(),
                    "text": f"node {c}: {push_text(r, nodes, neighbours)}"})
    out.sort(key=lambda a: -a["distance"])
    first = []
    for b in bump_groups or []:  # already largest first; a wrong-way bump is fixed before single nodes
        peak = nodes[b["peak"]]
        low = b["direction"] == "too low"
        how = "buckled down instead of up: lift here first" if low else "bulged up the wrong way: press down here first"
        first.append({"kind": "bump", "connection": b["peak"], "distance": peak.distance, "push": peak.push.tolist(),
                      "nodes": b["nodes"],
                      "text": f"region of nodes {', '.join(map(str, b['nodes']))} {how}, at node {b['peak']} "
                              f"({push_text(peak, nodes, neighbours)}), then check again"})
    return first + out
