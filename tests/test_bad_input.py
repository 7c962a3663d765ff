"""Bad input (SPEC section 6): a blockdem error naming the culprit, nothing half-built.

Each case checks three things: the error is a bd.BlockdemError (a subclass says which
kind), its message names the culprit (block id, vertex or edge index, parameter name,
value and allowed range), and the model afterwards is exactly what it was before
(blocks, positions, velocities, contacts, step, time, materials, time step).
Cases that exposed a bug in model.py say so in their docstring.
"""

import math
import re
import warnings

import numpy as np
import pytest
import shapely

import blockdem as bd
from blockdem.geometry import signed_area

SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
BASE = [(-5.0, -1.0), (5.0, -1.0), (5.0, 0.0), (-5.0, 0.0)]
TRIANGLE = [(2.0, 0.0), (3.0, 0.0), (2.5, 1.0)]
FREE = [(10.0, 10.0), (11.0, 10.0), (11.0, 11.0), (10.0, 11.0)]  # overlaps nothing


@pytest.fixture
def model():
    """A fixed base with a square and a triangle on it, cycled so that it has contacts,
    a step count and a time."""
    m = bd.Model(joint=bd.Coulomb(kn=1e9, ks=1e8, friction=30.0))
    m.add_block(BASE, fixed=True)
    m.add_block(SQUARE)
    m.add_block(TRIANGLE)
    m.cycle(20)
    assert len(m.contacts) > 0 and m.step == 20 and m.time > 0
    return m


def snapshot(m):
    """Everything a failed call must leave as it was."""
    c = m.contacts
    return dict(n=m.n_blocks, pos=m.position.copy(), angle=m.angle.copy(),
                vel=m.velocity.copy(), spin=m.spin.copy(), mass=m.mass.copy(),
                inertia=m.inertia.copy(), fixed=m.fixed.copy(), removed=m.removed.copy(),
                contacts=len(c), fn=c.fn.copy(), pairs=np.column_stack([c.a, c.b]),
                step=m.step, time=m.time, joints=list(m.joints), dt=m.dt,
                damping=m.damping, viscous=m.viscous, stress=m.stress.copy(),
                energy=m.energy,
                vertices=[m.vertices(i) for i in range(m.n_blocks) if not m.removed[i]])


def assert_unchanged(m, before, skip=()):
    after = snapshot(m)
    assert after.keys() == before.keys()
    for key, value in before.items():
        if key in skip:
            continue
        if key == "vertices":
            assert len(after[key]) == len(value)
            for u, v in zip(after[key], value):
                np.testing.assert_array_equal(u, v)
        elif isinstance(value, np.ndarray):
            np.testing.assert_array_equal(after[key], value, err_msg=key)
        else:
            assert after[key] == value, key


def refused(m, error, pattern, call):
    """Run call(); it must raise `error` (a blockdem error) with a message matching every
    regular expression in `pattern`, and leave `m` unchanged.  Returns the message."""
    assert issubclass(error, bd.BlockdemError)
    before = snapshot(m)
    with pytest.raises(error) as e:
        call()
    assert isinstance(e.value, bd.BlockdemError)
    msg = str(e.value)
    print(f"{type(e.value).__name__}: {msg}")
    for p in [pattern] if isinstance(pattern, str) else pattern:
        assert re.search(p, msg), f"{p!r} not in {msg!r}"
    assert_unchanged(m, before)
    return msg


# ----------------------------------------------------------------------- polygons

BOWTIE = [(4.0, 4.0), (5.0, 5.0), (5.0, 4.0), (4.0, 5.0)]  # edge 0 crosses edge 2


@pytest.mark.parametrize("how", ["add_block", "add_blocks"])
def test_self_intersecting_polygon(model, how):
    n = model.n_blocks
    if how == "add_block":
        refused(model, bd.GeometryError, [rf"block {n}\b", "self-intersecting",
                                          r"edge 0 crosses edge 2"],
                lambda: model.add_block(BOWTIE))
    else:  # the second of two: named by its own id, and the first is not added either
        refused(model, bd.GeometryError, [rf"block {n + 1}\b", "self-intersecting",
                                          r"edge 0 crosses edge 2"],
                lambda: model.add_blocks([FREE, BOWTIE]))


