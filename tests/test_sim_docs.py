"""The Python example of docs/sim.md runs and does what it says."""

import contextlib
import io
import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parent.parent / "docs" / "sim.md"


def test_docs_example_runs_and_converges():
    if not DOC.is_file():
        pytest.skip("docs/sim.md not present")
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(DOC), "exec"), {})
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("True")           # cantilever converged
    assert lines[2].startswith("True")           # arch converged
    assert lines[3].startswith("True")           # screwed pair converged
    tip_mm = float(re.search(r"tip deflection ([\d.]+) mm", lines[1]).group(1))
    from egg.sim import Section

    sec = Section.from_material(0.01, 0.001, "limewood")
    q = sec.mass_per_length * 9.81
    # clamped first edge: the free length is L - l/2 (l = 0.3 / 60)
    assert tip_mm / 1e3 == pytest.approx(q * (0.3 - 0.0025) ** 4 / (8 * sec.B1), rel=0.02)
