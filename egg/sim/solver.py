"""Static equilibrium by a damped Newton method with a line search (TOG 2020, Section 5).

Each iteration solves (H + lambda D) d = -g on the free DOFs (:mod:`egg.sim.linear`): H is the
sparse Hessian, scattered into a fixed pattern and factorised by CHOLMOD's supernodal Cholesky.
Far from equilibrium H is positive semi-definite by construction: stretching exact but with
the negative geometric stiffness of compressed edges dropped (``project_stretch``, which tames
the stiff axial terms), Gauss-Newton for bending, twisting, connections and supports, the
sliding terms exact but without the negative curvature of the friction hump at a vertex. After
a full, undamped step (the Newton regime) the dropped parts are added back (``curvature``: the
compressed edges, the hump, for bending the moments times the second derivatives of the
curvatures through theta, :func:`egg.sim.rods.bend_twist_terms`, for screws and supports
their forces times the second derivatives of the points and normals through u and theta,
:func:`egg.sim.connections.end_second_derivatives`), when H stays positive
definite: the Gauss-Newton Hessian alone converges only linearly where the grid is soft (we
measured the generalised eigenvalues of H_true against H between 0.37 and 1.66 at the mu = 1
equilibrium of the 6 + 6 pavilion deployed from flat, 20 points, and 0.88 to 1.09 completed), so
the tail of a solve took tens of iterations. D is the diagonal of H and lambda a
Levenberg-Marquardt shift, raised tenfold whenever the factorisation finds H + lambda D not
positive definite (the inertia fallback) and lowered after full steps. A backtracking Armijo
line search on the energy follows; steps that would turn an edge by more than ``max_turn``
radians are shortened first, and a sliding end is kept within half its distance to the notch
bound it moves towards (the barrier is infinite there: before, one end at its bound halved the
whole step five or six times while the flat grid deployed). The energy never rises: every
accepted step lowers it by the Armijo amount, except at the very end, where the predicted
decrease is below the round-off of the energy (1e-13 |E|): there a full step is accepted if it
lowers the residual force and the energy does not rise beyond that round-off.

Convergence is declared only when the largest residual force (gradient entries; twist and
sliding entries divided by the mean edge length to make them forces) is below
``gtol * F`` with F = max(weight, B1 / L^2) of the structure, or below the round-off floor of
the stiffest spring, ``1e3 eps max(EA / l) * size`` (forces below it are noise of double
precision). Anything else is reported as not converged, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import EggValueError
from ..tolerances import tol
from .connections import connection_stencils
from .energy import FrameState, evaluate, initial_frames
from .linear import FACTORIZATIONS, HessianPattern, cholmod_available, newton_direction, superlu_direction

#: the corrections the previous solver (``factorization="superlu"``) had in its Hessian: the
#: exact stretching (with ``project_stretch=False``) and sliding terms, Gauss-Newton bending
PREVIOUS_EXACT = ("stretch", "sliding")


@dataclass(frozen=True)
class SolverOptions:
    gtol: float = tol.sim_force_rel  # residual force tolerance relative to the force scale
    max_iter: int = 300
    max_turn: float = 0.5       # radians an edge may turn in one step
    max_twist_step: float = 1.0  # radians of theta per step
    max_slide_step: float = 0.45  # edge units per step
    armijo: float = 1e-4
    min_step: float = 1e-10
    damping0: float = 0.0
    project_stretch: bool = True  # drop the negative geometric stiffness of compressed edges
    curvature: bool = True  # in the Newton regime, the exact Hessian (see the module doc)
    factorization: str = "cholmod"  # or "superlu", the previous solver (see egg.sim.linear)


@dataclass
class Result:
    """Outcome of :func:`solve`. Energies in J, forces in N."""

    z: np.ndarray
    frames: FrameState
    converged: bool
    iterations: int
    energy: float
    residual: float            # largest residual force, N
    tolerance: float           # the force it had to reach, N
    status: str
    energies: list = field(default_factory=list)  # energy after each accepted step
    parts: dict = field(default_factory=dict)
    system: object = None

    def positions(self) -> np.ndarray:
        """(n, 3) vertex positions, metres."""
        return self.z[: 3 * self.system.n_vertices].reshape(-1, 3)

    def rod_points(self, rod: int) -> np.ndarray:
        v0, k = self.system.rod_vertices[rod]
        return self.positions()[v0: v0 + k]


def residual_force(system, g: np.ndarray) -> float:
    """Largest entry of the gradient on free DOFs, as a force (N)."""
    free = ~system.fixed
    scale = np.ones(system.ndof)
    scale[system.theta_offset:] = 1.0 / max(float(np.mean(system.rest)), 1e-12)
    gs = np.abs(g * scale)[free]
    return float(gs.max()) if gs.size else 0.0


def tolerance(system, opts: SolverOptions) -> float:
    """The residual force (N) a solution must reach (see the module docstring)."""
    size = float(np.linalg.norm(np.ptp(system.x0, axis=0))) or 1.0
    floor = 1e3 * np.finfo(float).eps * float(np.max(system.EA / system.rest)) * size
    return max(opts.gtol * system.force_scale(), floor)


def _step_cap(system, fr, z, dz, opts) -> float:
    """Largest alpha <= 1 keeping edge turns, twist and sliding steps moderate."""
    n = system.n_vertices
    dx = dz[: 3 * n].reshape(-1, 3)
    de = dx[system.edges[:, 1]] - dx[system.edges[:, 0]]
    turn = np.linalg.norm(de, axis=1) / fr["length"]
    cap = 1.0
    if turn.size and turn.max() > opts.max_turn:
        cap = min(cap, opts.max_turn / turn.max())
    dth = np.abs(dz[system.theta_offset: system.u_offset])
    if dth.size and dth.max() > opts.max_twist_step:
        cap = min(cap, opts.max_twist_step / dth.max())
    du = np.abs(dz[system.u_offset:])
    if du.size and du.max() > opts.max_slide_step:
        cap = min(cap, opts.max_slide_step / du.max())
    return cap


def _inside_notches(system, z: np.ndarray, z_try: np.ndarray) -> np.ndarray:
    """z_try with every sliding coordinate kept within half its distance to the notch bound
    it moves towards (the barrier E_n is infinite at the bound): a step that would carry an
    end out of its notch moves that end only, instead of shortening the whole step."""
    slide = system.ends["u_dof"] >= 0
    if not np.any(slide):
        return z_try
    dof = system.ends["u_dof"][slide]
    u, lo, hi = z[dof], system.ends["lo"][slide], system.ends["hi"][slide]
    out = z_try.copy()
    out[dof] = np.clip(z_try[dof], u - 0.5 * (u - lo), u + 0.5 * (hi - u))
    return out


def hessian_pattern(system) -> HessianPattern:
    """The :class:`~egg.sim.linear.HessianPattern` of ``system``, made by its first solve and
    kept on it (``system.linear``): every stage of a continuation shares one symbolic analysis."""
    if system.linear is None:
        system.linear = HessianPattern(system, connection_stencils(system))
    return system.linear


def solve(system, z0: np.ndarray | None = None, frames: FrameState | None = None,
          options: SolverOptions = SolverOptions(), load: float = 1.0,
          targets: dict | None = None, callback=None) -> Result:
    """Find a static equilibrium of ``system`` starting from z0 (default: its initial state)
    with reference frames ``frames`` (default: the initial ones; pass a previous
    :class:`Result`'s ``z`` and ``frames`` to warm-start from it).

    ``callback(iteration, energy, residual)`` is called after every accepted step.
    """
    opts = options
    if opts.factorization not in FACTORIZATIONS:
        raise EggValueError(f"factorization {opts.factorization!r} is not one of {', '.join(FACTORIZATIONS)}")
    cholmod = opts.factorization == "cholmod" and cholmod_available()
    pattern = hessian_pattern(system) if cholmod else None
    z = system.z0() if z0 is None else z0.copy()
    state = initial_frames(system) if frames is None else frames
    free = ~system.fixed
    tol = tolerance(system, opts)

    def at(zz):
        return evaluate(system, zz, state, load=load, targets=targets, project_stretch=opts.project_stretch)

    terms, fr, state = at(z)
    energy = terms.energy
    energies = [energy]
    damping = opts.damping0
    status = "iteration limit reached"
    converged = False
    it = 0
    res = residual_force(system, terms.grad)
    newton = False  # the last step was a full, undamped one: the curvature blocks may be used
    for it in range(1, opts.max_iter + 1):
        if res <= tol:
            converged, status, it = True, "converged", it - 1
            break
        g = terms.grad
        d_free = None
        if cholmod and opts.curvature and newton:
            d_free, _ = newton_direction(pattern, pattern.values(terms.blocks), g[free], 0.0, shift=False)
        if d_free is None and cholmod:
            d_free, damping = newton_direction(pattern, pattern.values(terms.semidefinite_blocks()), g[free], damping)
        elif d_free is None:
            d_free, damping = superlu_direction(terms.hessian(terms.semidefinite_blocks(PREVIOUS_EXACT)), g, free, damping)
        dz = np.zeros(system.ndof)
        dz[free] = d_free
        slope = float(g @ dz)
        alpha = _step_cap(system, fr, z, dz, opts)
        accepted = False
        roundoff = 1e-13 * max(abs(energy), 1e-300)
        if -slope <= roundoff:
            # the predicted decrease is below the round-off of the energy: the energy cannot
            # judge the step, so accept the full step if it lowers the residual force and the
            # energy does not rise beyond its round-off
            z_try = z + alpha * dz
            t_terms, t_fr, t_state = at(z_try)
            e_try = t_terms.energy
            if e_try <= energy + roundoff and residual_force(system, t_terms.grad) < res:
                accepted = True
                alpha = opts.min_step / 2  # skip the energy line search below
        while not accepted and alpha >= opts.min_step:
            z_try = _inside_notches(system, z, z + alpha * dz) if cholmod else z + alpha * dz
            t_terms, t_fr, t_state = at(z_try)
            e_try = t_terms.energy
            if np.isfinite(e_try) and e_try <= energy + opts.armijo * alpha * slope:
                accepted = True
                break
            alpha *= 0.5
        newton = accepted and (alpha >= 1.0 or alpha < opts.min_step) and damping == 0.0
        if not accepted:
            status = "line search failed (no energy decrease along the Newton direction)"
            if damping < 1e10:
                damping = max(1e-6, damping * 100.0)
                continue
            break
        z, terms, fr, state, energy = z_try, t_terms, t_fr, t_state, e_try
        energies.append(energy)
        damping = damping * 0.1 if alpha >= 1.0 or alpha < opts.min_step else damping
        if damping < 1e-12:
            damping = 0.0
        res = residual_force(system, terms.grad)
        if callback is not None:
            callback(it, energy, res)
    else:
        if res <= tol:
            converged, status = True, "converged"
    return Result(z=z, frames=state, converged=converged, iterations=it, energy=energy,
                  residual=res, tolerance=tol, status=status, energies=energies,
                  parts=dict(terms.parts), system=system)
