"""Graded block size: joint sets limited to a region (`JointSet.within`, UDEC's joint-set
`range`), fine joints in a region of interest and coarse ones everywhere."""

import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import Polygon

import blockdem as bd
from blockdem.errors import MaterialError
from blockdem.generate import JointSet, box, circle, cut

REGION = box(-10, -10, 10, 10)
ORIGIN = (0.13, -0.21)
FINE = (0.5, 0.6)       # m, spacings of the fine sets (dips 30 and 120: blocks 0.3 m^2)
COARSE = 3              # coarse spacing / fine spacing (blocks 2.7 m^2)
SHAPES = {
    "box": box(-4.0, -3.5, 4.5, 4.0),
    "rotated box": shapely.affinity.rotate(box(-3.0, -2.5, 3.3, 2.9), 37.0),
    "circle": circle((0.3, 0.1), 3.3),
    "concave L": Polygon([(-4, -4), (4, -4), (4, -1), (-1, -1), (-1, 4), (-4, 4)]),
}


def graded_sets(within, origin=ORIGIN):
    """Fine sets limited to `within`, coarse ones (COARSE x the spacing, same dips and
    origin, so every coarse joint is a fine one) everywhere."""
    return ([JointSet(30.0, FINE[0], origin=origin, within=within),
             JointSet(120.0, FINE[1], origin=origin, within=within)]
            + [JointSet(30.0, COARSE * FINE[0], origin=origin),
               JointSet(120.0, COARSE * FINE[1], origin=origin)])


def fine_sets(origin=ORIGIN):
    return [JointSet(30.0, FINE[0], origin=origin), JointSet(120.0, FINE[1], origin=origin)]


def polygons(blocks, ref=(0.0, 0.0)):
    """Blocks as shapely Polygons about `ref` (exact areas far from the origin)."""
    return np.array([Polygon(np.asarray(v) - ref) for v in blocks])


def share_inside(polys, shape):
    """Fraction of each block's area inside `shape`."""
    return shapely.area(shapely.intersection(polys, shape)) / shapely.area(polys)


def check_graded(blocks, region, within, ref=(0.0, 0.0)):
    """Partition of `region`, no block across the boundary of `within`; returns the
    blocks' polygons and which of them lie inside."""
    polys = polygons(blocks, ref)
    region = shapely.affinity.translate(region, -ref[0], -ref[1])
    within = shapely.affinity.translate(within, -ref[0], -ref[1])
    areas = shapely.area(polys)
    err = abs(areas.sum() - region.area) / region.area
    i, j = shapely.STRtree(polys).query(polys, predicate="intersects")
    overlap = shapely.area(shapely.intersection(polys[i[i < j]], polys[j[i < j]])).sum()
    share = share_inside(polys, within)
    straddle = np.minimum(share, 1.0 - share).max()
    print(f"{len(blocks)} blocks: area error {err:.2e} (bound 1e-9), overlap "
          f"{overlap / region.area:.2e} (bound 1e-9), worst straddle {straddle:.2e} of a block "
          f"(bound 1e-6)")
    assert (areas > 0).all() and err < 1e-9 and overlap < 1e-9 * region.area
    assert straddle < 1e-6
    return polys, share > 0.5


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_fine_inside_coarse_outside(name):
    within = SHAPES[name]
    blocks = cut(REGION, graded_sets(within))
    polys, inside = check_graded(blocks, REGION, within)
    areas = shapely.area(polys)
    fine = FINE[0] * FINE[1]                      # dips 90 degrees apart
    coarse = COARSE ** 2 * fine
    med_in, med_out = np.median(areas[inside]), np.median(areas[~inside])
    print(f"{name}: median block inside {med_in:.4f} m^2 (fine {fine:.4f}), outside "
          f"{med_out:.4f} m^2 (coarse {coarse:.4f}); bound 20 %")
    assert abs(med_in / fine - 1) < 0.2 and abs(med_out / coarse - 1) < 0.2
    # the fine joints reach the boundary of `within` (none dropped as dangling): inside,
    # the blocks are those of the plain fine cut of `within` itself
    plain = cut(within, fine_sets())
    print(f"{name}: {inside.sum()} blocks inside, plain fine cut {len(plain)} (bound +-2)")
    assert abs(int(inside.sum()) - len(plain)) <= 2


def test_coincident_fine_and_coarse_joints_node_cleanly():
    """Inside `within`, every COARSE-th fine joint is also a coarse one, computed with
    different round-off: the blocks there are the plain fine cut's, one for one, with no
    sliver between the two copies of a joint."""
    within = SHAPES["rotated box"]
    blocks = cut(REGION, graded_sets(within))
    polys, inside = check_graded(blocks, REGION, within)
    plain = polygons(cut(within, fine_sets()))
    assert int(inside.sum()) == len(plain)
    ours = polys[inside]
    a, b = shapely.area(ours), shapely.area(plain)
    ca, cb = shapely.get_coordinates(shapely.centroid(ours)), shapely.get_coordinates(
        shapely.centroid(plain))
    order_a, order_b = np.lexsort(np.round(ca, 6).T), np.lexsort(np.round(cb, 6).T)
    darea = np.abs(a[order_a] - b[order_b]).max() / b.max()
    dpos = np.abs(ca[order_a] - cb[order_b]).max()
    print(f"matched blocks: area difference {darea:.2e} of a block (bound 1e-9), centroid "
          f"{dpos:.2e} m (bound 1e-9 m); smallest inside {a.min():.3e} m^2, plain "
          f"{b.min():.3e} m^2")
    assert darea < 1e-9 and dpos < 1e-9


