"""GRBL 1.1 replies: what a line from the controller is, status reports, error and alarm texts.

After the "Grbl v1.1 Interface" documentation (gnea/grbl wiki): every line sent gets ``ok`` or
``error:N``; ``ALARM:N``, ``[MSG:...]``, ``[OPT:...]``, ``<...>`` status reports and the banner
``Grbl X.Xx ['$' for help]`` are pushed by the controller on its own.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

_BANNER = re.compile(r"^Grbl\s+(\S+)")
_OPT = re.compile(r"^\[OPT:([^,\]]*),(\d+),(\d+)")


def kind(line: str) -> str:
    """One of ok, error, alarm, status, banner, msg (any ``[...]``), setting (``$n=v``), other."""
    if line == "ok":
        return "ok"
    if line.startswith("error:"):
        return "error"
    if line.startswith("ALARM:"):
        return "alarm"
    if line.startswith("<") and line.endswith(">"):
        return "status"
    if _BANNER.match(line):
        return "banner"
    if line.startswith("["):
        return "msg"
    if line.startswith("$") and "=" in line:
        return "setting"
    return "other"


def code(line: str) -> int:
    """N of ``error:N`` / ``ALARM:N`` (0 if not a number)."""
    try:
        return int(line.split(":", 1)[1])
    except (IndexError, ValueError):
        return 0


@dataclass(frozen=True)
class Status:
    """A parsed status report. ``bf`` = (planner blocks free, RX bytes free) when reported."""

    state: str
    mpos: tuple | None
    wpos: tuple | None
    bf: tuple | None
    feed_mm_min: float | None
    s: float | None
    line: int | None
    wco: tuple | None = None

    @property
    def position(self) -> tuple | None:
        return self.mpos if self.mpos is not None else self.wpos

    @property
    def base_state(self) -> str:
        return self.state.split(":")[0]


def parse_status(line: str) -> Status:
    fields = line.strip("<>").split("|")
    vals = {}
    for f in fields[1:]:
        if ":" in f:
            k, v = f.split(":", 1)
            vals[k] = v

    def nums(key):
        if key not in vals:
            return None
        try:
            return tuple(float(x) for x in vals[key].split(","))
        except ValueError:
            return None

    fs = nums("FS") or nums("F")
    bf = nums("Bf")
    ln = nums("Ln")
    return Status(state=fields[0], mpos=nums("MPos"), wpos=nums("WPos"),
                  bf=tuple(int(x) for x in bf) if bf else None,
                  feed_mm_min=fs[0] if fs else None, s=fs[1] if fs and len(fs) > 1 else None,
                  line=int(ln[0]) if ln else None, wco=nums("WCO"))


def parse_opt(line: str) -> tuple[int, int] | None:
    """(planner blocks, RX buffer bytes) from ``[OPT:V,15,128]``; the last field is the RX size."""
    m = _OPT.match(line)
    return (int(m.group(2)), int(m.group(3))) if m else None


def banner_version(line: str) -> str | None:
    m = _BANNER.match(line)
    return m.group(1) if m else None


@lru_cache(maxsize=1)
def _codes() -> dict:
    return tomllib.loads(resources.files("machines").joinpath("data", "grbl_codes.toml").read_text())


def error_text(n: int) -> str:
    return _codes()["errors"].get(str(n), "unknown error code (see the controller's documentation)")


def alarm_text(n: int) -> str:
    return _codes()["alarms"].get(str(n), "unknown alarm (see the controller's documentation); unlock with $X or home with $H")
