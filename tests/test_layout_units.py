import math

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
