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
