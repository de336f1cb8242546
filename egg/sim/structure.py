"""Build a structure by hand: rods, connections, supports, fixed ends, gravity.

This is the Python API under ``egg simulate`` (``model.py`` builds the same from a
design.json). Lengths in metres, angles in radians, forces in newtons::

    from egg.sim import Section, Structure, solve
    s = Structure(gravity=(0, 0, -9.81))
    sec = Section.from_material(0.01, 0.001, "limewood")
    r = s.add_rod([[0, 0, 0], [0.5, 0, 0]], sec, normal=(0, 0, 1), n=41)
    s.clamp(r, end=0)
    result = solve(s.build())

:meth:`Structure.build` compiles everything into a flat :class:`System` of numpy arrays that the
energy terms and the solver work on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import EggValueError
from ..tolerances import tol
from .frames import edge_vectors, initial_director
from .section import Section
from .sliding import FRICTION_EPS, FRICTION_MU


@dataclass
class _Rod:
    points: np.ndarray
    section: Section
    normals: np.ndarray
    rest_lengths: np.ndarray
    name: str


@dataclass
class System:
    """Flat arrays of a structure (all rods concatenated). Units SI.

    DOF vector: 3 per vertex (positions), then one twist angle per edge, then one sliding
    coordinate (in edge units of its rod) per sliding connection end.
    """

    x0: np.ndarray            # (n, 3) initial vertex positions
    d1: np.ndarray            # (m, 3) initial reference directors (adapted to x0)
    edges: np.ndarray         # (m, 2)
    rest: np.ndarray          # (m,)
    EA: np.ndarray            # (m,)
    bends: np.ndarray         # (b, 3) vertex ids of interior vertices with neighbours
    bend_edges: np.ndarray    # (b, 2)
    voronoi: np.ndarray       # (b,)
    B1: np.ndarray
    B2: np.ndarray
    GJ: np.ndarray
    kappa_bar: np.ndarray     # (b, 2)
    twist_bar: np.ndarray     # (b,)
    mass: np.ndarray          # (n,) lumped vertex masses, kg
    rod_vertices: list        # per rod: (first vertex, count)
    rod_edges: list           # per rod: (first edge, count)
    sections: list
    rod_names: list
    ends: dict                # connection ends and supports: arrays, see Structure.build
    connections: dict
    anchors: dict
    fixed: np.ndarray         # (ndof,) bool
    gravity: np.ndarray       # (3,) m/s^2
    friction_mu: float
    friction_eps: float
    ndof: int
    theta_offset: int
    u_offset: int
    loads: np.ndarray = None    # (n, 3) external vertex forces, N
    theta0: np.ndarray = None   # (m,) initial twist angles, radians
    linear: object = field(default=None, repr=False, compare=False)  # egg.sim.linear.HessianPattern, made by solve

    @property
    def n_vertices(self) -> int:
        return len(self.x0)

    def z0(self) -> np.ndarray:
        z = np.zeros(self.ndof)
        z[: 3 * self.n_vertices] = self.x0.ravel()
        if self.theta0 is not None:
            z[self.theta_offset: self.u_offset] = self.theta0
        slide = self.ends["u_dof"] >= 0
        z[self.ends["u_dof"][slide]] = self.ends["u0"][slide]
        return z

    def force_scale(self) -> float:
        """A force (N) to judge residual forces against: weight or bending force scale."""
        weight = float(np.sum(self.mass) * np.linalg.norm(self.gravity))
        if self.loads is not None:
            weight += float(np.sum(np.linalg.norm(self.loads, axis=1)))
        bend = max(float(np.max(self.B1)) if len(self.B1) else 0.0, 1e-30)
        length = max(float(np.sum(self.rest)) / max(len(self.rod_edges), 1), 1e-9)
        return max(weight, bend / length**2)


@dataclass
class Structure:
    """A structure under construction. ``gravity`` in m/s^2 (a vector).

    ``friction_mu``/``friction_eps`` are the pseudo-friction constants of sliding ends
    (TOG 2020, Section 5: mu = 0.1, eps = 1e-4).
    """

    gravity: tuple = (0.0, 0.0, 0.0)
    friction_mu: float = FRICTION_MU
    friction_eps: float = FRICTION_EPS
    connection_stiffness: float = 1.0
    support_stiffness: float = 1.0
    rods: list = field(default_factory=list)
    _ends: list = field(default_factory=list)
    _connections: list = field(default_factory=list)
    _anchors: list = field(default_factory=list)
    _fixed: list = field(default_factory=list)
    _loads: list = field(default_factory=list)
    _twists: list = field(default_factory=list)

    # -- rods ------------------------------------------------------------------------------
    def add_rod(self, points, section: Section, normal=(0.0, 0.0, 1.0), n: int | None = None,
                name: str | None = None, length: float | None = None) -> int:
        """Add a lamella whose initial centreline is the polyline ``points`` (k, 3) in metres.

        ``n`` resamples it to n vertices equally spaced in arc length. The rest shape is
        straight (a lamella cut flat) with the polyline's length, or ``length`` (m) if given
        (then with n equal edges). ``normal`` is the initial lamella normal m1, (3,) or one per
        input point. Returns the rod index.
        """
        pts = np.asarray(points, float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise EggValueError("a rod needs a polyline of at least 2 points as a (k, 3) array")
        nrm = np.asarray(normal, float)
        nrm = np.broadcast_to(nrm, pts.shape) if nrm.ndim == 1 else nrm
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg <= 0):
            raise EggValueError("rod polyline has repeated points; remove duplicate points")
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if n is not None:
            if n < 3:
                raise EggValueError("a rod needs at least 3 vertices; raise n")
            s_new = np.linspace(0.0, s[-1], n)
            pts = np.stack([np.interp(s_new, s, pts[:, k]) for k in range(3)], 1)
            nrm = np.stack([np.interp(s_new, s, nrm[:, k]) for k in range(3)], 1)
            rest = np.full(n - 1, (s[-1] if length is None else length) / (n - 1))
        else:
            rest = seg if length is None else seg * (length / s[-1])
        self.rods.append(_Rod(pts, section, np.asarray(nrm, float), rest, name or f"rod {len(self.rods)}"))
        return len(self.rods) - 1

    def end_rod(self, end: int) -> int:
        """The rod a connection or support end lies on."""
        return self._ends[end][0]

    def rod_length(self, rod: int) -> float:
        return float(np.sum(self.rods[rod].rest_lengths))

    def _edge_coordinate(self, rod: int, s: float) -> float:
        """Arc length s (m, along the rest rod) -> coordinate in edge units (edge id + beta)."""
        rest = self.rods[rod].rest_lengths
        cum = np.concatenate([[0.0], np.cumsum(rest)])
        if not (-tol.sim_on_rod <= s <= cum[-1] + tol.sim_on_rod):
            raise EggValueError(f"position {s:.4f} m is outside rod {rod} (length {cum[-1]:.4f} m)")
        j = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(rest) - 1))
        return j + (s - cum[j]) / rest[j]

    def _add_end(self, rod: int, s: float, slide) -> int:
        if not 0 <= rod < len(self.rods):
            raise EggValueError(f"no rod {rod}; add the rod first")
        u = self._edge_coordinate(rod, s)
        lo = hi = np.nan
        if slide is not None:
            lo, hi = (self._edge_coordinate(rod, float(v)) for v in sorted(slide))
            if not lo < u < hi:
                raise EggValueError(f"sliding end at {s} m must lie strictly inside its notch {slide}; widen the notch")
        self._ends.append((rod, u, slide is not None, lo, hi))
        return len(self._ends) - 1

    # -- connections, supports, fixed DOFs -----------------------------------------------------
    def add_connection(self, rod_a: int, s_a: float, rod_b: int, s_b: float, slide_a=None,
                       slide_b=None, offset: float | None = None) -> int:
        """Screw rod_b onto rod_a: q_b = q_a + offset m1_a and m1_b = m1_a (TOG 2020, E_q).

        s_a, s_b: arc lengths (m) of the screw on each rest rod. slide_a/slide_b: ``(lo, hi)``
        arc-length bounds of a notch on that rod (the end then slides). ``offset`` defaults to
        the distance of the two centrelines, (h_a + h_b) / 2. Members rotate about the screw.
        """
        ea = self._add_end(rod_a, s_a, slide_a)
        eb = self._add_end(rod_b, s_b, slide_b)
        if offset is None:
            offset = 0.5 * (self.rods[rod_a].section.thickness + self.rods[rod_b].section.thickness)
        self._connections.append((ea, eb, float(offset)))
        return len(self._connections) - 1

    def add_support(self, rod: int, s: float, point=None, normal=None) -> int:
        """Anchor the rod's material point s (m) at ``point`` and its normal m1 to ``normal``.

        A support of the paper (E_a): position and tangent plane. Either may be None (free).
        ``point`` defaults to the initial position.
        """
        end = self._add_end(rod, s, None)
        self._anchors.append((end, None if point is None else np.asarray(point, float),
                              None if normal is None else np.asarray(normal, float) / np.linalg.norm(normal)))
        return len(self._anchors) - 1

    def fix(self, rod: int, vertices=(), twists=(), axes=(0, 1, 2)) -> None:
        """Hold vertex coordinates (``axes`` of each vertex) and edge twist angles of a rod
        exactly (Dirichlet conditions). Vertex and edge ids are local to the rod; negative
        ids count from the end."""
        self._fixed.append((rod, tuple(vertices), tuple(twists), tuple(axes)))

    def add_load(self, rod: int, vertex: int, force) -> None:
        """A constant external force (N, a 3-vector) on a vertex of a rod (negative ids from the end)."""
        self._loads.append((rod, int(vertex), np.asarray(force, float)))

    def set_twist(self, rod: int, edge: int, angle: float) -> None:
        """Initial twist angle (radians) of an edge's material frame; hold it with ``fix(twists=)``."""
        self._twists.append((rod, int(edge), float(angle)))

    def clamp(self, rod: int, end: int = 0) -> None:
        """A built-in (clamped) end: the first (end=0) or last (end=-1) two vertices and edge."""
        n = len(self.rods[rod].points)
        if end == 0:
            self.fix(rod, (0, 1), (0,))
        else:
            self.fix(rod, (n - 2, n - 1), (n - 2,))

    # -- compile -------------------------------------------------------------------------------
    def build(self) -> System:
        """Compile into flat arrays (the energy and solver input)."""
        if not self.rods:
            raise EggValueError("the structure has no rods; add one with add_rod")
        xs, d1s, edges, rest, EA, bends, bedges, vor, B1, B2, GJ, mass = ([] for _ in range(12))
        rod_v, rod_e = [], []
        nv = ne = 0
        for rod in self.rods:
            k = len(rod.points)
            sec = rod.section
            e_ids = np.stack([np.arange(k - 1), np.arange(1, k)], 1) + nv
            _, _, t = edge_vectors(rod.points, e_ids - nv)
            nrm_e = 0.5 * (rod.normals[:-1] + rod.normals[1:])
            d1s.append(initial_director(t, nrm_e))
            xs.append(rod.points)
            edges.append(e_ids)
            rest.append(rod.rest_lengths)
            EA.append(np.full(k - 1, sec.EA))
            bends.append(np.stack([np.arange(k - 2), np.arange(1, k - 1), np.arange(2, k)], 1) + nv)
            bedges.append(np.stack([np.arange(k - 2), np.arange(1, k - 1)], 1) + ne)
            vor.append(0.5 * (rod.rest_lengths[:-1] + rod.rest_lengths[1:]))
            B1.append(np.full(k - 2, sec.B1))
            B2.append(np.full(k - 2, sec.B2))
            GJ.append(np.full(k - 2, sec.GJ))
            m = np.zeros(k)
            m[:-1] += 0.5 * rod.rest_lengths * sec.mass_per_length
            m[1:] += 0.5 * rod.rest_lengths * sec.mass_per_length
            mass.append(m)
            rod_v.append((nv, k))
            rod_e.append((ne, k - 1))
            nv += k
            ne += k - 1
        cat = np.concatenate
        bends_a = cat(bends)
        theta_offset = 3 * nv
        u_offset = theta_offset + ne
        # connection ends
        n_end = len(self._ends)
        ends = {
            "rod": np.array([e[0] for e in self._ends], int).reshape(n_end),
            "u0": np.array([e[1] for e in self._ends], float).reshape(n_end),
            "lo": np.array([e[3] for e in self._ends], float).reshape(n_end),
            "hi": np.array([e[4] for e in self._ends], float).reshape(n_end),
            "u_dof": np.full(n_end, -1, int),
        }
        slide = np.array([e[2] for e in self._ends], bool).reshape(n_end)
        ends["u_dof"][slide] = u_offset + np.arange(int(slide.sum()))
        ends["first_edge"] = np.array([rod_e[r][0] for r in ends["rod"]], int).reshape(n_end)
        ends["n_edges"] = np.array([rod_e[r][1] for r in ends["rod"]], int).reshape(n_end)
        # weight w of the sliding energies (see sliding.py): chosen so that with mu = 0.1 the
        # energy barrier of one vertex, 0.85 w, equals the work of the force B1 / L^2 (the
        # rod's bending force scale) over one edge l: w = B1 l / (0.85 L^2)
        rest_a = cat(rest)

        def _w(r):
            rl = self.rods[r].rest_lengths
            return self.rods[r].section.B1 * float(np.mean(rl)) / (0.848 * float(np.sum(rl)) ** 2)

        ends["energy_scale"] = np.array([_w(r) for r in ends["rod"]], float).reshape(n_end)
        ndof = u_offset + int(slide.sum())
        # penalty weights: lambda1 = c EA / l (N/m), lambda2 = c B2 / l (J) (TOG 2020, E_q, E_a)

        def lam(end_ids, c):
            secs = [self.rods[ends["rod"][i]].section for i in end_ids]
            ls = [float(np.mean(self.rods[ends["rod"][i]].rest_lengths)) for i in end_ids]
            return (np.array([c * s.EA / (2 * l) for s, l in zip(secs, ls)]).reshape(-1),
                    np.array([c * s.B2 / (2 * l) for s, l in zip(secs, ls)]).reshape(-1))

        con = np.array([(a, b) for a, b, _ in self._connections], int).reshape(-1, 2)
        l1a, l2a = lam(con[:, 0], self.connection_stiffness)
        l1b, l2b = lam(con[:, 1], self.connection_stiffness)
        connections = {
            "ends": con,
            "offset": np.array([o for _, _, o in self._connections], float),
            "lambda1": np.minimum(l1a, l1b) if len(con) else np.zeros(0),
            "lambda2": np.minimum(l2a, l2b) if len(con) else np.zeros(0),
        }
        anc_end = np.array([a[0] for a in self._anchors], int)
        x_all = cat(xs)
        pts, has_p, nrms, has_n = [], [], [], []
        for end, p, nvec in self._anchors:
            has_p.append(p is not None)
            has_n.append(nvec is not None)
            if p is None:
                r, u = ends["rod"][end], ends["u0"][end]
                j = int(np.clip(np.floor(u), 0, rod_e[r][1] - 1))
                a = rod_v[r][0] + j
                beta = u - j
                p = (1 - beta) * x_all[a] + beta * x_all[a + 1]
            pts.append(p)
            nrms.append(np.zeros(3) if nvec is None else nvec)
        l1, l2 = lam(anc_end, self.support_stiffness)
        anchors = {
            "end": anc_end,
            "point": np.array(pts, float).reshape(-1, 3),
            "normal": np.array(nrms, float).reshape(-1, 3),
            "has_point": np.array(has_p, bool),
            "has_normal": np.array(has_n, bool),
            "lambda1": l1,
            "lambda2": l2,
        }
        fixed = np.zeros(ndof, bool)
        for rod, verts, twists, axes in self._fixed:
            v0, nvr = rod_v[rod]
            e0, ner = rod_e[rod]
            for v in verts:
                for ax in axes:
                    fixed[3 * (v0 + v % nvr) + ax] = True
            for e in twists:
                fixed[theta_offset + e0 + e % ner] = True
        loads = np.zeros((nv, 3))
        for rod, v, force in self._loads:
            v0, nvr = rod_v[rod]
            loads[v0 + v % nvr] += force
        theta0 = np.zeros(ne)
        for rod, e, angle in self._twists:
            e0, ner = rod_e[rod]
            theta0[e0 + e % ner] = angle
        nb = len(bends_a)
        return System(
            x0=x_all, d1=cat(d1s), edges=cat(edges), rest=rest_a, EA=cat(EA), bends=bends_a,
            bend_edges=cat(bedges), voronoi=cat(vor), B1=cat(B1), B2=cat(B2), GJ=cat(GJ),
            kappa_bar=np.zeros((nb, 2)), twist_bar=np.zeros(nb), mass=cat(mass),
            rod_vertices=rod_v, rod_edges=rod_e, sections=[r.section for r in self.rods],
            rod_names=[r.name for r in self.rods], ends=ends, connections=connections,
            anchors=anchors, fixed=fixed, gravity=np.asarray(self.gravity, float),
            friction_mu=float(self.friction_mu), friction_eps=float(self.friction_eps),
            ndof=ndof, theta_offset=theta_offset, u_offset=u_offset, loads=loads, theta0=theta0,
        )
