"""egg.parallel: work in a forked child gives what it would give here, its errors are raised
here, a child that dies has its work redone here, and a layout on two cores is the layout in
one process, field for field."""

import os

import numpy as np
import pytest

from egg import parallel, pipeline
from egg.errors import InfeasiblePatchError

forks = pytest.mark.skipif(not parallel.available(), reason="needs Linux and two cores")


@forks
def test_the_child_computes_in_another_process():
    here, there = parallel.both(os.getpid, os.getpid)
    assert here == os.getpid() and there != here
    assert parallel.start(lambda: np.arange(5) ** 2).result().tolist() == [0, 1, 4, 9, 16]


@forks
def test_an_error_of_the_child_is_raised_here():
    def fails():
        raise InfeasiblePatchError("no member of family 1 fits; try another --alpha")

    with pytest.raises(InfeasiblePatchError, match="no member of family 1 fits"):
        parallel.both(lambda: 1, fails)


@forks
def test_a_child_that_dies_has_its_work_done_here():
    parent = os.getpid()

    def dies_unless_here():
        if os.getpid() != parent:
            os.kill(os.getpid(), 9)
        return "done here"

    assert parallel.both(lambda: 0, dies_unless_here) == (0, "done here")


def test_one_process_with_egg_workers_1(monkeypatch):
    monkeypatch.setenv(parallel.ENV, "1")
    assert not parallel.available()
    assert parallel.both(os.getpid, os.getpid) == (os.getpid(), os.getpid())


@forks
def test_a_layout_on_two_cores_is_the_layout_in_one_process(monkeypatch):
    two = pipeline.run_layout("example:saddle", members=(6, 6)).to_dict()
    monkeypatch.setenv(parallel.ENV, "1")
    one = pipeline.run_layout("example:saddle", members=(6, 6)).to_dict()
    assert two == one


def test_one_process_where_other_threads_run():
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not parallel.available()
        assert parallel.both(os.getpid, os.getpid) == (os.getpid(), os.getpid())
    finally:
        stop.set()
        other.join()
