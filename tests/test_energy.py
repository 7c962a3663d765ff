"""Energy balance: kinetic + strain + dissipated = reference + work, within 1 %.

The ledger counts the work of gravity and of boundary loads, and the energy taken out
by friction (limit x plastic slip), local damping, dashpots, breaking bonds and
excavation; Model.energy["balance"] is the residual over the energy in play.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import blockdem as bd
from .conftest import block_on_base, tilted_gravity

SQUARE = np.array([(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)])


# released from where it was placed, touching (Model.run warns: static before dynamic)
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
def test_sliding_block_balance():
    model, _, block = block_on_base(bd.Coulomb(kn=1e10, ks=1e10, friction=20.0),
                                    gravity=tilted_gravity(30.0))
    model.run(time=1.0)
    e = model.energy
    n = model.mass[block] * 9.81 * math.cos(math.radians(30.0))
    friction = math.tan(math.radians(20.0)) * n * model.displacement[block, 0]
    print(f"balance {e['balance']:.2e}; friction {e['friction']:.1f} J, mu N x {friction:.1f} J")
    assert abs(e["balance"]) < 0.01
    assert abs(e["friction"] - friction) / friction < 0.01


@pytest.mark.parametrize("offset, friction", [(0.0, 20.0), (0.4, 20.0), (0.4, 0.0)])
def test_collision_balance(offset, friction):
    model = bd.Model(gravity=(0.0, 0.0), joint=bd.Coulomb(kn=1e9, ks=1e9, friction=friction))
    left = model.add_block(SQUARE + (-1.0, 0.0))
    right = model.add_block(SQUARE + (1.0, offset))
    model.set_velocity(left, (2.0, 0.0))
    model.set_velocity(right, (-1.0, 0.0))
    model.dt = 0.25 * model.dt_limit     # contact onset inside a step: an O(dt) error
    model.run(time=1.5)
    e = model.energy
    print(f"offset {offset}, friction {friction}: balance {e['balance']:.2e}, "
          f"friction {e['friction']:.1f} J of {e['reference']:.1f} J")
    assert abs(e["balance"]) < 0.01
    assert (e["friction"] > 0) == (offset > 0 and friction > 0)


def test_tunnel_stage_balance():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "tunnel"))
    import tunnel
    model, heading, _ = tunnel.build("tiny", 55.0, 1.2)
    model.solve(scaling=False)
    model.excavate(heading, relax=2000)
    model.solve(scaling=False)           # mass scaling would change the kinetic energy
    e = model.energy
    print({k: round(v, 3) for k, v in e.items()})
    assert e["excavated"] > 0 and e["damping"] > 0 and e["friction"] > 0
    assert abs(e["balance"]) < 0.01


def test_ledger_restarts_at_insitu_and_counts_set_velocity():
    model = bd.Model(gravity=(0.0, 0.0))
    block = model.add_block(SQUARE)
    model.set_velocity(block, (3.0, 0.0), spin=1.0)
    e = model.energy
    expected = 0.5 * model.mass[block] * 9.0 + 0.5 * model.inertia[block] * 1.0
    assert e["reference"] == pytest.approx(expected) and e["balance"] == 0.0


def kinked_voussoir_beam(kink=1e-6):
    """Ten 1 m voussoirs spanning 10 m, the end ones fixed, clamped by a 20 kPa
    horizontal in situ stress, kn = ks = 1e10 Pa/m; both faces of every joint carry
    vertices at a quarter and three quarters of the height, 1 um off the straight line (as a joint
    traced with a few extra points gives them)."""
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e10, friction=35.0))
    for i in range(10):
        right = [(i + 1 + kink, 0.25), (i + 1 + kink, 0.75)]
        left = [(i + kink, 0.75), (i + kink, 0.25)]
        model.add_block([(i, 0), (i + 1, 0)] + right + [(i + 1, 1), (i, 1)] + left)
    model.insitu(-20e3, 0.0)
    model.boundary("fixed", "left")
    model.boundary("fixed", "right")
    return model


def test_kinked_voussoir_beam_balance():
    """The kinks are corners nested in nearly flat reflex corners of the neighbour: when
    their contact length jumped with the nearer edge, the undamped beam gained energy
    from nowhere and stopped at step 600 with "energy grew without a source"."""
    model = kinked_voussoir_beam()
    model.run(time=0.1)
    e = model.energy
    print(f"balance {e['balance']:.2e}; kinetic {e['kinetic']:.3g} J, friction "
          f"{e['friction']:.3g} J, gravity work {e['gravity_work']:.3g} J")
    assert model.step > 1000
    assert abs(e["balance"]) < 0.01
