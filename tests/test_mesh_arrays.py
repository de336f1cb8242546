"""egg.mesh_arrays against trimesh, the library whose results it reproduces without importing it:
the same merged vertices and faces, the same kept pieces, the same vertex normals and mean
edge length, on meshes with repeated and unused vertices (an STL-like triangle soup), and the
same closest points on triangles, degenerate ones included."""

import numpy as np
import pytest
import trimesh

from egg import examples, mesh_arrays, surface


def _soup(seed: int):
    """The pavilion grid as a triangle soup, as STL files hold it: every face with its own three
    vertices, the faces shuffled, plus vertices no face uses."""
    rng = np.random.default_rng(seed)
    ex = examples.get("pavilion")
    v, f = examples.grid_mesh(ex.shape, ex.domain, (23, 17))
    f = f[rng.permutation(len(f))]
    soup = v[f.reshape(-1)]
    unused = rng.uniform(-1, 1, (40, 3))
    vertices = np.vstack([unused[:20], soup, unused[20:]])
    faces = np.arange(3 * len(f)).reshape(-1, 3) + 20
    return vertices, faces


@pytest.mark.parametrize("seed", [0, 1])
def test_merge_vertices_is_trimeshs(seed):
    vertices, faces = _soup(seed)
    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    mesh.merge_vertices()
    mesh.remove_unreferenced_vertices()
    v, f = mesh_arrays.merge_vertices(vertices, faces)
    assert len(v) == 23 * 17  # every grid vertex once
    np.testing.assert_array_equal(v, mesh.vertices)
    np.testing.assert_array_equal(f, mesh.faces)


def test_keep_faces_is_trimeshs():
    vertices, faces = mesh_arrays.merge_vertices(*_soup(2))
    keep = np.random.default_rng(3).random(len(faces)) < 0.4
    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    mesh.update_faces(keep)
    mesh.remove_unreferenced_vertices()
    v, f = mesh_arrays.keep_faces(vertices, faces, keep)
    np.testing.assert_array_equal(v, mesh.vertices)
    np.testing.assert_array_equal(f, mesh.faces)


def test_normals_areas_and_edges_are_trimeshs():
    surf = surface.load("example:dome")
    mesh = trimesh.Trimesh(surf.vertices, surf.faces, process=False, validate=False)
    np.testing.assert_allclose(surf.vertex_normals, mesh.vertex_normals, atol=1e-12)
    np.testing.assert_allclose(mesh_arrays.face_areas(surf.vertices, surf.faces), mesh.area_faces, rtol=1e-12)
    theirs = mesh.edges_unique  # each edge once, lower id first, in an order of trimesh's own
    np.testing.assert_array_equal(mesh_arrays.unique_edges(surf.faces, len(surf.vertices)),
                                  theirs[np.lexsort((theirs[:, 1], theirs[:, 0]))])
    assert surf.mean_edge_length == pytest.approx(float(mesh.edges_unique_length.mean()), rel=1e-12)


def test_normals_of_a_tilted_plane_are_its_normal():
    """Closed form: every vertex normal of a flat mesh is the plane's unit normal."""
    ex = examples.get("pavilion")
    v, f = examples.grid_mesh(lambda u, w: np.stack([u, w, 0 * u], -1), ex.domain, (9, 7))
    c, s = np.cos(0.3), np.sin(0.3)
    tilt = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    n = mesh_arrays.vertex_normals(v @ tilt.T, f)
    np.testing.assert_allclose(n, np.broadcast_to(tilt @ [0, 0, 1], n.shape), atol=1e-14)


def test_closest_points_are_trimeshs():
    """Random triangles and points reach every Voronoi region (vertices, edges, face); a tenth of
    the triangles are degenerate (a repeated corner, or three corners nearly on a line)."""
    rng = np.random.default_rng(4)
    tri, points = rng.normal(size=(20_000, 3, 3)), 2 * rng.normal(size=(20_000, 3))
    tri[:1000, 2] = tri[:1000, 0]
    tri[1000:2000, 2] = tri[1000:2000, 0] + 0.3 * (tri[1000:2000, 1] - tri[1000:2000, 0]) + 1e-12
    foot, bary = mesh_arrays.closest_points(tri, points)
    np.testing.assert_allclose(foot, trimesh.triangles.closest_point(tri, points), atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ijk->ik", bary, tri), foot, atol=1e-12)
    assert bary.min() >= 0 and np.allclose(bary.sum(axis=1), 1)
    on_face = (bary > 1e-9).all(axis=1)
    assert 0.05 < on_face.mean() < 0.95  # both the face's region and the others are tested


@pytest.mark.parametrize("nodes, pairs", [(1, 0), (10, 4), (2_000, 1_200), (2_000, 4_000), (50_000, 45_000)])
def test_components_are_scipys(nodes, pairs):
    """Random graphs from all isolated nodes to one giant component, and the faces of a mesh of
    three pieces: the labels of scipy's connected_components, numbered the same way."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(nodes + pairs)
    a, b = rng.integers(0, nodes, pairs), rng.integers(0, nodes, pairs)
    expected = connected_components(coo_matrix((np.ones(pairs), (a, b)), shape=(nodes, nodes)), directed=False)[1]
    np.testing.assert_array_equal(mesh_arrays.components(a, b, nodes), expected)


def test_a_mesh_of_three_pieces_has_three_face_components():
    v, f = examples.grid_mesh(examples.get("pavilion").shape, examples.get("pavilion").domain, (9, 7))
    pieces = [f, f + len(v), f + 2 * len(v)]
    faces = np.vstack([pieces[1], pieces[0], pieces[2]])
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    labels = surface.face_components(edges[:, 0] * (3 * len(v)) + edges[:, 1], len(faces))
    per_piece = [set(labels[k * len(f):(k + 1) * len(f)].tolist()) for k in range(3)]
    assert per_piece == [{0}, {1}, {2}]  # numbered by each piece's lowest face
