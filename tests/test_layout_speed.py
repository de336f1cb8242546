"""Invariants of the fast paths of issue 12 item 6 (no timings here: see benchmarks/bench_layout.py).

- egg.obj reads plain OBJ files into exactly the arrays trimesh reads, and declines anything else;
- the crossing tests that skip far points find the same crossings as projecting every point;
- `egg --help` and the layout command's plugins load without numpy, scipy or trimesh.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from egg import examples, obj, polylines


def _trimesh_arrays(path):
    mesh = trimesh.load(path, process=False, force="mesh")
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


@pytest.mark.parametrize("newline", [b"\n", b"\r\n"])
def test_plain_obj_reads_what_trimesh_reads(tmp_path, newline):
    v, f = examples.grid_mesh(examples.get("pavilion").shape, examples.get("pavilion").domain, (9, 7))
    path = tmp_path / "grid.obj"
    trimesh.Trimesh(v, f, process=False).export(path)
    raw = path.read_bytes().replace(b"\n", newline)
    raw = b"# exported\nmtllib x.mtl\no grid\n" + raw.split(b"\n", 1)[1] if newline == b"\n" else raw
    path.write_bytes(raw)
    vertices, faces = obj.read_plain(raw)
    tv, tf = _trimesh_arrays(path)
    assert np.array_equal(vertices, tv) and np.array_equal(faces, tf)
    assert faces.dtype == np.int64 and faces.min() == 0 and faces.max() == len(vertices) - 1


@pytest.mark.parametrize("text", [
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n",  # a quad: trimesh triangulates it
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",  # normal ids
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # negative (relative) ids
    "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nf 1 2 3\n",  # vertex colours
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv 1 1 0\nf 2 4 3\n",  # interleaved blocks
    "g a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # groups
    "v 0 0 0\nv 1 0 0\nv 0 1 0\n",  # no faces
])
def test_anything_but_plain_obj_is_left_to_trimesh(text):
    assert obj.read_plain(text.encode()) is None


def _all_points_crossings(paths, curve, stride=8):
    """first_crossings with every point projected (no reach): the reference."""
    far = polylines.SidedCurve(curve.points, curve.cum, curve.inward, curve.tree, curve.closed)
    far.project = lambda q, reach=np.inf: polylines.SidedCurve.project(curve, q)  # type: ignore[method-assign]
    return polylines.first_crossings(paths, far, stride=stride)


def test_crossings_skip_far_points_without_changing_them():
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 200)
    curve = polylines.sided_curve(np.c_[x, 0.3 + 0.05 * np.sin(7 * x), 0 * x], np.tile([0.0, 0.0, 1.0], (200, 1)))
    paths = []
    for _ in range(60):  # wiggly paths from below, some reaching the curve and crossing it, some not
        start, end = rng.uniform([0, -0.5], [1, 0.0]), rng.uniform([0, 0.0], [1, 0.8])
        t = np.linspace(0.0, 1.0, rng.integers(20, 400))[:, None]
        p = start + t * (end - start) + 0.002 * rng.standard_normal((len(t), 2))
        paths.append(np.c_[p, np.zeros(len(t))])
    got = polylines.first_crossings(paths, curve)
    want = _all_points_crossings(paths, curve)
    assert sum(w is not None for w in want) > 10 and sum(w is None for w in want) > 5
    for g, w in zip(got, want):
        assert (g is None) == (w is None)
        if g is not None:
            assert g[0] == w[0] and g[1] == pytest.approx(w[1], abs=1e-12) and g[2] == pytest.approx(w[2], abs=1e-12)


def _windowed_crossings(paths, curve, stride):
    """The crossing test path by path, as it was before it was vectorised: the sides of every
    stride-th point, then each stretch that changes side point by point (the reference)."""
    result = []
    for p in paths:
        coarse = np.unique(np.concatenate([np.arange(0, len(p), stride), [len(p) - 1]]))
        side = curve.project(p[coarse])[2] > 0
        window = [i for f in np.nonzero(side[:-1] != side[1:])[0] for i in range(coarse[f] + 1, coarse[f + 1] + 1)]
        hit = None
        for w in sorted(set(window)):
            s, d, off = curve.project(p[[w - 1, w]])
            reach = np.linalg.norm(p[w] - p[w - 1]) * 1.01 + 1e-12
            if (off[0] > 0) != (off[1] > 0) and d.max() <= reach:
                t, s_curve = polylines._segment_crossings(p[[w - 1]], p[[w]], curve, np.array([s.mean()]))
                hit = (w, float(t[0]), float(s_curve[0]))
                break
        result.append(hit)
    return result


@pytest.mark.parametrize("stride", [1, 3, 8])
def test_crossings_of_many_paths_at_once_are_those_path_by_path(stride):
    rng = np.random.default_rng(stride)
    x = np.linspace(0.0, 1.0, 150)
    curve = polylines.sided_curve(np.c_[x, 0.3 + 0.05 * np.sin(9 * x), 0 * x], np.tile([0.0, 0.0, 1.0], (150, 1)))
    paths = []
    for _ in range(80):  # some cross once, some twice within a stretch, some never; 1 to 300 points
        start, end = rng.uniform([0, -0.5], [1, 0.0]), rng.uniform([0, 0.0], [1, 0.8])
        t = np.linspace(0.0, 1.0, rng.integers(1, 300))[:, None]
        p = start + t * (end - start) + rng.choice([0.0005, 0.01]) * rng.standard_normal((len(t), 2))
        paths.append(np.c_[p, np.zeros(len(t))])
    got = polylines.first_crossings(paths, curve, stride=stride)
    want = _windowed_crossings(paths, curve, stride)
    assert sum(w is not None for w in want) > 20 and sum(w is None for w in want) > 5
    for g, w in zip(got, want):
        assert (g is None) == (w is None)
        if g is not None:
            assert g[0] == w[0] and g[1] == pytest.approx(w[1], abs=1e-12) and g[2] == pytest.approx(w[2], abs=1e-12)


def test_project_beyond_reach_reports_far_points():
    curve = polylines.sided_curve(np.array([[0.0, 0, 0], [1.0, 0, 0]]), np.array([[0, 0, 1.0]] * 2))
    s, d, off = curve.project(np.array([[0.5, 0.1, 0], [0.5, -3.0, 0]]), reach=1.0)
    assert s[0] == pytest.approx(0.5) and d[0] == pytest.approx(0.1) and off[0] == pytest.approx(0.1)
    assert np.isnan(s[1]) and d[1] == np.inf and off[1] == 0.0


def test_help_loads_no_heavy_library():
    code = ("import sys, egg.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'trimesh', 'potpourri3d', 'matplotlib') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_face_components_are_trimesh_labels():
    from egg.boundary import edge_keys
    from egg.surface import face_components

    pieces = [trimesh.creation.icosphere(1).apply_translation([3.0 * i, 0, 0]) for i in range(3)]
    pieces.append(trimesh.creation.box())
    mesh = trimesh.util.concatenate(pieces)
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[np.random.default_rng(1).permutation(len(mesh.faces))],
                           process=False)
    directed = np.asarray(mesh.edges, dtype=np.int64)
    _, edge_of = np.unique(edge_keys(np.sort(directed, axis=1), len(mesh.vertices)), return_inverse=True)
    want = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))
    assert np.array_equal(face_components(edge_of, len(mesh.faces)), want) and want.max() == 3


def test_shots_fired_together_are_the_shots_fired_one_by_one():
    """The distance maps fire all their start points' shots together (one crossing test for a
    batch): each shot lands exactly where it lands fired alone."""
    from egg import distance_maps, geodesic_patch, surface

    ex = examples.get("pavilion")
    surf = surface.from_arrays(*examples.grid_mesh(ex.shape, ex.domain, (61, 43)))
    patch = geodesic_patch.build(surf, ex.corners)
    frame = distance_maps.family_frame(surf, patch, 1)
    starts = distance_maps.origins(surf, frame, np.linspace(0.05, 0.5, 4))
    thetas = [np.linspace(0.1, 3.0, 9), [0.3], np.linspace(1.0, 2.0, 5), np.array([1.5, 0.2])]
    together = distance_maps.fire_many(surf, frame, starts, thetas, 1.5)
    wheres = set()
    for origin, angles, hits in zip(starts, thetas, together):
        alone = [distance_maps.fire(surf, frame, origin, a, 1.5)[0] for a in angles]
        for a, b in zip(hits, alone):
            assert (a.theta, a.where, a.length) == (b.theta, b.where, b.length)
            assert np.array_equal(a.shot.points, b.shot.points) and (np.isnan(a.u2) and np.isnan(b.u2) or a.u2 == b.u2)
            wheres.add(a.where)
    assert {"end", "first", "last"} <= wheres  # shots landing on the end side and on both boundary members


def test_json_text_holds_the_values_of_json_dumps():
    import json

    from egg.files import json_text

    doc = {"schema": "x/1", "a": [], "b": {}, "c": [[], [1, 2.5]], 3: True, None: [None, "x", False],
           "members": [{"id": 0, "surface": [[0.1, 0.2, 0.3], [1e-300, -0.0, 1.5e17]], "u": (1, 2)}],
           "nested": {"deep": {"deeper": [{"k": [float("nan"), float("inf")]}]}}, "s": "é\n\"q\""}
    text = json_text(doc)
    assert text == json_text(json.loads(text))
    assert json.dumps(json.loads(text), sort_keys=True) == json.dumps(json.loads(json.dumps(doc)), sort_keys=True)
    lines = text.splitlines()
    assert lines[0] == "{" and lines[-1] == "}" and '  "schema": "x/1",' in lines
    # the items of the document's lists are one line each; so is a list of points
    assert '    {"id": 0, "surface": [[0.1, 0.2, 0.3], [1e-300, -0.0, 1.5e+17]], "u": [1, 2]}' in lines
    assert '  "c": [[], [1, 2.5]],' in lines


@pytest.mark.parametrize("neighbours", [1, 5, 64])
def test_curvature_neighbours_spread_as_linspace_picks_them(neighbours):
    """The fits' neighbours, picked for all balls at once, are those picked ball by ball at
    np.linspace(0, len - 1, neighbours) (all of a ball with fewer)."""
    from egg.curvature import _spread

    rng = np.random.default_rng(neighbours)
    balls = [list(rng.permutation(5000)[:rng.integers(0, 400)]) for _ in range(60)] + [[]]
    near, used = _spread(balls, neighbours)
    for j, ball in enumerate(balls):
        pick = ball if len(ball) <= neighbours else [ball[k] for k in np.linspace(0, len(ball) - 1, neighbours).astype(int)]
        assert near[j, :len(pick)].tolist() == pick and used[j].sum() == len(pick) and not near[j, len(pick):].any()


@pytest.mark.parametrize("first_reach", [0.3, 1.3])
def test_shots_traced_short_first_land_where_full_traces_land(monkeypatch, first_reach):
    """A shot is traced first only as far as its target needs (``tol.shot_first_reach`` times the
    farthest corner of the target's box) and again in full where it did not cross: it lands
    where the full trace lands. With 0.3 most shots need the second trace; the example's
    corners lie inside the mesh, so the full traces run on beyond the patch."""
    import dataclasses

    from egg import distance_maps, geodesic_patch, geodesics, surface
    from egg.tolerances import tol

    ex = examples.get("pavilion")
    surf = surface.from_arrays(*examples.grid_mesh(ex.shape, ex.domain, (61, 43)))
    patch = geodesic_patch.build(surf, ex.corners)
    frame = distance_maps.family_frame(surf, patch, 0)
    starts = distance_maps.origins(surf, frame, np.linspace(0.05, 0.6, 5))
    thetas = [np.linspace(0.05, 3.1, 13)] * len(starts)
    monkeypatch.setattr(geodesics, "tol", dataclasses.replace(tol, shot_first_reach=first_reach))
    short = distance_maps.fire_many(surf, frame, starts, thetas, 1.5)
    monkeypatch.setattr(geodesics, "tol", dataclasses.replace(tol, shot_first_reach=1e9))
    full = distance_maps.fire_many(surf, frame, starts, thetas, 1.5)
    for a, b in zip(sum(short, []), sum(full, [])):
        assert a.where == b.where and a.where != "miss"
        assert a.length == pytest.approx(b.length, abs=1e-12) and a.u2 == pytest.approx(b.u2, abs=1e-12)
        np.testing.assert_allclose(a.shot.points, b.shot.points, atol=1e-12)
