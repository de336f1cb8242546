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
