"""Property tests (hypothesis): cutting, mass properties and materials on random input.

Every test is deterministic (derandomize=True) and the file stays well under a minute on
two cores.  BLOCKDEM_PROPERTY_SCALE=k multiplies every example count by k for a deeper
search; BLOCKDEM_PROPERTY_RANDOM=1 also draws fresh random examples instead of the
fixed sequence.

The contract checked: on any simple polygon (convex or not, holed or not, either
orientation, any offset, any size) and any joint sets, `bd.cut` either returns blocks
that tile the region exactly, or raises a blockdem error; never another exception, a
NaN, or silently lost area.  Far from the origin a small region cannot be tiled to 1e-9
of its area: its vertices themselves only hold a few ulps of their coordinate, so the
bounds below add what float64 resolves there (`_resolution`) to the relative 1e-9.
"""

import math
import os
import re
from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, event, given, note, settings, target
from hypothesis import strategies as st

import blockdem as bd
from blockdem.geometry import as_polygon, mass_properties, max_rounding, rounded_core, signed_area

SCALE = int(os.environ.get("BLOCKDEM_PROPERTY_SCALE", "1"))
FIXED = os.environ.get("BLOCKDEM_PROPERTY_RANDOM", "0") != "1"


def examples(n):
    """Settings of one property: n examples (times SCALE), no deadline, reproducible."""
    return settings(max_examples=n * SCALE, deadline=None, derandomize=FIXED,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
                    print_blob=True)


# -------------------------------------------------------------------------- polygons

OFFSETS = st.one_of(
    st.just((0.0, 0.0)),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
    st.tuples(st.sampled_from([5e5, -5e5, 5e5 + 0.123456789]),
              st.sampled_from([7e6, 0.0, -5e5, 6.5e6 + 0.987654321])),
)
SCALES = st.floats(-2.0, 3.0).map(lambda e: 10.0 ** e)


