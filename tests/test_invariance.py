"""Invariance of the calculation cycle: a scene turned and moved, gravity turned with
it, moves the same (hypothesis draws the angle and the shift).

Nothing in the physics has a preferred direction, so everything that decides a force
(rounded-corner geometry, the Coulomb law, central differences) must give the turned
scene's motion turned.  What is laid out on the axes (bounding boxes, the cell grid)
may only change which open candidates are looked at.  Local damping on the global x
and y components (Model.damping_mode = "global", UDEC's) is the exception, so jointed
blocks are compared undamped; damping along the velocity ("velocity") turns with the
scene and is compared damped, on discs rolling down a slope.
"""

import functools
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import blockdem as bd
from blockdem.geometry import signed_area

SCALE = int(os.environ.get("BLOCKDEM_PROPERTY_SCALE", "1"))
FIXED = os.environ.get("BLOCKDEM_PROPERTY_RANDOM", "0") != "1"
# Bound on the difference of displacements, as a fraction of the block size, and of
# rotations (rad).
BOUND = 1e-9
SHIFT = 100.0           # m, the largest translation drawn
ANGLES = st.floats(0.0, 2.0 * math.pi)
SHIFTS = st.tuples(st.floats(-SHIFT, SHIFT), st.floats(-SHIFT, SHIFT))
# Steps of the jointed scene: its blocks slide and rock by up to 2 % of their size, and
# the round-off of the turned scene, amplified by contacts that open and close (about
# x4 per 100 steps, measured), stays 50 times below BOUND.
STEPS = 450
# Steps of the rolling discs: they roll 6 % of a diameter.
ROLL_STEPS = 500


def examples(n):
    """Settings of one property: n examples (times SCALE), no deadline, reproducible."""
    return settings(max_examples=n * SCALE, deadline=None, derandomize=FIXED,
                    suppress_health_check=[HealthCheck.too_slow], print_blob=True)


def _turn(angle, shift):
    """(2 x 2 rotation by angle (rad), function placing vertices (m): turned, then
    moved by shift (m))."""
    c, s = math.cos(angle), math.sin(angle)
    turn = np.array([[c, -s], [s, c]])
    return turn, lambda v: np.asarray(v, dtype=float) @ turn.T + np.asarray(shift, dtype=float)


def jointed(angle, shift):
    """Nine blocks of a 3 m x 2 m box cut by joints dipping 70 and 165 deg, on a fixed
    base, gravity (4, -9.81) m/s^2 so they slide and rock (friction 15 deg), all turned
    by `angle` (rad) about the origin and moved by `shift` (m), gravity turned too;
    after STEPS undamped steps.  Returns (displacements turned back, float64[n, 2] m;
    rotations, float64[n] rad; median block size, m)."""
    turn, place = _turn(angle, shift)
    model = bd.Model(gravity=turn @ np.array([4.0, -9.81]),
                     joint=bd.Coulomb(kn=1e8, ks=5e7, friction=15.0))
    model.add_block(place([(-3, -1), (6, -1), (6, 0), (-3, 0)]), fixed=True)
    blocks = bd.cut(bd.box(0, 0, 3, 2), [bd.JointSet(dip=70, spacing=1.4, origin=(0.3, 0.0)),
                                         bd.JointSet(dip=165, spacing=1.2, origin=(0.0, 0.2))])
    ids = model.add_blocks([place(b) for b in blocks])
    model.cycle(STEPS)
    size = float(np.median([math.sqrt(abs(signed_area(b))) for b in blocks]))
    return model.displacement[ids] @ turn, model.angle[ids], size


