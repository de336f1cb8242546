"""Shortest geodesics between mesh vertices, straightened on a band of faces around them.

geometry-central's edge-flip solver (FlipOut, Sharp and Crane 2020) shortens the Dijkstra path
along mesh edges into a geodesic by flipping edges of an intrinsic triangulation. Its data
structures take about 3 kB per vertex of the mesh it is built on (3.3 GB at 1M vertices), so on
large meshes (more than :data:`WHOLE_MESH_VERTICES`) each path is straightened on a band:

1. the Dijkstra path along the edges from ``a`` to ``b`` (scipy, one search per source vertex,
   kept for the other paths from it);
2. the band: the faces whose three vertices lie within graph distance ``r`` of that path, with
   ``r`` = max(``tol.band_edges`` mean edges, ``tol.band_rel`` of the path's length);
3. the edge-flip solver on the band alone, from ``a`` to ``b``;
4. the band's border (its vertices that also belong to faces outside it) must stay more than
   ``tol.band_clearance`` mean edges away from the geodesic found (Euclidean distance, a lower
   bound of the distance on the surface): then the band did not hold the path back, and it is a
   geodesic of the whole mesh. Otherwise the band is centred on the path found, widened
   (``r`` times :data:`GROWTH`) and the path found again, until the band lets it be (at worst
   the band grows into the whole mesh, which is then solved whole).

On the meshes of the tests and the benchmark the result is the path of the edge-flip solver on
the whole mesh, point for point (``tests/test_layout_geodesics.py``).
"""

from __future__ import annotations

import numpy as np

from . import polylines
from .surface import Surface
from .tolerances import tol

#: meshes up to this many vertices are solved whole: the solver takes about 0.6 GB there, and
#: building it once costs less than the bands of the six paths of a patch (on the 50k-vertex
#: benchmark mesh 1.10 s for the whole mesh against 1.35 s for the bands, under the same load)
WHOLE_MESH_VERTICES = 200_000
#: how much wider each new band is than the last
GROWTH = 1.5


def prepare(surface: Surface) -> bool:
    """Build the whole-mesh solver now where :func:`shortest_path` would use it (a mesh of at
    most :data:`WHOLE_MESH_VERTICES`), so that processes forked afterwards share it; whether it
    did (else each path is found on a band of its own)."""
    if len(surface.vertices) > WHOLE_MESH_VERTICES:
        return False
    surface.edge_flip  # noqa: B018 - built for its cache
    return True


def shortest_path(surface: Surface, a: int, b: int) -> np.ndarray:
    """The edge-flip geodesic from vertex ``a`` to ``b`` as a polyline ``(n, 3)`` (m), found on a
    band of faces around the Dijkstra path (module docstring)."""
    import potpourri3d as pp3d

    if len(surface.vertices) <= WHOLE_MESH_VERTICES:
        return np.asarray(surface.edge_flip.find_geodesic_path(a, b), dtype=float)
    seeds = edge_path(surface, a, b)
    edge = surface.mean_edge_length
    radius = max(tol.band_edges * edge, tol.band_rel * float(polylines.length(surface.vertices[seeds])))
    while True:
        keep = band(surface, seeds, radius)
        if keep.all():  # the band has become the whole mesh
            return np.asarray(surface.edge_flip.find_geodesic_path(a, b), dtype=float)
        faces = surface.faces[keep]
        used = np.unique(faces)
        local = np.full(len(surface.vertices), -1, dtype=np.int64)
        local[used] = np.arange(len(used))
        try:
            solver = pp3d.EdgeFlipGeodesicSolver(surface.vertices[used], local[faces])
        except RuntimeError:  # a vertex where the band pinches (not a manifold): a wider band
            radius *= 2
            continue
        path = np.asarray(solver.find_geodesic_path(int(local[a]), int(local[b])), dtype=float)
        del solver
        border = surface.vertices[border_vertices(surface, keep)]
        if len(border) == 0 or _clearance(path, border) > tol.band_clearance * edge:
            return path
        seeds = np.unique(surface.vertex_tree.query(path)[1])  # recentred on the path found
        radius *= GROWTH


def _clearance(path: np.ndarray, border: np.ndarray) -> float:
    """Smallest distance (m) between the points of ``path`` and the ``border`` vertices."""
    from scipy.spatial import cKDTree

    return float(cKDTree(border).query(path)[0].min())


def edge_path(surface: Surface, a: int, b: int) -> np.ndarray:
    """Vertex ids of the shortest path along mesh edges from ``a`` to ``b`` (Dijkstra)."""
    pred = surface.edge_predecessors(a)
    path = [int(b)]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
        if path[-1] < 0:
            raise ValueError(f"vertex {b} cannot be reached from vertex {a} along the mesh edges")
    return np.array(path[::-1])


def band(surface: Surface, seeds: np.ndarray, radius: float) -> np.ndarray:
    """The faces (bool mask) whose three vertices lie within graph distance ``radius`` (m) of
    the vertices ``seeds``."""
    from scipy.sparse.csgraph import dijkstra

    dist = dijkstra(surface.edge_graph, directed=False, indices=seeds, limit=radius, min_only=True)
    return np.isfinite(dist)[surface.faces].all(axis=1)


def border_vertices(surface: Surface, keep: np.ndarray) -> np.ndarray:
    """Ids of the vertices of the faces ``keep`` (bool mask) that also belong to a face outside
    it: where the band ends inside the mesh (the mesh's own boundary is not a border)."""
    inside = np.zeros(len(surface.vertices), dtype=bool)
    inside[surface.faces[keep]] = True
    outside = np.zeros(len(surface.vertices), dtype=bool)
    outside[surface.faces[~keep]] = True
    return np.nonzero(inside & outside)[0]
