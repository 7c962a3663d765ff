"""Polygon mass properties against closed forms, and validation of bad polygons."""

import math

import numpy as np
import pytest

import blockdem as bd
from blockdem.geometry import as_polygon, mass_properties, max_rounding, rounded_core


def test_rectangle_mass_properties_exact():
    v = as_polygon([(0, 0), (3, 0), (3, 2), (0, 2)])
    m, c, i = mass_properties(v, 2.0)
    assert m == pytest.approx(12.0, rel=1e-14)
    assert np.allclose(c, [1.5, 1.0], rtol=1e-14)
    assert i == pytest.approx(12.0 * (9 + 4) / 12.0, rel=1e-13)   # m (a^2 + b^2) / 12


def test_triangle_and_rotated_square():
    # right triangle legs a, b: I_c = m (a^2 + b^2) / 18
    m, c, i = mass_properties(as_polygon([(0, 0), (3, 0), (0, 4)]), 1.0)
    assert np.allclose(c, [1.0, 4.0 / 3.0], rtol=1e-14)
    assert i == pytest.approx(6.0 * 25.0 / 18.0, rel=1e-13)
    # a rotated, shifted unit square keeps I = m / 6
    t = 0.3
    sq = np.array([(0, 0), (1, 0), (1, 1), (0, 1)]) @ np.array(
        [[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]]) + (5.0, -7.0)
    m, c, i = mass_properties(as_polygon(sq), 1.0)
    assert i == pytest.approx(1.0 / 6.0, rel=1e-12)


def test_non_convex_l_shape():
    """L of three unit squares: I about the centroid from the parallel-axis sum."""
    v = as_polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    m, c, i = mass_properties(v, 1.0)
    centres = np.array([(0.5, 0.5), (1.5, 0.5), (0.5, 1.5)])
    cc = centres.mean(axis=0)
    exact = 3 * (1.0 / 6.0) + np.sum((centres - cc) ** 2)
    assert m == pytest.approx(3.0)
    assert np.allclose(c, cc)
    assert i == pytest.approx(exact, rel=1e-13)


def test_clockwise_is_reordered_and_collinear_dropped():
    v = as_polygon([(0, 1), (1, 1), (1, 0), (0.5, 0), (0, 0)])
    assert len(v) == 4
    assert bd.geometry.signed_area(v) > 0


@pytest.mark.parametrize("bad, word", [
    ([(0, 0), (1, 1), (1, 0), (0, 1)], "self-intersecting"),
    ([(0, 0), (1, 0), (2, 0)], "vertices"),
    ([(0, 0), (1, 0), (1, float("nan"))], "not finite"),
    ([(0, 0), (1, 0), (1, 1e-20), (0, 1e-20)], "zero area"),
])
def test_bad_polygons_raise_with_culprit(bad, word):
    with pytest.raises(bd.GeometryError, match=word):
        as_polygon(bad, name="block 7")


def test_rounded_core_is_radius_from_both_edges():
    v = as_polygon([(0, 0), (2, 0), (1, 1.5)])
    r = 0.05
    core = rounded_core(v, r)
    for k in range(3):
        for a, b in ((v[k - 1], v[k]), (v[k], v[(k + 1) % 3])):
            e = b - a
            n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            assert (core[k] - a) @ n == pytest.approx(r, rel=1e-12)
    with pytest.raises(bd.GeometryError, match="rounding"):
        rounded_core(v, 10 * max_rounding(v))
