"""The "Python API" snippets of the layout's docs run as written (issue 11), and print what
their comments say."""

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def python_api_snippets():
    """(file, code) of the first python block under a "Python API" heading that uses egg.pipeline."""
    found = []
    for doc in (ROOT / "docs" / "layout.md", ROOT / "README.md"):
        text = doc.read_text()
        section = re.split(r"^## Python API\s*$", text, maxsplit=1, flags=re.M)
        if len(section) < 2:
            continue
        block = re.search(r"```python\n(.*?)```", section[1], flags=re.S)
        if block and "egg.pipeline" in block.group(1):
            found.append((doc.name, block.group(1)))
    return found


@pytest.mark.parametrize("name, code", python_api_snippets())
def test_python_api_snippet_runs_as_written(name, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, name, "exec"), {})
    printed = out.getvalue().splitlines()
    assert (tmp_path / "design.json").is_file()
    assert printed[0].startswith("True (")  # feasible, with an alpha domain in radians
    expected = re.search(r"^# ([\d. ]+?)\s{2,}", code, flags=re.M).group(1)
    assert printed[-1] == expected


def test_the_layout_docs_hold_a_snippet():
    assert "layout.md" in [name for name, _ in python_api_snippets()]
