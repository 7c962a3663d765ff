"""Symmetric roof wedge (SPEC: tunnel verification; Hoek and Brown, Underground
Excavations in Rock, 1980, ch. 7; Crawford and Bray 1983).

A triangular wedge of height h, half apex angle alpha (joints at alpha from vertical),
sits in the roof between two fixed blocks.  A horizontal clamping stress sigma_h gives
each joint the normal force N0 = sigma_h h cos(alpha) and shear S0 = sigma_h h sin(alpha).
Gravity adds the elastic response of the wedge sinking by delta:

    2 L delta (ks cos^2 a + kn sin^2 a) = W,  dS = ks L delta cos a,  dN = -kn L delta sin a

(L = h / cos a the joint length).  The wedge holds while S0 + dS <= (N0 + dN) tan(phi),
which with kn = ks gives the critical clamping stress

    sigma_crit = W / (2 h tan(phi - alpha)).

Without clamping the joints open at once and the wedge falls freely: y = -g t^2 / 2.
"""

import math

import numpy as np
import pytest

import blockdem as bd
from ..conftest import load_in_stages

G = 9.81
H = 2.0                  # wedge height (m)
ALPHA = math.radians(20.0)
PHI = 40.0


def _roof(clamp):
    joint = bd.Coulomb(kn=5e9, ks=5e9, friction=PHI)
    model = bd.Model(gravity=(0.0, 0.0), joint=joint)
    b = H * math.tan(ALPHA)
    top = H + 2.0
    model.add_block([(-6.0, 0.0), (-b, 0.0), (0.0, H), (0.0, top), (-6.0, top)], fixed=True)
    model.add_block([(b, 0.0), (6.0, 0.0), (6.0, top), (0.0, top), (0.0, H)], fixed=True)
    wedge = model.add_block([(-b, 0.0), (b, 0.0), (0.0, H)])
    if clamp:
        model.insitu(-clamp, 0.0, 0.0)
    return model, wedge


def _critical(model, wedge):
    weight = model.mass[wedge] * G
    return weight / (2.0 * H * math.tan(math.radians(PHI) - ALPHA))


# released from where it was placed, touching (Model.run warns: static before dynamic)
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
def test_unclamped_wedge_falls_freely():
    model, wedge = _roof(clamp=0.0)
    model.gravity = np.array([0.0, -G])
    model.run(time=0.4)
    drop = -model.displacement[wedge, 1]
    exact = 0.5 * G * 0.4 ** 2
    error = abs(drop - exact) / exact
    print(f"unclamped wedge: drop {drop:.5f} m in 0.4 s, free fall {exact:.5f} m, "
          f"relative error {error:.2e}")
    assert error < 0.01


@pytest.mark.parametrize("factor, holds", [(1.03, True), (0.97, False)])
def test_clamped_wedge_holds_above_critical_stress_and_falls_below(factor, holds):
    probe, wedge = _roof(clamp=0.0)
    critical = _critical(probe, wedge)
    model, wedge = _roof(clamp=factor * critical)
    load_in_stages(model, (0.0, -G))
    model.run(time=0.3)
    drop = -model.displacement[wedge, 1]
    print(f"sigma_h = {factor} x critical ({critical:.0f} Pa): wedge moved {drop:.3e} m")
    if holds:
        assert drop < 1e-4
        assert not model.contacts.has(bd.ContactState.SLIP).any()
    else:
        assert drop > 0.1