@st.composite
def star_polygons(draw, convex=None, scale=None, offset=None, offsets=OFFSETS):
    """(vertices float64[n, 2] (m), centre, scale): a simple polygon, star-shaped about
    its centre: sorted angles with every angular gap below pi, radii in [0.25, 1] x scale
    (all equal: convex).  Either orientation."""
    n = draw(st.one_of(st.integers(3, 12), st.integers(13, 48)))
    weights = np.array(draw(st.lists(st.floats(0.05, 1.0), min_size=n, max_size=n)))
    gaps = 2.0 * np.pi * weights / weights.sum()
    assume(gaps.max() < 0.9 * np.pi)
    angles = draw(st.floats(0.0, 2.0 * np.pi)) + np.concatenate([[0.0], np.cumsum(gaps)[:-1]])
    convex = draw(st.booleans()) if convex is None else convex
    if convex:
        radii = np.ones(n)
    else:
        radii = np.array(draw(st.lists(st.floats(0.25, 1.0), min_size=n, max_size=n)))
    scale = draw(SCALES) if scale is None else scale
    centre = np.array(draw(offsets) if offset is None else offset, dtype=float)
    v = centre + scale * radii[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    if draw(st.booleans()):
        v = v[::-1]
    return v, centre, scale


@st.composite
def regions(draw, offsets=OFFSETS):
    """(shapely Polygon, centre, scale): a star polygon, sometimes with a star hole."""
    v, centre, scale = draw(star_polygons(offsets=offsets))
    region = shapely.Polygon(v)
    if draw(st.integers(0, 4)) == 0:  # a hole well inside the 0.25 x scale inner radius
        hole, _, _ = draw(star_polygons(scale=0.15 * scale, offset=tuple(centre)))
        region = shapely.Polygon(v, [hole])
    assume(region.is_valid)  # round-off far from the origin can fold a sliver corner
    return region, centre, scale


@st.composite
def joint_sets(draw, centre, scale, corners):
    """A JointSet whose lengths are fractions of `scale` (so a few tens of blocks); the
    degenerate cases are drawn often: joints through the region's corners (`corners`,
    float64[n, 2]) and along its edges."""
    k = draw(st.integers(0, len(corners) - 1))
    edge = corners[(k + 1) % len(corners)] - corners[k]
    dip = draw(st.one_of(st.sampled_from([0.0, 90.0, 45.0, -90.0, 180.0, 135.0]),
                         st.floats(-360.0, 360.0),
                         st.just(math.degrees(math.atan2(edge[1], edge[0])))))
    spacing = scale * draw(st.floats(0.2, 2.0))
    if draw(st.booleans()):
        origin = tuple(corners[k])
    else:
        origin = tuple(centre + scale * np.array(draw(st.tuples(st.floats(-2, 2),
                                                                st.floats(-2, 2)))))
    trace = gap = None
    if draw(st.booleans()):
        trace = scale * draw(st.floats(0.1, 2.0))
        gap = scale * draw(st.floats(0.0, 1.0))
    jitter = None
    if draw(st.booleans()):
        jitter = {"dip": draw(st.floats(0.0, 30.0)),
                  "spacing": spacing * draw(st.floats(0.0, 0.9))}
        if trace is not None:
            jitter["trace"] = trace * draw(st.floats(0.0, 0.9))
            jitter["gap"] = gap * draw(st.floats(0.0, 1.0))
    kw = dict(dip=dip, spacing=spacing, origin=origin, jitter=jitter,
              seed=draw(st.integers(0, 2 ** 32)))
    if trace is not None:
        kw.update(trace=trace, gap=gap)
    return bd.JointSet(**kw)


@st.composite
def cut_cases(draw, offsets=OFFSETS):
    """(region, joint sets, outlines, scale) for bd.cut."""
    region, centre, scale = draw(regions(offsets))
    corners = np.asarray(region.exterior.coords)[:-1]
    sets = [draw(joint_sets(centre, scale, corners)) for _ in range(draw(st.integers(0, 3)))]
    if sets and draw(st.integers(0, 3)) == 0:  # a near-parallel twin: slivers and needles
        twin = sets[0]
        sets.append(bd.JointSet(dip=twin.dip + 10.0 ** draw(st.floats(-10.0, -2.0)),
                                spacing=twin.spacing, origin=twin.origin))
    outlines = []
    if draw(st.integers(0, 3)) == 0:
        shift = scale * np.array(draw(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))))
        ring, _, _ = draw(star_polygons(scale=scale * draw(st.floats(0.1, 0.6)),
                                        offset=tuple(centre + shift)))
        outlines.append(ring)
    return region, sets, outlines, scale


# --------------------------------------------------------------------------- helpers

def _resolution(geom):
    """What float64 resolves at a geometry's coordinates (m), as cut sees it: it snaps to
    a grid of up to 8e-16 of the largest coordinate and drops T-junction vertices within
    4 cells of an edge, so a neighbour may overlap a block by a sliver that thin."""
    x0, y0, x1, y1 = geom.bounds
    return 4e-15 * max(abs(x0), abs(y0), abs(x1), abs(y1), 1e-300)


def _shifted(geom, ref):
    return shapely.transform(geom, lambda xy: xy - ref)


def _area(v):
    return signed_area(v - v[0])


