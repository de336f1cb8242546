"""Tolerances in one place (the trimesh ``tol`` pattern). Lengths in metres."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    # -- layout (egg/) -------------------------------------------------------------------------

    #: relative length agreement required for condition (i) after exact refinement
    length_rel: float = 1e-6
    #: accepted when no nudge of the start reaches ``length_rel`` (highly curved coarse meshes)
    length_rel_fallback: float = 2e-5
    #: default fabrication tolerance below which a sliding mismatch needs no notch (m)
    notch: float = 1e-4
    #: a face whose area is below this fraction of the mean face area is degenerate
    degenerate_area_rel: float = 1e-10
    #: minimum number of mesh edges a patch side must span
    min_edges_per_side: int = 8
    #: integrated |K| dA over the patch (rad) below which it counts as developable
    developable_total_curvature: float = 1e-2
    #: direction tolerance of geodesic shooting (rad)
    shooting_angle: float = 1e-11
    #: a shot is first traced this many times as far as the farthest point of its target from its
    #: start (a geodesic crossing the target is rarely longer than 1.1 times that chord), and
    #: traced again to its full distance only when it did not cross the target within that
    shot_first_reach: float = 1.3
    #: how far (m) a position along a member may lie beyond its ends and still count as on it:
    #: a micrometre, far below the fabrication tolerance and far above rounding in design.json
    fab_position: float = 1e-6
    #: a vertex is uncovered by shortest geodesics when its gap exceeds this share of the mean side length
    coverage_gap_rel: float = 0.02
    #: two sheets of a folding fan within this relative length are two near-equal shortest geodesics
    double_path_rel: float = 5e-3
    #: connections of two modules on their shared lamella further apart than this (m) are warned about
    shared_offset: float = 1e-4
    #: supports of two modules closer than this (m) are one shared support
    shared_support: float = 1e-3
    #: half-width (rad) of the angle window searched around a member's predicted direction
    member_search_angle: float = 0.02
    #: most members per family: more cannot be meant (and would run for minutes)
    max_members: int = 200
    #: member counts per family when none are given: `egg layout`'s, and the trial layout's that
    #: `egg check`'s feasible verdict rests on, so that the check predicts the layout
    default_members: tuple[int, int] = (12, 12)
    #: a corner or split point farther than this many mean edge lengths from the surface is refused
    snap_edges: float = 3.0
    #: the band of faces a shortest geodesic is straightened on (egg.geodesic_band): its radius
    #: around the Dijkstra path, at least this many mean edges ...
    band_edges: float = 4.0
    #: ... and this share of the path's length
    band_rel: float = 0.06
    #: the geodesic must stay this many mean edges from the band's border, else the band grows
    band_clearance: float = 2.0
    #: radius of the quadric fits for curvature, relative to the patch's mean side length
    curvature_fit_rel: float = 0.04
    #: ... and at least this many mean edge lengths
    curvature_fit_edges: float = 4.0
    #: most vertices of a patch at which the curvature is fitted
    curvature_samples: int = 2500
    #: a patch is developable when its quad unrolls flat with both diagonals matched within this many
    #: times the mesh's noise (or its integrated |K| is below ``developable_total_curvature``); noise
    #: is the cause of a failure when its part of the integrated |K| is over 1/this of it
    developable_noise_factor: float = 3.0
    #: alpha auto: feasible intervals whose best scores agree within this (relative) are a tie,
    #: won by the widest; widths within this too (mirror intervals told apart only by mesh noise):
    #: the lowest
    alpha_tie: float = 0.02
    #: alphas alpha auto tries, its choice first, before it says no layout exists (``cladding.alpha_candidates``)
    alpha_tries: int = 5
    #: Taubin iterations the errors suggest where noise is the cause (``--smooth``): enough for
    #: 1 mm noise on a 12 mm grid (the noise measured by the curvature fits falls 3.6x)
    smooth_iterations: int = 10

    # -- simulation (egg/sim) ------------------------------------------------------------------
    #: residual force at equilibrium, relative to the structure's force scale max(weight, B1/L^2)
    sim_force_rel: float = 1e-8
    #: residual force of the intermediate stages of a continuation (deployment from flat, gravity
    #: below full load), relative to the same force scale: the path, not yet the equilibrium
    sim_path_force_rel: float = 1e-3
    #: residual force of the deployment stage "fixing the supports" from flat, relative to the
    #: same force scale: close enough that the sliding ends settle (measured on the pavilion: the
    #: deployed state moves by less than 1e-3 mm against 1e-3, see docs/sim.md)
    sim_deploy_force_rel: float = 1e-2
    #: residual force of the stage "two corners pulled" from flat, relative to the same force
    #: scale (its pull starts at ~1e7 of it): the grid held at two corners alone is a floppy
    #: mechanism whose last drift towards equilibrium the support stage overrides; 1e-2 took
    #: 109 Newton iterations on the archway and 140 on the saddle, 1e2 47 and 7 (measured
    #: before the screws' Hessian correction), and 1e2 leaves
    #: the end state the same to 1e-6 mm up to mu = 0.273 (see docs/sim.md)
    sim_pull_force_rel: float = 1e2
    #: points of a member's polyline closer than this (m at f = 1, scaled with f) are one point
    sim_duplicate_point: float = 1e-12
    #: an arc-length position within this (m; notch padding: m at f = 1, scaled with f) of a
    #: rod's end still lies on the rod
    sim_on_rod: float = 1e-9
    #: below this |t1 x t2| two edge tangents count as parallel (transport = identity)
    sim_parallel: float = 1e-14
    #: a lamella normal this close (|n - (n.t) t|) to its tangent is replaced by a perpendicular
    sim_normal_along_tangent: float = 1e-9
    #: a sliding end starts at least this far (edge units) inside its notch on the flat start
    sim_slide_start_pad: float = 1e-3
    #: a continuation parameter (load, deployment) within this of 1 has arrived
    sim_continuation_done: float = 1e-12
    #: relative slack when a ratio of lengths becomes a count (edges per member)
    sim_count_rounding: float = 1e-9

    # -- fabrication (fab/) --------------------------------------------------------------------

    # -- machines (machines/) ------------------------------------------------------------------
    #: mm: a machine position or work offset this close to the journal's is where the job stopped
    #: (status reports give 3 decimals; a held-then-reset GRBL keeps its position exactly)
    machine_position: float = 0.01
    #: mm: a stopped head this close to a straight move lies on it (3-decimal status positions round
    #: by at most 0.0005 mm per axis)
    machine_on_line: float = 0.002

    # -- deployment checks (deploy_assist/) ----------------------------------------------------
    #: allowed deviation of a deployed node from its target (m): `egg deploy check --tolerance`
    deploy_node: float = 0.01
    #: a support counts as agreeing with the registration within max(tolerance, this) (m)
    deploy_inlier_min: float = 0.005
    #: a registration scale further than this (relative) from 1 is flagged (wrong tag size, scaled print)
    deploy_scale_warn: float = 0.02
    #: a node seen in one photo only is kept when that view alone pins it to this 1-sigma (m)
    deploy_single_view_sigma: float = 0.002
    #: supports closer than this (m) to one line fix no rotation about it
    deploy_collinear: float = 1e-6
    #: how well a support sits where the design puts it (m, 1 sigma per axis): the floor of the
    #: support scatter in the registration's covariance
    deploy_support_sigma: float = 0.0005
    #: a registration is sound when it rests on >= 4 supports and places every node to within
    #: this fraction of the tolerance (1 sigma, 3D)
    deploy_registration_sound: float = 0.2
    #: the deviations of a deployed grid are smooth: all its nodes tell a shape-based
    #: registration about as much as this many independent points would
    deploy_shape_regions: float = 8.0
    #: a node whose 1-sigma uncertainty exceeds this fraction of the tolerance is "uncertain"
    deploy_uncertain_fraction: float = 0.5
    #: "ok" / "off" need the distance this many sigmas clear of the tolerance, else "borderline"
    deploy_verdict_sigmas: float = 2.0
    #: a bundle adjustment reprojection RMS above this (px) is a warning at the top of the report
    deploy_reprojection_warn_px: float = 0.6
    #: self-calibration priors (1 sigma): focal length (relative) and k1 of the given camera
    deploy_prior_focal: float = 0.08
    deploy_prior_k1: float = 0.2
    deploy_prior_k2: float = 0.2
    #: ... and of the principal point (relative to the image width)
    deploy_prior_centre: float = 0.01
    #: refined intrinsics further than this from the given ones are a warning (relative focal, k1)
    deploy_focal_warn: float = 0.02
    deploy_k1_warn: float = 0.05


tol = Tolerances()


@dataclass(frozen=True)
class LengthTolerance:
    """Condition (i)'s accepted mismatch |ell - ell_bar| (m) of a member of length ell (m):
    ``max(relative * ell, absolute)``, where ``absolute`` is the mesh's noise level (m, the RMS
    residual of the curvature fits, :attr:`egg.curvature.InjectivityCheck.noise`): a scan's
    geodesic lengths are not known better than its noise. Recorded in design.json as
    ``checks.length_tolerance``."""

    relative: float = tol.length_rel_fallback
    absolute: float = 0.0

    def of(self, length: float) -> float:
        """The accepted mismatch (m) for a member ``length`` m long."""
        return max(self.relative * length, self.absolute)

    def to_dict(self) -> dict:
        return {"relative": float(self.relative), "absolute": float(self.absolute)}
