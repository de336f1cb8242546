import os
import sys

import pytest

from egg import examples, surface


def example_surface(name: str, resolution=(81, 61)):
    ex = examples.get(name)
    v, f = examples.grid_mesh(ex.shape, ex.domain, resolution)
    return surface.from_arrays(v, f, path=f"example:{name}"), list(ex.corners)


@pytest.fixture(scope="session")
def saddle_layout():
    from egg import layout

    surf, corners = example_surface("saddle", (101, 101))
    return layout.layout(surf, corners, members=(7, 6))


@pytest.fixture(scope="session")
def dome_layout():
    from egg import layout

    surf, corners = example_surface("dome", (101, 101))
    return layout.layout(surf, corners, members=(6, 6))


_STATUS: dict = {}


def pytest_sessionfinish(session, exitstatus):
    _STATUS["exit"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End the test process once pytest has reported, without the interpreter's finalization.

    potpourri3d 1.4.0, the only wheel there is, is built with pybind11 3.0, which frees its
    function records wrongly while the interpreter finalizes (pybind11 issue 5991, fixed upstream
    in pull request 6010 after that wheel). A process that has loaded all the extensions of this
    suite segfaulted there in one fresh-clone run in five, after every test had passed, which
    turns the run red. The exit status stays pytest's own."""
    if "exit" in _STATUS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_STATUS["exit"])