@pytest.mark.parametrize("bad", [
    [(4.0, 4.0), (5.0, 4.0), (6.0, 4.0)],                    # collinear
    [(4.0, 4.0), (4.0, 4.0), (4.0, 4.0), (4.0, 4.0)],        # one point
    [(4.0, 4.0), (5.0, 4.0), (5.0, 4.0 + 1e-20), (4.0, 4.0 + 1e-20)],  # flat
    [(4.0, 4.0), (5.0, 4.0)],                                # two vertices
], ids=["collinear", "repeated", "flat", "two-vertices"])
def test_zero_area_polygon(model, bad):
    n = model.n_blocks
    refused(model, bd.GeometryError, [rf"block {n}\b", "zero area"],
            lambda: model.add_block(bad))


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_polygon_names_the_vertex(model, value):
    n = model.n_blocks
    bad = [(4.0, 4.0), (5.0, 4.0), (5.0, value), (4.0, 5.0)]
    shown = re.escape(repr(value))
    refused(model, bd.GeometryError, [rf"block {n}\b", r"vertex 2\b", "not finite", shown],
            lambda: model.add_block(bad))
    refused(model, bd.GeometryError, [rf"block {n + 1}\b", r"vertex 2\b", "not finite"],
            lambda: model.add_blocks([FREE, bad]))


@pytest.mark.parametrize("bad", [
    "square", [(0, 0), (1, 0), (1, "one")], [(0, 0, 0), (1, 0, 0), (1, 1, 0)],
    [(0, 0), (1, 0), (1,)], None,
], ids=["string", "string-coordinate", "3-d", "ragged", "none"])
def test_vertices_that_are_not_an_n_by_2_array(model, bad):
    n = model.n_blocks
    refused(model, bd.GeometryError, [rf"block {n}\b", r"\(n, 2\)"],
            lambda: model.add_block(bad))


def test_huge_polygon_is_refused_before_its_inertia_overflows(model):
    n = model.n_blocks
    big = [(0.0, 0.0), (1e200, 0.0), (0.0, 1e200)]
    refused(model, bd.GeometryError, [rf"block {n}\b", "extent 1e\\+200 m", "at most 1e\\+30 m"],
            lambda: model.add_block(big))


def test_clockwise_vertices_are_accepted_and_reordered(model):
    ccw = [(4.0, 4.0), (6.0, 4.0), (6.0, 5.0), (5.0, 6.0), (4.0, 5.0)]
    cw = ccw[::-1]
    a = model.add_block(ccw, rock=bd.Rock(density=1000.0))
    m2 = bd.Model()
    b = m2.add_block(cw, rock=bd.Rock(density=1000.0))
    v = m2.vertices(b)
    assert signed_area(v - v[0]) > 0  # stored counter-clockwise
    assert signed_area(np.array(cw) - cw[0]) < 0
    assert m2.mass[b] == pytest.approx(1000.0 * shapely.Polygon(ccw).area, rel=1e-14)  # as given
    assert m2.mass[b] == pytest.approx(model.mass[a], rel=1e-14)
    assert m2.inertia[b] == pytest.approx(model.inertia[a], rel=1e-14)
    np.testing.assert_allclose(m2.position[b], model.position[a], rtol=1e-14)
    assert {tuple(p) for p in v} == {tuple(p) for p in model.vertices(a)}


# ------------------------------------------------------------------------ overlaps