def check_tiling(blocks, region):
    """Blocks are finite, valid, CCW, lie in the region, do not overlap and sum to its
    area.  Returns the relative area error."""
    ref = np.array(region.bounds[:2])
    reg = _shifted(region, ref)
    area = reg.area
    floor = _resolution(region) * region.length  # what the region's own vertices hold
    assert isinstance(blocks, list) and len(blocks) >= 1
    polys = []
    for k, v in enumerate(blocks):
        assert isinstance(v, np.ndarray) and v.dtype == np.float64, k
        assert v.ndim == 2 and v.shape[1] == 2 and len(v) >= 3, (k, v.shape)
        assert np.isfinite(v).all(), k
        assert _area(v) > 0, f"block {k} not counter-clockwise"
        p = shapely.Polygon(v - ref)
        assert p.is_valid, (k, shapely.is_valid_reason(p))
        # what add_blocks will validate: the very same numbers, so that a vertex two
        # blocks share stays one point (GEOS takes edges 1 ulp apart for overlapping)
        np.testing.assert_array_equal(as_polygon(v), v, err_msg=f"block {k}")
        polys.append(p)
    polys = np.array(polys, dtype=object)
    areas = np.array([_area(v - ref) for v in blocks])
    total = areas.sum()
    err = abs(total - area)
    assert err <= 1e-9 * area + floor, (
        f"blocks cover {total!r} of {area!r} m^2 (relative error {err / area:.3g})")
    # snapping moves the region's own outline by up to a cell (1e-13 of its size), so a
    # block on it may stick out by that much: counted against the region, as the area is
    outside = shapely.area(shapely.difference(polys, reg)).sum()
    assert outside <= 1e-9 * area + floor, (outside, area)
    i, j = shapely.STRtree(polys).query(polys, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    common = shapely.area(shapely.intersection(polys[i], polys[j]))
    smaller = np.minimum(areas[i], areas[j])
    # a vertex of one block on an edge of its neighbour is dropped when within a few
    # snapping cells of the chord: the overlap is at most edge length x that distance
    length = np.minimum(shapely.length(polys[i]), shapely.length(polys[j]))
    bound = 1e-9 * smaller + length * _resolution(region)
    bad = np.flatnonzero(common > bound)
    assert not bad.size, [(int(i[k]), int(j[k]), common[k], smaller[k]) for k in bad[:3]]
    return err / area


# ------------------------------------------------------------------------- cutting

@examples(300)
@given(cut_cases())
def test_cut_tiles_the_region_or_raises_a_blockdem_error(case):
    region, sets, outlines, scale = case
    note(f"region={region.wkt}\nsets={sets}\noutlines={[o.tolist() for o in outlines]}")
    try:
        blocks = bd.cut(region, sets, outlines=outlines)
    except bd.BlockdemError as e:
        event(f"cut raised {type(e).__name__}: {str(e)[:90]}")
        assert str(e)
        return
    event(f"blocks: {'1' if len(blocks) == 1 else '2-9' if len(blocks) < 10 else '10+'}")
    err = check_tiling(blocks, region)
    target(err, label="relative area error")


@examples(150)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=0, max_size=8),
       st.sampled_from([(0.0, 0.0), (5e5, 7e6)]))
def test_cut_of_arbitrary_vertex_lists_tiles_or_raises(points, offset):
    """Random vertex lists, mostly self-intersecting: a GeometryError, or a tiling."""
    v = np.array(points, dtype=float).reshape(-1, 2) + offset
    try:
        blocks = bd.cut(v, [bd.JointSet(dip=30.0, spacing=3.0, origin=offset)])
    except bd.BlockdemError:
        event("raised")
        return
    event("cut")
    check_tiling(blocks, shapely.Polygon(as_polygon(v)))


@examples(80)
@given(cut_cases(), st.floats(0.0, 1.0))
def test_model_takes_every_tiling_and_refuses_an_overlap(case, split):
    """Model.add_blocks takes what cut gives, at once or in two calls (the second batch
    then meets the first as stored by the model, centroid + local vertices, which differ
    from cut's by round-off), and refuses a copy of a block, naming both ids."""
    region, sets, outlines, scale = case
    try:
        blocks = bd.cut(region, sets, outlines=outlines)
    except bd.BlockdemError:
        return
    rock = bd.Rock(density=2000.0)
    model = bd.Model()
    k = int(split * len(blocks))
    ids = np.concatenate([model.add_blocks(blocks[:k], rock=rock),
                          model.add_blocks(blocks[k:], rock=rock)])
    assert list(ids) == list(range(len(blocks)))
    areas = np.array([_area(v) for v in blocks])
    np.testing.assert_allclose(model.mass, 2000.0 * areas, rtol=1e-9)
    assert np.isfinite(model.position).all() and (model.inertia > 0).all()
    # a copy of a block, or one nudged by 1 % of its size: refused, naming the new id
    # and a block it overlaps
    k = int(np.argmax(areas))
    v = blocks[k]
    before = model.n_blocks, model.position.copy(), model.mass.copy()
    for moved in (v.copy(), v + 0.01 * np.ptp(v, axis=0)):
        with pytest.raises(bd.OverlapError) as e:
            model.add_block(moved, rock=rock)
        msg = str(e.value)
        found = re.fullmatch(r"block (\d+) overlaps block (\d+) \(common area .* m\^2\)", msg)
        assert found, msg
        named = sorted(int(n) for n in found.groups())
        assert named[1] == len(blocks), msg
        ref = v.min(axis=0)
        other = shapely.Polygon(blocks[named[0]] - ref)
        assert shapely.Polygon(moved - ref).intersection(other).area > 1e-9 * other.area, msg
        assert model.n_blocks == before[0]
        np.testing.assert_array_equal(model.position, before[1])
        np.testing.assert_array_equal(model.mass, before[2])


