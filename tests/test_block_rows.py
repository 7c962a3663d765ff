"""Block rows built in one compiled pass (block_rows.polygon_rows, geometry.polygon_properties)
against the one-polygon geometry functions they replace.

Bound: every row agrees with the reference to 1e-12 relative, |new - ref| <=
1e-12 (|ref| + max |ref| of that row), so entries near zero (vertex coordinates about
the centroid) are held to the row's scale.  The kernel repeats the reference's
operations and NumPy's pairwise summation, so in practice the rows are bit-identical;
the bound leaves room for a NumPy that sums in another order.
"""

import math

import numpy as np
import pytest

import blockdem as bd
from blockdem.geometry import (as_polygon, convex_corners, mass_properties, max_rounding,
                               rounded_core)
from blockdem.block_rows import disc_rows, polygon_rows
from blockdem.state import BlockFlag, Blocks

REL = 1e-12
NAMES = Blocks.ARRAYS2 + Blocks.PER_BLOCK + Blocks.PER_VERTEX + ("vertex_count",)


def reference_polygon_rows(polygons, density, rounding, joint, fixed):
    """polygon_rows as it was: a Python loop over the one-polygon functions."""
    rows = {name: [] for name in NAMES}
    for v in polygons:
        mass, centroid, inertia = mass_properties(v, density)
        area = mass / density
        r = 0.02 * np.sqrt(area) if rounding is None else rounding
        r = min(r, max_rounding(v))
        core = rounded_core(v, r) - centroid
        edges = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        local = v - centroid
        _reference_block(rows, centroid, mass, inertia, area, r, joint, fixed, False, local,
                         core, convex_corners(v), 0.1 * np.minimum(edges, np.roll(edges, 1)),
                         edges.sum(), np.linalg.norm(local, axis=1).max())
    return rows


def reference_disc_rows(centres, radii, density, joint, fixed):
    rows = {name: [] for name in NAMES}
    for c, r in zip(centres, radii):
        mass = density * np.pi * r * r
        zero = np.zeros((1, 2))
        _reference_block(rows, np.asarray(c, float), mass, 0.5 * mass * r * r, np.pi * r * r, r,
                         joint, fixed, True, zero, zero, [True], [r], 2 * np.pi * r, 0.0)
    return rows


def _reference_block(rows, centroid, mass, inertia, area, r, joint, fixed, disc, local, core,
                     convex, corner_length, perimeter, reach):
    flags = BlockFlag.FRESH | (BlockFlag.DISC if disc else 0) | (BlockFlag.FIXED if fixed else 0)
    one = dict(pos=[centroid], vel=[[0.0, 0.0]], force=[[0.0, 0.0]], ext_force=[[0.0, 0.0]],
               ext_dipole=[[0.0, 0.0, 0.0]], pos0=[centroid], bbox=[[0.0] * 4], angle=[0.0],
               omega=[0.0], moment=[0.0], ext_moment=[0.0], mass=[mass], inertia=[inertia],
               inv_mass=[0.0 if fixed else 1.0 / mass],
               inv_inertia=[0.0 if fixed else 1.0 / inertia], radius=[r], flags=[int(flags)],
               joint=[joint], area=[area], perimeter=[perimeter], reach=[reach + r], load=[0.0],
               quiet=[0], vert_local=list(local), core_local=list(core), vert_world=list(local + centroid),
               core_world=list(np.asarray(core) + centroid), convex=list(convex),
               corner_length=list(corner_length), vertex_count=[len(local)])
    for name, value in one.items():
        rows[name].extend(value)


def assert_rows_equal(new, ref):
    assert set(new) == set(NAMES)
    for name in NAMES:
        a = np.asarray(new[name])
        b = np.asarray(ref[name])
        assert a.shape == b.shape, name
        if b.dtype.kind in "bi":
            assert a.dtype.kind == b.dtype.kind and np.array_equal(a, b), name
            continue
        scale = float(np.abs(b).max()) if b.size else 0.0
        assert np.all(np.abs(a - b) <= REL * (np.abs(b) + scale)), (
            name, float(np.abs(a - b).max()), scale)


def _regular(n, radius, centre=(0.0, 0.0), turn=0.1):
    t = turn + 2 * np.pi * np.arange(n) / n
    return np.column_stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)])