def test_limited_copy_of_a_set_adds_only_its_boundary():
    """A set limited to `within` whose joints are all joints of an unlimited set adds
    nothing but the boundary of `within`: the same blocks as the unlimited set cut with
    that boundary as an outline."""
    within = SHAPES["rotated box"]
    sets = [JointSet(30.0, 1.0, origin=ORIGIN), JointSet(120.0, 1.0, origin=ORIGIN)]
    limited = [JointSet(30.0, 1.0, origin=ORIGIN, within=within)]
    ours = polygons(cut(REGION, limited + sets))
    theirs = polygons(cut(REGION, sets, outlines=[within]))
    assert len(ours) == len(theirs)
    assert np.allclose(np.sort(shapely.area(ours)), np.sort(shapely.area(theirs)), atol=1e-9)


def test_within_far_from_the_origin():
    """Mine coordinates: the grid is then a few ulps; the limited joints still end on the
    boundary and coincide with the coarse ones."""
    off = np.array([5e5, 3e5])
    within = shapely.affinity.translate(SHAPES["rotated box"], *off)
    region = shapely.affinity.translate(REGION, *off)
    origin = tuple(off + ORIGIN)
    blocks = cut(region, graded_sets(within, origin))
    _, inside = check_graded(blocks, region, within, ref=off)
    plain = cut(within, fine_sets(origin))
    print(f"{inside.sum()} blocks inside, plain fine cut {len(plain)} (bound +-2)")
    assert abs(int(inside.sum()) - len(plain)) <= 2


@pytest.mark.parametrize("seed", range(12))
def test_random_regions_and_dips(seed):
    """Turned boxes at random dips, near the origin and at mine coordinates: without
    carrying the limited joints past the boundary of `within`, most of these lost joints
    as dangling (29 of 40 in the probe that set OVERSHOOT_CELLS)."""
    rng = np.random.default_rng(seed)
    off = np.array([0.0, 0.0]) if seed % 2 == 0 else np.array([5e5, 5e5])
    turn, d1 = rng.uniform(0, 90), rng.uniform(0, 180)
    d2 = d1 + rng.uniform(20, 160)
    within = shapely.affinity.translate(shapely.affinity.rotate(box(-3, -2.5, 3.3, 2.9), turn),
                                        *(off + rng.uniform(-1, 1, 2)))
    region = shapely.affinity.translate(REGION, *off)
    origin = tuple(off + rng.uniform(-1, 1, 2))
    sets = [JointSet(d1, 0.5, origin=origin, within=within), JointSet(d1, 1.5, origin=origin),
            JointSet(d2, 0.6, origin=origin, within=within), JointSet(d2, 1.8, origin=origin)]
    _, inside = check_graded(cut(region, sets), region, within, ref=off)
    plain = cut(within, [JointSet(d1, 0.5, origin=origin), JointSet(d2, 0.6, origin=origin)])
    print(f"dips {d1:.1f}, {d2:.1f}: {inside.sum()} blocks inside, plain fine cut {len(plain)} "
          f"(bound +-2: a block the plain cut keeps can be a sliver of the larger region)")
    assert abs(int(inside.sum()) - len(plain)) <= 2


def test_nested_regions_three_sizes():
    """Fine within a small region, medium within a larger one, coarse everywhere."""
    small, large = box(-2.0, -2.0, 2.0, 2.0), box(-6.0, -6.0, 6.0, 6.0)
    sets = [JointSet(0.0, 0.5, within=small), JointSet(90.0, 0.5, within=small),
            JointSet(0.0, 1.0, within=large), JointSet(90.0, 1.0, within=large),
            JointSet(0.0, 2.0), JointSet(90.0, 2.0)]
    blocks = cut(REGION, sets)
    polys, in_small = check_graded(blocks, REGION, small)
    _, in_large = check_graded(blocks, REGION, large)
    areas = shapely.area(polys)
    assert np.allclose(areas[in_small], 0.25)
    assert np.allclose(areas[in_large & ~in_small], 1.0)
    assert np.allclose(areas[~in_large], 4.0)
    assert len(blocks) == 16 * 4 + (144 - 16) + (400 - 144) // 4


