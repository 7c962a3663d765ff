"""Block on an incline (SPEC section 4, rows 1 and 2).

The incline is a horizontal fixed base under gravity tilted by theta.  A block on a
frictional joint with theta > phi slides with constant acceleration

    x(t) = g (sin theta - cos theta tan phi) t^2 / 2,

and with theta < phi it stays, creeping only by the elastic shear displacement
Fs / (ks L) = m g sin(theta) / (ks w).
"""

import math

import pytest

import blockdem as bd
from ..conftest import block_on_base, settle, tilted_gravity

G = 9.81


@pytest.mark.parametrize("theta, phi", [(30.0, 20.0), (45.0, 30.0), (20.0, 5.0), (60.0, 0.0)])
def test_sliding_displacement_matches_closed_form(theta, phi):
    model, _, block = block_on_base(bd.Coulomb(kn=1e10, ks=1e10, friction=phi),
                                    gravity=tilted_gravity(theta))
    start = settle(model)
    model.run(time=1.0)
    t = math.radians(theta)
    exact = G * (math.sin(t) - math.cos(t) * math.tan(math.radians(phi))) * 1.0 ** 2 / 2.0
    computed = model.displacement[block, 0] - start[block, 0]
    error = abs(computed - exact) / exact
    print(f"theta={theta} phi={phi}: x(1 s) = {computed:.6f} m, exact {exact:.6f} m, "
          f"relative error {error:.2e}")
    assert error < 0.01


@pytest.mark.parametrize("theta, phi", [(20.0, 30.0), (29.0, 30.0)])
def test_block_sticks_below_friction_angle(theta, phi):
    ks = 1e9
    model, _, block = block_on_base(bd.Coulomb(kn=1e10, ks=ks, friction=phi),
                                    gravity=tilted_gravity(theta))
    settle(model)
    loaded = model.solve(ratio=1e-6)  # apply the tilt statically: no dynamic overshoot
    assert loaded.converged, loaded
    start = model.displacement[block, 0]
    model.run(time=0.5)
    mass = model.mass[block]
    elastic = mass * G * math.sin(math.radians(theta)) / (ks * 1.0)
    creep = abs(model.displacement[block, 0] - start)
    print(f"theta={theta} phi={phi}: static shear {start:.3e} m (elastic {elastic:.3e} m), "
          f"creep in 0.5 s undamped {creep:.3e} m")
    # The overturning moment unloads the rear corner, which may slip while the front
    # corner holds (partial slip, path dependent): the static shear displacement is a
    # few times the elastic one, micrometres against metres when the block slides.
    assert 0.5 * elastic < start < 10.0 * elastic
    assert creep < 0.01 * elastic
    assert not model.contacts.has(bd.ContactState.SLIP).any()
