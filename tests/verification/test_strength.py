"""Joint strength: cohesion, dilation and tension (SPEC section 4, rows 2 to 4).

Cohesion: a block of width w on a joint with cohesion c and friction phi, under normal
load N, holds a shear load F below c w + N tan(phi) and slides above it.  A flat block
(height w / 40) keeps the overturning moment, which unloads one corner, below 1.5 %.

Dilation: while slipping, the joint opens by |us| tan(psi) until |us| reaches the
dilation limit, then the opening stays at limit * tan(psi).

Tension: a block hanging from a fixed roof by a bonded joint of tension T over width w
holds while its weight m g < T w and falls freely (acceleration g) once m g > T w.
"""

import math

import numpy as np
import pytest

import blockdem as bd
from ..conftest import block_on_base, load_in_stages, settle

G = 9.81


def _shear_test(joint, load_fraction, width=4.0, height=0.1):
    """Block under its weight, then a horizontal gravity component giving the shear load
    `load_fraction` x the predicted strength; returns (model, block, strength)."""
    model, _, block = block_on_base(joint, width=width, height=height)
    settle(model)
    weight = model.mass[block] * G
    phi = math.radians(joint.friction)
    strength = joint.cohesion * width + weight * math.tan(phi)
    gx = load_fraction * strength / model.mass[block]
    load_in_stages(model, (gx, -G))
    return model, block, strength


@pytest.mark.parametrize("phi", [0.0, 30.0])
def test_cohesion_holds_below_and_fails_above_predicted_load(phi):
    joint = bd.Coulomb(kn=1e10, ks=1e9, friction=phi, cohesion=2e4)
    model, block, strength = _shear_test(joint, 0.97)
    touching = ~model.contacts.has(bd.ContactState.OPEN)
    intact = model.contacts.has(bd.ContactState.BONDED)[touching].all()
    held = abs(model.displacement[block, 0])
    model.gravity = np.array([1.03 * strength / model.mass[block], -G])  # sudden: fails
    model.run(time=0.2)
    moved = model.displacement[block, 0] - held
    print(f"phi={phi}: strength {strength:.0f} N; at 0.97 x: shear {held:.2e} m, "
          f"bonds intact {intact}; at 1.03 x: slid {moved:.3f} m in 0.2 s")
    assert touching.sum() == 2 and intact
    assert held < 1e-4
    assert not model.contacts.has(bd.ContactState.BONDED).any()
    assert moved > 0.01


@pytest.mark.parametrize("limit", [None, 0.02])
def test_dilation_opening_is_shear_times_tan_psi(limit):
    psi = 10.0
    joint = bd.Coulomb(kn=1e10, ks=1e10, friction=20.0, dilation=psi, dilation_limit=limit)
    model, _, block = block_on_base(joint, width=1.0, height=0.25)
    start = settle(model)[block]
    model.gravity = np.array([G * 0.6, -G])      # tan(20 deg) = 0.36 < 0.6: slides
    # normal dashpots keep the block from chattering on the dilating joint
    model.run(time=0.3, viscous=0.5)
    dx, dy = model.displacement[block] - start
    us = abs(dx)
    expected = (us if limit is None else min(us, limit)) * math.tan(math.radians(psi))
    error = abs(dy - expected) / expected
    print(f"limit={limit}: shear {us:.4f} m, opening {dy:.6f} m, expected {expected:.6f} m, "
          f"relative error {error:.2e}")
    assert us > 0.05
    assert error < 0.02


def _hanging(tension_over_weight):
    # cohesion well above T tan(phi): under tension the shear limit c L + Fn tan(phi)
    # stays positive, so the bond fails by tension, the case tested here
    joint = bd.Coulomb(kn=1e10, ks=1e10, friction=30.0, cohesion=1e6, tension=1.0)
    model = bd.Model(gravity=(0.0, -G), joint=joint)
    model.add_block([(-1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (-1.0, 2.0)], fixed=True)
    block = model.add_block([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    weight = model.mass[block] * G
    tension = tension_over_weight * weight / 1.0    # T w = ratio x weight, w = 1 m
    model.joints[0] = bd.Coulomb(kn=1e10, ks=1e10, friction=30.0, cohesion=1e6,
                                 tension=tension)
    return model, block


# released from where it was placed, touching (Model.run warns: static before dynamic)
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
def test_tension_holds_below_limit_and_fails_above():
    holds, block = _hanging(1.1)
    holds.gravity = np.zeros(2)
    load_in_stages(holds, (0.0, -G))
    held = holds.displacement[block, 1]
    holds.run(time=0.5)
    print(f"T w = 1.1 m g: sag {held:.2e} m, after 0.5 s undamped "
          f"{holds.displacement[block, 1]:.2e} m")
    assert holds.contacts.has(bd.ContactState.BONDED).all()
    assert abs(holds.displacement[block, 1]) < 1e-5

    falls, block = _hanging(0.9)
    falls.run(time=0.5)
    drop = -falls.displacement[block, 1]
    exact = 0.5 * G * 0.5 ** 2
    error = abs(drop - exact) / exact
    print(f"T w = 0.9 m g: drop in 0.5 s {drop:.5f} m, free fall {exact:.5f} m, "
          f"relative error {error:.2e}")
    assert error < 0.01
