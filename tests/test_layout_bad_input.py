"""Every bad input of the layout commands gets exit code 2 and one clear line, no traceback."""

import json

import numpy as np
import trimesh

from egg import examples
from egg.cli import main


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # a usage error found by argparse: one line, exit 2
        code = exc.code
    err = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()
    return code, [line for line in err if line.strip() and not line.startswith("[")]


def write_obj(path, vertices, faces):
    lines = [f"v {x} {y} {z}" for x, y, z in vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def grid(n=41, size=1.0, z=lambda x, y: 0.3 * (x**2 - y**2)):
    return examples.grid_mesh(lambda u, v: np.stack([u, v, z(u, v)], -1), (-size / 2, size / 2, -size / 2, size / 2), (n, n))


CORNERS = ["-0.4,-0.4,0", "0.4,-0.4,0", "0.4,0.4,0", "-0.4,0.4,0"]


def expect_error(capsys, words, *argv):
    code, err = run(capsys, *argv)
    assert code == 2
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for w in words:
        assert w in err[0]
    return err[0]


def test_missing_file(capsys, tmp_path):
    expect_error(capsys, ["no such surface file"], "layout", tmp_path / "nope.obj", "--corners", *CORNERS)


def test_empty_file(capsys, tmp_path):
    (tmp_path / "empty.obj").write_text("")
    expect_error(capsys, ["empty"], "layout", tmp_path / "empty.obj", "--corners", *CORNERS)


def test_unreadable_file(capsys, tmp_path):
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01garbage" * 10)
    expect_error(capsys, ["junk.stl"], "layout", tmp_path / "junk.stl", "--corners", *CORNERS)


def test_nan_coordinates(capsys, tmp_path):
    v, f = grid()
    v[5, 2] = np.nan
    expect_error(capsys, ["NaN"], "layout", write_obj(tmp_path / "nan.obj", v, f), "--corners", *CORNERS)


def test_degenerate_faces(capsys, tmp_path):
    v, f = grid()
    v = np.vstack([v, [[2, 2, 0], [3, 3, 0], [4, 4, 0]]])
    f = np.vstack([f, [[len(v) - 3, len(v) - 2, len(v) - 1]]])  # collinear: zero area
    expect_error(capsys, ["degenerate"], "layout", write_obj(tmp_path / "deg.obj", v, f), "--corners", *CORNERS)


def test_non_manifold_edges(capsys, tmp_path):
    v, f = grid()
    a, b = f[500][0], f[500][1]  # an inner edge, already shared by two faces
    v = np.vstack([v, [[0.0, 0.0, 1.0]]])
    f = np.vstack([f, [[b, a, len(v) - 1]]])
    expect_error(capsys, ["non-manifold"], "layout", write_obj(tmp_path / "nm.obj", v, f), "--corners", *CORNERS)


def test_inconsistent_orientation(capsys, tmp_path):
    v, f = grid()
    f[10] = f[10][::-1]
    expect_error(capsys, ["oriented"], "layout", write_obj(tmp_path / "flip.obj", v, f), "--corners", *CORNERS)


def test_several_components(capsys, tmp_path):
    v, f = grid()
    v2 = v + [3.0, 0, 0]
    path = write_obj(tmp_path / "two.obj", np.vstack([v, v2]), np.vstack([f, f + len(v)]))
    expect_error(capsys, ["2 separate pieces", "--component largest"], "layout", path, "--corners", *CORNERS)


def test_several_components_keep_largest(capsys, tmp_path):
    v, f = grid(61)
    small = trimesh.creation.box().subdivide()
    path = write_obj(tmp_path / "two.obj", np.vstack([v, small.vertices + 5]), np.vstack([f, small.faces + len(v)]))
    code, _ = run(capsys, "check", path, "--component", "largest", "--corners", *CORNERS)
    assert code == 0


def test_too_coarse_mesh_offers_refinement(capsys, tmp_path):
    v, f = grid(6)
    path = write_obj(tmp_path / "coarse.obj", v, f)
    msg = expect_error(capsys, ["too coarse", "--refine"], "check", path, "--corners", *CORNERS)
    refine = msg.split("--refine ")[1].split()[0]
    code, _ = run(capsys, "check", path, "--corners", *CORNERS, "--refine", refine)
    assert code == 0


def test_non_convex_corner_is_named(capsys, tmp_path):
    path = write_obj(tmp_path / "s.obj", *grid())
    corners = ["-0.4,-0.4,0", "0.4,-0.4,0", "-0.1,-0.1,0", "-0.4,0.4,0"]
    expect_error(capsys, ["not convex at corner 2"], "layout", path, "--corners", *corners)


def test_developable_patch_is_explained(capsys):
    expect_error(capsys, ["developable", "alpha = 90"], "layout", "example:cylinder", "--out", "/dev/null")


def test_alpha_outside_domain(capsys, tmp_path):
    path = write_obj(tmp_path / "s.obj", *grid())
    expect_error(capsys, ["outside the feasible domain"], "layout", path, "--corners", *CORNERS, "--alpha", "90deg",
                 "--out", tmp_path / "d.json")
    assert not (tmp_path / "d.json").exists()


def test_wrong_unit(capsys, tmp_path):
    path = write_obj(tmp_path / "s.obj", *grid())
    expect_error(capsys, ["unknown unit"], "layout", path, "--units", "parsec", "--corners", *CORNERS)


def test_corners_need_four_triples(capsys, tmp_path):
    path = write_obj(tmp_path / "s.obj", *grid())
    expect_error(capsys, ["4 corners"], "layout", path, "--corners", *CORNERS[:3])


def test_units_scale_the_surface(capsys, tmp_path):
    v, f = grid(61)
    path = write_obj(tmp_path / "mm.obj", v * 1000, f)
    out = tmp_path / "check.json"
    mm = [",".join(str(1000 * float(x)) for x in c.split(",")) for c in CORNERS]
    assert run(capsys, "check", path, "--units", "mm", "--corners", *mm, "--json", out)[0] == 0
    sides = json.loads(out.read_text())["side_lengths"]
    assert 0.8 < min(sides) and max(sides) < 0.9  # metres, not millimetres


def test_negative_values_with_units_reach_their_own_check(capsys, tmp_path):
    path = write_obj(tmp_path / "s.obj", *grid())
    expect_error(capsys, ["--alpha -5deg", "between 0 and 180 deg"], "layout", path, "--corners", *CORNERS,
                 "--alpha", "-5deg")


def test_issue12_the_degenerate_face_advice_removes_what_is_refused():
    import re

    import pytest

    from egg import surface
    from egg.errors import MeshError

    v, f = grid()
    # an anisotropic sliver: a micrometre long and 15 nm high, far below 1e-10 of the mean area
    v = np.vstack([v, [[2, 2, 0], [2 + 1e-6, 2, 0], [2, 2 + 1.5e-8, 0]]])
    f = np.vstack([f, [[len(v) - 3, len(v) - 2, len(v) - 1]]])
    with pytest.raises(MeshError, match="degenerate") as err:
        surface.from_arrays(v, f)
    advice = re.search(r"mesh\.update_faces\((.*?)\); mesh\.remove_unreferenced_vertices\(\)", str(err.value)).group(1)
    mesh = trimesh.Trimesh(v, f, process=False)
    mesh.update_faces(eval(advice, {"mesh": mesh}))  # the advice, as written in the message
    mesh.remove_unreferenced_vertices()
    assert len(surface.from_arrays(mesh.vertices, mesh.faces).faces) == len(f) - 1
