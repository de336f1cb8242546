"""The design surface: loading (OBJ, STL, PLY, OFF, GLB via trimesh), validation, and the
geodesic machinery built on it once (geometry-central's tracer and edge-flip solver).

Coordinates are metres inside; ``units`` scales the file's numbers on loading.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from . import mesh_arrays, obj
from .boundary import edge_keys
from .errors import EggFileError, MeshError
from .tolerances import tol
from .units import length_scale

SUPPORTED_FORMATS = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
EXAMPLE_PREFIX = "example:"


@dataclass
class Surface:
    """A validated triangle mesh in metres.

    ``vertices (n, 3) float``, ``faces (m, 3) int``; ``path`` and ``sha256`` identify the input.
    Heavy helpers (tracer, edge-flip solver, spatial trees) are built on first use and cached.
    """

    vertices: np.ndarray
    faces: np.ndarray
    path: str = "<arrays>"
    sha256: str = ""
    info: dict = field(default_factory=dict)

    @cached_property
    def mesh(self):
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """Unit vertex normals ``(n, 3)``, angle-weighted (:func:`egg.mesh_arrays.vertex_normals`)."""
        return mesh_arrays.vertex_normals(self.vertices, self.faces)

    @cached_property
    def mean_edge_length(self) -> float:
        """The mean edge length (m)."""
        return mesh_arrays.mean_edge_length(self.vertices, self.faces)

    @cached_property
    def tracer(self):
        import potpourri3d as pp3d

        return _geometry_central(pp3d.GeodesicTracer, self)

    @cached_property
    def edge_flip(self):
        import potpourri3d as pp3d

        return _geometry_central(pp3d.EdgeFlipGeodesicSolver, self)

    @cached_property
    def edge_graph(self):
        """The mesh edges as a sparse graph (scipy CSR, ``(n, n)``) weighted by their lengths (m):
        each face's three half-edges once (both directions of an inner edge of an oriented mesh)."""
        from scipy.sparse import csr_matrix

        i = self.faces.ravel()
        j = np.roll(self.faces, -1, axis=1).ravel()
        n = len(self.vertices)
        return csr_matrix((np.linalg.norm(self.vertices[i] - self.vertices[j], axis=1), (i, j)), shape=(n, n))

    def edge_predecessors(self, source: int) -> np.ndarray:
        """Predecessor of every vertex on the shortest edge paths from ``source`` (Dijkstra over
        :attr:`edge_graph`; -9999 where unreached), kept for the next path from ``source``."""
        from scipy.sparse.csgraph import dijkstra

        cache = self.__dict__.setdefault("_edge_predecessors", {})
        if source not in cache:
            cache[source] = dijkstra(self.edge_graph, directed=False, indices=int(source),
                                     return_predecessors=True)[1].astype(np.int32)
        return cache[source]

    @cached_property
    def vertex_tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self.vertices)

    @cached_property
    def face_tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self.vertices[self.faces].mean(axis=1))

    def prepare_geometry(self) -> "Surface":
        """Compute the normals and the mean edge length now rather than on first use (they are
        kept when the surface is pickled, e.g. sent from the process that loaded it; numpy alone
        computes them)."""
        for name in ("vertex_normals", "mean_edge_length"):
            getattr(self, name)
        return self

    def prepare_tracing(self) -> None:
        """Build what shooting geodesics needs (the tracer, the spatial trees and closest points,
        and :meth:`prepare_geometry`) now, once, rather than on first use."""
        self.prepare_geometry()
        self.tracer  # noqa: B018 - built for its cache
        self.vertex_tree  # noqa: B018
        self.locate(self.vertices[:1])

    def locate(self, points: np.ndarray, candidates: int = 12):
        """Closest surface points: ``(faces (k,), bary (k, 3), closest (k, 3))``.

        The closest point is searched on the ``candidates`` faces with the nearest centroids.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        _, near = self.face_tree.query(points, k=min(candidates, len(self.faces)))
        return mesh_arrays.closest_on_faces(self.vertices, self.faces, np.atleast_2d(near), points)

    def normals_at(self, points: np.ndarray) -> np.ndarray:
        """Unit surface normals ``(k, 3)`` at points on (or near) the surface: vertex normals
        interpolated over the closest face."""
        face, bary, _ = self.locate(points)
        n = np.einsum("ij,ijk->ik", bary, self.vertex_normals[self.faces[face]])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def nearest_vertex_normals(self, points: np.ndarray) -> np.ndarray:
        """Normals of the nearest vertices: cheap, for telling sides of curves apart."""
        _, j = self.vertex_tree.query(points)
        return self.vertex_normals[j]

    def snap_to_vertex(self, point) -> int:
        """Index of the mesh vertex nearest to a 3D point."""
        _, j = self.vertex_tree.query(np.asarray(point, dtype=float))
        return int(j)


def _geometry_central(kind, surface: "Surface"):
    """Build a geometry-central solver; its mesh assertions become a one-line MeshError."""
    try:
        return kind(surface.vertices, surface.faces)
    except RuntimeError as exc:
        reason = str(exc).split(" - ")[-1]
        raise MeshError(f"{surface.path}: geometry-central rejects the mesh ({reason}); make it a manifold, "
                        "consistently oriented triangle mesh") from None


def load(path: str, units: str = "m", component: str | None = None, refine: float | None = None,
         smooth: int | None = None) -> Surface:
    """Load and validate a surface file (or ``example:NAME``) and return it in metres.

    ``component="largest"`` keeps the largest connected piece of a mesh with several;
    ``refine`` (m) subdivides until no edge is longer than that; ``smooth`` is a number of
    Taubin smoothing iterations (:mod:`egg.smoothing`) against scanning noise.
    """
    if str(path).startswith(EXAMPLE_PREFIX):
        from . import examples

        vertices, faces = examples.mesh(str(path)[len(EXAMPLE_PREFIX):])
        digest = hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest()
        surf = from_arrays(vertices, faces, path=str(path), sha256=digest, component=component, refine=refine,
                           smooth=smooth)
        surf.info.update(units="m", component=component, refine=refine, smooth=smooth)
        return surf
    file = Path(path)
    if not file.is_file():
        raise EggFileError(f"{file}: no such surface file; check the path, or use example:pavilion (see `egg examples`)")
    if file.suffix.lower() not in SUPPORTED_FORMATS:
        raise EggFileError(f"{file}: unsupported format {file.suffix!r}; export the surface as {', '.join(SUPPORTED_FORMATS)}")
    raw = file.read_bytes()
    if not raw.strip():
        raise EggFileError(f"{file}: the file is empty; export the surface again")
    vertices, faces = _read_mesh(file, raw)
    vertices = vertices * length_scale(units)
    surf = from_arrays(vertices, faces, path=str(file.resolve()), sha256=hashlib.sha256(raw).hexdigest(),
                       component=component, refine=refine, smooth=smooth)
    surf.info.update(units=units, component=component, refine=refine, smooth=smooth)
    return surf


def load_recorded(record: dict) -> Surface:
    """The surface a design was laid out on, from design.json's ``surface`` record: the same
    file with the same ``units``, ``component``, ``refine`` and ``smooth`` options (metres, as at
    layout)."""
    path = record.get("path", "")
    surf = load(path, units=record.get("units", "m"), component=record.get("component"),
                refine=record.get("refine"), smooth=record.get("smooth"))
    if record.get("sha256") and surf.sha256 != record["sha256"]:
        raise EggFileError(f"{path}: the surface file changed since the layout (sha256 differs); "
                           "re-run `egg layout` on it")
    return surf


def _read_mesh(file: Path, raw: bytes):
    """Vertices and faces of a mesh file (its own units): plain OBJ files by :mod:`egg.obj`,
    everything else by trimesh (without processing, so the arrays are the file's)."""
    plain = obj.read_plain(raw) if file.suffix.lower() == ".obj" else None
    if plain is not None:
        return plain
    import trimesh

    try:
        loaded = trimesh.load(file, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many kinds for a corrupt file
        raise EggFileError(f"{file}: cannot read it as a mesh ({type(exc).__name__}: {exc}); re-export it") from None
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float)
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise EggFileError(f"{file}: the file holds no triangles; export the surface as a triangle mesh")
    return vertices, faces


def face_components(edge_of: np.ndarray, count: int) -> np.ndarray:
    """Connected-component label of each of ``count`` faces, faces joined across shared edges;
    ``edge_of (3 count,)`` is the edge id of edge k of face i at row 3i + k (every edge in at
    most two faces). Labels follow the lowest face of each component, as in trimesh."""
    order = np.argsort(edge_of, kind="stable")
    pair = np.nonzero(edge_of[order[1:]] == edge_of[order[:-1]])[0]
    a, b = order[pair] // 3, order[pair + 1] // 3
    return mesh_arrays.components(a, b, count)


def from_arrays(vertices, faces, path: str = "<arrays>", sha256: str = "", component: str | None = None,
                refine: float | None = None, smooth: int | None = None) -> Surface:
    """Validate arrays and make a :class:`Surface` (metres), refined (``refine``, m) and then
    smoothed (``smooth`` Taubin iterations) when asked. Raises :class:`MeshError`."""
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise MeshError(f"{path}: expected triangles with 3D vertices; triangulate the surface before export")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise MeshError(f"{path}: {bad.sum()} vertices have NaN or infinite coordinates (first: vertex {np.argmax(bad)}); fix or remove them in the modeller")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{path}: faces refer to vertices that do not exist; re-export the mesh")
    vertices, faces = mesh_arrays.merge_vertices(vertices, faces)  # STL and some OBJ exports repeat vertices per face
    areas = mesh_arrays.face_areas(vertices, faces)
    degenerate = areas <= tol.degenerate_area_rel * max(areas.mean(), 1e-300)
    degenerate |= (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    if degenerate.any():
        raise MeshError(f"{path}: {degenerate.sum()} degenerate (zero-area) faces, first face {np.argmax(degenerate)}; remove them (in trimesh: mesh.update_faces(mesh.area_faces > {tol.degenerate_area_rel:g} * mesh.area_faces.mean()); mesh.remove_unreferenced_vertices(), the test used here) or remesh")
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # row 3i + k: edge k of face i
    _, edge_of, counts = np.unique(edge_keys(np.sort(directed, axis=1), len(vertices)), return_inverse=True,
                                   return_counts=True)
    if (counts > 2).any():
        raise MeshError(f"{path}: {(counts > 2).sum()} non-manifold edges (shared by more than two faces); make the surface a single sheet in the modeller")
    _, dcounts = np.unique(edge_keys(directed, len(vertices)), return_counts=True)
    if (dcounts > 1).any():
        raise MeshError(f"{path}: the faces are not consistently oriented ({(dcounts > 1).sum()} edges run the same way in two faces); "
                        "unify the normals in the modeller (or trimesh.repair.fix_winding)")
    labels = face_components(edge_of, len(faces))
    pieces = np.bincount(labels)
    if len(pieces) > 1:
        if component != "largest":
            raise MeshError(f"{path}: the mesh has {len(pieces)} separate pieces; join them, or pass --component largest to keep the biggest")
        vertices, faces = mesh_arrays.keep_faces(vertices, faces, labels == np.argmax(pieces))
    if refine is not None:
        if refine <= 0:
            raise MeshError(f"--refine must be a positive length, got {refine}")
        import trimesh

        vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=refine, max_iter=20)
    if smooth:
        from .smoothing import taubin

        vertices = taubin(vertices, np.asarray(faces), smooth)
    return Surface(np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, dtype=np.int64),
                   path=path, sha256=sha256)
