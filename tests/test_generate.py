"""Block generation: shapes, joint sets (UDEC's conventions) and cutting a region."""

import sys

import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import Polygon

import blockdem as bd
from blockdem.errors import GeometryError, MaterialError
from blockdem.generate import JointSet, box, circle, cut, horseshoe, inside
from blockdem.geometry import signed_area


def areas(blocks):
    """Block areas, each about its first vertex (exact far from the origin too)."""
    return np.array([signed_area(v - v[0]) for v in blocks])


def check_partition(blocks, region):
    """Blocks are CCW, sum to the region's area and do not overlap; returns the error."""
    region = region if isinstance(region, Polygon) else Polygon(region)
    a = areas(blocks)
    assert (a > 0).all()
    err = abs(a.sum() - region.area) / region.area
    print(f"area error {err:.2e} over {len(blocks)} blocks (bound 1e-9)")
    assert err < 1e-9
    polys = np.array([Polygon(v - region.bounds[:2]) for v in blocks])
    region = shapely.affinity.translate(region, -region.bounds[0], -region.bounds[1])
    i, j = shapely.STRtree(polys).query(polys, predicate="intersects")
    keep = i < j
    overlap = shapely.area(shapely.intersection(polys[i[keep]], polys[j[keep]])).sum()
    assert overlap < 1e-9 * region.area
    return err


def sizes(blocks):
    """(width, height) of each block's bounding box."""
    return np.array([np.ptp(v, axis=0) for v in blocks])


# ----------------------------------------------------------------------------- shapes

def test_box_and_bad_box():
    b = box(-1, -2, 3, 4)
    assert b.area == 24.0 and b.exterior.is_ccw
    with pytest.raises(GeometryError, match="x1"):
        box(1, 0, 1, 2)
    with pytest.raises(GeometryError, match="y1"):
        box(0, 3, 1, 2)
    with pytest.raises(GeometryError, match="x0"):
        box(np.nan, 0, 1, 1)


def test_circle_is_inscribed_polygon():
    c = circle((1, 2), 3.0, segments=16)
    assert len(c.exterior.coords) == 17
    assert c.area == pytest.approx(8 * 9 * np.sin(2 * np.pi / 16), rel=1e-12)
    assert np.allclose(np.hypot(*(np.array(c.exterior.coords) - (1, 2)).T), 3.0)
    with pytest.raises(GeometryError, match="radius"):
        circle((0, 0), 0.0)


def test_horseshoe():
    w, h, n = 4.0, 5.0, 32
    t = horseshoe((1, 0), w, h, segments=n)
    assert t.is_valid and t.exterior.is_ccw
    assert t.bounds == pytest.approx((-1, 0, 3, 5))  # floor midpoint at center, crown at h
    roof = n * (w / 2) ** 2 / 2 * np.sin(np.pi / n)
    assert t.area == pytest.approx(w * (h - w / 2) + roof, rel=1e-12)
    assert horseshoe((0, 0), 4.0, 2.0).area == pytest.approx(roof, rel=1e-12)  # half disc
    with pytest.raises(GeometryError, match="height"):
        horseshoe((0, 0), 4.0, 1.9)


# ------------------------------------------------------------------------- joint sets

@pytest.mark.parametrize("kwargs, culprit", [
    (dict(dip=0, spacing=0.0), "spacing"),
    (dict(dip=0, spacing=-1.0), "spacing"),
    (dict(dip=np.inf, spacing=1.0), "dip"),
    (dict(dip=0, spacing=1.0, trace=2.0, gap=-0.5), "gap"),
    (dict(dip=0, spacing=1.0, trace=0.0), "trace"),
    (dict(dip=0, spacing=1.0, gap=1.0), "gap"),  # gap without a trace
    (dict(dip=0, spacing=1.0, jitter={"azimuth": 1.0}), "azimuth"),
    (dict(dip=0, spacing=1.0, jitter={"dip": -1.0}), "dip"),
    (dict(dip=0, spacing=1.0, jitter={"spacing": 1.0}), "spacing"),
    (dict(dip=0, spacing=1.0, jitter=(1.0, 0.1)), "4-tuple"),
    (dict(dip=0, spacing=1.0, trace=2.0, gap=1.0, jitter={"trace": 2.0}), "trace"),
    (dict(dip=0, spacing=1.0, jitter={"dip": 1.0}, seed=-3), "seed"),
])
def test_bad_joint_set_names_parameter(kwargs, culprit):
    with pytest.raises(MaterialError, match=culprit) as e:
        JointSet(**kwargs)
    print(e.value)


