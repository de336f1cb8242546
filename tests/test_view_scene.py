"""The viewer's scene (issue 17), without a browser: documents -> plain dict, checked against
closed forms of the exact cylinder grid and against the documents read independently."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from view_project import RADIUS, REPORT_NODES, make_project  # noqa: E402

from egg.contracts import design as design_contract  # noqa: E402
from egg.errors import EggFileError  # noqa: E402
from egg.view import page, project_scene, run_view  # noqa: E402
from egg.view.scene import VERDICT_COLOURS, decimate, tangent_square  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view-project")
    design = make_project(folder)
    return folder, design, project_scene(folder)


def xyz(flat_list) -> np.ndarray:
    return np.asarray(flat_list, float).reshape(-1, 3)


def test_decimate_keeps_a_plane_flat_and_a_sphere_round():
    n = 120
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    idx = np.arange(n * n).reshape(n, n)
    q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    f = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    dv, df = decimate(v, f, 2000)
    assert 0 < len(df) <= 2000 and np.all(dv[:, 2] == 0) and df.max() < len(dv)
    assert np.allclose(dv.min(axis=0)[:2], 0, atol=0.05) and np.allclose(dv.max(axis=0)[:2], 1, atol=0.05)
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=5, radius=2.0)
    sv, sf = decimate(s.vertices, s.faces, 3000)
    assert len(sf) <= 3000 < len(s.faces)
    assert np.allclose(np.linalg.norm(sv, axis=1), 2.0, atol=0.05)  # cluster means stay near the sphere
    small_v, small_f = decimate(v[:4], np.array([[0, 1, 2]]), 10)
    assert len(small_f) == 1  # a small mesh is left as it is


def test_tangent_square_lies_in_the_plane_of_the_normal():
    normal = np.array([0.3, -0.2, 0.9])
    normal /= np.linalg.norm(normal)
    sq = tangent_square([1.0, 2.0, 3.0], normal, 0.1)
    assert np.allclose((sq - [1.0, 2.0, 3.0]) @ normal, 0)
    assert np.allclose(sq.mean(axis=0), [1.0, 2.0, 3.0])
    sides = np.linalg.norm(np.roll(sq, -1, axis=0) - sq, axis=1)
    assert np.allclose(sides, 0.1)
    assert np.dot(np.cross(sq[1] - sq[0], sq[2] - sq[1]), normal) > 0  # counter-clockwise about the normal


def test_every_layer_is_there_with_every_member_and_connection(project):
    folder, design, scene = project
    assert set(scene["layers"]) == {"surface", "members", "plane", "sim", "supports", "fab", "report"}
    json.dumps(scene, allow_nan=False)  # plain JSON
    members = scene["layers"]["members"]
    assert len(members["lines"]) == len(design.members) and len(members["nodes"]) == len(design.connections)
    for node, c in zip(members["nodes"], design.connections):
        assert node["id"] == f"connection {c.id}" and node["label"] == str(c.id)
        assert np.allclose(node["point"], c.point, atol=1e-5)
    assert len(scene["layers"]["supports"]["items"]) == len(design.supports)
    assert scene["notes"] == []


def test_planar_grid_members_keep_their_length(project):
    """Condition (i): each straight lamella is as long as the member (the plane is only moved)."""
    _, design, scene = project
    for line, m in zip(scene["layers"]["plane"]["lines"], design.members):
        p = xyz(line["points"])
        assert math.isclose(np.linalg.norm(p[1] - p[0]), m.length, rel_tol=1e-4)
        assert np.allclose(p[:, 2], p[0, 2])  # flat on the ground plane


def test_sim_distances_are_the_distances_to_the_cylinder(project):
    """Independent closed form: the distance of (x, y, z) to the cylinder of radius R about the
    axis (x = 0, z = -R) is | sqrt(x^2 + (z + R)^2) - R |."""
    _, _, scene = project
    sim = scene["layers"]["sim"]
    step = 0.75 * 0.3 * 2 / 30  # the mesh's edge across the axis (cylinder_grid, width 0.3, mesh_n 31)
    sag = RADIUS * (1 - math.cos(step / (2 * RADIUS))) * 1000  # mm: the chords lie inside the cylinder
    for node in sim["nodes"]:
        x, _, z = node["point"]
        exact = abs(math.hypot(x, z + RADIUS) - RADIUS) * 1000
        assert node["value"] == pytest.approx(exact, abs=sag + 0.01)
    assert sim["scale_mm"][1] >= max(n["value"] for n in sim["nodes"])


def test_report_layer_colours_verdicts_and_pushes_back_to_target(project):
    _, _, scene = project
    items = {i["connection"]: i for i in scene["layers"]["report"]["items"]}
    assert set(items) == set(REPORT_NODES)
    for cid, (verdict, dev) in REPORT_NODES.items():
        item = items[cid]
        assert item["colour"] == VERDICT_COLOURS[verdict] and item["info"]["verdict"] == verdict
        if verdict == "off":
            assert np.allclose(item["push"], -np.asarray(dev), atol=1e-6)  # back onto the target
        else:
            assert item["push"] is None
        if dev is None:
            assert item["measured"] is None and np.allclose(item["point"], item["target"])
    assert items[5]["info"]["distance (mm)"] == 12.0


def test_fab_layer_and_each_connection_knows_its_panel_and_segment(project):
    folder, design, scene = project
    job = json.loads((folder / "fab" / "job.json").read_text())
    panels = {p["index"]: p for p in job["panels"]}
    nodes = {n["id"]: n for n in scene["layers"]["members"]["nodes"]}
    checked = 0
    for pl in job["placements"]:
        for hole in pl["holes"]:
            text = nodes[f"connection {hole['connection']}"]["info"][f"hole on member {pl['member']}"]
            panel, seg = text.removeprefix("panel ").split(", segment ")
            assert int(panel) == pl["panel"]
            w = next(s for s in panels[pl["panel"]]["segments"] if s["index"] == int(seg))["window_mm"]
            x, y = hole["xy_mm"]
            assert w[0] <= x <= w[2] and w[1] <= y <= w[3]  # the segment's window holds the hole
            checked += 1
    assert checked >= len(design.connections)
    outlines = scene["layers"]["fab"]["outlines"]
    assert sum(o["id"].startswith("panel ") and "segment" not in o["id"] for o in outlines) == len(job["panels"])
    assert sum("segment" in o["id"] for o in outlines) == sum(len(p["segments"]) for p in job["panels"])


def test_a_design_alone_gives_the_layers_it_can(tmp_path):
    make_project(tmp_path, n_members=4, fab_too=False, sim_too=False, report_too=False)
    scene = project_scene(tmp_path)
    assert set(scene["layers"]) == {"surface", "members", "plane", "supports"}
    assert set(scene["missing"]) == {"sim", "fab", "report"}
    assert scene["notes"] == []
    (tmp_path / "cylinder-R0.35.ply").unlink()
    scene = project_scene(tmp_path)
    assert "surface" not in scene["layers"] and scene["notes"][-1].startswith("no surface layer")


def test_bad_folders_are_one_line_errors(tmp_path):
    with pytest.raises(EggFileError, match="no design.json"):
        project_scene(tmp_path)
    with pytest.raises(EggFileError, match="no such folder"):
        project_scene(tmp_path / "nope")


def test_page_is_one_file_with_three_bundled_and_no_network(project, tmp_path):
    folder, _, _ = project
    out = run_view(folder, tmp_path / "page.html")
    text = out.read_text()
    assert len(text) < 3_000_000
    assert 'name="viewport"' in text and page.MARK in text
    assert "<script src" not in text and "<link rel=\"stylesheet\"" not in text
    assert 'const t="170"' in page.asset("three.module.min.js")  # the file is three.js r170
    assert page.THREE_VERSION == "0.170.0"
    assert page.asset("LICENSE-three.txt").startswith("The MIT License")
    for path in page.ADDONS:  # every addon is in the page, and imports only what the import map names
        source = page.bare_imports(page.asset(path.split("/")[-1]))
        assert page.data_url(source) in text and "from '." not in source
    # a file that is not a page of egg view is not replaced
    (tmp_path / "mine.html").write_text("<p>my notes</p>")
    with pytest.raises(EggFileError, match="not a page of `egg view`"):
        run_view(folder, tmp_path / "mine.html")
    assert run_view(folder, tmp_path / "mine.html", force=True).read_text().count(page.MARK) == 1


def test_egg_view_command(project, tmp_path):
    folder, _, _ = project
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-m", "egg.cli", "view", str(folder), "--out", str(tmp_path / "v.html")],
                         capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "v.html").is_file() and "3D view" in run.stdout
    piped = subprocess.run([sys.executable, "-m", "egg.cli", "view", str(folder), "--out", "-"],
                           capture_output=True, text=True, env=env)
    assert piped.returncode == 0 and piped.stdout.startswith("<!doctype html>") and piped.stdout.rstrip().endswith("</html>")
    bad = subprocess.run([sys.executable, "-m", "egg.cli", "view", str(tmp_path / "none")],
                         capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "no such folder" in bad.stderr


def test_design_read_back_matches_scene_members(project):
    folder, _, scene = project
    design = design_contract.read(folder / "design.json")
    lengths = {f"member {m.id}": round(m.length * 1000, 2) for m in design.members}
    for line in scene["layers"]["members"]["lines"]:
        assert line["info"]["length (mm)"] == lengths[line["id"]]


def test_a_report_with_push_vectors_is_drawn_as_it_says(project):
    """A report whose nodes carry ``push`` (the deployment check's own vectors) is used as it is:
    the arrow is that vector, and a node without one gets none; its warnings go on the page."""
    from dataclasses import replace

    from egg.contracts import report as report_contract
    from egg.view.scene import build_scene

    folder, design, _ = project
    rep = report_contract.read(folder / "report" / "report.json")
    nodes = tuple(replace(n, push=np.array([0.0, 0.003, -0.012]) if n.connection == 5 else None) for n in rep.nodes)
    newer = replace(rep, nodes=nodes, warnings=("one photo only",))
    scene = build_scene(design, report=newer)
    items = {i["connection"]: i for i in scene["layers"]["report"]["items"]}
    assert items[5]["push"] == [0.0, 0.003, -0.012] and items[5]["info"]["push up (mm)"] == -12.0
    assert all(items[c]["push"] is None for c in items if c != 5)
    assert scene["notes"] == ["deployment check: one photo only"]


def test_documents_are_found_where_the_stages_put_them(tmp_path):
    """A design file may be given itself; a stray file of a document's name found by a glob is
    passed over with a note; a broken document at its own place is bad input."""
    from egg.errors import EggValueError

    make_project(tmp_path, n_members=4, fab_too=False, sim_too=False, report_too=True)
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "sim.json").write_text('{"schema": "something/else"}')
    scene = project_scene(tmp_path / "design.json")
    assert "report" in scene["layers"] and "sim" not in scene["layers"]
    assert any(n.startswith("notes/sim.json passed over") for n in scene["notes"])
    (tmp_path / "report" / "report.json").write_text("{not json")
    with pytest.raises(EggFileError, match="not valid JSON"):
        project_scene(tmp_path)
    (tmp_path / "report" / "report.json").write_text('{"schema": "egg.sim/1"}')
    with pytest.raises(EggValueError):
        project_scene(tmp_path)


def test_a_split_patch_shows_every_module_and_its_own_simulation(tmp_path):
    """An egg.modules/1 design.json (egg layout --split): every module's members and
    connections, ids prefixed by the module; a sim.json made from module 1 informs module 1 only."""
    from dataclasses import replace

    from egg.contracts import modules as modules_contract
    from egg.sim import run_simulate

    a = design_contract.cylinder_grid(tmp_path / "a", n_members=4, width=0.3, radius=RADIUS, material="limewood",
                                      thickness=0.001, mesh_n=31)
    b = design_contract.cylinder_grid(tmp_path / "b", n_members=4, width=0.3, radius=RADIUS, material="limewood",
                                      thickness=0.001, mesh_n=31)
    shift = np.array([0.0, 0.32, 0.0])  # module 1 beside module 0 along the axis (same cylinder)
    b = replace(b, members=tuple(replace(m, surface=m.surface + shift) for m in b.members),
                connections=tuple(replace(c, point=c.point + shift) for c in b.connections),
                supports=tuple(replace(s, point=s.point + shift) for s in b.supports), corners=b.corners + shift)
    cov = modules_contract.CoverageSummary(0.0, (), 0)
    doc = modules_contract.Modules(a.surface, a.corners, (), (2, 1), np.zeros((3, 2, 3)),
                                   ("design.module-0.json", "design.module-1.json"), (a, b), (), (), cov, (cov, cov))
    modules_contract.write(tmp_path / "design.json", doc)
    run_simulate(tmp_path / "design.module-1.json", points=10, out=tmp_path / "sim.json")
    scene = project_scene(tmp_path)
    nodes = {n["id"]: n for n in scene["layers"]["members"]["nodes"]}
    assert len(nodes) == len(a.connections) + len(b.connections)
    assert np.allclose(nodes["module 1 connection 5"]["point"], b.connection_by_id[5].point, atol=1e-5)
    assert nodes["module 1 connection 5"]["label"] == "1.5"
    assert "simulated: distance to surface (mm)" in nodes["module 1 connection 5"]["info"]
    assert "simulated: distance to surface (mm)" not in nodes["module 0 connection 5"]["info"]
    assert scene["notes"] == []  # the sim matches module 1's file
    planes = [np.asarray(line["points"]).reshape(-1, 3) for line in scene["layers"]["plane"]["lines"]]
    x0 = max(p[:, 0].max() for p in planes[: len(a.members)])
    assert all(p[:, 0].min() > x0 for p in planes[len(a.members):])  # the planar modules do not overlap


def test_a_scaled_simulation_is_drawn_at_design_scale_with_built_distances(tmp_path):
    """At scale f the simulated grid is drawn divided by f (on the design), and its colours are
    the distances at the built scale: f |sqrt(x^2 + (z + R)^2) - R| for a drawn point (x, y, z)."""
    from egg.sim import run_simulate

    make_project(tmp_path, n_members=4, fab_too=False, sim_too=False, report_too=False)
    f = 2.0
    run_simulate(tmp_path / "design.json", points=10, scale=f, out=tmp_path / "sim.json")
    sim = project_scene(tmp_path)["layers"]["sim"]
    step = 0.75 * 0.3 * 2 / 30
    sag = RADIUS * (1 - math.cos(step / (2 * RADIUS))) * 1000
    for node in sim["nodes"]:
        x, _, z = node["point"]
        assert abs(z) < 0.1  # on the design's scale (the built grid is twice as large)
        assert node["value"] == pytest.approx(f * abs(math.hypot(x, z + RADIUS) - RADIUS) * 1000, abs=f * sag + 0.02)
    assert sim["info"]["scale factor"] == f
