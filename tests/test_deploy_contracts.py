"""The deployment documents' contracts: tag map (egg.tags/1), board (egg.board/1), report
(egg.deploy/1): round trips, and every problem of a broken document reported at once in one line."""

import json

import numpy as np
import pytest

from egg.contracts import report as report_contract
from egg.contracts import tags as tags_contract
from egg.contracts.camera import nominal
from egg.contracts.document import FileRef
from egg.contracts.report import NodeRecord, Report, Settings
from egg.contracts.tags import DEFAULT_FAMILY, FAMILIES, BoardSpec, TagMap
from egg.errors import EggValueError


def _one_line_naming(read, path, *parts):
    """``read(path)`` raises one one-line error that names every part."""
    with pytest.raises(EggValueError) as exc:
        read(path)
    text = str(exc.value)
    assert "problems" in text and "\n" not in text
    for part in parts:
        assert part in text


def test_tag_map_round_trip_and_every_problem_at_once(tmp_path):
    tags = TagMap({0: 5, 1: 7}, tag_size=0.04, design=FileRef("design.json", "ab" * 32))
    tags_contract.write(tmp_path / "tags.json", tags)
    assert tags_contract.read(tmp_path / "tags.json") == tags
    assert FAMILIES[tags.family] is DEFAULT_FAMILY and DEFAULT_FAMILY.ids == 587 and DEFAULT_FAMILY.bits == 8
    doc = {"schema": "egg.tags/1", "family": "tag36h11", "tag_size": -1,
           "tags": {"0": 3, "x": 4, "2": 3, "5": 900, "6": "7"}}
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    _one_line_naming(tags_contract.read, tmp_path / "bad.json", "5 problems", "tag_size is -1, must be positive",
                     "'x' is not a connection id", "outside tag36h11's ids 0..586", "tags[6] is '7', not an integer id",
                     "tag 3 is given to connections 0 and 2")


def test_board_spec_round_trip_and_checks(tmp_path):
    spec = BoardSpec(9, 6, 0.03, 0.022)
    tags_contract.write_board(tmp_path / "board.json", spec)
    assert tags_contract.read_board(tmp_path / "board.json") == spec
    with pytest.raises(EggValueError, match="3 problems.*at least 3 x 3.*marker must be smaller.*AprilTags"):
        tags_contract.board_from_dict({"squares_x": 2, "square": 0.02, "marker": 0.03,
                                       "dictionary": "DICT_APRILTAG_36h11"})


def _report():
    node = NodeRecord(3, 3, np.array([0.0, 1.0, 0.5]), "off", np.array([0.0, 1.0, 0.52]), np.array([0.0, 0.0, 0.02]),
                      0.02, 0.02, 0.0, 0.001, 4)
    lost = NodeRecord(4, 4, np.array([1.0, 1.0, 0.5]), "unmeasured", reason="tag not seen in any photo")
    return Report(None, None, nominal((400, 300)), Settings(0.04, 0.0015, 0.01), (node, lost), mode="bundle",
                  photos=({"name": "a.jpg", "tags": 2, "used": 1, "note": ""},),
                  actions=({"kind": "node", "connection": 3, "distance": 0.02, "text": "node 3: 20 mm too high"},))


def test_report_round_trip_summary_and_every_problem_at_once(tmp_path):
    rep = _report()
    assert rep.summary["off"] == 1 and rep.summary["unmeasured"] == 1 and rep.summary["photos_used"] == 1
    assert rep.summary["max_distance"] == 0.02 and rep.measured == 1 and not rep.all_good
    report_contract.write(tmp_path / "report.json", rep)
    again = report_contract.read(tmp_path / "report.json")
    assert again.to_dict() == rep.to_dict() and again.camera.nominal
    doc = rep.to_dict()
    doc["nodes"][0]["verdict"] = "fine"
    doc["nodes"][1]["measured"] = [1, 2]
    doc["settings"]["tolerance"] = 0
    doc["actions"][0].pop("text")
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    _one_line_naming(report_contract.read, tmp_path / "bad.json", "settings.tolerance is 0, must be positive",
                     "nodes[0].verdict is 'fine'", "nodes[1].measured has shape", "actions[0] has no text")