def test_jitter_forms_are_equivalent_and_hashable():
    a = JointSet(30, 1.0, trace=2.0, gap=1.0, jitter={"dip": 2.0, "gap": 0.5}, seed=7)
    b = JointSet(30, 1.0, trace=2.0, gap=1.0, jitter=(2.0, 0.0, 0.0, 0.5), seed=7)
    assert a == b and hash(a) == hash(b) and a.jitter == (2.0, 0.0, 0.0, 0.5)
    # no seed: one is drawn on creation and kept, so the set is reproducible
    c = JointSet(30, 1.0, jitter={"dip": 2.0})
    assert isinstance(c.seed, int)
    region = box(0, 0, 10, 10)
    assert _coords(c.lines(region)) == _coords(c.lines(region))


def _coords(lines):
    return [np.round(shapely.get_coordinates(line), 12).tolist() for line in lines]


def test_lines_are_clipped_to_region():
    lines = JointSet(0, 1.0).lines(box(0, 0, 4, 4))
    ys = sorted(shapely.get_coordinates(line)[0, 1] for line in lines)
    assert ys == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert all(line.length == pytest.approx(4.0) for line in lines)


def test_jitter_deterministic_and_seed_dependent():
    region = box(0, 0, 10, 10)
    kw = dict(dip=30, spacing=1.0, trace=2.0, gap=1.0,
              jitter={"dip": 5.0, "spacing": 0.3, "trace": 0.5, "gap": 0.5})
    same = [JointSet(**kw, seed=1).lines(region) for _ in range(2)]
    other = JointSet(**kw, seed=2).lines(region)
    assert _coords(same[0]) == _coords(same[1])
    assert _coords(same[0]) != _coords(other)
    b1 = cut(region, [JointSet(**kw, seed=1), JointSet(120, 1.0)])
    b2 = cut(region, [JointSet(**kw, seed=1), JointSet(120, 1.0)])
    assert len(b1) == len(b2) and all(np.array_equal(u, v) for u, v in zip(b1, b2))
    check_partition(b1, region)


def test_jitter_same_joints_in_any_region():
    """Each joint line draws from its own stream, so a sub-region sees the same joints."""
    js = JointSet(10, 0.7, trace=1.5, gap=0.5, seed=5,
                  jitter={"dip": 3.0, "spacing": 0.2, "trace": 0.3, "gap": 0.2})
    small, large = box(2, 2, 4, 4), box(-10, -10, 10, 10)
    a = shapely.union_all(js.lines(small))
    b = shapely.union_all(shapely.intersection(js.lines(large), small))
    assert a.symmetric_difference(b).length < 1e-9


def test_jitter_stays_within_bounds():
    js = JointSet(0, 1.0, trace=2.0, gap=1.0, jitter={"dip": 4.0, "trace": 0.5, "gap": 0.25},
                  seed=11)
    lines = js.lines(box(-50, -50, 50, 50))
    xy = np.array([shapely.get_coordinates(line)[[0, -1]] for line in lines])
    d = xy[:, 1] - xy[:, 0]
    dip = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    assert np.abs(dip).max() <= 4.0 + 1e-9 and np.abs(dip).max() > 3.0
    inner = np.all(np.abs(xy) < 49, axis=(1, 2))  # segments not clipped by the region
    length = np.hypot(*d[inner].T)
    assert length.min() >= 1.5 - 1e-9 and length.max() <= 2.5 + 1e-9


