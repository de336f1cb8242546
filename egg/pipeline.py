"""The layout commands as library calls: :func:`run_layout` is ``egg layout``, :func:`run_check`
is ``egg check``. A planning script calls them with the same arguments the commands take, as
plain values (paths, numbers in metres and radians), and gets the document the command writes.

    from egg.pipeline import run_layout, run_check
    design = run_layout("example:pavilion", members=(12, 12), out="design.json")
    report = run_check("surface.obj", corners, units="mm")

The command line (:mod:`egg.layout_cli`) only parses flags, calls these and prints.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import numpy as np

from . import coverage as cov_mod
from . import design as design_mod
from . import examples, layout, modules, sanity
from . import pictures as drawings
from . import surface as surface_mod
from .contracts import check as check_contract
from .contracts import design as design_contract
from .contracts import modules as modules_contract
from .contracts.design import Design
from .errors import EggValueError
from .outputs import OutputFolder, check_output, is_special, write_output_json
from .progress import Progress
from .tolerances import tol
from .units import length_scale, parse_angle, parse_length

#: the pictures of a layout, written into ``pictures`` by :func:`run_layout`
LAYOUT_PICTURES = ("surface.png", "planar.png", "distance_maps.png", "criterion.png")


def load_patch(surface, corners=None, units: str = "m", component: str | None = None,
               refine: float | None = None, smooth: int | None = None):
    """The surface (in metres) and its four corners (metres, or vertex ids).

    ``surface`` is a mesh file, ``example:NAME`` or an :class:`egg.surface.Surface` (metres);
    ``corners`` are four ``[x, y, z]`` in the surface file's ``units`` or four vertex ids, or
    None for an example's own corners. ``refine`` (m) subdivides the mesh until no edge is longer;
    ``smooth`` applies that many Taubin iterations against scanning noise.
    """
    scale = length_scale(units)
    if corners is not None:
        corners = scale_corners(corners, scale)  # bad corners are refused before the mesh is read
    if isinstance(surface, surface_mod.Surface):
        surf, name = surface, surface.path
    else:
        name = str(surface)
        surf = surface_mod.load(name, units=units, component=component, refine=refine, smooth=smooth)
        sanity.surface_size(surf, units)
    if corners is None:
        if not name.startswith(surface_mod.EXAMPLE_PREFIX):
            raise EggValueError("--corners is required for a surface file; give four X,Y,Z points around the patch")
        return surf, list(examples.get(name[len(surface_mod.EXAMPLE_PREFIX):]).corners)
    sanity.points_on_surface(surf, corners, "corner", units)
    sanity.vertex_ids(surf, corners)
    return surf, corners


def scale_corners(corners, scale: float) -> list:
    """Four corners: ``[x, y, z]`` times ``scale`` (metres per unit), or vertex ids kept as they are."""
    corners = list(corners)
    if len(corners) != 4:
        raise EggValueError(f"--corners takes 4 corners, got {len(corners)}; write --corners X,Y,Z X,Y,Z X,Y,Z X,Y,Z")
    out = []
    for k, c in enumerate(corners):
        if isinstance(c, (int, np.integer)) and not isinstance(c, bool):
            out.append(int(c))
            continue
        point = np.asarray(c, dtype=float)
        if point.shape != (3,):
            raise EggValueError(f"corner {k} is {c!r}; give three numbers X,Y,Z or a vertex id")
        if not np.all(np.isfinite(point)):
            raise EggValueError(f"corner {k} {list(point)} is not finite; give real numbers X,Y,Z")
        out.append((point * scale).tolist())
    return out


def angle_value(value, what: str = "alpha"):
    """An angle given to the Python API: a number in radians, a string with a unit (``"95deg"``,
    ``"1.6rad"``; a bare number in a string is degrees, as on the command line), or "auto"."""
    if isinstance(value, str) and value.strip() != "auto":
        return parse_angle(value)
    if isinstance(value, str) or (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)):
        return value.strip() if isinstance(value, str) else float(value)
    raise EggValueError(f"{what} is {value!r}; give an angle in radians, a string such as \"95deg\", or \"auto\"")


def length_value(value, what: str):
    """A length given to the Python API: a number in metres, a string with a unit (``"10mm"``;
    a bare number in a string is millimetres, as on the command line), or None."""
    if value is None or isinstance(value, str) and value.strip().lower() == "none":
        return None
    if isinstance(value, str):
        return parse_length(value)
    if isinstance(value, (int, float, np.floating)) and not isinstance(value, bool):
        return float(value)
    raise EggValueError(f"{what} is {value!r}; give a length in metres or a string such as \"10mm\"")


def _members(members) -> tuple[int, int]:
    counts = tuple(int(n) for n in members)
    if len(counts) != 2:
        raise EggValueError(f"--members takes two counts (family 0 and 1), got {len(counts)}")
    if min(counts) < 2:
        raise EggValueError("--members counts include the 2 boundary members, so each must be at least 2")
    if max(counts) > tol.max_members:
        raise EggValueError(f"--members {counts[0]} {counts[1]} is more than the limit of {tol.max_members} per family; "
                            "give fewer members")
    return counts


def run_layout(surface, corners=None, *, units: str = "m", alpha: float | str = "auto",
               members: tuple[int, int] = tol.default_members, spacing: str = "uniform", width: float | None = None,
               thickness: float | None = None, material: str = "limewood", supports: list[int] | None = None,
               add_supports=(), remove_supports=(), notch_tolerance: float | None = None,
               refine: float | None = None, component: str | None = None, smooth: int | None = None,
               split=None, module_grid=None,
               out: str | Path | None = None, pictures: str | Path | None = None, force: bool = False,
               progress: Progress | None = None) -> Design | modules_contract.Modules:
    """``egg layout``: the elastic geodesic grid of a surface patch (TOG 2020, SCF 2020).

    ``surface``: a mesh file (OBJ, STL, PLY, OFF, GLB), ``example:NAME`` or an
    :class:`egg.surface.Surface`; ``units`` of the file and of ``corners`` (m, cm, mm, in, ft);
    ``corners``: four ``[x, y, z]`` around the patch or four vertex ids (None: an example's own).
    ``alpha``: the planar angle at corner 0 in radians, a string with a unit (``"95deg"``), or
    "auto". ``members``: counts of family
    0 and 1, boundary members included (2..200). ``spacing``: "uniform" or "adaptive".
    ``width``, ``thickness``, ``notch_tolerance`` and ``refine`` in metres or as strings with a
    unit (``"10mm"``) (None: the defaults:
    width 2% of the patch, thickness width/10, notch tolerance 0.1 mm, no refinement).
    ``material``: an id of egg/data/materials.toml. ``supports``, ``add_supports``,
    ``remove_supports``: connection ids. ``split``: "auto" or pairs ``([x, y, z], [x, y, z])``
    in ``units`` on opposite sides; ``module_grid``: ``((A, B), points)`` with (A+1)(B+1) corner
    points in ``units`` row by row. ``out``: the document's file (None: not written; a special
    file such as /dev/null is written into; an existing file that is not a layout document is
    replaced only with ``force``); ``pictures``: a folder of PNGs this command owns
    (egg.outputs.OutputFolder: refused when it holds other files, unless ``force``).
    ``progress(step, done, total)`` is called on the way.

    Returns the :class:`~egg.contracts.design.Design` (``egg.design/1``), or with ``split`` or
    ``module_grid`` the :class:`~egg.contracts.modules.Modules` (``egg.modules/1``, whose module
    designs are also written beside ``out`` as ``NAME.module-K.json``). Bad input raises an
    :class:`~egg.errors.EggError` with one line naming the problem and the fix, before the long
    work where it can be seen then; nothing is written unless the layout succeeds.
    """
    counts = _members(members)
    alpha = angle_value(alpha)
    width, thickness = length_value(width, "width"), length_value(thickness, "thickness")
    notch_tolerance, refine = length_value(notch_tolerance, "notch_tolerance"), length_value(refine, "refine")
    if alpha != "auto" and not (isinstance(alpha, float) and 0 < alpha < np.pi):
        shown = f"{np.degrees(alpha):.6g} deg" if isinstance(alpha, float) else repr(alpha)
        raise EggValueError(f"alpha is {shown}; give the angle at corner 0 between 0 and 180 deg (e.g. \"95deg\", or "
                            "1.66 in radians), or \"auto\"")
    modular = split is not None or module_grid is not None
    if modular and (alpha != "auto" or supports or add_supports or remove_supports):
        raise EggValueError("with --split every module chooses its own alpha and supports; drop --alpha and the "
                            "support flags, or lay out each module on its own")
    if out is not None:  # refused before the work: a folder, a user's file, a place that cannot be written
        check_output(out, modules_contract.SCHEMA if modular else design_contract.SCHEMA, force)
    options = dict(members=counts, spacing=spacing, width=width, thickness=thickness, material=material,
                   notch_tolerance=tol.notch if notch_tolerance is None else float(notch_tolerance), progress=progress)
    inputs = _inputs(surface, out)
    with _picture_folder(pictures, "egg layout", inputs, force) as folder:
        if modular:
            return _run_modules(surface, corners, units, component, (refine, smooth), split, module_grid, out, folder,
                                force, options)
        surf, corners_m = load_patch(surface, corners, units, component, refine, smooth)
        sanity.lamella_section(surf, corners_m, width, thickness)
        result, doc = layout_design(surf, corners_m, alpha=alpha, supports=supports, add_supports=add_supports,
                                    remove_supports=remove_supports, **options)
        if out is not None:
            write_output_json(out, doc.to_dict(), force=force)
        if folder is not None:
            write_pictures(result, folder)
        return doc


def layout_design(surf: surface_mod.Surface, corners, **options) -> tuple[layout.Layout, Design]:
    """:func:`egg.layout.layout` (same arguments: metres, radians; ``alpha`` may also be a
    string with a unit such as ``"95deg"``) and its design document."""
    if "alpha" in options:
        options["alpha"] = angle_value(options["alpha"])
    result = layout.layout(surf, corners, **options)
    return result, design_mod.from_layout(result)


def _inputs(surface, out) -> list:
    """The files a command reads or replaces: its picture folder never deletes or overwrites
    them (a surface given as a :class:`~egg.surface.Surface` by the file it was read from)."""
    surface = surface.path if isinstance(surface, surface_mod.Surface) else surface
    return [p for p in (surface, out) if isinstance(p, (str, Path))]


def _picture_folder(path, command: str, inputs, force: bool):
    """The ``--pictures`` folder, opened before the work so that a folder that cannot be used is
    refused at once (a context giving None for no folder)."""
    return OutputFolder(path, command, inputs=inputs, force=force) if path is not None else nullcontext()


def _run_modules(surface, corners, units, component, mesh_options, split, module_grid, out, folder, force, options):
    scale = length_scale(units)
    if module_grid is not None:
        shape, points = module_grid
        shape = (int(shape[0]), int(shape[1]))
        if min(shape) < 1:
            raise EggValueError(f"--module-grid {shape[0]} {shape[1]}: give at least 1 x 1 modules")
        surf, _ = load_patch(surface, [0, 1, 2, 3], units, component, *mesh_options)
        pts = scale_points(points, scale, "--module-grid point")
        sanity.points_on_surface(surf, pts, "--module-grid point", units)
        sanity.lamella_section(surf, [pts[0], pts[shape[0]], pts[-1], pts[-1 - shape[0]]], options["width"],
                               options["thickness"])
        result = modules.layout_corner_grid(surf, pts, shape, **options)
    else:
        surf, corners_m = load_patch(surface, corners, units, component, *mesh_options)
        sanity.lamella_section(surf, corners_m, options["width"], options["thickness"])
        if split == "auto":
            splits = "auto"
        else:
            pts = scale_points([p for pair in split for p in pair], scale, "--split point")
            sanity.points_on_surface(surf, pts, "--split point", units)
            splits = [(pts[i], pts[i + 1]) for i in range(0, len(pts), 2)]
        result = modules.layout_modules(surf, corners_m, splits, **options)
    stem = Path(out).stem if out is not None and not is_special(Path(out)) else "design"
    doc = modules.document(result, [f"{stem}.module-{k}.json" for k in range(len(result.modules))])
    if out is not None:
        beside = Path(out).parent if not is_special(Path(out)) else None
        if beside is not None:
            for name, module in zip(doc.module_files, doc.modules):
                write_output_json(beside / name, module.to_dict(), force=force)
        write_output_json(out, doc.to_dict(), force=force)
    if folder is not None:
        drawings.modules_view(result, folder.path("modules.png"))
        for k, mod in enumerate(result.modules):
            write_pictures(mod, folder, f"module-{k}/")
    return doc


def scale_points(points, scale: float, what: str) -> np.ndarray:
    """Points ``[x, y, z]`` times ``scale`` as an (n, 3) array in metres; refused unless finite."""
    try:
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
    except (TypeError, ValueError):
        raise EggValueError(f"{what}s must be X,Y,Z triples") from None
    if not np.all(np.isfinite(pts)):
        raise EggValueError(f"a {what} is not finite; give real numbers X,Y,Z")
    return pts * scale


def write_pictures(result: layout.Layout, folder: OutputFolder, prefix: str = "") -> list[Path]:
    """The pictures of a layout (:data:`LAYOUT_PICTURES`) written into the output ``folder``
    (under ``prefix``, e.g. ``"layout/"``)."""
    surface_png, planar_png, maps_png, criterion_png = (folder.path(prefix + name) for name in LAYOUT_PICTURES)
    return [drawings.surface_view(result, surface_png), drawings.planar_layout(result, planar_png),
            drawings.cladding_maps(result, maps_png), drawings.criterion_plot(result.check, result.alpha, criterion_png)]


def run_check(surface, corners=None, *, units: str = "m", refine: float | None = None,
              component: str | None = None, smooth: int | None = None,
              members: tuple[int, int] = tol.default_members,
              out: str | Path | None = None, pictures: str | Path | None = None,
              force: bool = False, progress: Progress | None = None) -> check_contract.Check:
    """``egg check``: the feasibility report of a patch, without a layout.

    The convex geodesic quad, the diagonal criterion over alpha and the feasible alpha domain, the
    Gaussian curvature and the injectivity bound pi/sqrt(K_max), and the coverage by shortest
    geodesics. Arguments as for :func:`run_layout` (``refine`` in metres, ``smooth`` Taubin
    iterations). ``feasible`` means that the layout of ``members`` (counts of family 0 and 1,
    as ``egg layout --members``) at alpha auto exists: the check runs that cheap part of the
    layout, and a failure's ``problem`` names the fix (``--smooth``, ``--split auto``,
    ``--refine``). ``out``: where to write
    the ``egg.check/1`` report (None: not written); ``pictures``: a folder for criterion.png and
    coverage.png. Returns the :class:`~egg.contracts.check.Check`; an infeasible patch is a
    report with ``feasible`` false and the ``problem`` (exit code 1 on the command line), not an
    error.
    """
    refine = length_value(refine, "refine")
    counts = _members(members)
    if out is not None:
        check_output(out, check_contract.SCHEMA, force)
    inputs = _inputs(surface, out)
    with _picture_folder(pictures, "egg check", inputs, force) as folder:
        surf, corners_m = load_patch(surface, corners, units, component, refine, smooth)
        check = layout.check_patch(surf, corners_m, progress=progress)
        patch = check.patch
        cover = layout.coverage_of(surf, check, progress)
        report = check_report(surf, check, cover, layout.trial_problem(surf, corners_m, check, counts))
        if out is not None:
            write_output_json(out, report.to_dict(), force=force)
        if folder is not None:
            drawings.criterion_plot(check, None, folder.path("criterion.png"))
            drawings.coverage_view(surf, patch, cover, folder.path("coverage.png"))
        return report


def check_report(surf: surface_mod.Surface, check: layout.PatchCheck, cover: cov_mod.Coverage,
                 problem: str | None = None) -> check_contract.Check:
    """The ``egg.check/1`` report of a patch check and its coverage; ``problem`` (default: the
    check's own) is why no layout exists, e.g. from :func:`egg.layout.trial_problem`."""
    p = check.patch
    problem = check.problem() if problem is None else problem
    domain = check.domain
    return check_contract.Check(
        feasible=problem is None, problem=problem,
        side_lengths=np.asarray(p.lengths, float), corner_angles=np.asarray(p.angles, float),
        diagonals=(float(check.criterion.e), float(check.criterion.f)),
        alpha_domain=None if domain is None else (float(domain[0]), float(domain[1])),
        alpha_intervals=tuple((float(lo), float(hi)) for lo, hi in check.intervals),
        criterion=check_contract.Criterion(np.asarray(check.criterion.alphas, float),
                                           np.nan_to_num(check.criterion.value, nan=0.0),
                                           np.asarray(check.scan.feasible, bool)),
        k_max=float(check.injectivity.k_max), k_max_at=tuple(float(x) for x in check.injectivity.where),
        injectivity_bound=float(check.injectivity.bound),
        coverage=check_contract.Coverage(
            float(cover.uncovered_share), float(cover.threshold),
            tuple(check_contract.Region(r.vertices, r.area, tuple(r.worst), r.gap, r.family) for r in cover.regions),
            tuple(check_contract.DoublePath(d.family, d.u1, d.u2) for d in cover.double_paths),
            tuple(float(x) for x in cover.family_shares)),
        warnings=tuple(check.warnings + cover.messages()),
        surface=design_mod.surface_record(surf), corners=np.asarray(p.corners, float),
        extra={"mesh_noise": float(check.injectivity.noise), "curvature_fit_radius": float(check.injectivity.fit_radius),
               "total_abs_curvature": float(check.injectivity.total_abs_curvature),
               "noise_total_curvature": float(check.injectivity.noise_curvature),
               "holes": [{"centre": [float(x) for x in h.centre], "diameter": float(h.diameter)} for h in check.holes]})
