"""Lamella pieces, splices, labels and stickers checked against independent geometry (shapely)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fab_designs import cylinder_mm
from shapely.affinity import rotate, translate
from shapely.geometry import LineString, Point, Polygon, box

from fab import stickers
from fab.geometry import Circle, Poly, Slot
from fab.lamellas import LamellaOptions, build_lamellas


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    return cylinder_mm(tmp_path_factory.mktemp("cyl"), n_members=5, width=2.0, radius=2.0, notch_slack=0.012)


def test_fab_pieces_fit_the_panel_and_splices_avoid_connections(design):
    opts = LamellaOptions(max_piece_length=1200.0)
    pieces, plates, stats = build_lamellas(design, 5.2, opts)
    assert all(p.length <= 1200.0 + 1e-9 for p in pieces)
    for mid, m in design.members.items():
        own = sorted((p for p in pieces if p.member == mid), key=lambda p: p.u0)
        assert sum(p.length for p in own) == pytest.approx(m.length_mm + 2 * opts.end_allowance)
    assert stats["splice_plates"] == len(pieces) - len(design.members)
    for plate in plates:
        mid, u = plate.member, plate.info["joint_u_mm"]
        span = (u - plate.length / 2, u + plate.length / 2)
        for cid in design.members[mid].connections:
            c = design.connections[cid]
            s = c.s_plane_mm[c.index_of(mid)]
            # the crossing lamella covers |u - s| < w / (2 sin theta) around the connection
            theta = design.planar_angle(cid)
            half = design.width_mm / (2 * math.sin(theta))
            assert span[1] <= s - half or span[0] >= s + half, (plate.key, cid)


def _geom(shape):
    if isinstance(shape, Circle):
        return Point(shape.cx, shape.cy).buffer(shape.r, 64)
    if isinstance(shape, Slot):
        return LineString([(shape.x0, shape.y0), (shape.x1, shape.y1)]).buffer(shape.r, 64)
    return Polygon(shape.points) if shape.closed else LineString(shape.points)


def test_fab_labels_are_outlines_inside_the_strip_clear_of_holes(design):
    pieces, _, _ = build_lamellas(design, 5.2, LamellaOptions())
    for p in pieces:
        strip = box(p.u0, -p.width / 2, p.u1, p.width / 2)
        holes = [_geom(f.shape) for f in p.features if f.layer == "HOLES"]
        labels = [f for f in p.features if f.layer == "ENGRAVE"]
        assert labels, p.key
        texts = {f.meta.get("text") for f in labels}
        assert any(t and t.startswith(f"M{p.member}") for t in texts)  # member id
        assert "direction" in texts  # the arrow
        for f in labels:
            assert isinstance(f.shape, Poly) and f.shape.closed
            g = _geom(f.shape)
            assert strip.contains(g)
            assert all(not g.intersects(h) for h in holes)
        for h in holes:
            assert strip.contains(h)


def test_fab_stickers_cover_the_contact_area_with_the_slot_cut_out(design):
    st = stickers.build_stickers(design, 5.2)
    assert len(st) == len(design.notches)
    w = design.width_mm
    for s, n in zip(st, design.notches):
        theta = design.planar_angle(n.connection)
        sticker = box(s.u0, -s.width / 2, s.u1, s.width / 2)
        # the crossing lamella's footprint on this one, slid from `from` to `to` (shapely, independent)
        other = rotate(box(-2000, -w / 2, 2000, w / 2), math.degrees(theta), origin=(0, 0))
        mine = box(-2000, -w / 2 + 0.5, 2000, w / 2 - 0.5)
        contact = mine.intersection(other)
        swept = translate(contact, n.from_mm).union(translate(contact, n.to_mm)).convex_hull
        assert sticker.buffer(1e-6).contains(swept)
        slot = [f for f in s.features if f.layer == "HOLES"]
        assert len(slot) == 1
        assert slot[0].shape.x0 == pytest.approx(n.from_mm) and slot[0].shape.x1 == pytest.approx(n.to_mm)
        assert 2 * slot[0].shape.r >= 5.2
        labels = [_geom(f.shape) for f in s.features if f.layer == "ENGRAVE"]
        assert labels  # every sticker is labelled, on the sticker, clear of its slot
        assert all(sticker.contains(g) and not g.intersects(_geom(slot[0].shape)) for g in labels)


def test_fab_hardware_preset_fits_the_lamella():
    from fab.presets import hardware_for_width

    assert hardware_for_width(10.0).hole_mm <= 5.0
    assert hardware_for_width(30.0).screw == "M5"
    with pytest.raises(ValueError, match="too narrow"):
        hardware_for_width(4.0)


def _inside(mesh, pts):
    """Winding number > 1/2 (solid angles, Van Oosterom & Strackee 1983), independent of trimesh."""
    tri = mesh.triangles[None, :, :, :] - np.asarray(pts)[:, None, None, :]
    a, b, c = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    num = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la + np.einsum("ijk,ijk->ij", c, a) * lb
    return np.abs(2 * np.arctan2(num, den).sum(axis=1) / (4 * np.pi)) > 0.5


def test_fab_mould_is_watertight_and_holds_the_anchor_along_the_normal(tmp_path):
    pytest.importorskip("trimesh")
    from fab import presets, supports

    design = cylinder_mm(tmp_path, n_members=3, width=0.6, radius=0.6)
    assert max(supports.plan_blocks(design, presets.concrete()), key=lambda b: b.tilt_deg).tilt_deg > 20
    conc = presets.concrete()
    for b in supports.plan_blocks(design, conc):
        explicit = supports._mould_explicit(b, conc)
        assert explicit.is_watertight
        # explicit mould = outer box - cavity: volume by the closed form
        H = b.heights.max()
        outer = (b.side + 2 * conc.mould_wall_mm) ** 2 * (conc.mould_floor_mm + H)
        assert explicit.volume == pytest.approx(outer - b.volume_mm3(), rel=1e-9)
        if not supports.has_boolean_engine():
            continue
        mould = supports.mould_mesh(b, conc)
        assert mould.is_watertight and mould.volume < explicit.volume
        # points on the anchor axis below the cavity floor are not inside the mould (the bore)
        n = np.array([b.normal[0], b.normal[1], -b.normal[2]])
        top = conc.mould_floor_mm + H
        p = np.array([*(b.top_point[:2] - b.corners_xy.mean(0)), top - (b.top_point[2] - b.ground_z)])
        t = np.linspace(0.5, (p[2] - 0.5) / -n[2], 20)  # from the cavity floor down to the outer bottom
        pts = p + t[:, None] * n
        assert not _inside(mould, pts).any()
        # and the floor next to the bore is solid
        side = np.cross(n, [1.0, 0, 0])
        side /= np.linalg.norm(side)
        assert _inside(mould, pts[5:15] + (conc.anchor_d_mm / 2 + 2.0) * side).all()
