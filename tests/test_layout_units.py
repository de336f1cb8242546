import math

import numpy as np
import pytest

from egg.errors import EggValueError
from egg.units import parse_angle, parse_length


def test_lengths_convert_to_metres():
    assert parse_length("3mm") == pytest.approx(0.003)
    assert parse_length("0.2in") == pytest.approx(0.00508)
    assert parse_length("2") == pytest.approx(0.002)  # a bare number is mm on every flag
    assert parse_length("2", "m") == 2.0
    assert parse_length("15", "mm") == pytest.approx(0.015)


def test_angles_convert_to_radians():
    assert parse_angle("90deg") == pytest.approx(math.pi / 2)
    assert parse_angle("1.5rad") == 1.5
    assert parse_angle("45") == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("bad", ["3 parsecs", "abc", "1.2.3mm"])
def test_bad_units_are_clear_errors(bad):
    with pytest.raises(EggValueError):
        parse_length(bad)


def test_atomic_writes_have_ordinary_permissions(tmp_path):
    import os
    import stat

    from egg.files import write_atomic

    mask = os.umask(0o022)
    try:
        path = write_atomic(tmp_path / "out.gcode", "G21\n")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert path.read_text() == "G21\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.gcode"]  # no temporary file left


def test_issue12_python_api_takes_angles_and_lengths_as_strings_with_units():
    from conftest import example_surface

    from egg import pipeline

    assert pipeline.angle_value("95deg") == pytest.approx(math.radians(95))
    assert pipeline.angle_value("1.6rad") == pytest.approx(1.6)
    assert pipeline.angle_value(1.2) == 1.2 and pipeline.angle_value("auto") == "auto"
    assert pipeline.length_value("17mm", "width") == pytest.approx(0.017)
    assert pipeline.length_value(0.017, "width") == 0.017 and pipeline.length_value(None, "width") is None
    with pytest.raises(EggValueError, match="95deg"):
        pipeline.angle_value([95])
    surf, corners = example_surface("dome", (61, 61))
    a = pipeline.run_layout(surf, corners, alpha="64deg", members=(4, 4), width="20mm")
    b = pipeline.run_layout(surf, corners, alpha=math.radians(64), members=(4, 4), width=0.02)
    assert a.alpha == pytest.approx(b.alpha) and a.lamella.width == pytest.approx(0.02)
    assert [m.length for m in a.members] == pytest.approx([m.length for m in b.members])


def test_issue12_run_check_returns_what_egg_check_prints_with_corners_in_the_given_units(tmp_path, capsys):
    import re

    import trimesh

    from egg import examples, pipeline
    from egg.cli import main

    v, f = examples.mesh("dome", (41, 41))
    mesh = tmp_path / "dome_mm.stl"
    trimesh.Trimesh(1000 * v, f, process=False).export(mesh)
    corners_mm = [[1000 * x for x in c] for c in examples.get("dome").corners]
    report = pipeline.run_check(str(mesh), corners_mm, units="mm")
    assert report.feasible and report.coverage.family_shares is not None
    assert np.allclose(report.corners, np.array(corners_mm) / 1000, atol=0.02)  # corners snapped nearby, in metres
    code = main(["check", str(mesh), "--units", "mm", "--corners", *(",".join(f"{x:.4f}" for x in c) for c in corners_mm)])
    printed = capsys.readouterr().out
    assert code == 0
    shown = [float(x) for x in re.search(r"coverage: ([\d.]+)% .*family 0 alone leaves ([\d.]+)%, family 1 ([\d.]+)%",
                                         printed).groups()]
    assert shown == pytest.approx([round(100 * report.coverage.uncovered_share, 1),
                                   *(round(100 * s, 1) for s in report.coverage.family_shares)])
    assert f"{report.k_max:.4g}" in printed
    # the same corners in metres, read as millimetres, lie far from the surface: refused, not snapped
    with pytest.raises(EggValueError, match=r"corner 0 .* from the surface.*--units mm"):
        pipeline.run_check(str(mesh), examples.get("dome").corners, units="mm")