MINE = (500_000.0, 7_000_000.0)


@pytest.mark.parametrize("outline", [False, True])
def test_model_takes_a_tiling_at_mine_coordinates(outline):
    """The set-up of test_generate.test_mine_coordinates_far_from_origin: the model must
    take what cut gives (it once refused it: float64 resolves ~1e-9 m there, and cut's
    dropped T-junction vertices left slivers of ~1e-10 m^2 between neighbours)."""
    x0, y0 = MINE
    region = bd.box(x0, y0, x0 + 20, y0 + 20)
    sets = [bd.JointSet(30, 0.8, origin=(x0, y0)),
            bd.JointSet(120, 0.9, origin=(x0, y0), trace=3.0, gap=1.0)]
    blocks = bd.cut(region, sets, outlines=[bd.circle((x0 + 10, y0 + 10), 3.0)] if outline else [])
    check_tiling(blocks, region)
    model = bd.Model()
    assert len(model.add_blocks(blocks)) == len(blocks)


def test_model_takes_a_tiling_added_in_two_batches():
    """Blocks 0-11 in one call, the rest in another, is the same assembly as all at once
    (found by the property above: GEOS once took two blocks sharing an edge up to
    round-off for overlapping wholly)."""
    blocks = bd.cut(bd.box(-1, -1, 1, 1), [bd.JointSet(179.62590071154858, 0.75, origin=(0, -1)),
                                           bd.JointSet(45.0, 0.3)])
    check_tiling(blocks, bd.box(-1, -1, 1, 1))
    bd.Model().add_blocks(blocks)  # all at once: taken
    model = bd.Model()
    model.add_blocks(blocks[:12])
    assert len(model.add_blocks(blocks[12:])) == len(blocks) - 12


@pytest.mark.parametrize("case", ["needle", "needle-at-a-corner", "needle-by-a-flat-corner",
                                  "hole-at-mine-coordinates", "tiny-coordinates", "sliver-spike",
                                  "twin-trace-sets", "joint-along-an-edge", "pocket-outside",
                                  "pocket-outside-by-a-trace", "shared-vertex-1-ulp-apart",
                                  "twin-needle-at-mine-coordinates"])
