"""Validation and overlap test of many polygons at once (geometry.as_polygons,
geometry.first_overlap) against the one-polygon path and the overlap test they replace.

Bounds: the validated arrays and their shapely outlines are bit-identical to
as_polygon's (the batched path repeats its operations; where its sums could differ,
near the zero-area limit, it calls as_polygon); for bad input, the same error type and
message.  first_overlap names the same new block as the old test and, of the blocks
that one overlaps, the lowest id (the old test took the first its STRtree walk met), with
the same common area; the outline areas its median size is taken of are shapely's to
the bit for polygons and within 1e-13 relative for discs (the 128-gon's area in closed
form against GEOS's round-off on the buffer's vertices, for centres within a few hundred
radii of the origin).
"""

import math

import numpy as np
import pytest
import shapely

import blockdem as bd
from blockdem import geometry
from blockdem.errors import GeometryError
from blockdem.geometry import (DISC_OUTLINE_SIDES, _outline_areas, as_polygon, as_polygons,
                               as_polygons_and_shapes, first_overlap)

OVERLAP_TOLERANCE = 1e-6   # Model's


def reference(polygons, first=0):
    """What Model.add_blocks did: as_polygon of each, in turn."""
    out = []
    for k, p in enumerate(polygons):
        if isinstance(p, shapely.Polygon):
            p = np.asarray(p.exterior.coords)
        out.append(as_polygon(p, name=f"block {first + k}"))
    return out


def star(rng, n, scale=1.0, centre=(0.0, 0.0)):
    """A simple polygon of n vertices, counter-clockwise: random radii about a centre, at
    angles no more than pi apart."""
    t = (np.arange(n) + rng.uniform(0.0, 0.4, n)) * (2.0 * np.pi / n)
    r = scale * rng.uniform(0.3, 1.0, n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)]) + centre


