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


tol = Tolerances()
