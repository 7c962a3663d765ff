"""Free flight, free rotation and an undamped collision (SPEC section 4, row 5).

Without contacts, central differences integrate constant gravity exactly at the whole
steps: x(t) = x0 + v0 t + g t^2 / 2 up to the half-step start, theta(t) = w t.  In a
collision without damping the contact forces are equal and opposite at one point, so
linear and angular momentum are conserved to round-off, and the linear springs return
the kinetic energy they stored (to O(dt^2)).
"""


import numpy as np
import pytest

import blockdem as bd

SQUARE = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]


def test_free_flight_and_rotation_follow_closed_form():
    model = bd.Model(gravity=(0.0, -9.81))
    block = model.add_block(SQUARE)
    model.set_velocity(block, (3.0, 4.0), spin=2.0)
    model.run(time=1.0)
    # the velocity starts at t = -dt/2 in central differences, so x(t) = v0 t + g t (t - dt)/2
    dt = 1.0 / model.step
    exact = np.array([3.0, 4.0 - 9.81 * 1.0 * (1.0 + dt) / 2.0])
    error = np.abs(model.displacement[block] - exact).max() / np.abs(exact).max()
    spin_error = abs(model.angle[block] - 2.0) / 2.0
    print(f"free flight relative error {error:.2e}, rotation relative error {spin_error:.2e}")
    assert error < 1e-9
    assert spin_error < 1e-12


def _momentum(model):
    m, x, v = model.mass, model.position, model.velocity
    p = (m[:, None] * v).sum(axis=0)
    lz = (m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) + model.inertia * model.spin).sum()
    return p, lz


def _kinetic(model):
    return model.energy["kinetic"]


@pytest.mark.parametrize("offset", [0.0, 0.4])
def test_undamped_collision_conserves_momentum_and_energy(offset):
    """Two squares meet head on (offset = 0) or off centre (offset 0.4 m: they spin).
    Off centre the faces slide on each other, so the joint is frictionless there: a
    frictional slip would dissipate energy (correctly) and this test is about the
    integrator."""
    friction = 20.0 if offset == 0.0 else 0.0
    model = bd.Model(gravity=(0.0, 0.0), joint=bd.Coulomb(kn=1e9, ks=1e9, friction=friction))
    left = model.add_block(np.array(SQUARE) + (-1.0, 0.0))
    right = model.add_block(np.array(SQUARE) + (1.0, offset))
    model.set_velocity(left, (2.0, 0.0))
    model.set_velocity(right, (-1.0, 0.0))
    # a contact starts at some instant inside a step, an O(dt) energy error: half the
    # default step keeps it well inside the bound (0.4 % measured, 0.5 % at the default)
    model.dt = 0.25 * model.dt_limit
    p0, l0 = _momentum(model)
    e0 = _kinetic(model)
    model.run(time=1.5)
    p1, l1 = _momentum(model)
    e = model.energy
    e1 = e["kinetic"] + e["strain"]
    dp = np.abs(p1 - p0).max() / np.abs(p0).max()
    dl = abs(l1 - l0) / max(abs(l0), 1e-300)
    de = abs(e1 - e0) / e0
    print(f"offset {offset}: momentum {dp:.2e}, angular momentum {dl:.2e}, energy {de:.2e} "
          f"(relative changes); final velocities {model.velocity[:, 0]}")
    assert model.velocity[left, 0] < 0.0 < model.velocity[right, 0]    # they bounced apart
    assert dp < 1e-12
    assert dl < 1e-6
    assert de < 0.01


def test_undamped_oscillation_keeps_energy():
    """A block bouncing on a fixed base under gravity: kinetic + strain + gravity stays."""
    model = bd.Model(gravity=(0.0, -9.81), joint=bd.Coulomb(kn=1e9, ks=1e9, friction=30.0))
    model.add_block([(-3.0, -1.0), (3.0, -1.0), (3.0, 0.0), (-3.0, 0.0)], fixed=True)
    block = model.add_block(np.array(SQUARE) + (0.0, 0.6))
    model.dt = 0.125 * model.dt_limit    # the O(dt) onset error of each bounce adds up
    e = model.energy
    e0 = e["kinetic"] + e["strain"] + e["gravity"]
    model.run(time=1.0)
    e = model.energy
    e1 = e["kinetic"] + e["strain"] + e["gravity"]
    scale = model.mass[block] * 9.81 * 0.1
    drift = abs(e1 - e0) / scale
    print(f"energy drift after 1 s of bouncing: {drift:.2e} of the drop energy m g h")
    assert drift < 0.01
