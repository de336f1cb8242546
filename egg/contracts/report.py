"""report.json (``egg.deploy/1``): the deployment check, written by ``egg deploy check`` (and
rewritten by ``egg deploy watch``) into the report folder; read by anyone who wants the
figures (docs/deploy.md, docs/formats.md).

All lengths in metres, in the target's frame (the design's, or sim.json's). Per node:
``deviation = measured - target``; ``normal_deviation`` its part along the target surface
normal (positive = too high); ``tangential_deviation`` the length of the rest; ``distance`` its
length; ``uncertainty`` the 1-sigma position uncertainty (measurement and registration);
``verdict`` one of :data:`VERDICTS`: ``ok`` / ``off`` when ``distance`` is more than
``settings.verdict_sigmas`` uncertainties below / above ``settings.tolerance``, ``borderline`` in
between, ``uncertain`` when the uncertainty exceeds ``settings.uncertain_fraction`` x tolerance
(the registration or the views cannot tell), ``unmeasured`` without a measurement. ``push``
(off nodes) is the move that brings the node onto its target, ``-deviation``, in the site frame
(the target's frame: x east, y north, z up, plumb); ``push_vertical`` its z part (+ = up) and
``push_horizontal`` the length of its x-y part. ``warnings`` (report level) are what the crew
must read first: a weak registration (one sentence with what to photograph), a camera model that
does not fit the photos, a single photo, a nominal camera.

Use::

    from egg.contracts import report
    rep = report.read("report/report.json")     # Report, every problem reported at once
    rep.summary["off"], rep.all_good            # counts; True when every node is measured and ok
    [n.connection for n in rep.nodes if n.verdict == "off"]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import write_json
from . import camera as camera_contract
from .audit import Audit
from .camera import CameraModel
from .document import TOOLKIT, FileRef, load
from .tags import DEFAULT_FAMILY, FAMILIES

SCHEMA = "egg.deploy/1"
FIX = "run `egg deploy check` again"
#: what a node's verdict may be (borderline: the tolerance lies within the uncertainty;
#: uncertain: the registration or the views cannot tell)
VERDICTS = ("ok", "off", "borderline", "uncertain", "unmeasured")


@dataclass(frozen=True)
class NodeRecord:
    """One connection node. ``target`` (3,) m; ``measured``/``deviation`` (3,) m or None when
    unmeasured; ``distance``, ``normal_deviation``, ``tangential_deviation``, ``uncertainty`` in m
    (None when unmeasured); ``views`` photos it was measured from; ``reason`` why it is not
    measured, ``note`` a remark on a measured node."""

    connection: int
    tag: int
    target: np.ndarray
    verdict: str
    measured: np.ndarray | None = None
    deviation: np.ndarray | None = None
    distance: float | None = None
    normal_deviation: float | None = None
    tangential_deviation: float | None = None
    uncertainty: float | None = None
    views: int = 0
    reason: str = ""
    note: str = ""
    push: np.ndarray | None = None

    def to_dict(self) -> dict:
        vec = (lambda v: None if v is None else np.asarray(v, float).tolist())  # noqa: E731
        num = (lambda v: None if v is None else float(v))  # noqa: E731
        doc = {"connection": int(self.connection), "tag": int(self.tag), "measured": vec(self.measured),
               "target": vec(self.target), "deviation": vec(self.deviation), "distance": num(self.distance),
               "normal_deviation": num(self.normal_deviation),
               "tangential_deviation": num(self.tangential_deviation), "uncertainty": num(self.uncertainty),
               "views": int(self.views), "verdict": self.verdict}
        if self.push is not None:
            p = np.asarray(self.push, float)
            doc.update(push=p.tolist(), push_vertical=float(p[2]), push_horizontal=float(np.hypot(p[0], p[1])))
        if self.reason:
            doc["reason"] = self.reason
        if self.note:
            doc["note"] = self.note
        return doc


@dataclass(frozen=True)
class RegistrationRecord:
    """``measured -> target``: x_t = scale * rotation @ x_m + translation. ``rotation`` (3, 3);
    ``translation`` (3,) m; ``rms`` m on the connections ``used``; ``outliers`` supports left out;
    ``sound`` True when it rests on >= 4 well-spread supports (docs/deploy.md); ``sigma_max`` m the
    largest 1-sigma uncertainty it adds to a node; ``supports`` the supports that were measured."""

    method: str
    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    rms: float | None
    used: tuple[int, ...]
    outliers: tuple[int, ...] = ()
    note: str = ""
    sound: bool = False
    sigma_max: float | None = None
    supports: tuple[int, ...] = ()

    def to_dict(self) -> dict:
        return {"method": self.method, "rotation": np.asarray(self.rotation, float).tolist(),
                "translation": np.asarray(self.translation, float).tolist(), "scale": float(self.scale),
                "rms": None if self.rms is None else float(self.rms), "used": [int(u) for u in self.used],
                "outliers": [int(u) for u in self.outliers], "note": self.note, "sound": bool(self.sound),
                "sigma_max": None if self.sigma_max is None else float(self.sigma_max),
                "supports": [int(u) for u in self.supports]}


@dataclass(frozen=True)
class Settings:
    """What the check was run with: ``tag_size`` (black-square side), ``tag_offset`` (tag centre
    to node along the tag normal) and ``tolerance`` in metres; the tag family's name; the verdict
    rule: ``verdict_sigmas`` (ok/off need the distance this many uncertainties clear of the
    tolerance) and ``uncertain_fraction`` (uncertainty / tolerance above which a node is uncertain)."""

    tag_size: float
    tag_offset: float
    tolerance: float
    tag_family: str = DEFAULT_FAMILY.name
    verdict_sigmas: float = 2.0
    uncertain_fraction: float = 0.5

    def to_dict(self) -> dict:
        return {"tag_size": float(self.tag_size), "tag_offset": float(self.tag_offset),
                "tolerance": float(self.tolerance), "tag_family": self.tag_family,
                "verdict_sigmas": float(self.verdict_sigmas), "uncertain_fraction": float(self.uncertain_fraction)}


@dataclass(frozen=True)
class Report:
    """An ``egg.deploy/1`` document. ``design``/``target`` the files compared (the target is
    the design itself without a simulation); ``mode`` "bundle", "single-photo" or "none";
    ``reprojection_rms_px`` pixels; ``missing``/``rejected`` tag entries with their reasons;
    ``photos`` per photo ``{"name", "tags", "used", "note"}``; ``actions`` the crew's list,
    largest deviation first (``{"kind", "connection", "distance" (m), "text"}``, node actions also
    ``push`` (3,) m in the site frame); ``warnings`` what the crew must read first;
    ``calibration`` the intrinsics refined by the bundle adjustment (``{"focal_given",
    "focal", "focal_sigma"`` px, ``"k1_given", "k1", "k1_sigma"``, the same for k2,
    ``"centre_given", "centre", "centre_sigma"`` [x, y] px, ``"refined"}``) or None;
    ``site_frame`` ``{"east", "north", "up"}`` unit vectors (target frame) and ``"north_hint"``."""

    design: FileRef | None
    target: FileRef | None
    camera: CameraModel
    settings: Settings
    nodes: tuple[NodeRecord, ...]
    mode: str = "none"
    reprojection_rms_px: float | None = None
    registration: RegistrationRecord | None = None
    missing: tuple[dict, ...] = ()
    rejected: tuple[dict, ...] = ()
    photos: tuple[dict, ...] = ()
    bumps: tuple[dict, ...] = ()
    actions: tuple[dict, ...] = ()
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    calibration: dict | None = None
    site_frame: dict | None = None
    toolkit: str = TOOLKIT
    extra: dict = field(default_factory=dict)

    @property
    def summary(self) -> dict:
        """Node counts per verdict, the largest distance (m) and the photos given and used."""
        counts = {v: sum(n.verdict == v for n in self.nodes) for v in VERDICTS}
        dists = [n.distance for n in self.nodes if n.distance is not None]
        return {**counts, "max_distance": max(dists) if dists else None, "photos": len(self.photos),
                "photos_used": sum(1 for p in self.photos if p.get("used"))}

    @property
    def measured(self) -> int:
        """How many nodes were measured."""
        return sum(n.verdict != "unmeasured" for n in self.nodes)

    @property
    def all_good(self) -> bool:
        """True when something was measured and every node is measured and within tolerance."""
        return bool(self.nodes) and all(n.verdict == "ok" for n in self.nodes)

    def to_dict(self) -> dict:
        doc = {
            "schema": SCHEMA, "toolkit": self.toolkit,
            "design": None if self.design is None else self.design.to_dict(),
            "target": None if self.target is None else self.target.to_dict(),
            "camera": self.camera.to_dict(), "settings": self.settings.to_dict(), "mode": self.mode,
            "reprojection_rms_px": self.reprojection_rms_px,
            "registration": None if self.registration is None else self.registration.to_dict(),
            "summary": self.summary, "nodes": [n.to_dict() for n in self.nodes],
            "missing": list(self.missing), "rejected": list(self.rejected), "photos": list(self.photos),
            "bumps": list(self.bumps), "actions": list(self.actions), "notes": list(self.notes),
            "warnings": list(self.warnings), "calibration": self.calibration, "site_frame": self.site_frame,
        }
        return {**doc, **self.extra}


FIELDS = ("schema", "toolkit", "version", "design", "target", "camera", "settings", "mode", "reprojection_rms_px",
          "registration", "summary", "nodes", "missing", "rejected", "photos", "bumps", "actions", "notes",
          "warnings", "calibration", "site_frame")


def from_dict(doc: dict, where: str = "report.json") -> Report:
    """Check a report dict (every problem at once) and make a :class:`Report`."""
    a = Audit(where, FIX)
    a.require_fields(doc, ("camera", "settings", "nodes"))
    cam_doc = a.mapping(doc["camera"], "camera")
    cam = None
    try:
        cam = camera_contract.from_dict(cam_doc, f"{where} camera")
    except ValueError as exc:
        a.add(f"camera: {str(exc).split(': ', 1)[-1]}")
    s = a.mapping(doc["settings"], "settings")
    settings = Settings(a.number(s.get("tag_size"), "settings.tag_size", positive=True),
                        a.number(s.get("tag_offset", 0.0), "settings.tag_offset"),
                        a.number(s.get("tolerance"), "settings.tolerance", positive=True),
                        a.text(s.get("tag_family", DEFAULT_FAMILY.name), "settings.tag_family"),
                        a.number(s.get("verdict_sigmas", 2.0), "settings.verdict_sigmas", nonnegative=True),
                        a.number(s.get("uncertain_fraction", 0.5), "settings.uncertain_fraction", positive=True))
    a.require(settings.tag_family in FAMILIES, f"settings.tag_family {settings.tag_family!r} is unknown")
    nodes = tuple(_node(n, i, a) for i, n in enumerate(a.listing(doc["nodes"], "nodes")))
    ids = [n.connection for n in nodes]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        a.add(f"node {dup} is listed twice")
    reg = doc.get("registration")
    registration = None if reg is None else _registration(a.mapping(reg, "registration"), a)
    rms = doc.get("reprojection_rms_px")
    rms = None if rms is None else a.number(rms, "reprojection_rms_px", nonnegative=True)
    lists = {k: tuple(a.listing(doc.get(k, []), k)) for k in ("missing", "rejected", "photos", "bumps", "actions")}
    for i, act in enumerate(lists["actions"]):
        a.require(isinstance(act, dict) and isinstance(act.get("text"), str), f"actions[{i}] has no text")
    notes = tuple(a.text(n, f"notes[{i}]") for i, n in enumerate(a.listing(doc.get("notes", []), "notes")))
    warnings = tuple(a.text(n, f"warnings[{i}]") for i, n in enumerate(a.listing(doc.get("warnings", []), "warnings")))
    calibration = None if doc.get("calibration") is None else a.mapping(doc["calibration"], "calibration")
    site_frame = None if doc.get("site_frame") is None else a.mapping(doc["site_frame"], "site_frame")
    refs = {k: None if doc.get(k) is None else FileRef.from_dict(doc[k], k, a) for k in ("design", "target")}
    a.raise_if_any()
    return Report(refs["design"], refs["target"], cam, settings, nodes, a.text(doc.get("mode", "none"), "mode"),
                  rms, registration, notes=notes, warnings=warnings, calibration=calibration,
                  site_frame=site_frame, toolkit=str(doc.get("toolkit", doc.get("version", ""))),
                  extra={k: v for k, v in doc.items() if k not in FIELDS}, **lists)


def _node(n, i: int, a: Audit) -> NodeRecord:
    n = a.mapping(n, f"nodes[{i}]")
    name = f"nodes[{i}]"
    verdict = a.text(n.get("verdict"), f"{name}.verdict")
    a.require(verdict in VERDICTS, f"{name}.verdict is {verdict!r}, not one of {', '.join(VERDICTS)}")
    vec = (lambda key: None if n.get(key) is None else a.array(n[key], (3,), f"{name}.{key}"))  # noqa: E731
    num = (lambda key, **kw: None if n.get(key) is None else a.number(n[key], f"{name}.{key}", **kw))  # noqa: E731
    measured = vec("measured")
    a.require((measured is None) == (verdict == "unmeasured"),
              f"{name} is {verdict!r} but has {'no ' if measured is None else 'a '}measured point")
    return NodeRecord(
        connection=a.integer(n.get("connection"), f"{name}.connection"), tag=a.integer(n.get("tag"), f"{name}.tag"),
        target=a.array(n.get("target"), (3,), f"{name}.target"), verdict=verdict, measured=measured,
        deviation=vec("deviation"), distance=num("distance", nonnegative=True),
        normal_deviation=num("normal_deviation"), tangential_deviation=num("tangential_deviation", nonnegative=True),
        uncertainty=num("uncertainty", nonnegative=True), views=a.integer(n.get("views", 0), f"{name}.views"),
        reason=str(n.get("reason", "")), note=str(n.get("note", "")), push=vec("push"))


def _registration(r: dict, a: Audit) -> RegistrationRecord:
    rms = r.get("rms")
    return RegistrationRecord(
        a.text(r.get("method"), "registration.method"), a.array(r.get("rotation"), (3, 3), "registration.rotation"),
        a.array(r.get("translation"), (3,), "registration.translation"),
        a.number(r.get("scale", 1.0), "registration.scale", positive=True),
        None if rms is None else a.number(rms, "registration.rms", nonnegative=True),
        tuple(a.integer(u, "registration.used") for u in a.listing(r.get("used", []), "registration.used")),
        tuple(a.integer(u, "registration.outliers") for u in a.listing(r.get("outliers", []), "registration.outliers")),
        str(r.get("note", "")), bool(r.get("sound", False)),
        None if r.get("sigma_max") is None else a.number(r["sigma_max"], "registration.sigma_max", nonnegative=True),
        tuple(a.integer(u, "registration.supports") for u in a.listing(r.get("supports", []), "registration.supports")))


def read(path: str | Path) -> Report:
    """Read and check report.json."""
    doc, _ = load(path, SCHEMA, FIX)
    return from_dict(doc, str(path))


def write(path: str | Path, report: Report) -> Path:
    """Write ``report`` atomically."""
    return write_json(path, report.to_dict())