def mixed_polygons():
    """Good polygons of every kind as_polygon takes: CCW, CW, closed rings, repeated and
    collinear vertices, a flat corner it keeps, shapely input, tuples, integers, mine
    coordinates, extents near both limits, many vertices, thin ones near zero area."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(300):
        v = star(rng, int(rng.integers(3, 12)), scale=10.0 ** rng.uniform(-3, 3),
                 centre=rng.normal(size=2) * 10.0 ** rng.uniform(0, 4))
        kind = k % 12
        if kind == 1:
            v = v[::-1]                                   # clockwise
        elif kind == 2:
            v = np.vstack([v, v[:1]])                     # closed ring
        elif kind == 3:
            i = int(rng.integers(len(v)))
            v = np.insert(v, i, v[i], axis=0)             # repeated vertex
        elif kind == 4:
            i = int(rng.integers(len(v)))
            mid = 0.5 * (v[i] + v[(i + 1) % len(v)])
            v = np.insert(v, i + 1, mid, axis=0)          # collinear vertex
        elif kind == 5:
            i = int(rng.integers(len(v)))
            a, b = v[i], v[(i + 1) % len(v)]
            d = b - a
            bump = 0.5 * (a + b) + 1e-9 * np.array([-d[1], d[0]])
            v = np.insert(v, i + 1, bump, axis=0)[::-1]   # a flat corner, kept; clockwise
        elif kind == 6:
            v = shapely.Polygon(v)                        # shapely input (closed exterior)
        elif kind == 7:
            v = [tuple(p) for p in v]                     # tuples
        elif kind == 8:
            v = v + (500_000.0, 7_000_000.0)              # mine coordinates
        elif kind == 9:
            v = star(rng, 200, scale=3.0)                 # many vertices: pairwise sums
            v = v[::-1] if k % 24 == 9 else v
        elif kind == 10:
            v = np.vstack([v, v[:1], v[:1]])[::-1]        # closed twice, clockwise
        out.append(v)
    out += [np.array([[0, 0], [3, 0], [3, 2], [0, 2]]),                 # integers
            np.array([[0.0, 0.0], [1e29, 0.0], [0.0, 1e29]]),            # near MAX_EXTENT
            np.array([[0.0, 0.0], [2e-30, 0.0], [0.0, 2e-30]]),          # near MIN_EXTENT
            np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 3e-12]]),            # thin, area > limit
            np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.nextafter(2e-12, 1)]]),  # 1 ulp above
            np.array([[0.0, 0.0], [0.5, -2.5e-12], [1.0, 0.0], [1.0, 1.0]])]  # reflex, thin
    return out


def test_mixed_polygons_are_as_one_by_one():
    polygons = mixed_polygons()
    ref = reference(polygons, first=5)
    got, shapes = as_polygons_and_shapes(polygons, first=5)
    assert len(got) == len(ref) == len(shapes)
    for k, (u, v) in enumerate(zip(got, ref)):
        assert u.dtype == np.float64 and u.shape == v.shape, k
        np.testing.assert_array_equal(u, v, err_msg=f"polygon {k}")
        np.testing.assert_array_equal(shapely.get_coordinates(shapes[k]),
                                      shapely.get_coordinates(shapely.Polygon(v)), err_msg=k)
    assert [len(v) for v in as_polygons(polygons)] == [len(v) for v in ref]


def test_cut_output_is_as_one_by_one(monkeypatch):
    """...and all of it takes the batched path: as_polygon is not called."""
    blocks = bd.cut(bd.box(0, 0, 20, 20), [bd.JointSet(30, 0.8), bd.JointSet(120, 0.9)])
    ref = reference(blocks)
    slow = []
    monkeypatch.setattr(geometry, "as_polygon", lambda v, name: slow.append(name))
    for u, v in zip(as_polygons(blocks), ref):
        np.testing.assert_array_equal(u, v)
    assert slow == []


def test_empty():
    got, shapes = as_polygons_and_shapes([])
    assert got == [] and len(shapes) == 0


FREE = [(10.0, 10.0), (11.0, 10.0), (11.0, 11.0), (10.0, 11.0)]
# every polygon case of tests/test_bad_input.py, and a few more
BAD = {
    "bowtie": [(4.0, 4.0), (5.0, 5.0), (5.0, 4.0), (4.0, 5.0)],
    "collinear": [(4.0, 4.0), (5.0, 4.0), (6.0, 4.0)],
    "repeated": [(4.0, 4.0), (4.0, 4.0), (4.0, 4.0), (4.0, 4.0)],
    "flat": [(4.0, 4.0), (5.0, 4.0), (5.0, 4.0 + 1e-20), (4.0, 4.0 + 1e-20)],
    "two-vertices": [(4.0, 4.0), (5.0, 4.0)],
    "nan": [(4.0, 4.0), (5.0, 4.0), (5.0, math.nan), (4.0, 5.0)],
    "inf": [(4.0, 4.0), (5.0, 4.0), (5.0, math.inf), (4.0, 5.0)],
    "-inf": [(4.0, 4.0), (5.0, 4.0), (5.0, -math.inf), (4.0, 5.0)],
    "string": "square",
    "string-coordinate": [(0, 0), (1, 0), (1, "one")],
    "3-d": [(0, 0, 0), (1, 0, 0), (1, 1, 0)],
    "ragged": [(0, 0), (1, 0), (1,)],
    "none": None,
    "huge": [(0.0, 0.0), (1e200, 0.0), (0.0, 1e200)],
    "tiny": [(0.0, 0.0), (1e-31, 0.0), (0.0, 1e-31)],
    "closed-triangle-of-two": [(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)],
    "below-zero-area-limit": [(0.0, 0.0), (1.0, 0.0), (0.5, 1e-12)],
    "at-zero-area-limit": [(0.0, 0.0), (1.0, 0.0), (0.5, 2e-12)],
    "self-touching": [(0, 0), (4, 0), (4, 4), (2, 0.0), (0, 4)],
    "shapely-3-d": shapely.Polygon([(0, 0, 1), (1, 0, 1), (1, 1, 1)]),
    "shapely-empty": shapely.Polygon(),
}


def _raised(call):
    with pytest.raises(bd.BlockdemError) as e:
        call()
    return type(e.value), str(e.value)


@pytest.mark.parametrize("name", list(BAD))
@pytest.mark.parametrize("where", ["alone", "second", "first-of-two-bad"])
def test_bad_polygon_raises_as_one_by_one(name, where):
    bad = BAD[name]
    polygons = {"alone": [bad], "second": [FREE, bad, FREE],
                "first-of-two-bad": [FREE, bad, BAD["bowtie"] if name != "bowtie" else None]}[where]
    expected = _raised(lambda: reference(polygons, first=3))
    assert expected[0] is GeometryError
    assert _raised(lambda: as_polygons(polygons, first=3)) == expected
    assert _raised(lambda: as_polygons_and_shapes(polygons, first=3)) == expected


# ------------------------------------------------------------------------ overlaps

def old_check(model, shapes, first):
    """Model.add_blocks' overlap check as it was (outlines of every live block, one STRtree), but
    returning instead of raising: (a, {b: common area} of every block a overlaps, with
    b < a) of the lowest such a, or None."""
    old = model.outlines()
    everything = np.asarray(list(old.values()) + list(shapes), dtype=object)
    names = list(old.keys()) + list(range(first, first + len(shapes)))
    n_old = len(old)
    if len(everything) < 2:
        return None
    origin = shapely.bounds(everything[n_old:]).min(axis=0)[:2]
    local = shapely.transform(everything, lambda xy: xy - origin)
    tol = OVERLAP_TOLERANCE * float(np.median(np.sqrt(shapely.area(local))))
    shrunk = shapely.buffer(local, -tol, join_style="mitre")
    i_new, j = shapely.STRtree(shrunk).query(shrunk[n_old:], predicate="intersects")
    i = i_new + n_old
    keep = j < i
    if not keep.any():
        return None
    i, j = i[keep], j[keep]
    a = i[0]
    return names[a], {names[k]: float(shapely.area(shapely.intersection(local[a], local[k])))
                      for k in j[i == a]}


def new_check(model, shapes, first):
    start, points = model.outline_vertices
    live = ~model.removed
    disc = live & model.discs
    return first_overlap(shapes, first, points, start, live & ~disc, disc, model.position,
                         model.radius, OVERLAP_TOLERANCE)


def same_verdict(model, polygons=(), discs=()):
    """first_overlap and the old test on the model and new polygons (then discs, as
    (centre, radius)): the same block a, b the lowest id a overlaps, the same area."""
    shapes = [shapely.Polygon(v) for v in as_polygons(polygons)] + [
        shapely.Point(c).buffer(r, 32) for c, r in discs]
    first = model.n_blocks
    old, new = old_check(model, shapes, first), new_check(model, shapes, first)
    if old is None:
        assert new is None
        return None
    a, partners = old
    assert new is not None, old
    assert new[:2] == (a, min(partners)), (new, old)
    assert new[2] == partners[new[1]]
    return new


def test_tiling_added_in_two_parts_passes():
    blocks = bd.cut(bd.box(0, 0, 6, 6), [bd.JointSet(30, 0.8), bd.JointSet(120, 0.7)])
    m = bd.Model()
    m.add_blocks(blocks[: len(blocks) // 2])
    assert same_verdict(m, blocks[len(blocks) // 2:]) is None
    m2 = bd.Model()   # all new at once: new against new
    assert same_verdict(m2, blocks) is None


def test_touching_edges_pass_overlaps_do_not():
    m = bd.Model()
    m.add_blocks([[(0, 0), (1, 0), (1, 1), (0, 1)], [(1, 0), (2, 0), (2, 1), (1, 1)]])
    assert same_verdict(m, [[(0, 1), (2, 1), (2, 2), (0, 2)]]) is None       # on top
    assert same_verdict(m, [[(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)]])[:2] == (2, 0)
    assert same_verdict(m, [[(5, 5), (6, 5), (6, 6)], [(1.5, 0.5), (3, 0.5), (3, 3)]])[:2] == (3, 1)
    # new against new, the old blocks far away
    hit = same_verdict(m, [[(5, 5), (7, 5), (7, 7), (5, 7)], [(6, 6), (8, 6), (8, 8), (6, 8)]])
    assert hit == (3, 2, 1.0)


def test_shifted_block_over_two_names_the_lower():
    blocks = bd.cut(bd.box(0, 0, 4, 4), [bd.JointSet(dip=0, spacing=1.0)])
    m = bd.Model()
    m.add_blocks(blocks)
    ids = sorted(range(4), key=lambda k: blocks[k][:, 1].min())
    hit = same_verdict(m, [blocks[ids[2]] + (0.0, 0.5)])
    assert hit[0] == 4 and hit[1] == min(ids[2], ids[3])


def test_discs():
    m = bd.Model()
    m.add_block([(-5.0, -1.0), (5.0, -1.0), (5.0, 0.0), (-5.0, 0.0)], fixed=True)
    m.add_disc((0.0, 0.5), 0.5)          # resting on the base
    m.add_disc((3.0, 0.5), 0.5)
    assert same_verdict(m, discs=[((1.0, 0.5), 0.5)]) is None          # touching disc 1
    assert same_verdict(m, discs=[((0.8, 0.5), 0.5)])[:2] == (3, 1)
    assert same_verdict(m, discs=[((2.0, -0.5), 0.3)])[:2] == (3, 0)   # into the base
    assert same_verdict(m, [[(2.4, 0.0), (3.6, 0.0), (3.6, 1.0)]])[:2] == (3, 2)
    assert same_verdict(m, [[(-0.5, 1.0), (0.5, 1.0), (0.5, 2.0), (-0.5, 2.0)]]) is None


def test_removed_blocks_and_moved_blocks():
    m = bd.Model(joint=bd.Coulomb(kn=1e9, ks=1e8, friction=30.0))
    m.add_block([(-5.0, -1.0), (5.0, -1.0), (5.0, 0.0), (-5.0, 0.0)], fixed=True)
    m.add_block([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    m.add_block([(2.0, 0.0), (3.0, 0.0), (2.5, 1.0)])
    m.cycle(20)                          # vert_world has moved off the vertices as added
    over = [[(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)]]
    assert same_verdict(m, over)[:2] == (3, 1)
    m.remove([1])
    assert same_verdict(m, over) is None


def test_mine_coordinates_and_random_scatter():
    x0, y0 = 500_000.0, 7_000_000.0
    region = bd.box(x0, y0, x0 + 20, y0 + 20)
    blocks = bd.cut(region, [bd.JointSet(30, 0.8, origin=(x0, y0)),
                             bd.JointSet(120, 0.9, origin=(x0, y0), trace=3.0, gap=1.0)])
    m = bd.Model()
    m.add_blocks(blocks[::2])
    assert same_verdict(m, blocks[1::2]) is None
    rng = np.random.default_rng(3)
    for _ in range(20):   # squares scattered over the tiling: some overlap, some not
        squares = []
        for (x, y), s in zip(rng.uniform(0, 20, (3, 2)) + (x0, y0), rng.uniform(0.05, 0.5, 3)):
            squares.append([(x - s, y - s), (x + s, y - s), (x + s, y + s), (x - s, y + s)])
        same_verdict(m, squares)


def test_outline_areas_are_shapelys():
    rng = np.random.default_rng(11)
    polys = [star(rng, int(rng.integers(3, 40)), 10.0 ** rng.uniform(-2, 2),
                  rng.normal(size=2) * 10.0 ** rng.uniform(0, 6)) for _ in range(500)]
    vert = np.concatenate(polys)
    start = np.concatenate([[0], np.cumsum([len(v) for v in polys])]).astype(np.int64)
    origin = vert.min(axis=0) + rng.normal(size=2)
    got = np.empty(len(polys))
    _outline_areas(vert, start, np.arange(len(polys)), origin[0], origin[1], got)
    ref = shapely.area(shapely.transform(np.array([shapely.Polygon(v) for v in polys]),
                                         lambda xy: xy - origin))
    np.testing.assert_array_equal(got, ref)
    # discs: Point.buffer(r, 32) is a 128-gon on the circle
    for _ in range(200):
        c, r = rng.normal(size=2) * 10.0, 10.0 ** rng.uniform(-1, 1)
        o = c + rng.normal(size=2) * r
        outline = shapely.Point(c).buffer(r, 32)
        area = shapely.area(shapely.transform(outline, lambda xy, o=o: xy - o))
        n = DISC_OUTLINE_SIDES
        assert 0.5 * n * math.sin(2 * math.pi / n) * r * r == pytest.approx(area, rel=1e-13)
