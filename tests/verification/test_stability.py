"""Stands or falls: solve's verdict on scenes whose answer is known by hand (issue 11).

Block nudged on an incline, theta < phi.  The slope is a rotated polygon under vertical
gravity.  Coulomb friction holds a block while tan(phi) > tan(theta).  A nudge gives it
the kinetic energy E = m v^2 / 2 + I w^2 / 2; friction takes at least
m g (cos theta tan phi - sin theta) per metre of slide, so it slides at most

    s = E / (m g (cos theta tan phi - sin theta))

and stays: equilibrium, nothing falling.

Harmonic corbel (Paterson and Zwick, Overhang, Amer. Math. Monthly 116 (2009) 19-44).
Blocks of length L on a fixed base block, the k-th from the top overhanging the one
below it by f L / (2k) (f = 1: L/2, L/4, L/6).  The centroid of the top k blocks then
lies (f - 1) L / 2 beyond the edge of the block under them, at every level: f < 1
holds, f > 1 tips the stack.  The top block leaves; without it, block 2's centroid lies
(1/2 - f/4) L inside the edge of block 3 and the centroid of blocks 2 and 3
(1/2 - 7 f / 24) L inside the base's edge (0.24 L and 0.20 L at f = 1.03): they stand.

Slab leaning on a wall (a ladder with friction mu = tan phi at the floor and at the
wall).  A slab whose bottom corner stands on the floor at P1 and whose top corner leans
on the wall at P2, with the wall a horizontal X and a height Y from P1 and the centroid
a horizontal lever a beyond P1, slides when both contacts reach their friction limit.
The floor carries N1 = W / (1 + mu^2), the wall N2 = mu N1 and mu N2, and moments
about P1 give N2 Y + mu N2 X = W a, so it holds while

    mu^2 (X - a) + mu Y - a >= 0

(a thin ladder at beta from the vertical: tan(beta) <= tan(2 phi)).  Its sharp corners
stand on the floor and the wall, so its rounded corners start off them: 0.2 mm, or
7.3 mm with the default rounding.
"""

import math

import numpy as np
import pytest

import blockdem as bd

G = 9.81


