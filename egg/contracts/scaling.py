"""scaling.json (``egg.scaling/1``): the scaling study of ``egg scale`` (SCF 2020, Section 5,
Figures 7 and 9), one row per (material, scale factor, gravity) simulation and a summary per
material (docs/sim.md).

SI units: deviations in metres, stresses and moduli in pascals, density in kg/m^3, specific
modulus in m^2/s^2, times in seconds. A failed case has NaN figures, written as null.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, FileRef, load
from .sim import json_float, optional_number

SCHEMA = "egg.scaling/1"
FIX = "re-run `egg scale` on the design"
#: the columns of scaling.csv, in order (the fields of :class:`Case`)
COLUMNS = ("material", "scale", "gravity", "converged", "iterations", "nrmse", "mean", "max", "sigma_max",
           "breaking", "status", "seconds", "support_gap", "lost_support")


@dataclass(frozen=True)
class Case:
    """One simulation of the study: ``material`` id, ``scale`` factor f, with or without
    ``gravity``; ``converged``; Newton ``iterations``; deviation ``nrmse``, ``mean``, ``max`` in m;
    ``sigma_max`` the peak bending stress in Pa; ``breaking`` how many lamellas exceed their
    strength; ``status`` in words; ``seconds`` of wall time; ``support_gap`` m the largest
    distance of a supported point from its support, ``lost_support`` whether it exceeds one
    lamella thickness (a lost support contact, see :attr:`egg.contracts.sim.Sim.support_gap`)."""

    material: str
    scale: float
    gravity: bool
    converged: bool
    iterations: int
    nrmse: float
    mean: float
    max: float
    sigma_max: float
    breaking: int
    status: str
    seconds: float
    support_gap: float = float("nan")
    lost_support: bool = False

    @property
    def failed(self) -> bool:
        """Not converged, or no result at all (an error in the case)."""
        return not self.converged

    def to_dict(self) -> dict:
        return {k: json_float(getattr(self, k)) if isinstance(getattr(self, k), float) else getattr(self, k)
                for k in COLUMNS}


@dataclass(frozen=True)
class MaterialSummary:
    """A material in the study: ``E`` and ``bending_strength`` Pa, ``density`` kg/m^3,
    ``specific_modulus`` E / rho m^2/s^2; ``collapse_factor`` the first factor whose gravity run
    converged to a collapsed state: its NRMSE above ``collapse_ratio`` times the run without
    gravity, or a lost support contact (None: no collapse in the factors studied);
    ``unconverged`` the factors whose gravity run did not converge (no verdict on the structure:
    the solver failed, see the cases' status); NRMSE (m) per factor with and without gravity,
    and at the comparison factor (None when that run failed)."""

    material: str
    E: float
    density: float
    specific_modulus: float
    bending_strength: float
    collapse_factor: float | None
    nrmse_gravity: dict[float, float]
    nrmse_no_gravity: dict[float, float]
    nrmse_at_compare: float | None
    unconverged: tuple[float, ...] = ()

    def gravity_change(self, f: float) -> float | None:
        """NRMSE with gravity over NRMSE without at factor f, minus 1: the relative change
        self-weight makes to the deviation (negative where it pulls the grid nearer the design;
        None when either is missing or not finite, or the gravity run did not converge)."""
        if f in self.unconverged:
            return None
        g, ng = self.nrmse_gravity.get(f), self.nrmse_no_gravity.get(f)
        ok = g is not None and ng is not None and math.isfinite(g) and math.isfinite(ng) and ng > 0
        return g / ng - 1.0 if ok else None


@dataclass(frozen=True)
class Scaling:
    """An ``egg.scaling/1`` document: the ``design`` studied (path + sha256, None in memory), the
    ``factors``, every ``cases`` row, the ``materials`` summaries, the ``collapse_ratio``, the
    factor ``compare_at`` at which materials are ranked (``ranking``, best first: the smallest
    change self-weight makes to the deviation, ``abs`` of :meth:`MaterialSummary.gravity_change`),
    and ``pictures`` name -> file name in the study folder."""

    design: FileRef | None
    factors: tuple[float, ...]
    cases: tuple[Case, ...]
    materials: tuple[MaterialSummary, ...]
    collapse_ratio: float
    compare_at: float
    ranking: tuple[str, ...]
    pictures: dict[str, str] = field(default_factory=dict)
    toolkit: str = TOOLKIT
    #: where it was read from (None for a document made in memory)
    source: FileRef | None = None

    @property
    def failed(self) -> tuple[Case, ...]:
        """The cases that did not converge (or failed outright)."""
        return tuple(c for c in self.cases if c.failed)

    def material(self, material_id: str) -> MaterialSummary:
        return next(m for m in self.materials if m.material == material_id)

    def with_pictures(self, pictures: dict[str, str]) -> "Scaling":
        return replace(self, pictures=dict(pictures))

    def summary_dict(self) -> dict:
        """The ``summary`` object of the document."""
        key = f"nrmse_at_{self.compare_at:g}"
        return {
            "materials": {m.material: {
                "E": m.E, "density": m.density, "specific_modulus": m.specific_modulus,
                "bending_strength": m.bending_strength, "collapse_factor": m.collapse_factor,
                "unconverged_factors": list(m.unconverged),
                "nrmse_gravity": {f"{f:g}": json_float(v) for f, v in m.nrmse_gravity.items()},
                "nrmse_no_gravity": {f"{f:g}": json_float(v) for f, v in m.nrmse_no_gravity.items()},
                "nrmse_at_compare": json_float(m.nrmse_at_compare), key: json_float(m.nrmse_at_compare),
            } for m in self.materials},
            "collapse_ratio": self.collapse_ratio, "compare_at": self.compare_at,
            "ranking_at_compare": list(self.ranking),
        }

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "toolkit": self.toolkit,
                "design": self.design.to_dict() if self.design is not None else {"path": None, "sha256": None},
                "factors": list(self.factors), "rows": [c.to_dict() for c in self.cases],
                "summary": self.summary_dict(), "pictures": dict(self.pictures)}

    def csv(self) -> str:
        """scaling.csv: one line per case, the columns of :data:`COLUMNS` (SI units)."""
        import csv
        import io

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
        w.writeheader()
        w.writerows(c.to_dict() for c in self.cases)
        return buf.getvalue()


def read(path: str | Path) -> Scaling:
    """Read and check scaling.json; every problem is reported at once in one line."""
    doc, ref = load(path, SCHEMA, FIX)
    return replace(from_dict(doc, str(path)), source=ref)


def write(path: str | Path, scaling: Scaling) -> Path:
    """Write ``scaling`` atomically to ``path``."""
    return write_json(path, scaling.to_dict())


def from_dict(doc: dict, where: str = "scaling.json") -> Scaling:
    """Check a scaling dict and make a :class:`Scaling` (every problem at once)."""
    a = Audit(where, FIX)
    a.require_fields(doc, ("schema", "design", "factors", "rows", "summary"))
    ref = doc["design"]
    if isinstance(ref, str):  # written so by the first version of egg scale
        design = FileRef(ref, "")
    else:
        ref = a.mapping(ref, "design")
        design = None if ref.get("path") is None else FileRef(str(ref["path"]), str(ref.get("sha256") or ""))
    factors = tuple(a.number(f, f"factors[{i}]", positive=True)
                    for i, f in enumerate(a.listing(doc["factors"], "factors")))
    cases = tuple(_case(r, i, a) for i, r in enumerate(a.listing(doc["rows"], "rows")))
    summary = a.mapping(doc["summary"], "summary")
    compare_at = a.number(summary.get("compare_at"), "summary.compare_at", positive=True)
    materials = []
    for mid, m in a.mapping(summary.get("materials") or {}, "summary.materials").items():
        m = a.mapping(m, f"summary.materials.{mid}")
        name = f"summary.materials.{mid}"
        col = m.get("collapse_factor")
        at = m.get("nrmse_at_compare", m.get(f"nrmse_at_{compare_at:g}"))
        materials.append(MaterialSummary(
            str(mid), a.number(m.get("E"), f"{name}.E", positive=True),
            a.number(m.get("density"), f"{name}.density", positive=True),
            a.number(m.get("specific_modulus"), f"{name}.specific_modulus", positive=True),
            optional_number(a, m.get("bending_strength"), f"{name}.bending_strength"),
            None if col is None else a.number(col, f"{name}.collapse_factor"),
            _curve(m.get("nrmse_gravity"), f"{name}.nrmse_gravity", a),
            _curve(m.get("nrmse_no_gravity"), f"{name}.nrmse_no_gravity", a),
            None if at is None else a.number(at, f"{name}.nrmse_at_compare"),
            tuple(a.number(f, f"{name}.unconverged_factors[{i}]", positive=True)
                  for i, f in enumerate(a.listing(m.get("unconverged_factors") or [], f"{name}.unconverged_factors")))))
    ranking = tuple(a.text(r, "summary.ranking_at_compare")
                    for r in a.listing(summary.get("ranking_at_compare") or [], "summary.ranking_at_compare"))
    out = Scaling(design, factors, cases, tuple(materials),
                  a.number(summary.get("collapse_ratio", 3.0), "summary.collapse_ratio", positive=True),
                  compare_at, ranking,
                  {str(k): str(v) for k, v in a.mapping(doc.get("pictures") or {}, "pictures").items()},
                  str(doc.get("toolkit", "")))
    a.raise_if_any()
    return out


def _case(r, i: int, a: Audit) -> Case:
    r = a.mapping(r, f"rows[{i}]")
    name = f"rows[{i}]"
    return Case(a.text(r.get("material"), f"{name}.material"),
                a.number(r.get("scale"), f"{name}.scale", positive=True),
                a.flag(r.get("gravity"), f"{name}.gravity"), a.flag(r.get("converged"), f"{name}.converged"),
                a.integer(r.get("iterations", 0), f"{name}.iterations", 0),
                optional_number(a, r.get("nrmse"), f"{name}.nrmse"), optional_number(a, r.get("mean"), f"{name}.mean"),
                optional_number(a, r.get("max"), f"{name}.max"), optional_number(a, r.get("sigma_max"), f"{name}.sigma_max"),
                a.integer(r.get("breaking", 0), f"{name}.breaking", 0), a.text(r.get("status", ""), f"{name}.status"),
                optional_number(a, r.get("seconds", 0.0), f"{name}.seconds"),
                optional_number(a, r.get("support_gap"), f"{name}.support_gap"),
                a.flag(r.get("lost_support", False), f"{name}.lost_support"))


def _curve(value, name: str, a: Audit) -> dict[float, float]:
    out = {}
    for k, v in a.mapping(value or {}, name).items():
        try:
            f = float(k)
        except ValueError:
            a.add(f"{name} key {k!r} is not a scale factor")
            continue
        out[f] = optional_number(a, v, f"{name}[{k}]")
    return out
