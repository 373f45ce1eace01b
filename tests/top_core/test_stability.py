import numpy as np
import pytest

from top_core.stability import compute_stability, convex_hull_2d, signed_distance_to_polygon

SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)


def test_hull_is_ccw_and_drops_interior_points():
    pts = np.vstack([SQUARE, [[0.5, 0.5], [0.2, 0.7], [0.5, 0.0]]])
    hull = convex_hull_2d(pts)
    assert len(hull) == 4
    area = 0.5 * sum(hull[i, 0] * hull[(i + 1) % 4, 1] - hull[(i + 1) % 4, 0] * hull[i, 1] for i in range(4))
    assert area == pytest.approx(1.0)  # positive: counter-clockwise


@pytest.mark.parametrize(
    "point,expected",
    [
        ((0.5, 0.5), 0.5),
        ((0.1, 0.5), 0.1),
        ((1.5, 0.5), -0.5),
        ((2.0, 2.0), -np.sqrt(2)),
        ((1.0, 0.5), 0.0),
    ],
)
def test_signed_distance(point, expected):
    assert signed_distance_to_polygon(point, SQUARE) == pytest.approx(expected)


def test_degenerate_polygons_have_no_inside():
    assert signed_distance_to_polygon((0.5, 0.0), np.array([[0, 0], [1, 0]])) == pytest.approx(0.0)
    assert signed_distance_to_polygon((0.5, 0.5), np.array([[0, 0], [1, 0]])) < 0
    assert signed_distance_to_polygon((0, 0), np.zeros((0, 2))) == -np.inf


def test_zmp_is_centre_of_pressure():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 0, 10], [0, 0, 30], [0, 0, 30], [0, 0, 10]], dtype=float)
    m = compute_stability(np.array([0.7, 0.5, 0.8]), pts, f, np.array([0, 1, 1, 0]))
    np.testing.assert_allclose(m.zmp[:2], [0.75, 0.5])
    assert m.zmp_valid and m.zmp_inside
    assert m.zml_distance == pytest.approx(0.25)
    assert m.com_margin == pytest.approx(0.3)
    np.testing.assert_allclose(m.left_force, [0, 0, 20])
    np.testing.assert_allclose(m.right_force, [0, 0, 60])
    assert m.left_contacts == 2 and m.right_contacts == 2


def test_no_contact_means_no_zmp():
    m = compute_stability(np.zeros(3), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert not m.zmp_valid and not m.zmp_inside and np.isnan(m.zml_distance)


def test_nan_forces_do_not_produce_a_zmp():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 0, np.nan], [0, 0, 10], [0, 0, 10]])
    m = compute_stability(np.zeros(3), pts, f, np.array([0, 0, 1]))
    assert not m.zmp_valid
