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
    #: a corner or split point farther than this many mean edge lengths from the surface is refused
    snap_edges: float = 3.0

    # -- simulation (egg/sim) ------------------------------------------------------------------

    # -- fabrication (fab/) --------------------------------------------------------------------

    # -- machines (machines/) ------------------------------------------------------------------

    # -- deployment checks (deploy_assist/) ----------------------------------------------------


tol = Tolerances()
