"""A small, complete project folder for the viewer's tests: the exact cylinder grid
(:func:`egg.contracts.design.cylinder_grid`, radius R, axis y, crown at z = 0), its simulation
(``egg simulate``), its fab job (``egg fab``) and a deployment report made here with known
verdicts and deviations (through the report contract, as ``egg deploy check`` writes it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egg.contracts import camera as camera_contract
from egg.contracts import design as design_contract
from egg.contracts import report as report_contract

RADIUS = 0.35
#: connection id -> (verdict, deviation (m) or None) of the made-up report
REPORT_NODES = {0: ("ok", (0.001, 0.0, 0.0)), 5: ("off", (0.0, 0.0, 0.012)), 7: ("borderline", (0.0, 0.004, 0.0)),
                10: ("uncertain", (0.002, 0.0, 0.0)), 14: ("unmeasured", None)}


def write_report(folder: Path, design: design_contract.Design) -> Path:
    """``folder/report/report.json`` with the nodes of :data:`REPORT_NODES` (optional fields
    left out where a report may lack them)."""
    by_id = design.connection_by_id
    nodes = []
    for cid, (verdict, dev) in REPORT_NODES.items():
        target = by_id[cid].point
        measured = None if dev is None else target + np.asarray(dev)
        nodes.append(report_contract.NodeRecord(
            connection=cid, tag=cid, target=target, verdict=verdict, measured=measured,
            deviation=None if dev is None else np.asarray(dev), distance=None if dev is None else float(np.linalg.norm(dev)),
            uncertainty=None if verdict != "borderline" else 0.002, views=0 if dev is None else 3,
            reason="tag not seen" if dev is None else "",
            push=-np.asarray(dev) if verdict == "off" else None))  # egg deploy check pushes off nodes back
    cam = camera_contract.CameraModel(np.array([[1000.0, 0, 320], [0, 1000.0, 240], [0, 0, 1]]), np.zeros(5), (640, 480))
    rep = report_contract.Report(None, None, cam, report_contract.Settings(0.02, 0.0, 0.005), tuple(nodes), mode="bundle")
    path = folder / "report" / "report.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    report_contract.write(path, rep)
    return path


def make_project(folder: Path, n_members: int = 5, fab_too: bool = True, sim_too: bool = True,
                 report_too: bool = True) -> design_contract.Design:
    """Write the project into ``folder`` and return its design (as read back)."""
    folder = Path(folder)
    design = design_contract.cylinder_grid(folder, n_members=n_members, width=0.3, radius=RADIUS,
                                           lamella_width=0.01, thickness=0.001, material="limewood",
                                           notch_slack=0.003, mesh_n=31)
    design_contract.write(folder / "design.json", design)
    if sim_too:
        from egg.sim import run_simulate

        run_simulate(folder / "design.json", points=12, out=folder / "sim" / "sim.json")
    if fab_too:
        import fab

        fab.run_fab(folder / "design.json", folder / "fab")
    design = design_contract.read(folder / "design.json")
    if report_too:
        write_report(folder, design)
    return design