def test_cut_regressions_found_by_the_properties(case):
    """Valid input the properties above found cut to get wrong: a tiling the model then
    refused, or a blockdem error raised on a valid region ('please report', 'zero area',
    'self-intersecting').  Each must now tile and be taken by the model."""
    if case == "needle":  # two sets 1e-6 degrees apart: the sliver's 1e-8 rad tip
        region, sets, outlines = bd.box(0, 0, 4, 4), [bd.JointSet(0, 1.0),
                                                      bd.JointSet(1e-6, 1.0)], []
    elif case == "needle-at-a-corner":  # a dropped vertex cut 1e-7 off the needle
        o = (8.775825618903728, 4.79425538604203)
        region = shapely.Polygon([o, (-8.539859765994631, 5.2029602321319075),
                                  (-0.2359658529090994, -9.997215618173938)])
        sets, outlines = [bd.JointSet(1.0, 10.0, origin=o), bd.JointSet(0.0, 10.0),
                          bd.JointSet(1.00001, 10.0, origin=o)], []
    elif case == "needle-by-a-flat-corner":  # as_polygon took a 3e-14 m kink for straight
        a = np.radians(np.arange(24) * 15.0 + 3.0)
        ring = np.column_stack([np.cos(a), np.sin(a)])
        region = shapely.Polygon(ring)
        o = tuple(ring[8])
        sets, outlines = [bd.JointSet(0.0, 1.0, origin=o), bd.JointSet(1e-6, 1.0, origin=o)], []
    elif case == "tiny-coordinates":  # GEOS misjudged y = 1e-277 and 2e-313: +5e-7 of area
        region = shapely.Polygon([(-1000.2, -0.2), (-999.8, -0.2), (-999.76, 7.8e-277),
                                  (-999.8, 0.2), (-1000.2, 0.2)])
        sets, outlines = [bd.JointSet(0.0, 0.048, origin=(-1000.0, -2.2250738585e-313))], []
    elif case == "sliver-spike":  # a sliver merged by its 5e-13 m end: self-intersecting
        region = shapely.Polygon([(-813.5188515331618, -283.44327233229944),
                                  (-812.3391561848707, -282.44178230192847),
                                  (-813.5426123616363, -281.48052783606255)])
        o = (-813.3389978117034, -282.45957896601215)
        sets, outlines = [bd.JointSet(0.0, 0.2, origin=o),
                          bd.JointSet(90.0, 0.2, origin=(-812.3389978117034, -281.8000161980773)),
                          bd.JointSet(1e-10, 0.2, origin=o)], []
    elif case == "twin-trace-sets":  # a sliver thinner than the grid: a block of no area
        region = shapely.Polygon([(-363.41009483133564, 0.25329392152689517),
                                  (-362.09169755547765, 0.9363724979390352),
                                  (-361.4427054586538, 1.1754943537066757e-38)])
        twin = dict(dip=10.762640990641211, spacing=0.3000000006907755,
                    origin=(-362.67258301223166, 0.9732195620849748), trace=1.000000002302585,
                    seed=27)
        sets, outlines = [
            bd.JointSet(**twin, gap=0.14953896600896707, jitter=(
                27.65388984875025, 0.14945433180316106, 0.4019235241685674, 0.04645718447207477)),
            bd.JointSet(**twin, gap=0.050000000115129256, jitter=(
                27.65388984875025, 0.14945433180316106, 0.4019235241685674, 0.015533471247975791)),
        ], []
    elif case == "joint-along-an-edge":  # past a reflex corner: a block judged outside, -5 %
        region = shapely.Polygon([(-0.6382524129894902, -9.80871712098711),
                                  (-0.4125832513681297, -10.151742534225152),
                                  (0.19939471502724365, -9.699791710881271),
                                  (0.604017526667033, -9.820549806104815),
                                  (0.37955246911733703, -9.24553580069281),
                                  (0.5069163374769416, -8.779996457969943)])
        sets, outlines = [bd.JointSet(36.44617644157988, 2.000000000000046,
                                      origin=(-0.4125832513681297, -10.151742534225152),
                                      trace=0.8000000000000185, gap=1.0364466931635212e-88)], []
    elif case == "pocket-outside":  # a face outside, its point within round-off inside
        region = shapely.Polygon([(-822.2988320249962, -464.9522071192998),
                                  (-822.0527002403073, -464.42958676345927),
                                  (-822.1375364404073, -463.85621572849715),
                                  (-823.0215302213206, -463.2831942569288),
                                  (-823.2418003420947, -463.30317141027274)])
        sets, outlines = [bd.JointSet(98.41644184384111, 1.9000000000000008,
                                      origin=(-822.0527002403073, -464.42958676345927)),
                          bd.JointSet(-131.0384022106872, 1.6257251757027276,
                                      origin=(-821.2090728511068, -465.1073572635826),
                                      jitter=(10.294594832600708, 0.3038519466107788, 0.0, 0.0),
                                      seed=10152)], []
    elif case == "pocket-outside-by-a-trace":
        region = shapely.Polygon([(484.0273815989382, 714.5942244828517),
                                  (484.0371820188308, 714.6056658024443),
                                  (484.0353551757782, 714.615091883865)])
        sets, outlines = [bd.JointSet(49.41725985488997, 0.06845258491730516,
                                      origin=(484.0273815989382, 714.5942244828517),
                                      trace=0.025158035985030077, gap=0.0002080062468224119),
                          bd.JointSet(135.0, 0.02476009336548792,
                                      origin=(484.0242977218785, 714.5140344098518))], []
    elif case == "shared-vertex-1-ulp-apart":  # as_polygon shifted each block and back
        region = shapely.Polygon([(0.0, 1.0), (6.0, 1.0), (6.1875, -6.926515279942258e-08)])
        sets, outlines = [bd.JointSet(dip=30.0, spacing=3.0)], []
    elif case == "twin-needle-at-mine-coordinates":  # judged outside: GEOS gave it no area
        region = shapely.Polygon([(500004.60497122037, -500002.0127629123),
                                  (500003.1238991836, -500003.89005547215),
                                  (500000.61306195264, -500004.8882995943),
                                  (500001.67177881754, -499995.33760951494)])
        o = (500005.73515723995, -499999.5087242512)
        sets, outlines = [bd.JointSet(90.0, 2.136995788314409, origin=o),
                          bd.JointSet(90.00000095498616, 2.136995788314409, origin=o)], []
    else:  # the split through a hole ended a snapping cell off its neighbour's edge
        x0, y0 = 500_000.0, 7_000_000.0
        tri = [(x0 + 1.0, y0), (x0 - 0.5, y0 + 0.8660254037844386),
               (x0 - 0.5, y0 - 0.8660254037844386)]
        hole = [(x0 + 0.15, y0), (x0 - 0.075, y0 + 0.12990381056766578),
                (x0 - 0.075, y0 - 0.12990381056766578)]
        region, sets = shapely.Polygon(tri, [hole]), []
        outlines = [np.array([(x0 + 0.5, y0), (x0 - 0.25, y0 + 0.4330127018922193),
                              (x0 - 0.25, y0 - 0.4330127018922193)])]
    blocks = bd.cut(region, sets, outlines=outlines)
    check_tiling(blocks, region)
    assert len(bd.Model().add_blocks(blocks)) == len(blocks)


