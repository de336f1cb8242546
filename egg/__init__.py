"""EGG: the toolkit for elastic geodesic grids (Pillwein et al., TOG 2020 and SCF 2020).

The layout engine lives in this package, one module per step of the method:

    surface        -> load and validate the design surface (metres inside)
    examples       -> procedural example surfaces (pavilion, saddle, dome, archway)
    geodesics      -> shortest and straightest geodesics on the mesh
    geodesic_patch -> the four corners and the boundary geodesics (a convex geodesic quad)
    planar_patch   -> the planar quad with the same side lengths, fixed by alpha
    curvature      -> pointwise Gaussian curvature, K_max and the injectivity bound
    feasibility    -> the diagonal criterion (e - e_bar)(f - f_bar) < 0
    distance_maps  -> D(u1, u2) on the surface and D_bar(u1, u2, alpha) in the plane
    cladding       -> zero sets of D - D_bar, the feasible alpha domain, alpha auto
    members        -> member placement on the cladding functions, exact geodesics
    connections    -> crossings of the two families on surface and plane
    notches        -> slots where partial lengths differ
    supports       -> anchor points with their tangent planes
    lamella        -> cross-section sizing and the materials table
    layout         -> the whole method, surface + corners -> Layout
    modules        -> splitting a patch into modules along shortest geodesics
    design         -> a Layout as an egg.design/1 document (egg.contracts.design.Design)
    pipeline       -> the commands as library calls: run_layout (egg layout), run_check (egg check)
    demo           -> run_demo (egg demo): the pavilion through every installed stage
"""

__version__ = "0.1.0"
