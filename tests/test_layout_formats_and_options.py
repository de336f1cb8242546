"""Surface formats through trimesh, feature-adaptive spacing, supports on request, and
conditions (i)/(ii) over randomly moved corners (a seeded property test)."""

import numpy as np
import pytest
import trimesh
from conftest import example_surface

from egg import layout, surface
from egg.cli import main


@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "off", "glb"])
def test_every_format_loads_to_the_same_mesh(tmp_path, ext):
    surf, _ = example_surface("saddle", (21, 21))
    path = tmp_path / f"s.{ext}"
    trimesh.Trimesh(surf.vertices, surf.faces).export(path)
    back = surface.load(str(path))
    assert len(back.vertices) == len(surf.vertices) and len(back.faces) == len(surf.faces)
    assert np.allclose(np.sort(back.vertices, axis=0), np.sort(surf.vertices, axis=0), atol=1e-6)
    assert len(back.sha256) == 64


def test_adaptive_spacing_gathers_members_where_the_surface_bends():
    surf, corners = example_surface("pavilion", (96, 68))
    uniform = layout.layout(surf, corners, members=(9, 9), spacing="uniform")
    adaptive = layout.layout(surf, corners, members=(9, 9), spacing="adaptive", alpha=uniform.alpha)

    def bending(res):
        from egg.distance_maps import total_turning

        return np.mean([total_turning(m.surface) for m in res.members if not m.boundary])

    assert bending(adaptive) > bending(uniform)
    for m in adaptive.members:
        assert m.length == pytest.approx(m.plane_length, rel=1e-6)


def test_supports_can_be_added_and_removed(saddle_layout):
    ids = [s.connection for s in saddle_layout.supports]
    res = layout.layout(saddle_layout.surface, saddle_layout.check.patch.corner_vertices.tolist(), members=(7, 6),
                        alpha=saddle_layout.alpha, add_supports=[3], remove_supports=[ids[0]])
    got = [s.connection for s in res.supports]
    assert 3 in got and ids[0] not in got


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_conditions_hold_for_randomly_moved_corners(seed):
    surf, corners = example_surface("saddle", (81, 81))
    rng = np.random.default_rng(seed)
    moved = [np.array(c) + np.r_[rng.uniform(-0.06, 0.06, 2), 0.0] for c in corners]
    res = layout.layout(surf, moved, members=(5, 5))
    for m in res.members:
        assert m.length == pytest.approx(m.plane_length, rel=1e-6)
    for c in res.connections:
        for k, mid in enumerate((c.g, c.h)):
            if res.members[mid].boundary:
                assert c.s[k] == pytest.approx(c.s_plane[k], abs=1e-9)
    lo, hi = res.alpha_range  # the feasible interval alpha auto chose from (one of check.intervals)
    assert res.alpha_range in res.check.intervals
    assert lo <= res.alpha <= hi


def test_egg_layout_writes_design_and_pictures(tmp_path, capsys):
    out = tmp_path / "design.json"
    assert main(["layout", "example:saddle", "--members", "5", "5", "--alpha", "60deg", "--out", str(out),
                 "--pictures", str(tmp_path / "pics")]) == 0
    import json

    doc = json.loads(out.read_text())
    assert doc["alpha"] == pytest.approx(np.radians(60))
    assert len(doc["connections"]) == 25
    assert sorted(p.name for p in (tmp_path / "pics").iterdir()) == [".egg-manifest.json", "criterion.png",
                                                                      "distance_maps.png", "planar.png", "surface.png"]
    manifest = json.loads((tmp_path / "pics" / ".egg-manifest.json").read_text())
    assert manifest["command"] == "egg layout" and len(manifest["files"]) == 4


def test_egg_check_reports_domain(tmp_path, capsys):
    assert main(["check", "example:dome", "--json", str(tmp_path / "c.json")]) == 0
    assert "feasible: alpha in" in capsys.readouterr().out


def test_design_records_how_to_reload_its_surface(tmp_path, monkeypatch, capsys):
    import json

    surf, _ = example_surface("saddle", (61, 61))
    path = tmp_path / "saddle_mm.obj"
    trimesh.Trimesh(surf.vertices * 1000, surf.faces).export(path)
    monkeypatch.chdir(tmp_path)
    corners = ["-400,-400,0", "400,-400,0", "400,400,0", "-400,400,0"]
    assert main(["layout", "saddle_mm.obj", "--units", "mm", "--corners", *corners, "--members", "5", "5",
                 "--out", "d.json"]) == 0
    record = json.loads((tmp_path / "d.json").read_text())["surface"]
    assert record["units"] == "mm" and record["path"] == str(path.resolve())
    monkeypatch.chdir("/")
    again = surface.load_recorded(record)
    assert np.allclose(np.sort(again.vertices, axis=0), np.sort(surf.vertices, axis=0), atol=1e-9)
    path.write_text(path.read_text() + "\n# edited\n")
    from egg.errors import EggFileError

    with pytest.raises(EggFileError, match="changed since the layout"):
        surface.load_recorded(record)