def test_within_beyond_the_region():
    """A `within` that holds the whole region limits nothing and adds no cut; one that
    misses the region adds no joint; one across the region's edge is cut inside only."""
    sets = fine_sets()
    plain = cut(REGION, sets)
    big = box(-20, -20, 20, 20)
    assert len(cut(REGION, [JointSet(30.0, FINE[0], origin=ORIGIN, within=big),
                            JointSet(120.0, FINE[1], origin=ORIGIN, within=big)])) == len(plain)
    assert len(cut(REGION, [JointSet(30.0, 0.5, within=box(30, 30, 40, 40))])) == 1
    across = box(5.0, -3.0, 15.0, 3.0)  # its right half lies beyond the region
    blocks = cut(REGION, [JointSet(0.0, 1.0, within=across)])
    check_graded(blocks, REGION, across)
    areas = np.sort(shapely.area(polygons(blocks)))
    assert len(blocks) == 7 and np.allclose(areas[:6], 5.0)  # 6 slabs of 5 m x 1 m


def test_limited_segments_keep_their_ends_inside():
    """Segments with a trace: the ends inside `within` stay where the trace puts them
    (only those made by the clipping are carried on to the boundary)."""
    within = box(-3.0, -3.0, 3.0, 3.0)
    js = JointSet(0.0, 1.0, trace=2.0, gap=1.0, within=within)
    free = JointSet(0.0, 1.0, trace=2.0, gap=1.0)
    ours = js.lines(REGION)
    theirs = shapely.get_parts(shapely.intersection(free.lines(REGION), within))
    theirs = theirs[shapely.length(theirs) > 0]
    assert np.isclose(shapely.length(ours).sum(), shapely.length(theirs).sum(), rtol=1e-12)
    # 7 lines (y = -3 ... 3), each with segments [-3, -1] and [0, 2] inside
    assert shapely.length(ours).sum() == pytest.approx(7 * (2 + 2), rel=1e-12)
    ends = np.unique(np.round(shapely.get_coordinates(ours)[:, 0], 12))
    assert ends.tolist() == [-3.0, -1.0, 0.0, 2.0]
    blocks = cut(REGION, [js, JointSet(90.0, 1.0, within=within)])
    check_graded(blocks, REGION, within)


def test_lines_honour_within():
    within = SHAPES["circle"]
    js = JointSet(30.0, 0.5, origin=ORIGIN, within=within)
    lines = js.lines(REGION)
    assert len(lines) and shapely.distance(within, lines).max() == 0.0
    whole = JointSet(30.0, 0.5, origin=ORIGIN).lines(REGION)
    expected = shapely.length(shapely.intersection(whole, within)).sum()
    assert shapely.length(lines).sum() == pytest.approx(expected, rel=1e-12)
    # unclipped to the region (they run past it), but still limited
    small = box(-1, -1, 1, 1)
    unclipped = js.lines(small, clip=False)
    assert shapely.covers(within.buffer(1e-9), unclipped).all()
    assert shapely.intersects(small, unclipped).all() and not shapely.covers(small, unclipped).any()


def test_within_normalised_hashable_and_reproducible():
    ring = [(-3.0, -2.0), (-3.0, 2.0), (4.0, 2.0), (4.0, -2.0)]   # clockwise
    a = JointSet(30.0, 1.0, within=ring)
    b = JointSet(30.0, 1.0, within=Polygon(ring[::-1]))
    assert a == b and hash(a) == hash(b)
    assert isinstance(a.within, tuple) and all(type(x) is float for p in a.within for x in p)
    assert Polygon(a.within).exterior.is_ccw and Polygon(a.within).area == 28.0
    assert eval(repr(a), {"JointSet": JointSet}) == a
    assert a != JointSet(30.0, 1.0) and JointSet(30.0, 1.0).within is None
    assert len({a, b, JointSet(30.0, 1.0)}) == 2
    with pytest.raises(AttributeError):
        a.within = None   # frozen


@pytest.mark.parametrize("within, culprit", [
    ([(0, 0), (1, 1), (1, 0), (0, 1)], "self-intersecting"),     # bow tie
    (Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), "invalid polygon"),
    ([(0, 0), (1, 1), (2, 2)], "zero area"),
    (Polygon(), "empty"),
    ([(0, 0), (1, np.nan), (1, 1)], "not finite"),
    (shapely.LineString([(0, 0), (1, 1)]), "must be a Polygon"),
    (shapely.MultiPolygon([box(0, 0, 1, 1), box(2, 0, 3, 1)]), "must be a Polygon"),
    (box(0, 0, 4, 4).difference(box(1, 1, 2, 2)), "hole"),
    ("box", "vertices must"),
    (5.0, "vertices must"),
])
def test_bad_within_names_it(within, culprit):
    with pytest.raises(MaterialError, match=culprit) as e:
        JointSet(30.0, 1.0, within=within)
    assert "JointSet: within" in str(e.value)
    print(e.value)


def test_bad_within_is_a_blockdem_error():
    with pytest.raises(bd.BlockdemError):
        bd.JointSet(dip=0, spacing=1.0, within=[(0, 0), (1, 0)])
