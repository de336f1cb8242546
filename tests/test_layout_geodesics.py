"""Geodesics against closed forms: great circles on a sphere, straight lines in a plane."""

import numpy as np
import pytest
import trimesh

from egg import geodesics, polylines, surface


@pytest.fixture(scope="module")
def sphere():
    m = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    return surface.from_arrays(m.vertices, m.faces, path="sphere")


def test_shortest_path_on_sphere_is_great_circle_arc(sphere):
    rng = np.random.default_rng(1)
    for _ in range(5):
        a, b = rng.integers(len(sphere.vertices), size=2)
        pa, pb = sphere.vertices[a], sphere.vertices[b]
        central = np.arccos(np.clip(pa @ pb, -1, 1))
        if central > 2.5 or central < 0.3:
            continue
        path = geodesics.shortest_path(sphere, a, b)
        # the icosphere is inscribed: its geodesics are a little shorter than R * angle
        assert polylines.length(path) == pytest.approx(central, rel=5e-3)
        # and they lie in the plane through the centre and both ends
        n = np.cross(pa, pb)
        n /= np.linalg.norm(n)
        assert np.abs(path @ n).max() < 5e-3


def test_shot_on_a_plane_is_straight_and_stops_at_the_target():
    from egg.examples import grid_mesh

    vtx, fcs = grid_mesh(lambda a, b: np.stack([a, b, 0 * a], -1), (0, 1, 0, 1), (41, 41))
    flat = surface.from_arrays(vtx, fcs)
    target = polylines.sided_curve(np.array([[0.0, 0.8, 0], [1.0, 0.8, 0]]), np.array([[0, 0, 1.0]] * 2), sign=-1)
    face, bary, _ = flat.locate(np.array([[0.3, 0.1, 0.0]]))
    shot = geodesics.shoot(flat, [(face[0], bary[0])], np.array([[0.2, 0.7, 0.0]]), 2.0, target)[0]
    # straight line from (0.3, 0.1) along (0.2, 0.7) meets y = 0.8 at x = 0.5
    assert shot.points[-1] == pytest.approx([0.5, 0.8, 0.0], abs=1e-6)  # tracer precision
    assert shot.length == pytest.approx(np.hypot(0.2, 0.7), rel=1e-6)
    assert shot.s_target == pytest.approx(0.5, abs=1e-6)


@pytest.fixture(scope="module")
def pavilion():
    from egg import examples

    ex = examples.get("pavilion")
    vtx, fcs = examples.grid_mesh(ex.shape, ex.domain, (121, 86))
    surf = surface.from_arrays(vtx, fcs, path="pavilion")
    return surf, [surf.snap_to_vertex(c) for c in ex.corners]


def test_band_paths_are_the_whole_mesh_paths(pavilion, monkeypatch):
    """The edge-flip geodesics straightened on bands (as on meshes above 200k vertices) are the
    whole mesh's edge-flip geodesics: the four sides and the two diagonals over the bumps, where
    the Dijkstra path strays so far from the geodesic that the band has to grow."""
    from egg import geodesic_band

    surf, c = pavilion
    rounds = []
    band = geodesic_band.band
    monkeypatch.setattr(geodesic_band, "band", lambda *a: (lambda keep: rounds.append(keep.sum()) or keep)(band(*a)))
    monkeypatch.setattr(geodesic_band, "WHOLE_MESH_VERTICES", 0)
    for a, b in [(c[k], c[(k + 1) % 4]) for k in range(4)] + [(c[0], c[2]), (c[1], c[3])]:
        a, b = sorted((a, b))
        rounds.clear()
        got = geodesic_band.shortest_path(surf, a, b)
        want = np.asarray(surf.edge_flip.find_geodesic_path(a, b))
        assert polylines.length(got) == pytest.approx(polylines.length(want), rel=1e-9)
        assert got.shape == want.shape and np.abs(got - want).max() < 1e-12
        assert len(rounds) >= 1 and max(rounds) < 0.6 * len(surf.faces)  # a band, not the whole mesh
    assert len(rounds) >= 2  # the last diagonal needed a wider band


def test_band_never_crosses_the_border_it_left(pavilion):
    """The border of a band is where its faces meet faces outside it; the mesh's own rim is not."""
    from egg import geodesic_band

    surf, c = pavilion
    seeds = geodesic_band.edge_path(surf, c[0], c[1])
    keep = geodesic_band.band(surf, seeds, 0.02)
    border = geodesic_band.border_vertices(surf, keep)
    assert 0 < keep.sum() < len(surf.faces) and len(border) > 0
    inside = np.zeros(len(surf.vertices), bool)
    inside[surf.faces[keep]] = True
    outside = np.zeros(len(surf.vertices), bool)
    outside[surf.faces[~keep]] = True
    assert inside[border].all() and outside[border].all() and not np.isin(seeds, border).any()
    # every band vertex within 0.02 m of the seed path along the edges: its Euclidean distance too
    d = np.linalg.norm(surf.vertices[np.unique(surf.faces[keep])][:, None] - surf.vertices[seeds][None], axis=2)
    assert d.min(axis=1).max() <= 0.02 + 1e-12