def test_jitter_gaps_stay_within_bounds():
    js = JointSet(0, 1.0, trace=2.0, gap=1.0, jitter={"trace": 0.5, "gap": 0.25}, seed=3)
    lines = js.lines(box(-50, -50, 50, 50))
    xy = np.array([shapely.get_coordinates(line)[[0, -1]] for line in lines])
    gaps = []
    for y in np.unique(xy[:, 0, 1]):
        x = np.sort(xy[xy[:, 0, 1] == y][:, :, 0], axis=1)
        x = x[np.argsort(x[:, 0])]
        gaps.append(x[1:, 0] - x[:-1, 1])
    gaps = np.concatenate(gaps)
    assert gaps.min() >= 0.75 - 1e-9 and gaps.max() <= 1.25 + 1e-9 and gaps.std() > 0.1


# ---------------------------------------------------------------------------- cutting

def test_horizontal_set_gives_four_slabs():
    region = box(0, 0, 4, 4)
    blocks = cut(region, [JointSet(dip=0, spacing=1.0)])
    assert len(blocks) == 4
    assert np.allclose(areas(blocks), 4.0, rtol=1e-12)
    assert np.allclose(sizes(blocks), [4.0, 1.0])
    assert [len(v) for v in blocks] == [4, 4, 4, 4]
    check_partition(blocks, region)


def test_two_orthogonal_sets_give_unit_squares():
    region = box(0, 0, 4, 4)
    blocks = cut(region, [JointSet(0, 1.0), JointSet(90, 1.0)])
    assert len(blocks) == 16
    assert np.allclose(areas(blocks), 1.0, rtol=1e-12)
    assert all(len(v) == 4 for v in blocks)
    # sorted by centroid y, then x; each block starts at its lower-left corner
    assert np.allclose([v[0] for v in blocks], [(x, y) for y in range(4) for x in range(4)])
    check_partition(blocks, region)


def test_dip_convention_vertical():
    blocks = cut(box(0, 0, 4, 4), [JointSet(dip=90, spacing=1.0)])
    w, h = sizes(blocks).T
    assert len(blocks) == 4 and (h > w).all()
    assert np.allclose(w, 1.0) and np.allclose(h, 4.0)


def test_dip_30_traces_run_at_30_degrees():
    blocks = cut(box(0, 0, 10, 10), [JointSet(dip=30, spacing=2.0)])
    edges = np.concatenate([np.roll(v, -1, axis=0) - v for v in blocks])
    angle = np.degrees(np.arctan2(edges[:, 1], edges[:, 0])) % 180
    interior = ~np.isclose(angle, 0) & ~np.isclose(angle, 90)
    assert np.allclose(angle[interior], 30.0)


def test_origin_offset_shifts_the_joints():
    blocks = cut(box(0, 0, 4, 4), [JointSet(0, 1.0, origin=(7.0, 0.5))])
    assert np.allclose(sorted(areas(blocks)), [2, 2, 4, 4, 4])
    ys = sorted({round(y, 12) for v in blocks for y in v[:, 1]})
    assert ys == [0.0, 0.5, 1.5, 2.5, 3.5, 4.0]


def test_joint_on_region_boundary_adds_nothing():
    assert len(cut(box(0, 0, 4, 4), [JointSet(0, 4.0)])) == 1  # joints at y = 0 and y = 4
    assert len(cut(box(0, 0, 4, 4), [JointSet(90, 4.0)])) == 1
    triangle = [(0, 0), (4, 0), (4, 4)]
    blocks = cut(triangle, [JointSet(45, 100.0)])  # the one joint is the hypotenuse
    assert len(blocks) == 1 and len(blocks[0]) == 3
    check_partition(blocks, triangle)


def test_near_coincident_joint_sliver_is_merged():
    """A joint 1e-10 m inside the boundary would make a sliver; it is merged, not lost."""
    region = box(0, 0, 4, 4)
    blocks = cut(region, [JointSet(0, 1.0, origin=(0.0, 1e-10))])
    assert len(blocks) == 4
    check_partition(blocks, region)


