"""Tolerances in one place (the trimesh ``tol`` pattern). Lengths in metres."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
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

    # -- simulation (egg/sim) ------------------------------------------------------------------

    # -- fabrication (fab/) --------------------------------------------------------------------

    # -- machines (machines/) ------------------------------------------------------------------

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


tol = Tolerances()
