"""The printed targets of the deployment check (docs/deploy.md): the tag id map (``egg.tags/1``),
written by ``egg deploy tags`` next to the tag sheets and read by ``egg deploy check --tag-map``,
and the calibration board (``egg.board/1``), written by ``egg deploy board`` and read by
``egg deploy calibrate --board`` (and kept in camera.json's ``board``).

It also holds the one table of tag families (:data:`FAMILIES`): every module that draws,
detects or names a tag takes its dictionary, bit count and id range from there.

tags.json::

    {"schema": "egg.tags/1", "toolkit": "egg 0.x", "family": "tag36h11",
     "tag_size": 0.04,                 # metres, side of the black square
     "quiet_bits": 2,                  # white cells around the black square
     "design": {"path", "sha256"},     # the design.json the sheets were made for (or null)
     "tags": {"<connection id>": <tag id>, ...}}

board.json::

    {"schema": "egg.board/1", "toolkit": "egg 0.x", "squares_x": 7, "squares_y": 5,
     "square": 0.035, "marker": 0.026,   # metres
     "dictionary": "DICT_5X5_100"}       # an OpenCV aruco dictionary, never an AprilTag one
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, FileRef, load

SCHEMA = "egg.tags/1"
BOARD_SCHEMA = "egg.board/1"
FIX = "write it again with `egg deploy tags design.json`"
BOARD_FIX = "write it again with `egg deploy board`"


@dataclass(frozen=True)
class TagFamily:
    """An AprilTag family: ``name`` as AprilTag and the reports spell it, ``opencv`` its
    ``cv2.aruco`` dictionary constant's name, ``pupil`` its pupil-apriltags family, ``ids`` how
    many tags it has (ids 0..ids-1), ``bits`` cells across the black square (data + border)."""

    name: str
    opencv: str
    pupil: str
    ids: int
    bits: int


#: the tag families the toolkit prints and detects, by name
FAMILIES = {"tag36h11": TagFamily("tag36h11", "DICT_APRILTAG_36h11", "tag36h11", 587, 8)}
#: the family printed and detected unless told otherwise
DEFAULT_FAMILY = FAMILIES["tag36h11"]


@dataclass(frozen=True)
class TagMap:
    """Which tag sits on which node. ``tags``: connection id -> tag id; ``tag_size`` metres (the
    black square's side as printed); ``quiet_bits`` white cells around it; ``design`` the design
    the sheets were made for."""

    tags: dict[int, int]
    family: str = DEFAULT_FAMILY.name
    tag_size: float | None = None
    quiet_bits: int = 2
    design: FileRef | None = None
    toolkit: str = TOOLKIT

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "toolkit": self.toolkit, "family": self.family, "tag_size": self.tag_size,
                "quiet_bits": self.quiet_bits, "design": None if self.design is None else self.design.to_dict(),
                "tags": {str(c): int(t) for c, t in sorted(self.tags.items())}}


def from_dict(doc: dict, where: str = "tags.json") -> TagMap:
    """Check a tag map dict (every problem at once)."""
    a = Audit(where, FIX)
    family = a.text(doc.get("family", DEFAULT_FAMILY.name), "family")
    fam = FAMILIES.get(family)
    a.require(fam is not None, f"family {family!r} is not one of {', '.join(FAMILIES)}")
    size = doc.get("tag_size")
    size = None if size is None else a.number(size, "tag_size", positive=True)
    quiet = a.integer(doc.get("quiet_bits", 2), "quiet_bits")
    tags: dict[int, int] = {}
    for key, tag in a.mapping(doc.get("tags"), "tags").items():
        try:
            conn = int(key)
        except ValueError:
            a.add(f"tags key {key!r} is not a connection id")
            continue
        tag = a.integer(tag, f"tags[{key}]")
        if fam is not None and tag != -1:
            a.require(0 <= tag < fam.ids, f"tags[{key}] is {tag}, outside {family}'s ids 0..{fam.ids - 1}")
        tags[conn] = tag
    a.require(bool(tags), "maps no connection to a tag")
    used: dict[int, int] = {}
    for conn, tag in tags.items():
        if tag in used:
            a.add(f"tag {tag} is given to connections {used[tag]} and {conn}")
        used[tag] = conn
    design = doc.get("design")
    design = None if design is None else FileRef.from_dict(design, "design", a)
    a.raise_if_any()
    return TagMap(tags, family, size, quiet, design, str(doc.get("toolkit", doc.get("version", ""))))


def read(path: str | Path) -> TagMap:
    """Read and check a tag map."""
    doc, _ = load(path, SCHEMA, FIX)
    return from_dict(doc, str(path))


def write(path: str | Path, tag_map: TagMap) -> Path:
    """Write ``tag_map`` atomically."""
    return write_json(path, tag_map.to_dict())


# -- the calibration board ---------------------------------------------------------------------

@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: ``squares_x`` across x ``squares_y`` down, ``square`` and ``marker``
    sides in metres, ``dictionary`` the OpenCV aruco dictionary of its markers."""

    squares_x: int = 7
    squares_y: int = 5
    square: float = 0.035
    marker: float = 0.026
    dictionary: str = "DICT_5X5_100"

    def to_dict(self) -> dict:
        return {"schema": BOARD_SCHEMA, "toolkit": TOOLKIT, "squares_x": self.squares_x,
                "squares_y": self.squares_y, "square": self.square, "marker": self.marker,
                "dictionary": self.dictionary}


def board_from_dict(doc: dict, where: str = "board.json") -> BoardSpec:
    """Check a board dict (every problem at once): at least 3 x 3 squares, 0 < marker < square,
    a marker dictionary that is not an AprilTag family (the node tags are)."""
    a = Audit(where, BOARD_FIX)
    d = BoardSpec()
    sx = a.integer(doc.get("squares_x", d.squares_x), "squares_x")
    sy = a.integer(doc.get("squares_y", d.squares_y), "squares_y")
    a.require(sx >= 3 and sy >= 3, f"the board has {sx} x {sy} squares; give at least 3 x 3")
    square = a.number(doc.get("square", d.square), "square", positive=True)
    marker = a.number(doc.get("marker", d.marker), "marker", positive=True)
    a.require(not marker >= square, "marker must be smaller than square")
    dictionary = a.text(doc.get("dictionary", d.dictionary), "dictionary")
    a.require(dictionary.startswith("DICT_") and not dictionary.startswith("DICT_APRILTAG"),
              f"dictionary {dictionary!r} must be an OpenCV ArUco dictionary other than the node tags' AprilTags, "
              "e.g. DICT_5X5_100")
    a.raise_if_any()
    return BoardSpec(sx, sy, square, marker, dictionary)


def read_board(path: str | Path) -> BoardSpec:
    """Read and check board.json."""
    doc, _ = load(path, BOARD_SCHEMA, BOARD_FIX)
    return board_from_dict(doc, str(path))


def write_board(path: str | Path, board: BoardSpec) -> Path:
    """Write ``board`` atomically."""
    return write_json(path, board.to_dict())