def test_segments_outside_region_leave_one_block():
    js = JointSet(0, 100.0, origin=(-5.0, 2.0), trace=1.0, gap=10.0)  # x in [-5,-4], [6,7]
    assert len(js.lines(box(0, 0, 4, 4))) == 0
    assert len(cut(box(0, 0, 4, 4), [js])) == 1


def test_partial_segment_leaves_block_whole():
    js = JointSet(0, 100.0, origin=(-1.0, 2.0), trace=3.0, gap=100.0)  # ends at x = 2
    assert len(js.lines(box(0, 0, 4, 4))) == 1
    blocks = cut(box(0, 0, 4, 4), [js])
    assert len(blocks) == 1 and len(blocks[0]) == 4  # the dangling crack's node is dropped


def test_connecting_segments_split():
    crossing = JointSet(0, 100.0, origin=(-1.0, 2.0), trace=6.0, gap=100.0)
    assert len(cut(box(0, 0, 4, 4), [crossing])) == 2
    # vertical segments y in [0, 2] connect floor to the horizontal joint: the lower half
    # splits; the upper half has segments y in [4, 6] only, outside, so it stays whole
    blocks = cut(box(0, 0, 4, 4), [JointSet(0, 2.0), JointSet(90, 2.0, trace=2.0, gap=2.0)])
    assert np.allclose(sorted(areas(blocks)), [4, 4, 8])
    # a segment that connects at one end only is ignored
    blocks = cut(box(0, 0, 4, 4), [JointSet(0, 2.0), JointSet(90, 2.0, trace=1.0, gap=3.0)])
    assert np.allclose(sorted(areas(blocks)), [8, 8])


def test_outline_is_cut_and_selected():
    region = box(-5, -5, 5, 5)
    hole = circle((0.3, 0.2), 2.0, segments=48)
    blocks = cut(region, [JointSet(20, 0.9), JointSet(110, 1.3, trace=3.0, gap=1.0)],
                 outlines=[hole])
    check_partition(blocks, region)
    mask = inside(blocks, hole)
    a = areas(blocks)
    err = abs(a[mask].sum() - hole.area) / hole.area
    print(f"inside-outline area error {err:.2e} (bound 1e-9)")
    assert err < 1e-9
    assert 10 < mask.sum() < len(blocks)
    assert shapely.union_all([Polygon(v) for v in np.array(blocks, dtype=object)[mask]]
                             ).symmetric_difference(hole).area < 1e-9


def test_outline_inside_one_block_and_region_with_hole():
    """A block is one simple polygon: a ring around a hole is split in two."""
    region = box(0, 0, 10, 10)
    blocks = cut(region, [], outlines=[horseshoe((5, 4), 2.0, 2.5)])
    assert len(blocks) == 3
    check_partition(blocks, region)
    holed = region.difference(circle((5, 5), 2.0))
    blocks = cut(holed, [])
    assert len(blocks) == 2
    check_partition(blocks, holed)


def test_region_as_vertex_list_clockwise_and_bad_region():
    blocks = cut([(0, 0), (0, 2), (2, 2), (2, 0)], [JointSet(0, 1.0)])  # clockwise
    assert len(blocks) == 2
    with pytest.raises(GeometryError, match="region"):
        cut([(0, 0), (2, 2), (2, 0), (0, 2)], [])  # bow tie
    with pytest.raises(MaterialError, match="joint_sets"):
        cut(box(0, 0, 1, 1), [0.5])