# ----------------------------------------------------------------- mass properties

def _exact_mass_properties(v):
    """Area, centroid and polar moment about the centroid (unit density) in exact rational
    arithmetic, about the polygon's first vertex (so the shift itself is exact)."""
    x = [Fraction(float(a)) for a in v[:, 0]]
    y = [Fraction(float(b)) for b in v[:, 1]]
    n = len(x)
    a2 = cx = cy = ixx = iyy = Fraction(0)
    for k in range(n):
        x0, y0, x1, y1 = x[k], y[k], x[(k + 1) % n], y[(k + 1) % n]
        c = x0 * y1 - x1 * y0
        a2 += c
        cx += (x0 + x1) * c
        cy += (y0 + y1) * c
        ixx += (y0 * y0 + y0 * y1 + y1 * y1) * c
        iyy += (x0 * x0 + x0 * x1 + x1 * x1) * c
    area = a2 / 2
    cx, cy = cx / (6 * area), cy / (6 * area)
    polar = (ixx + iyy) / 12 - area * (cx * cx + cy * cy)
    return float(area), np.array([float(cx), float(cy)]), float(polar)


@examples(150)
@given(star_polygons(), st.floats(1.0, 1e4))
def test_mass_properties_match_shapely_and_exact_arithmetic(poly, density):
    v, centre, scale = poly
    v = as_polygon(v)
    m, c, j = mass_properties(v, density)
    ref = v.min(axis=0)  # the shift is exact (Sterbenz), so shifted is the same polygon
    shape = shapely.Polygon(v - ref)
    res = _resolution(shapely.Polygon(v))
    assert m == pytest.approx(density * shape.area, rel=1e-9)
    np.testing.assert_allclose(c - ref, np.array(shape.centroid.coords[0]),
                               rtol=0, atol=1e-9 * scale + res)
    area, centroid, polar = _exact_mass_properties(v - ref)
    assert m == pytest.approx(density * area, rel=1e-12)
    np.testing.assert_allclose(c, centroid + ref, rtol=0, atol=1e-12 * scale + res)
    assert j == pytest.approx(density * polar, rel=1e-9)
    assert j > 0
    # clockwise input: the same block
    m2, c2, j2 = mass_properties(v[::-1].copy(), density)
    assert (m2, j2) == pytest.approx((m, j), rel=1e-12)
    np.testing.assert_allclose(c2, c, rtol=0, atol=1e-12 * scale + res)


