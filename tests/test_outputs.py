"""Output folders and files (issue 11): a command writes only what it owns, never outside its
folder, never deletes what it did not write, and writes into special files."""

import json
import os
import stat

import pytest

from egg.errors import EggFileError
from egg.outputs import MANIFEST, OutputFolder, safe_name, write_output, write_output_json


def test_safe_name_never_leaves_the_folder():
    for bad in ("../../../x", "/../../../../x", "..", ".hidden", "a/b\\c", "", "  ", "x" * 300):
        name = safe_name(bad)
        assert "/" not in name and "\\" not in name and not name.startswith(".") and name not in ("", "..")
        assert len(name) <= 96
    assert safe_name("panel-00") == "panel-00"
    assert safe_name("../../../x") == "x"


def test_rerun_replaces_only_owned_files_and_removes_stale_ones(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, "egg test") as f:
        f.write("a.txt", "1")
        f.write("sub/b.txt", "2")
    with OutputFolder(out, "egg test") as f:
        f.write("a.txt", "3")
    assert (out / "a.txt").read_text() == "3"
    assert not (out / "sub").exists()  # b.txt was ours and is no longer written
    assert json.loads((out / MANIFEST).read_text())["files"] == ["a.txt"]


def test_folder_with_user_files_is_refused_and_force_writes_beside(tmp_path):
    (tmp_path / "design.json").write_text("user's")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(EggFileError, match="did not write"):
        OutputFolder(tmp_path, "egg test")
    with OutputFolder(tmp_path, "egg test", force=True) as f:
        f.write("job.json", "{}")
        with pytest.raises(EggFileError, match="not this command's"):
            f.path("notes.txt")
    assert (tmp_path / "design.json").read_text() == "user's" and (tmp_path / "notes.txt").read_text() == "mine"


def test_names_escaping_the_folder_are_refused(tmp_path):
    with OutputFolder(tmp_path / "o", "egg test") as f:
        for bad in ("../x", "/tmp/x", "a/../../x", ".manifest"):
            with pytest.raises(EggFileError):
                f.path(bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_file_given_as_folder_and_another_commands_folder_are_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(EggFileError, match="is a file"):
        OutputFolder(tmp_path / "f", "egg test")
    with OutputFolder(tmp_path / "o", "egg fab") as f:
        f.write("x", "1")
    with pytest.raises(EggFileError, match="egg fab"):
        OutputFolder(tmp_path / "o", "egg deploy check")


def test_failed_run_keeps_every_file_owned(tmp_path):
    out = tmp_path / "o"
    with OutputFolder(out, "egg test") as f:
        f.write("old.txt", "1")
    with pytest.raises(RuntimeError):
        with OutputFolder(out, "egg test") as f:
            f.write("new.txt", "2")
            raise RuntimeError("boom")
    assert (out / "old.txt").exists()
    assert json.loads((out / MANIFEST).read_text())["files"] == ["new.txt", "old.txt"]


def test_modes_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with OutputFolder(tmp_path / "o", "egg test") as f:
            f.write("sub/a.txt", "1")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "o" / "sub" / "a.txt").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "o" / "sub").stat().st_mode) == 0o755


def test_write_output_writes_into_special_files_and_guards_user_files(tmp_path):
    before = os.stat("/dev/null")
    write_output("/dev/null", "x")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and (before.st_ino, before.st_rdev) == (after.st_ino, after.st_rdev)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    pid = os.fork()
    if pid == 0:  # the reader
        with open(fifo) as handle:
            os._exit(0 if handle.read() == "hello" else 1)
    write_output(fifo, "hello")
    assert os.waitpid(pid, 0)[1] == 0 and stat.S_ISFIFO(os.stat(fifo).st_mode)
    user = tmp_path / "sim.json"
    user.write_text("my notes")
    with pytest.raises(EggFileError, match="not an egg.sim/1"):
        write_output_json(user, {"schema": "egg.sim/1"})
    assert user.read_text() == "my notes"
    write_output_json(tmp_path / "s.json", {"schema": "egg.sim/1", "v": 1})
    write_output_json(tmp_path / "s.json", {"schema": "egg.sim/1", "v": 2})  # our own: replaced
    assert json.loads((tmp_path / "s.json").read_text())["v"] == 2
    with pytest.raises(EggFileError, match="is a folder"):
        write_output(tmp_path, "x")


def test_delegated_subfolders_belong_to_the_command_they_were_handed_to(tmp_path):
    out = tmp_path / "demo"
    for _ in range(2):  # a re-run is not refused for the sub-command's files
        with OutputFolder(out, "egg demo") as demo:
            demo.write("index.html", "x")
            with OutputFolder(demo.delegate("sim"), "egg simulate") as sim:
                sim.write("sim.json", "{}")
    assert json.loads((out / MANIFEST).read_text())["folders"] == ["sim"]
    (out / "sim" / "notes.txt").write_text("mine")
    with pytest.raises(EggFileError, match="did not write"):  # the sub-command still guards its own folder
        OutputFolder(out / "sim", "egg simulate")
    with pytest.raises(EggFileError, match="plain relative"):
        OutputFolder(tmp_path / "x", "egg demo").delegate("../y")


def test_a_folder_made_for_a_run_that_failed_before_writing_is_removed(tmp_path):
    with pytest.raises(RuntimeError):
        with OutputFolder(tmp_path / "new", "egg test"):
            raise RuntimeError("bad input found after the folder was opened")
    assert not (tmp_path / "new").exists()
    (tmp_path / "kept").mkdir()  # a folder that was there before stays
    with pytest.raises(RuntimeError):
        with OutputFolder(tmp_path / "kept", "egg test"):
            raise RuntimeError("boom")
    assert (tmp_path / "kept").is_dir()
