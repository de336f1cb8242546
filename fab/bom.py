"""Bill of materials: panels, lamella pieces, hardware, foil, concrete, masses, cutting time.

Screw length from the stack (SCF 2020, Sec. 4 connections): washer + lamella g + lamella h +
washer + nut + two thread pitches of protrusion, rounded up to the preset's next length.
Grid mass = lamella volume x material density + hardware. CSV with columns
item, quantity, unit, note.
"""

from __future__ import annotations

import csv
import io
import math

from egg import materials

from .presets import Hardware


def screw_length(hw: Hardware, thickness_mm: float) -> tuple[float, float]:
    """(needed, chosen) screw length in mm for a two-lamella stack."""
    need = 2 * thickness_mm + 2 * hw.washer_t_mm + hw.nut_h_mm + 2 * 0.2 * hw.screw_d_mm * 2
    fits = [L for L in hw.screw_lengths_mm if L >= need]
    return need, (min(fits) if fits else math.ceil(need / 5) * 5)


def rows(summary: dict) -> list[list]:
    s = summary
    hw: Hardware = s["hardware"]
    n_conn = s["connections"]
    need, chosen = screw_length(hw, s["thickness_mm"])
    mat = materials.get(s["material"]) if s["material"] in materials.table() else None
    lam_volume_m3 = s["lamella_length_mm"] * s["width_mm"] * s["thickness_mm"] * 1e-9
    lam_mass = lam_volume_m3 * (mat.density if mat else 500.0)
    hw_mass = n_conn * (hw.screw_g + 2 * hw.washer_g + hw.nut_g + hw.shell_g_per_mm * 2 * s["thickness_mm"]) / 1000.0
    out = [
        ["stock panel", s["stock_panels"], "pcs", f"{s['panel_name']} {s['panel_length_mm']:.0f} x {s['panel_width_mm']:.0f} mm, grain along the length; yield {100 * s['yield']:.1f}% (area lower bound {s['panels_lower_bound']} panels)"],
        ["laser board", s["boards"], "pcs", f"boards {s['board_width_mm']:.1f} mm wide ripped along the grain (saw kerf {s['saw_kerf_mm']:.1f} mm)"],
        ["lamella piece", s["pieces"], "pcs", f"{s['members']} members, total length {s['lamella_length_mm'] / 1000:.3f} m, width {s['width_mm']:.1f} mm"],
        ["splice plate", s["splice_plates"], "pcs", f"{s['splice_len_mm']:.0f} mm long, glued over the butt joints"],
        ["screw", n_conn, "pcs", f"{hw.screw} x {chosen:.0f} mm (stack needs {need:.1f} mm)"],
        ["washer", 2 * n_conn, "pcs", f"{hw.screw}, {hw.washer_od_mm:.0f} mm outer diameter"],
        ["lock nut", n_conn, "pcs", hw.screw],
        ["brass shell", n_conn, "pcs", f"{hw.shell_od_mm:.1f} mm outer diameter x {2 * s['thickness_mm']:.1f} mm (hole {hw.hole_mm:.1f} mm)"],
        ["PTFE sticker", s["stickers"], "pcs", f"one per notch on {s['foil_sheets']} foil sheets"],
        ["PTFE foil", round(s["foil_area_m2"], 4), "m2", f"{s['sticker_area_m2']:.4f} m2 in stickers"],
        ["concrete support", s["supports"], "pcs", f"{s['concrete_volume_l']:.2f} l, {s['concrete_mass_kg']:.1f} kg in total"],
        ["concrete", round(s["concrete_volume_l"], 3), "l", "C20/25 fine concrete"],
        ["grid mass", round(lam_mass + hw_mass, 3), "kg", f"lamellas {lam_mass:.3f} kg + hardware {hw_mass:.3f} kg"],
        ["laser time", round(s["laser_time_min"], 1), "min", f"{s['segments']} panel segments on {s['laser_machine']}: the "
         "planner model of `egg machine simulate` with the speeds and passes of machines/data/processes.toml"],
        ["laser time, stickers", round(s["sticker_laser_time_min"], 1), "min", f"{s['foil_sheets']} foil sheet(s), same model"],
    ]
    for name, minutes, cut_mm, engrave_mm in s.get("segment_times", []):
        out.append([f"laser segment {name}", round(minutes, 2), "min", f"cut {cut_mm / 1000:.2f} m, engrave/mark {engrave_mm / 1000:.2f} m"])
    return out


def to_csv(table: list[list]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["item", "quantity", "unit", "note"])
    w.writerows(table)
    return buf.getvalue()