@examples(100)
@given(st.floats(-2, 3), st.floats(0.05, 1.0), st.floats(0, 2 * np.pi), OFFSETS, st.floats(1, 1e4))
def test_rectangle_inertia_is_analytic(log_w, aspect, turn, offset, density):
    w = 10.0 ** log_w
    h = aspect * w
    c, s = math.cos(turn), math.sin(turn)
    local = np.array([(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)])
    v = as_polygon(local @ np.array([[c, s], [-s, c]]) + offset)
    m, centroid, j = mass_properties(v, density)
    res = _resolution(shapely.Polygon(v))
    # rounding the corners to float64 at the offset perturbs the shape by `res`
    rel = 1e-9 + 8 * res / h
    assert m == pytest.approx(density * w * h, rel=rel)
    assert j == pytest.approx(density * w * h * (w * w + h * h) / 12.0, rel=2 * rel)
    np.testing.assert_allclose(centroid, offset, rtol=0, atol=1e-9 * w + res)


@examples(100)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=3),
       SCALES, OFFSETS)
def test_triangle_inertia_is_analytic(points, scale, offset):
    p = np.array(points)
    local_area = abs(signed_area(p))
    assume(local_area > 1e-3)
    v = as_polygon(scale * p + offset)
    ref = v.min(axis=0)
    u = v - ref  # exact: the triangle as stored, near the origin
    sides2 = sum(float(np.sum((u[k] - u[(k + 1) % 3]) ** 2)) for k in range(3))
    area = abs(signed_area(u))
    m, c, j = mass_properties(v, 1.0)
    assert m == pytest.approx(area, rel=1e-9)
    assert j == pytest.approx(area * sides2 / 36.0, rel=1e-9)   # m (a^2 + b^2 + c^2) / 36
    res = _resolution(shapely.Polygon(v))
    np.testing.assert_allclose(c, ref + u.mean(axis=0), rtol=0, atol=1e-9 * scale + res)


@examples(200)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True)), max_size=7))
def test_as_polygon_accepts_a_simple_polygon_or_raises_geometry_error(points):
    """Any coordinates at all, huge ones included: a valid finite CCW polygon, or a
    GeometryError."""
    try:
        v = as_polygon(points, name="block 3")
    except bd.GeometryError as e:
        assert "block 3" in str(e)
        return
    assert np.isfinite(v).all() and len(v) >= 3
    ref = v.min(axis=0)
    assert np.isfinite(v - ref).all()
    assert _area(v - ref) > 0 and math.isfinite(_area(v - ref))
    assert shapely.Polygon(v - ref).is_valid
    m, c, j = mass_properties(v, 1.0)
    assert np.isfinite([m, *c, j]).all() and m > 0 and j > 0


@examples(100)
@given(st.floats(-12.0, -1.0), st.floats(0.05, 1.0), SCALES, OFFSETS, st.booleans())
def test_rounding_of_needle_corners(log_tip, ratio, scale, offset, flip):
    """A triangle with a tip angle down to 1e-12 rad (the sliver between near-parallel
    joints): a positive rounding radius, and every core vertex that radius from both of
    its edges' lines."""
    tip = 10.0 ** log_tip
    p = scale * np.array([(0.0, 0.0), (1.0, 0.0), (ratio * math.cos(tip), ratio * math.sin(tip))])
    if flip:
        p = p[::-1]
    try:
        v = as_polygon(p + offset)
    except bd.GeometryError as e:
        assert "zero area" in str(e)  # thinner than float64 resolves there
        return
    r = max_rounding(v)
    assert math.isfinite(r) and r > 0
    core = rounded_core(v, r)
    assert np.isfinite(core).all()
    ref = v.min(axis=0)
    u, c = v - ref, core - ref
    for k in range(3):
        for a, b in ((u[k - 1], u[k]), (u[k], u[(k + 1) % 3])):
            e = (b - a) / np.hypot(*(b - a))
            inward = np.array([-e[1], e[0]])
            assert (c[k] - u[k]) @ inward == pytest.approx(r, rel=1e-6, abs=4 * _resolution(
                shapely.Polygon(v)))
    m, _, j = mass_properties(v, 2600.0)
    assert m > 0 and j > 0