def _rotated(points, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return [(c * x - s * y, s * x + c * y) for x, y in points]


def test_nudged_block_on_an_incline_comes_to_rest_and_is_not_falling():
    theta, phi = 30.0, 45.0
    model = bd.Model(gravity=(0.0, -G), joint=bd.Coulomb(kn=1e10, ks=1e9, friction=phi))
    model.add_block(_rotated([(-4, -1), (6, -1), (6, 0), (-4, 0)], theta), fixed=True)
    block = model.add_block(_rotated([(0, 0), (2, 0), (2, 1), (0, 1)], theta))
    assert model.solve().stable
    placed = model.position[block].copy()
    t = math.radians(theta)
    speed, spin = 0.01, 0.2
    model.set_velocity([block], (-speed * math.cos(t), -speed * math.sin(t)), spin=spin)
    result = model.solve()
    m, inertia = model.mass[block], model.inertia[block]
    energy = 0.5 * m * speed ** 2 + 0.5 * inertia * spin ** 2
    bound = energy / (m * G * (math.cos(t) * math.tan(math.radians(phi)) - math.sin(t)))
    slide = float(np.hypot(*(model.position[block] - placed)))
    print(f"nudged block: {result.verdict}; slid {slide:.2e} m (bound {bound:.2e} m)")
    assert result.stable and len(result.falling) == 0
    assert result.verdict.startswith("equilibrium")
    assert slide < bound


def _corbel(factor, length=2.0, height=0.5):
    model = bd.Model(gravity=(0.0, -G), joint=bd.Coulomb(kn=1e10, ks=1e9, friction=40.0))
    model.add_block([(-length, -height), (0, -height), (0, 0), (-length, 0)], fixed=True)
    edge, ids = 0.0, []
    for level, k in enumerate((3, 2, 1)):            # the k-th block from the top
        edge += factor * length / (2 * k)
        y = level * height
        ids.append(model.add_block([(edge - length, y), (edge, y), (edge, y + height),
                                    (edge - length, y + height)]))
    return model, ids


@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_harmonic_corbel_beyond_its_limit_drops_only_the_top_block(factor):
    length = 2.0
    model, (bottom, middle, top) = _corbel(factor, length)
    result = model.solve(max_steps=100_000)
    moved = {i: float(np.hypot(*model.displacement[i])) for i in (bottom, middle, top)}
    print(f"corbel at {factor} x harmonic: {result.verdict}; the two below moved "
          f"{moved[bottom]:.1e} and {moved[middle]:.1e} m (bound {1e-2 * length:.0e} m)")
    assert result.converged
    assert moved[bottom] < 1e-2 * length and moved[middle] < 1e-2 * length
    if factor < 1:
        assert result.stable and len(result.falling) == 0
    else:
        assert result.falling.tolist() == [top] and not result.stable
        assert result.verdict.startswith("1 block falls")
        assert "the rest is in equilibrium" in result.verdict


def _slab(phi, gap, beta=30.0, width=0.5, height=2.0):
    """The slab, tilted by beta (leaning right) with its sharp corners on the floor and
    the wall, rounded so that its rounded corners are `gap` (m) off both (None: the
    default rounding, which leaves them 7.3 mm off); and the friction coefficient at
    which it starts to slide (the root of the quadratic above)."""
    b = math.radians(beta)
    c, s = math.cos(b), math.sin(b)
    # a right-angle corner turned by beta has its arc r (c + s - 1) inside its sharp
    # corner, along x and along y
    rounding = None if gap is None else gap / (c + s - 1.0)
    model = bd.Model(gravity=(0.0, -G), rounding=rounding,
                     joint=bd.Coulomb(kn=1e10, ks=1e9, friction=phi))
    turn = np.array([[c, s], [-s, c]])
    corners = np.array([(-width / 2, -height / 2), (width / 2, -height / 2),
                        (width / 2, height / 2), (-width / 2, height / 2)]) @ turn.T
    corners[:, 1] -= corners[1, 1]
    wall = corners[2, 0]
    model.add_block([(-3, -1), (wall + 1, -1), (wall + 1, 0), (-3, 0)], fixed=True)
    model.add_block([(wall, 0), (wall + 1, 0), (wall + 1, 4), (wall, 4)], fixed=True)
    slab = model.add_block(corners)
    r = model.radius[slab]
    p1 = corners[1] + turn @ (-r, r) - (0.0, r)      # lowest point of the floor corner
    p2 = corners[2] + turn @ (-r, -r) + (r, 0.0)     # rightmost point of the wall corner
    x, y, a = p2[0] - p1[0], p2[1] - p1[1], corners.mean(axis=0)[0] - p1[0]
    mu = (-y + math.sqrt(y * y + 4.0 * (x - a) * a)) / (2.0 * (x - a))
    return model, slab, mu, r * (c + s - 1.0)


@pytest.mark.parametrize("gap", [2e-4, None])
@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_slab_leaning_on_a_wall_holds_above_its_friction_limit_and_slides_below(factor, gap):
    _, _, mu, _ = _slab(30.0, gap)
    phi = math.degrees(math.atan(factor * mu))
    model, slab, _, off = _slab(phi, gap)
    result = model.solve(max_steps=100_000)
    moved = float(np.hypot(*model.displacement[slab]))
    print(f"slab {off * 1e3:.2g} mm off, tan(phi) = {factor} x {mu:.4f} (phi {phi:.2f} deg, "
          f"limit {math.degrees(math.atan(mu)):.2f} deg): {result.verdict}; moved "
          f"{moved:.2e} m")
    if factor > 1:
        assert result.stable and moved < 2 * off + 1e-3
    else:
        assert not result.stable and result.falling.tolist() == [slab]
        assert slab in result.toppling          # it goes over, both ends on their support