MIXED = [
    [(0, 0), (3, 0), (3, 2), (0, 2)],                          # rectangle
    [(4, 0), (4.001, 0), (4.001, 5), (4, 5)],                  # thin rectangle
    [(0, 3), (3, 3), (0, 7)],                                  # right triangle
    [(5, 5), (9, 5.2), (5.1, 5.3)],                            # needle triangle
    [(10, 0), (12, 0), (12, 1), (11, 1), (11, 2), (10, 2)],    # concave L
    [(20, 0), (21, 0), (21, 0.5), (20.5, 0.5), (20.5, 1.5), (21, 1.5), (21, 2),
     (20, 2)],                                                 # concave C
    _regular(7, 1.0, (30, 0)),                                 # below NumPy's 8-sum block
    _regular(50, 2.0, (40, 0)),                                # 8 running sums
    _regular(129, 3.0, (50, 0)),                               # pairwise halves
    _regular(700, 1.5, (60, 0), turn=0.37),                    # several levels of halves
    _regular(5, 0.3, (5e5, -3e5)),                             # mine coordinates
    [(1e-3, 1e-3), (3e-3, 1e-3), (2e-3, 2.5e-3)],              # small block
]


@pytest.fixture(scope="module")
def mixed():
    return [as_polygon(p, name=f"mixed {k}") for k, p in enumerate(MIXED)]


@pytest.mark.parametrize("rounding", [None, 0.01, 10.0])
@pytest.mark.parametrize("fixed", [False, True])
def test_mixed_polygons_match_the_one_polygon_functions(mixed, rounding, fixed):
    """rounding 10 m is capped by every block's max_rounding, 0.01 m by some."""
    new = polygon_rows(mixed, 2600.0, rounding, 3, fixed)
    assert_rows_equal(new, reference_polygon_rows(mixed, 2600.0, rounding, 3, fixed))
    assert np.all(new["flags"] == int(BlockFlag.FRESH | (BlockFlag.FIXED if fixed else 0)))


def test_cut_rock_blocks_match_the_one_polygon_functions():
    """Blocks of a box cut by two joint sets, as benchmarks/scenes.rock_polygons makes
    them: partial blocks along the sides, slivers merged into neighbours."""
    pieces = bd.cut(bd.box(0.0, 0.0, 12.0, 9.0),
                    [bd.JointSet(dip=30.0, spacing=0.8), bd.JointSet(dip=120.0, spacing=0.8)],
                    min_area=0.02 * 0.8 ** 2)
    polys = [as_polygon(np.asarray(p), name=f"piece {k}") for k, p in enumerate(pieces)]
    assert len(polys) > 100
    for rounding in (None, 0.005):
        new = polygon_rows(polys, 2700.0, rounding, 0, False)
        assert_rows_equal(new, reference_polygon_rows(polys, 2700.0, rounding, 0, False))


def test_rows_go_into_blocks_like_before(mixed):
    """Blocks.append takes the arrays as it took the lists, CSR offsets included."""
    new, old = Blocks(), Blocks()
    new.append(polygon_rows(mixed, 2600.0, None, 0, False))
    old.append(reference_polygon_rows(mixed, 2600.0, None, 0, False))
    for name in new.names():
        assert np.asarray(getattr(new, name)).dtype == np.asarray(getattr(old, name)).dtype
        assert np.allclose(getattr(new, name), getattr(old, name), rtol=REL, atol=0.0), name
    assert np.array_equal(new.vert_start, [0] + np.cumsum([len(p) for p in mixed]).tolist())


def test_no_polygons_give_empty_rows():
    rows = polygon_rows([], 2600.0, None, 0, False)
    assert all(len(rows[name]) == 0 for name in NAMES)
    Blocks().append(rows)


def test_zero_area_raises_the_one_polygon_error():
    good = as_polygon([(0, 0), (1, 0), (0, 1)])
    flat = np.array([(2.0, 0.0), (3.0, 0.0), (4.0, 0.0)])   # not validated: collinear
    with pytest.raises(bd.GeometryError, match="area is 0.0"):
        polygon_rows([good, flat], 2600.0, None, 0, False)


@pytest.mark.parametrize("fixed", [False, True])
def test_disc_rows_match_the_loop(fixed):
    centres = [(0.0, 0.0), (3.0, -1.0), (5e5, 2.0)]
    radii = [0.5, 1e-3, 2.0]
    assert_rows_equal(disc_rows(centres, radii, 2600.0, 1, fixed),
                      reference_disc_rows(centres, radii, 2600.0, 1, fixed))
    assert math.isclose(disc_rows([(0, 0)], [1.0], 1.0, 0, False)["inertia"][0], np.pi / 2)