# ---------------------------------------------------------------------- materials

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-100.0, 100.0),
    st.floats(0.0, 1e12),
    st.integers(-10, 10 ** 12),
    st.sampled_from([0.0, -0.0, 90.0, 89.999, 1e-300, np.float32(30.0), np.float64(45.0),
                     np.int64(7)]),
)
JUNK = st.sampled_from([None, "30", "heavy", True, False, 1j, [1.0], np.array([1.0, 2.0]),
                        np.nan, float("inf"), object()])
VALUES = st.one_of(NUMBERS, NUMBERS, NUMBERS, JUNK)

# (low, high, low included) of every Coulomb parameter; None: unbounded
COULOMB = {"kn": (0.0, None, False), "ks": (0.0, None, False),
           "friction": (0.0, 90.0, True), "cohesion": (0.0, None, True),
           "tension": (0.0, None, True), "dilation": (0.0, 90.0, True),
           "dilation_limit": (0.0, None, True)}


def _allowed(value, low, high, low_in):
    """The rule materials follow: a real number (not a bool, not a string), finite, in
    range."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float,
                                                                               np.number)):
        return False
    if isinstance(value, (complex, np.complexfloating)):
        return False
    v = float(value)
    if not math.isfinite(v):
        return False
    if low is not None and not (v >= low if low_in else v > low):
        return False
    return high is None or v < high


# values anywhere in the range: a friction in radians or a density in t/m^3 warns
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
@examples(300)
@given(st.dictionaries(st.sampled_from(sorted(COULOMB)), VALUES, max_size=4))
def test_coulomb_constructs_or_names_the_bad_parameter(kwargs):
    bad = [k for k, v in kwargs.items()
           if not (k == "dilation_limit" and v is None) and not _allowed(v, *COULOMB[k])]
    if not bad:
        joint = bd.Coulomb(**kwargs)
        for k, v in kwargs.items():
            stored = getattr(joint, k)
            assert stored is None if v is None else (type(stored) is float and stored == v)
        assert np.isfinite(joint.row()[:6]).all()
        return
    with pytest.raises(bd.MaterialError) as e:
        bd.Coulomb(**kwargs)
    msg = str(e.value)
    named = [k for k in bad if f"Coulomb.{k} = " in msg]
    assert named, msg
    assert repr(kwargs[named[0]])[:20] in msg, msg
    assert "range" in msg, msg


# values anywhere in the range: a friction in radians or a density in t/m^3 warns
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
@examples(100)
@given(VALUES)
def test_rock_constructs_or_names_density(density):
    if _allowed(density, 0.0, None, False):
        rock = bd.Rock(density=density)
        assert type(rock.density) is float and rock.density == density
        return
    with pytest.raises(bd.MaterialError, match=r"Rock\.density = .* range \(0, inf\)"):
        bd.Rock(density=density)


@examples(150)
@given(st.fixed_dictionaries({}, optional={
    "dip": VALUES, "spacing": VALUES, "trace": st.one_of(st.none(), VALUES),
    "gap": VALUES, "seed": st.one_of(st.none(), st.integers(-5, 2 ** 40), JUNK)}))
def test_joint_set_constructs_or_names_the_bad_parameter(kwargs):
    kwargs.setdefault("dip", 30.0)
    kwargs.setdefault("spacing", 1.0)
    try:
        js = bd.JointSet(**kwargs)
    except bd.MaterialError as e:
        msg = str(e)
        assert any(f"{k} = " in msg for k in kwargs), msg
        assert "allowed" in msg or "needs" in msg, msg
        return
    assert not any(isinstance(v, (str, bool)) for v in kwargs.values()), "not a number"
    assert js.spacing > 0 and math.isfinite(js.dip)
    assert js.trace is None or js.trace > 0
    assert js.gap >= 0
    for k in ("dip", "spacing", "gap"):
        assert type(getattr(js, k)) is float
