import numpy as np
import pytest

from egg import planar_patch


def test_square_at_right_angle():
    q = planar_patch.corners(np.ones(4), np.pi / 2)
    assert np.allclose(q, [[0, 0], [1, 0], [1, 1], [0, 1]], atol=1e-12)


@pytest.mark.parametrize("alpha", [0.6, 1.0, 1.4, 2.0])
def test_sides_and_angle_are_kept(alpha):
    lengths = np.array([0.85, 0.57, 0.8, 0.6])
    q = planar_patch.corners(lengths, alpha)
    sides = np.linalg.norm(np.roll(q, -1, axis=0) - q, axis=1)
    assert np.allclose(sides, lengths, rtol=1e-12)
    assert planar_patch.corner_angles(q)[0] == pytest.approx(alpha)
    # law of cosines for the diagonal f from corner 1 to 3
    _, f = planar_patch.diagonals(q)
    assert f == pytest.approx(np.sqrt(0.85**2 + 0.6**2 - 2 * 0.85 * 0.6 * np.cos(alpha)))


def test_rhombus_area_is_sin_alpha():
    alphas = np.linspace(0.4, 2.6, 9)
    assert np.allclose(planar_patch.area(planar_patch.corners(np.ones(4), alphas)), np.sin(alphas))