def rolling(angle, shift, mode):
    """Three discs (radii 0.5, 0.3, 0.7 m) rolling at 0.5 m/s down a 40 deg slope
    (friction 30 deg) under local damping 0.8 in `mode`, the scene turned by `angle`
    and moved by `shift` as in jointed(); after ROLL_STEPS steps.  They start rolling:
    from rest, local damping's first step would switch on round-off (the sign of a
    velocity or spin that is zero in one scene and 1e-20 in the other).  Returns as
    jointed(), the size being the median diameter."""
    turn, place = _turn(angle, shift)
    tilt = math.radians(40.0)
    model = bd.Model(gravity=turn @ (9.81 * np.array([math.sin(tilt), -math.cos(tilt)])),
                     joint=bd.Coulomb(kn=1e9, ks=1e9, friction=30.0))
    model.add_block(place([(-1, -1), (30, -1), (30, 0), (-1, 0)]), fixed=True)
    discs = [(0.5, 0.5), (2.0, 0.3), (3.5, 0.7)]
    ids = [model.add_disc(place([(x, r)])[0], r) for x, r in discs]
    for i, (_, r) in zip(ids, discs):
        model.set_velocity([i], turn @ np.array([0.5, 0.0]), -0.5 / r)
    model.damping, model.damping_mode = 0.8, mode
    model.cycle(ROLL_STEPS)
    return model.displacement[ids] @ turn, model.angle[ids], 1.0


@functools.lru_cache(maxsize=None)
def upright(mode=None):
    """The scene as built, neither turned nor moved: jointed (mode None) or rolling."""
    if mode is None:
        return jointed(0.0, (0.0, 0.0))
    return rolling(0.0, (0.0, 0.0), mode)


def _difference(turned, reference):
    """(largest displacement difference / block size, largest rotation difference)."""
    (d, a, size), (d0, a0, _) = turned, reference
    return float(np.abs(d - d0).max() / size), float(np.abs(a - a0).max())


@examples(12)
@given(angle=ANGLES, shift=SHIFTS)
def test_turned_and_moved_scene_moves_the_same_undamped(angle, shift):
    """Displacements turned back, and rotations, within BOUND (1e-9) of the block size
    (and rad) of the upright scene's, for any angle and any shift up to 100 m.  The
    bound is round-off, not physics: a shift of 100 m keeps coordinates to ulp(100 m) =
    1.4e-14 m, and the rocking blocks' contacts amplify such a difference about four-fold
    every 100 steps (measured); after STEPS steps the worst of 30 draws was 2e-11.  A
    rule laid out on the axes would show at the size of the motion (2e-2 of a block)."""
    d0, _, size = upright()
    assert np.abs(d0).max() > 0.005 * size          # the blocks do move
    moved, turned = _difference(jointed(angle, shift), upright())
    assert moved < BOUND and turned < BOUND, (moved, turned)


@examples(8)
@given(angle=ANGLES, shift=SHIFTS)
def test_damping_along_the_velocity_turns_with_the_scene(angle, shift):
    """Damped 0.8 along the velocity (damping_mode = "velocity"), the rolling discs of
    the turned scene move as the upright ones within BOUND of their diameter (the worst
    of 30 draws was 1.2e-10): the round-off alone.  (The spin's damping
    opposes the sign of the spin in both modes, which turns with the scene but switches
    on round-off where a spin hovers about zero, as a sliding block's does: so discs.)"""
    moved, turned = _difference(rolling(angle, shift, "velocity"), upright("velocity"))
    assert moved < BOUND and turned < BOUND, (moved, turned)


def test_damping_on_global_axes_does_not_turn_with_the_scene():
    """Damped 0.8 on x and y (the default, UDEC's), the discs of the scene turned by 40
    deg roll otherwise than the upright ones, by far more than round-off (1.4e-3 to
    8.9e-3 of a diameter over 30 draws of angle and shift): the reason for the velocity
    mode."""
    moved, _ = _difference(rolling(math.radians(40.0), (0.0, 0.0), "global"), upright("global"))
    print(f"global damping, scene turned 40 deg: displacements differ by {moved:.2e} of a "
          f"diameter")
    assert moved > 1e3 * BOUND


def test_damping_mode_is_checked():
    model = bd.Model()
    model.add_block([(0, 0), (1, 0), (1, 1), (0, 1)])
    model.damping_mode = "contact"
    with pytest.raises(bd.BlockdemError, match="'contact'; allowed: 'global', 'velocity'"):
        model.cycle(1)
    assert model.step == 0