def test_cut_is_sound_on_a_jointed_mass():
    """Two orthogonal sets cut a 40 m square into over 2000 blocks: a partition, 3 to 6
    vertices a block, and every block clear of the sides a 0.8 m square.  How long the
    cut takes is measured by benchmarks/throughput.py (the rock scene, the same sets)."""
    region = box(0, 0, 40, 40)
    blocks = cut(region, [JointSet(30, 0.8), JointSet(120, 0.8)])
    assert len(blocks) > 2000
    check_partition(blocks, region)
    assert all(3 <= len(v) <= 6 for v in blocks)
    inner = [v for v in blocks if v.min() > 0 and v.max() < 40]
    assert len(inner) > 2000 and all(len(v) == 4 for v in inner)
    assert areas(inner) == pytest.approx(0.64, rel=1e-9)
    sides = np.concatenate([np.hypot(*(np.roll(v, -1, axis=0) - v).T) for v in inner])
    assert sides == pytest.approx(0.8, rel=1e-9)


def python_calls(fn):
    """(number of Python function calls made while running fn(), its result): work
    counted, not timed, so that it is the same on any machine under any load."""
    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        calls += event == "call"

    sys.setprofile(count)
    try:
        result = fn()
    finally:
        sys.setprofile(None)
    return calls, result


def test_cut_work_is_linear_in_blocks():
    """The Python-level work of cut per block stays put from 10 m to 20 m squares (four
    times the blocks): its loops run over joint lines and blocks, never over pairs, which
    would multiply it by four."""
    sets = [JointSet(30, 0.8), JointSet(120, 0.8)]
    per_block = []
    for side in (10, 20):
        calls, blocks = python_calls(lambda: cut(box(0, 0, side, side), sets))
        per_block.append(calls / len(blocks))
    print(f"Python calls per block: {per_block[0]:.0f} (10 m), {per_block[1]:.0f} (20 m)")
    assert per_block[1] < 1.25 * per_block[0]


def test_small_corner_block_far_from_origin_keeps_its_corners():
    """A 5e-4 m corner triangle at x = 100 m: its first and last vertices are closer than
    numpy's allclose tolerance there, and must not be taken for a closing repeat."""
    region = box(90, 90, 100, 100)
    blocks = cut(region, [JointSet(45, 100.0, origin=(100 - 5e-4, 90))])
    assert sorted(len(v) for v in blocks) == [3, 5]
    assert min(areas(blocks)) == pytest.approx(1.25e-7, rel=1e-6)
    check_partition(blocks, region)


def test_lines_in_concave_region_are_linestrings():
    region = Polygon([(0, 0), (4, 0), (4, 4), (3, 4), (3, 1), (1, 1), (1, 4), (0, 4)])  # a U
    lines = JointSet(0, 1.0, origin=(0, 0.5)).lines(region)
    assert set(shapely.get_type_id(lines)) == {shapely.GeometryType.LINESTRING}
    assert len(lines) == 1 + 2 * 3  # y = 0.5 spans the U; y = 1.5, 2.5, 3.5 cross both arms
    blocks = cut(region, [JointSet(0, 1.0, origin=(0, 0.5))])
    check_partition(blocks, region)


def test_mine_coordinates_far_from_origin():
    """A 20 m model at UTM-like coordinates: noding, validation and areas stay exact."""
    x0, y0 = 500_000.0, 7_000_000.0
    region = box(x0, y0, x0 + 20, y0 + 20)
    sets = [JointSet(30, 0.8, origin=(x0, y0)), JointSet(120, 0.9, origin=(x0, y0), trace=3.0,
                                                         gap=1.0)]
    hole = circle((x0 + 10, y0 + 10), 3.0)
    blocks = cut(region, sets, outlines=[hole])
    check_partition(blocks, region)
    assert abs(areas(blocks)[inside(blocks, hole)].sum() - hole.area) < 1e-9 * hole.area


def test_outline_around_a_hole_in_the_region():
    """Two nested rings (the region's hole, an outline around it) both get split."""
    region = box(0, 0, 10, 10).difference(circle((5, 5), 1.0, segments=16))
    ring = circle((5, 5), 2.5, segments=24)
    blocks = cut(region, [], outlines=[ring])
    assert len(blocks) == 4
    check_partition(blocks, region)
    assert inside(blocks, ring).sum() == 2


