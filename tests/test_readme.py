"""Every Python block of the README runs as written (issue 11) and prints what its comment says.

A block's last ``print`` is followed by a comment holding the expected output; each printed
token is compared with the comment's token at the comment's precision (``0.00633`` matches
0.006330...). The "Python API" layout block is also checked by test_layout_readme.py.
"""

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def expected_tokens(code: str) -> list[str]:
    after = code[code.rindex("print("):]
    return re.search(r"^# (.+)$", after, flags=re.M).group(1).split()


def matches(printed: str, expected: str) -> bool:
    try:
        value, want = float(printed), float(expected.rstrip(";,"))
    except ValueError:
        return printed == expected
    decimals = len(expected.rstrip(";,").partition(".")[2])
    return abs(value - want) <= 0.5 * 10.0 ** -decimals + 1e-12


def test_the_readme_has_its_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{k}" for k in range(len(BLOCKS))])
def test_readme_block_runs_and_prints_what_it_says(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    printed = out.getvalue().split("\n")[-2].split()
    expected = expected_tokens(code)[: len(printed)]
    assert len(expected) == len(printed)
    assert all(matches(p, e) for p, e in zip(printed, expected)), (printed, expected)
