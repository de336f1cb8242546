"""The feasibility report of a patch (``egg.check/1``), as ``egg check --json`` writes it
(docs/layout.md).

Lengths in metres, angles in radians, curvature in 1/m^2. ``criterion`` is the diagonal
criterion (e - e_bar)(f - f_bar) sampled over alpha (SCF 2020, Section 3.2; ``value`` in m^2, 0
where the planar quad does not exist); ``coverage`` tells where no shortest geodesic between
opposite sides passes (SCF 2020, Section 3.1). :func:`read` checks the whole document and
reports every problem in one line; :func:`write` writes it atomically.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import write_json
from .audit import Audit
from .design import SurfaceRecord
from .document import TOOLKIT, FileRef, load

SCHEMA = "egg.check/1"
FIX = "regenerate it with `egg check --json`"
REQUIRED = ("schema", "feasible", "problem", "side_lengths", "corner_angles", "diagonals", "alpha_domain",
            "criterion", "k_max", "k_max_at", "injectivity_bound", "coverage", "warnings")


@dataclass(frozen=True)
class Region:
    """A connected region no shortest geodesic of ``family`` crosses: ``vertices`` (count),
    ``area`` (m^2), ``worst`` (3,) m the point of largest ``gap`` (m, d(A,x) + d(x,B) - d(A,B));
    ``family`` None in reports written before it was recorded."""

    vertices: int
    area: float
    worst: tuple[float, float, float]
    gap: float
    family: int | None = None

    def to_dict(self) -> dict:
        return {"vertices": self.vertices, "area": self.area, "worst": list(self.worst), "gap": self.gap,
                "family": self.family}


@dataclass(frozen=True)
class DoublePath:
    """Boundary points of ``family`` at arc lengths ``u1``, ``u2`` (m) joined by two near-equal
    shortest geodesics."""

    family: int
    u1: float
    u2: float

    def to_dict(self) -> dict:
        return {"family": self.family, "u1": self.u1, "u2": self.u2}


@dataclass(frozen=True)
class Coverage:
    """``uncovered_share`` of the patch area (0..1) that the members of either family leave,
    ``family_shares`` what each family leaves alone (None in older reports), the gap
    ``threshold`` (m), the uncovered ``regions`` and the ``double_paths``."""

    uncovered_share: float
    threshold: float
    regions: tuple[Region, ...] = ()
    double_paths: tuple[DoublePath, ...] = ()
    family_shares: tuple[float, float] | None = None

    def to_dict(self) -> dict:
        return {"uncovered_share": self.uncovered_share, "threshold": self.threshold,
                "family_shares": None if self.family_shares is None else [float(x) for x in self.family_shares],
                "regions": [r.to_dict() for r in self.regions],
                "double_paths": [d.to_dict() for d in self.double_paths]}


@dataclass(frozen=True)
class Criterion:
    """The diagonal criterion over ``alpha`` (n,) rad: ``value`` (n,) m^2 (0 where no planar quad
    exists) and ``feasible`` (n,) bool (every condition on alpha holds)."""

    alpha: np.ndarray
    value: np.ndarray
    feasible: np.ndarray

    def to_dict(self) -> dict:
        return {"alpha": self.alpha.tolist(), "value": self.value.tolist(), "feasible": self.feasible.tolist()}


@dataclass(frozen=True)
class Check:
    """An ``egg.check/1`` report. ``feasible`` and the ``problem`` (one sentence, or None);
    ``side_lengths`` (4,) m of the geodesic sides; ``corner_angles`` (4,) rad on the surface;
    ``diagonals`` (e, f) m; ``alpha_domain`` (lo, hi) rad or None, the widest feasible interval;
    ``alpha_intervals`` every feasible interval (rad, increasing; ``egg layout`` accepts an alpha
    in any of them); ``k_max`` 1/m^2 at
    ``k_max_at`` (3,) m; ``injectivity_bound`` pi/sqrt(K_max) m (inf on a surface with no
    positive curvature); ``surface`` and ``corners`` (4, 3) m say which patch was checked."""

    feasible: bool
    problem: str | None
    side_lengths: np.ndarray
    corner_angles: np.ndarray
    diagonals: tuple[float, float]
    alpha_domain: tuple[float, float] | None
    criterion: Criterion
    k_max: float
    k_max_at: tuple[float, float, float]
    injectivity_bound: float
    coverage: Coverage
    warnings: tuple[str, ...] = ()
    surface: SurfaceRecord | None = None
    corners: np.ndarray | None = None
    toolkit: str = TOOLKIT
    extra: dict = field(default_factory=dict)
    #: where it was read from (None for a report made in memory)
    source: FileRef | None = None
    alpha_intervals: tuple[tuple[float, float], ...] = ()

    def to_dict(self) -> dict:
        doc = {
            "schema": SCHEMA, "toolkit": self.toolkit, "units": "m",
            "feasible": self.feasible, "problem": self.problem,
            "side_lengths": np.asarray(self.side_lengths, float).tolist(),
            "corner_angles": np.asarray(self.corner_angles, float).tolist(),
            "diagonals": [float(x) for x in self.diagonals],
            "alpha_domain": None if self.alpha_domain is None else [float(x) for x in self.alpha_domain],
            "alpha_intervals": [[float(x), float(y)] for x, y in self.alpha_intervals],
            "criterion": self.criterion.to_dict(),
            "k_max": float(self.k_max), "k_max_at": [float(x) for x in self.k_max_at],
            "injectivity_bound": float(self.injectivity_bound),
            "coverage": self.coverage.to_dict(),
            "warnings": list(self.warnings),
            "surface": None if self.surface is None else self.surface.to_dict(),
            "corners": None if self.corners is None else np.round(np.asarray(self.corners, float), 9).tolist(),
        }
        return {**doc, **self.extra}


def read(path: str | Path) -> Check:
    """Read and check an ``egg.check/1`` report; every problem is reported at once in one line."""
    doc, ref = load(path, SCHEMA, FIX)
    return from_dict(doc, str(path), ref)


def write(path: str | Path, check: Check) -> Path:
    """Write ``check`` atomically to ``path``."""
    return write_json(path, check.to_dict())


def from_dict(doc: dict, where: str = "check.json", source: FileRef | None = None) -> Check:
    """Check a report dict (as JSON gives it) and make a :class:`Check`."""
    a = Audit(where, FIX)
    a.require_fields(doc, REQUIRED)
    domain = doc["alpha_domain"]
    if domain is not None:
        lo_hi = a.array(domain, (2,), "alpha_domain")
        domain = (float(lo_hi[0]), float(lo_hi[1]))
    default = [] if domain is None else [list(domain)]
    intervals = tuple((float(x), float(y)) for x, y in a.array(doc.get("alpha_intervals", default), (-1, 2),
                                                                 "alpha_intervals")) \
        if doc.get("alpha_intervals", default) else ()
    crit = a.mapping(doc["criterion"], "criterion")
    alphas = a.array(crit.get("alpha", []), (-1,), "criterion.alpha")
    values = a.array(crit.get("value", []), (-1,), "criterion.value")
    feasible = a.listing(crit.get("feasible", []), "criterion.feasible")
    a.require(len(alphas) == len(values) == len(feasible),
              "criterion.alpha, value and feasible must have the same length")
    cov = a.mapping(doc["coverage"], "coverage")
    coverage = Coverage(
        a.number(cov.get("uncovered_share"), "coverage.uncovered_share", nonnegative=True),
        a.number(cov.get("threshold"), "coverage.threshold", nonnegative=True),
        tuple(region_from_dict(r, f"coverage.regions[{i}]", a)
              for i, r in enumerate(a.listing(cov.get("regions", []), "coverage.regions"))),
        tuple(double_path_from_dict(d, f"coverage.double_paths[{i}]", a)
              for i, d in enumerate(a.listing(cov.get("double_paths", []), "coverage.double_paths"))),
        None if cov.get("family_shares") is None else
        tuple(float(x) for x in a.array(cov["family_shares"], (2,), "coverage.family_shares")))
    diag = a.array(doc["diagonals"], (2,), "diagonals")
    bound = doc["injectivity_bound"]
    surface = doc.get("surface")
    corners = doc.get("corners")
    out = Check(
        feasible=a.flag(doc["feasible"], "feasible"),
        problem=None if doc["problem"] is None else a.text(doc["problem"], "problem"),
        side_lengths=a.array(doc["side_lengths"], (4,), "side_lengths"),
        corner_angles=a.array(doc["corner_angles"], (4,), "corner_angles"),
        diagonals=(float(diag[0]), float(diag[-1])),
        alpha_domain=domain,
        criterion=Criterion(alphas, values, np.array([bool(x) for x in feasible])),
        k_max=a.number(doc["k_max"], "k_max"),
        k_max_at=tuple(a.array(doc["k_max_at"], (3,), "k_max_at")),
        injectivity_bound=float(bound) if bound == float("inf") else a.number(bound, "injectivity_bound"),
        coverage=coverage,
        warnings=tuple(str(w) for w in a.listing(doc["warnings"], "warnings")),
        surface=None if surface is None else SurfaceRecord.from_dict(surface, a),
        corners=None if corners is None else a.array(corners, (4, 3), "corners"),
        toolkit=str(doc.get("toolkit", "")),
        extra={k: v for k, v in doc.items()
               if k not in REQUIRED + ("toolkit", "units", "surface", "corners", "alpha_intervals")},
        source=source, alpha_intervals=intervals)
    a.require(out.feasible == (out.problem is None), "feasible must be true exactly when problem is null")
    a.raise_if_any()
    return out


def region_from_dict(value, name: str, a: Audit) -> Region:
    """A :class:`Region` from its JSON object (problems go to ``a``)."""
    r = a.mapping(value, name)
    return Region(a.integer(r.get("vertices"), f"{name}.vertices"), a.number(r.get("area"), f"{name}.area"),
                  tuple(a.array(r.get("worst"), (3,), f"{name}.worst")), a.number(r.get("gap"), f"{name}.gap"),
                  None if r.get("family") is None else a.integer(r.get("family"), f"{name}.family"))


def double_path_from_dict(value, name: str, a: Audit) -> DoublePath:
    """A :class:`DoublePath` from its JSON object (problems go to ``a``)."""
    d = a.mapping(value, name)
    return DoublePath(a.integer(d.get("family"), f"{name}.family"), a.number(d.get("u1"), f"{name}.u1"),
                      a.number(d.get("u2"), f"{name}.u2"))