def test_sliver_merging_never_crosses_an_outline():
    """Slivers below min_area join a neighbour on their own side of every outline, so an
    excavation still removes whole blocks (a tunnel's heading and bench)."""
    tunnel = bd.horseshoe((0.0, -3.0), 6.0, 6.0)
    heading = tunnel.intersection(bd.box(-6, -1, 6, 4))
    bench = tunnel.intersection(bd.box(-6, -4, 6, -1))
    sets = [bd.JointSet(dip=50.0, spacing=2.0, origin=(0.3, 0.7)),
            bd.JointSet(dip=130.0, spacing=2.4, origin=(-0.2, 0.4))]
    plain = bd.cut(bd.box(-15, -15, 15, 15), sets, outlines=[heading, bench])
    merged = bd.cut(bd.box(-15, -15, 15, 15), sets, outlines=[heading, bench], min_area=0.1)
    assert len(merged) < len(plain)                      # some slivers did merge
    polys = np.array([shapely.Polygon(b) for b in merged], dtype=object)
    for outline in (heading, bench):
        inside = shapely.area(shapely.intersection(polys, outline)) / shapely.area(polys)
        assert not np.any((inside > 1e-9) & (inside < 1 - 1e-9))
    assert abs(shapely.area(polys).sum() - 900.0) < 1e-9 * 900.0


@pytest.mark.parametrize("region, sets", [
    (box(0, 0, 10, 10), [JointSet(0, 1.0), JointSet(90, 1.0)]),
    (box(-20, -20, 20, 20), [JointSet(dip=50, spacing=1.0), JointSet(dip=130, spacing=1.5),
                             JointSet(dip=0, spacing=2.0)]),
    (circle((0, 0), 10), [JointSet(dip=20, spacing=0.7),
                          JointSet(dip=100, spacing=0.9, trace=3, gap=1, seed=2)]),
    (box(-25, -25, 25, 25), [JointSet(dip=50, spacing=2.0, within=box(-9, -9, 9, 9)),
                             JointSet(dip=50, spacing=6.0),
                             JointSet(dip=130, spacing=2.0, within=box(-9, -9, 9, 9)),
                             JointSet(dip=130, spacing=6.0)]),
])
def test_block_estimate_is_near_the_cut(region, sets):
    """The estimate cut makes before cutting (area x sin / spacings, plus the lines)."""
    from blockdem.joint_sets import block_estimate
    estimate, made = block_estimate(region, sets)[0], len(cut(region, sets))
    print(f"estimate {estimate:.0f}, cut {made}")
    assert made <= estimate < 1.5 * made


def test_cut_of_too_many_blocks_is_refused_at_once_with_the_estimate():
    """Spacings of 1e-4 m (millimetres meant as metres?) on a 10 m square: 1e10 blocks,
    refused before any line is drawn instead of running for minutes; max_blocks sets
    the cap."""
    import time
    start = time.perf_counter()
    with pytest.raises(MaterialError, match=r"about 1e\+10 blocks .* more than max_blocks = "
                                            r"2,000,000: are the spacings in metres\?"):
        cut(box(0, 0, 10, 10), [JointSet(0, 1e-4), JointSet(90, 1e-4)])
    assert time.perf_counter() - start < 1.0
    with pytest.raises(MaterialError, match=r"about 121 blocks .* max_blocks = 50"):
        cut(box(0, 0, 10, 10), [JointSet(0, 1.0), JointSet(90, 1.0)], max_blocks=50)
    with pytest.raises(MaterialError, match="max_blocks"):
        cut(box(0, 0, 10, 10), [JointSet(0, 1.0)], max_blocks=0)


def test_cut_of_many_blocks_warns(monkeypatch):
    """Above WARN_BLOCKS (100,000; lowered here to keep the test small) cut warns."""
    import blockdem.generate
    monkeypatch.setattr(blockdem.generate, "WARN_BLOCKS", 100)
    with pytest.warns(bd.InputWarning, match=r"about 121 blocks .* are the spacings in metres"):
        blocks = cut(box(0, 0, 10, 10), [JointSet(0, 1.0), JointSet(90, 1.0)])
    assert len(blocks) == 100
