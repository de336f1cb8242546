"""Trotec-style job folders and the queue spooler (machines.trotec, machines.spool)."""

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from machines_testjobs import vector_job

from egg.contracts import vectorjob
from egg.errors import EggFileError, EggValueError
from machines import presets, trotec
from machines.spool import placed, spool


def _write(tmp_path, name="seg", index=0, prev=None):
    job = vectorjob.from_dict(vector_job(name=name))
    info = trotec.SegmentInfo(panel="0", index=index, count=2, feed_offset_mm=350.0 * index, previous_offset_mm=prev)
    return job, trotec.write_job(job, presets.material(job.material), presets.machine("trotec-speedy-500"),
                                 tmp_path / name, info)


def test_svg_hairlines_in_driver_colours_with_flipped_y(tmp_path):
    job, folder = _write(tmp_path)
    root = ET.parse(folder / "seg.svg").getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    assert root.get("width") == "400mm" and root.get("viewBox") == "0 0 400 400"
    groups = {g.get("id"): g for g in root.findall("s:g", ns)}
    assert [g.get("id") for g in root.findall("s:g", ns)] == ["ENGRAVE", "MARKS", "HOLES", "CUT"]
    assert groups["CUT"].get("stroke") == "#FF0000" and groups["ENGRAVE"].get("stroke") == "#336699"
    # labels are strokes: vector engraving, never black (raster: sweeps the whole bounding box)
    assert "#000000" not in {g.get("stroke") for g in groups.values()}
    ticket = json.loads((folder / "ticket.json").read_text())
    assert {c["mode"] for c in ticket["colours"]} == {"vector"}
    for g in groups.values():
        assert g.get("stroke") in trotec.DRIVER_COLOURS and float(g.get("stroke-width")) <= 0.025
    for layer in job.layers:
        polys = groups[layer.name].findall("s:polyline", ns)
        assert len(polys) == len(layer.paths)
        first = np.array([list(map(float, p.split(","))) for p in polys[0].get("points").split()])
        np.testing.assert_allclose(first, np.c_[layer.paths[0][:, 0], 400.0 - layer.paths[0][:, 1]], atol=1e-3)


def test_pdf_page_is_the_bed(tmp_path):
    _, folder = _write(tmp_path)
    data = (folder / "seg.pdf").read_bytes()
    assert data.startswith(b"%PDF")
    box = re.search(rb"/MediaBox\s*\[\s*0 0 ([\d.]+) ([\d.]+)\s*\]", data)
    assert float(box.group(1)) == pytest.approx(400 / 25.4 * 72, abs=0.5)


def test_ticket_lists_colours_in_order_with_parameters(tmp_path):
    job, folder = _write(tmp_path, index=1, prev=0.0)
    t = json.loads((folder / "ticket.json").read_text())
    mat, mach = presets.material(job.material), presets.machine("trotec-speedy-500")
    layers = [c["layer"] for c in t["colours"]]
    assert layers.index("HOLES") < layers.index("CUT")
    cut = next(c for c in t["colours"] if c["layer"] == "CUT")
    assert cut["power_pct"] == mat.process("cut").power_pct and cut["passes"] == mat.process("cut").passes
    assert cut["speed_pct"] == pytest.approx(100 * mat.process("cut").speed_mm_min / mach.max_feed_mm_min, abs=1e-3)
    assert t["material_template"] == "egg poplar-plywood-3mm"
    steps = (folder / "steps.txt").read_text()
    assert "350.0 mm" in steps and "Re-align" in steps


def test_trotec_needs_a_trotec_profile(tmp_path):
    job = vectorjob.from_dict(vector_job())
    with pytest.raises(EggValueError, match="trotec profile"):
        trotec.write_job(job, presets.material(job.material), presets.machine("grbl-laser"), tmp_path / "x")


def test_spooler_places_in_order_and_waits_for_the_operator(tmp_path):
    folders = [_write(tmp_path, name=f"s{i}", index=i, prev=350.0 * (i - 1) if i else None)[1] for i in range(3)]
    queue = tmp_path / "queue"
    prompts = []

    def wait(prompt):
        prompts.append(prompt)
        assert sorted(p.name for p in queue.iterdir() if p.is_dir()) == [f"{k:03d}-s{k}" for k in range(len(prompts))]
        return len(prompts) < 2  # the operator stops after the second job

    done = spool(folders, queue, wait=wait)
    assert [p.name for p in done] == ["000-s0", "001-s1"]
    assert "s1" in prompts[0] and "Push panel" in prompts[0]
    assert placed(queue) == ["000-s0", "001-s1"]
    assert not [p for p in queue.iterdir() if p.name.startswith(".")]  # no partial copies left
    assert (queue / "001-s1" / "ticket.json").is_file()
    with pytest.raises(EggFileError, match="already in the queue"):
        spool(folders[:1], queue)


def test_steps_name_the_push_and_the_mark_positions(tmp_path):
    doc = vector_job(name="s1")
    doc["registration"] = {"align_marks_bed_mm": [[5.0, 12.5], [300.0, 12.5]]}
    job = vectorjob.from_dict(doc)
    info = trotec.SegmentInfo(panel="0", index=1, count=3, feed_offset_mm=420.0, previous_offset_mm=0.0, push_mm=420.0)
    steps = trotec.operator_steps(job, presets.material(job.material), info, "egg poplar-plywood-3mm")
    text = "\n".join(steps)
    assert "by 420.0 mm" in text and "(5.0, 12.5); (300.0, 12.5)" in text
    foil = presets.material("ptfe-foil-0.1mm")
    first = trotec.operator_steps(job, foil, trotec.SegmentInfo(), "t")[0]
    assert first.startswith("WARNING") and "PTFE" in first


def test_material_sheet_has_every_colour_with_the_process_table_values(tmp_path):
    """The sheet the operator types into Trotec's material template (no import format is
    documented): read back with the csv module, each row matches the process table, in the
    colours' processing order, and PPI is the frequency per inch of travel at that speed."""
    import csv

    job, folder = _write(tmp_path)
    mat, mach = presets.material(job.material), presets.machine("trotec-speedy-500")
    rows = list(csv.DictReader((folder / "material-sheet.csv").read_text().splitlines()))
    ticket = json.loads((folder / "ticket.json").read_text())
    assert [r["colour"] for r in rows] == [c["colour"] for c in ticket["colours"]]
    assert [r["layer"] for r in rows] == [c["layer"] for c in ticket["colours"]]
    for r in rows:
        proc = mat.process(r["process"])
        assert r["template"] == f"egg {mat.id}" and r["mode"] == "vector"
        assert float(r["power_pct"]) == proc.power_pct and int(r["passes"]) == proc.passes
        assert float(r["speed_mm_min"]) == proc.speed_mm_min
        assert float(r["speed_pct"]) == pytest.approx(min(100.0, 100.0 * proc.speed_mm_min / mach.max_feed_mm_min), abs=1e-3)
        assert float(r["frequency_hz"]) == proc.frequency_hz and r["air"] == ("on" if proc.air else "off")
        inches_per_s = proc.speed_mm_min / 60.0 / 25.4
        assert int(r["ppi"]) == round(proc.frequency_hz / inches_per_s)
    assert "material-sheet.csv" in (folder / "steps.txt").read_text()