def test_overlapping_initial_blocks_are_named(model):
    n = model.n_blocks
    a = [(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]
    b = [(5.0, 5.0), (7.0, 5.0), (7.0, 7.0), (5.0, 7.0)]  # overlaps a by 1 m^2
    refused(model, bd.OverlapError, [rf"block {n + 2} overlaps block {n + 1}\b",
                                     r"common area 1 m\^2"],
            lambda: model.add_blocks([FREE, a, b]))


def test_overlapping_initial_blocks_of_a_fresh_model():
    m = bd.Model()
    blocks = bd.cut(bd.box(0, 0, 4, 4), [bd.JointSet(dip=0, spacing=1.0)])
    shifted = blocks[2] + (0.0, 0.5)  # half over blocks 2 and 3
    msg = refused(m, bd.OverlapError, [r"block 4 overlaps block [23]\b"],
                  lambda: m.add_blocks(blocks + [shifted]))
    assert m.n_blocks == 0, msg
    assert len(m.add_blocks(blocks)) == 4  # the tiling itself is fine: edges are shared


@pytest.mark.parametrize("kind", ["polygon", "polygon-in-list", "disc", "inside"])
def test_block_overlapping_one_in_the_model(model, kind):
    n = model.n_blocks
    if kind == "polygon":       # over the square (block 1)
        call = lambda: model.add_block([(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)])
        pattern = rf"block {n} overlaps block 1\b"
    elif kind == "polygon-in-list":
        call = lambda: model.add_blocks([FREE, [(2.0, 0.5), (3.0, 0.5), (2.5, 1.5)]])
        pattern = rf"block {n + 1} overlaps block 2\b"
    elif kind == "disc":        # on the square's corner
        call = lambda: model.add_disc((1.0, 1.0), 0.3)
        pattern = rf"block {n} overlaps block 1\b"
    else:                       # wholly inside the base
        call = lambda: model.add_block([(-4.0, -0.9), (-3.0, -0.9), (-3.0, -0.1)])
        pattern = rf"block {n} overlaps block 0\b"
    refused(model, bd.OverlapError, [pattern, r"common area [0-9.e+-]+ m\^2"], call)


def test_touching_blocks_are_not_an_overlap(model):
    """Positive control: a block sharing an edge with one in the model is taken."""
    i = model.add_block([(0.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)])
    assert i == 3


# ----------------------------------------------------------------------- materials

@pytest.mark.parametrize("density", [0.0, -2600.0, -0.0, math.nan, math.inf])
def test_non_positive_density(model, density):
    refused(model, bd.MaterialError,
            [rf"Rock\.density = {re.escape(repr(density))} ", r"allowed range \(0, inf\)"],
            lambda: model.add_block(FREE, rock=bd.Rock(density=density)))


@pytest.mark.parametrize("name", ["kn", "ks"])
@pytest.mark.parametrize("value", [0.0, -1e10, math.nan])
def test_non_positive_stiffness(model, name, value):
    refused(model, bd.MaterialError,
            [rf"Coulomb\.{name} = {re.escape(repr(value))} ", r"allowed range \(0, inf\)"],
            lambda: model.add_block(FREE, joint=bd.Coulomb(**{name: value})))
    with pytest.raises(bd.MaterialError, match=rf"Coulomb\.{name} = "):
        bd.Model(joint=bd.Coulomb(**{name: value}))


@pytest.mark.parametrize("friction", [-1.0, -1e-12, 90.0, 90.5, 1e3, math.nan, math.inf])
def test_friction_outside_0_90(model, friction):
    refused(model, bd.MaterialError,
            [rf"Coulomb\.friction = {re.escape(repr(friction))} ", r"allowed range \[0, 90\)"],
            lambda: model.add_block(FREE, joint=bd.Coulomb(friction=friction)))


@pytest.mark.parametrize("friction", [0.0, 45.0, 89.999])
def test_friction_inside_0_90_is_taken(friction):
    assert bd.Coulomb(friction=friction).friction == friction


@pytest.mark.parametrize("kwargs", [dict(friction="30"), dict(kn=True), dict(kn=None),
                                    dict(dilation=[5.0])])
def test_material_parameter_that_is_not_a_number(kwargs):
    (name, value), = kwargs.items()
    with pytest.raises(bd.MaterialError,
                       match=rf"Coulomb\.{name} = {re.escape(repr(value))} is not a number"):
        bd.Coulomb(**kwargs)


def test_material_of_the_wrong_type(model):
    refused(model, bd.BlockdemError, [r"rock must be a bd\.Rock", "float"],
            lambda: model.add_block(FREE, rock=2600.0))
    refused(model, bd.BlockdemError, [r"joint must be a bd\.Coulomb", "dict"],
            lambda: model.add_block(FREE, joint={"friction": 30.0}))


# ---------------------------------------------------------------------------- time

@pytest.mark.parametrize("time", [0.0, -1.0, -0.0, math.nan, math.inf])
def test_run_needs_a_positive_time(model, time):
    refused(model, bd.TimeStepError, [rf"run\(time={re.escape(repr(time))}\)", r"time > 0"],
            lambda: model.run(time=time))


@pytest.mark.parametrize("steps", [-1, -100])
def test_cycle_needs_non_negative_steps(model, steps):
    refused(model, bd.BlockdemError, [rf"cycle\(steps={steps}\)", r"steps >= 0"],
            lambda: model.cycle(steps))


def test_cycle_zero_steps_changes_nothing(model):
    before = snapshot(model)
    model.cycle(0)
    assert_unchanged(model, before)


@pytest.mark.parametrize("time", [None, [1e-3], 1j])
def test_run_time_that_is_not_a_number(model, time):
    """Once a TypeError from math.isfinite (fixed in model.py meanwhile)."""
    refused(model, bd.TimeStepError, [rf"run\(time={re.escape(repr(time))}\)", r"time > 0"],
            lambda: model.run(time=time))


@pytest.mark.parametrize("steps", [math.nan, math.inf, 2.5, "3", None, True])
def test_cycle_steps_that_are_not_a_count(model, steps):
    """Once int(steps): ValueError for NaN, OverflowError for inf, 2.5 and '3' taken
    silently (fixed in model.py meanwhile)."""
    refused(model, bd.BlockdemError, [r"cycle\(steps=", r"steps >= 0"],
            lambda: model.cycle(steps))


@pytest.mark.parametrize("damping", [-0.1, 1.0, math.nan])
def test_run_damping_outside_0_1(model, damping):
    refused(model, bd.BlockdemError, [rf"damping = {re.escape(repr(damping))}", r"\[0, 1\)"],
            lambda: model.run(time=1e-3, damping=damping))
    refused(model, bd.BlockdemError, [rf"viscous = {re.escape(repr(damping))}", r"\[0, 1\)"],
            lambda: model.run(time=1e-3, viscous=damping))


# ----------------------------------------------------------------------- time step

@pytest.mark.parametrize("factor", [1.0001, 2.0, 1e6])
def test_dt_above_the_stable_limit_is_refused_naming_the_limit(model, factor):
    limit = model.dt_limit
    msg = refused(model, bd.TimeStepError,
                  [r"above the stable limit", re.escape(f"{limit:.4g} s"),
                   re.escape(f"{factor * limit:.4g} s")],
                  lambda: setattr(model, "dt", factor * limit))
    assert "above the stable limit" in msg
    model.dt = 0.9 * limit  # just below it is taken
    assert model.dt == 0.9 * limit


@pytest.mark.parametrize("dt", [0.0, -1e-4, math.nan, math.inf])
def test_dt_must_be_positive(model, dt):
    refused(model, bd.TimeStepError, [rf"time step {re.escape(repr(dt))} s", r"> 0"],
            lambda: setattr(model, "dt", dt))


@pytest.mark.parametrize("dt", [None, [1e-5], 1j])
def test_dt_that_is_not_a_number(model, dt):
    """Once a TypeError from math.isfinite (fixed in model.py meanwhile); None is
    allowed: it goes back to the default step."""
    if dt is None:
        model.dt = 0.5 * model.dt_limit
        model.dt = None
        assert model.dt == pytest.approx(0.5 * model.dt_limit)
        return
    refused(model, bd.TimeStepError, [rf"time step {re.escape(repr(dt))} s", r"> 0"],
            lambda: setattr(model, "dt", dt))


NUMERIC_STRINGS = {
    "run": lambda m: m.run(time="1e-3"),
    "dt": lambda m: setattr(m, "dt", "1e-5"),
    "add_disc": lambda m: m.add_disc((20.0, 20.0), "0.2"),
    "solve": lambda m: m.solve(ratio="0.5", max_steps=5),
}


@pytest.mark.parametrize("call", sorted(NUMERIC_STRINGS))
def test_numeric_strings_are_refused_as_elsewhere(model, call):
    refused(model, bd.BlockdemError, [r"'[0-9.e-]+'"], lambda: NUMERIC_STRINGS[call](model))


# ---------------------------------------------------------------------- joint sets

@pytest.mark.parametrize("spacing", [0.0, -1.0, -0.0, math.nan, -math.inf])
def test_joint_set_spacing_must_be_positive(model, spacing):
    shown = "nan" if math.isnan(spacing) else f"{spacing:g}" if math.isfinite(spacing) else ""
    refused(model, bd.MaterialError,
            [r"JointSet: spacing = ", re.escape(shown), r"allowed: spacing > 0 \(m\)"],
            lambda: model.add_blocks(bd.cut(bd.box(10, 10, 12, 12),
                                            [bd.JointSet(dip=30.0, spacing=spacing)])))


def test_joint_set_spacing_too_fine_for_the_region(model):
    """A spacing that would make billions of joints: refused at once, not a hang or a
    MemoryError."""
    region = bd.box(10, 10, 1010, 1010)
    refused(model, bd.MaterialError,
            [r"JointSet: spacing = 1e-06 m", r"joint lines", r"allowed: spacing >= "],
            lambda: bd.cut(region, [bd.JointSet(dip=30.0, spacing=1e-6)]))
    refused(model, bd.MaterialError,
            [r"JointSet: trace \+ gap = 2e-06 m", r"segments", r"allowed: trace \+ gap >= "],
            lambda: bd.cut(region, [bd.JointSet(dip=30.0, spacing=1.0, trace=1e-6,
                                                gap=1e-6)]))


@pytest.mark.parametrize("region, culprit", [
    (BOWTIE, "region"), ([(0, 0), (1, 0), (2, 0)], "region"),
    ([(0, 0), (1, math.nan), (1, 1)], "region"),
])
def test_cut_of_a_bad_region(model, region, culprit):
    refused(model, bd.GeometryError, [culprit],
            lambda: model.add_blocks(bd.cut(region, [bd.JointSet(dip=0, spacing=0.3)])))


@pytest.mark.parametrize("kwargs, error, pattern", [
    (dict(joint_sets=3), bd.MaterialError, r"joint_sets = 3 must be a list"),
    (dict(joint_sets=[bd.JointSet(0, 1.0), {"dip": 30}]), bd.MaterialError,
     r"joint_sets\[1\] is a dict, not a JointSet"),
    (dict(joint_sets=[], outlines=7), bd.GeometryError, r"outlines = 7 must be a list"),
    (dict(joint_sets=[], min_area=-1.0), bd.GeometryError, r"min_area = -1 m\^2 must be >= 0"),
    (dict(joint_sets=[], min_area="small"), bd.GeometryError,
     r"min_area = 'small' is not a number"),
], ids=["sets-not-a-list", "set-not-a-joint-set", "outlines-not-a-list", "min-area-negative",
        "min-area-string"])
def test_cut_arguments_of_the_wrong_kind(model, kwargs, error, pattern):
    refused(model, error, [pattern], lambda: bd.cut(bd.box(0, 0, 4, 4), **kwargs))


def test_cut_with_a_bad_outline(model):
    refused(model, bd.GeometryError, [r"outlines\[1\]", "self-intersecting"],
            lambda: bd.cut(bd.box(0, 0, 10, 10), [], outlines=[bd.circle((5, 5), 1.0), BOWTIE]))


# ---------------------------------------------------------------------- excavation

@pytest.mark.parametrize("shape", [
    [(20.0, 20.0), (21.0, 20.0), (21.0, 21.0), (20.0, 21.0)],   # far from every block
    bd.circle((0.5, 0.5), 0.1),                                 # too small a bite of one
], ids=["outside", "small"])
def test_excavation_that_removes_nothing_warns(model, shape):
    before = snapshot(model)
    with pytest.warns(RuntimeWarning) as record:
        gone = model.excavate(shape)
    messages = [str(w.message) for w in record]
    assert any("removes no block" in m for m in messages), messages
    if isinstance(shape, shapely.Geometry):  # the small bite also straddles block 1
        assert any("straddle the outline (e.g. block 1)" in m for m in messages), messages
    assert len(gone) == 0
    assert_unchanged(model, before)


def test_excavation_that_removes_nothing_keeps_the_stresses(model):
    """Once remove([]) zeroed the contact forces, so model.stress read all zeros until
    the next cycle (fixed in model.py meanwhile)."""
    before = model.stress.copy()
    assert np.abs(before).max() > 0
    with pytest.warns(RuntimeWarning, match="removes no block"):
        model.excavate(FREE)
    np.testing.assert_array_equal(model.stress, before)


def test_excavation_that_removes_a_block_does_not_warn(model):
    """Positive control: a removal is silent and the id goes stale."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gone = model.excavate(bd.box(1.9, 0.0, 3.1, 1.1))
    assert list(gone) == [2] and model.removed[2]
    with pytest.raises(bd.BlockdemError, match="block 2 was excavated"):
        model.fix([2])


@pytest.mark.parametrize("shape", [BOWTIE, [(0.0, 0.0), (1.0, math.nan), (1.0, 1.0)],
                                   shapely.Polygon(BOWTIE)],
                         ids=["self-intersecting", "non-finite", "invalid-shapely"])
def test_excavation_outline_that_is_not_a_polygon(model, shape):
    """Once shapely's GEOSException (fixed in model.py meanwhile)."""
    refused(model, bd.GeometryError, [r"excavat", r"self-intersect|not finite|not a valid"],
            lambda: model.excavate(shape))


@pytest.mark.parametrize("radius", [None, [0.2], 1j])
def test_disc_radius_that_is_not_a_number(model, radius):
    """Once a TypeError from math.isfinite (fixed in model.py meanwhile)."""
    refused(model, bd.GeometryError, [rf"disc {model.n_blocks}\b",
                                      rf"radius = {re.escape(repr(radius))}"],
            lambda: model.add_disc((20.0, 20.0), radius))


@pytest.mark.parametrize("radius", [0.0, -1.0, math.nan])
def test_disc_radius_must_be_positive(model, radius):
    refused(model, bd.GeometryError, [rf"disc {model.n_blocks}\b",
                                      rf"radius = {re.escape(repr(radius))}", r"> 0"],
            lambda: model.add_disc((20.0, 20.0), radius))


# ----------------------------------------------------------------------- instability
# A run that goes unstable: tests/test_instability.py (step, blocks and cause named,
# model rolled back).
