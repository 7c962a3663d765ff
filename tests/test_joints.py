"""Model.joints: one law per entry, changed between stages.

Each block carries a joint index into model.joints; a contact takes the law of the
larger index of its two blocks.  Replacing an entry changes that joint from the next
step: a weaker law acts through the joint table, a law with more cohesion or tension
also bonds the joint's closed contacts (persist.bond_strengthened), as UDEC's CHANGE
jmat gives a material's strength to the contacts in range.
"""

import math

import numpy as np
import pytest

import blockdem as bd
from .conftest import block_on_base, settle, tilted_gravity

G = 9.81
BASE = [(-1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (-1.0, 2.0)]
UNIT = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]


def _hanging_unbonded():
    """A 1 m block under a fixed one, their joint without a bond, 10 steps taken without
    gravity (so the block's first step is past and its contacts exist)."""
    model = bd.Model(gravity=(0.0, 0.0), joint=bd.Coulomb(kn=1e10, ks=1e10, friction=30.0))
    model.add_block(BASE, fixed=True)
    block = model.add_block(UNIT)
    model.cycle(10)
    assert len(model.contacts) and not model.contacts.has(bd.ContactState.BONDED).any()
    return model, block


@pytest.mark.parametrize("tension_over_weight", [3.0, 0.9])
def test_bonding_a_joint_after_the_first_step_holds_the_block(tension_over_weight):
    """The joint is given cohesion and tension T after the first step, then gravity acts
    at once (undamped: the bond's force swings up to twice the weight).  T w = 3 m g
    holds the block (it fell freely, 1.226 m in 0.5 s, when the new bond was ignored);
    T w = 0.9 m g breaks and the block falls freely: the new law's strength governs."""
    model, block = _hanging_unbonded()
    weight = model.mass[block] * G
    tension = tension_over_weight * weight / 1.0            # T w, w = 1 m
    model.joints[0] = bd.Coulomb(kn=1e10, ks=1e10, friction=30.0, cohesion=1e7,
                                 tension=tension)
    model.gravity = np.array([0.0, -G])
    model.run(time=0.5)
    drop = -model.displacement[block, 1]
    print(f"T w = {tension_over_weight} m g: drop in 0.5 s {drop:.3g} m")
    if tension_over_weight > 2.0:
        assert model.contacts.has(bd.ContactState.BONDED).all()
        assert abs(drop) < 1e-5
    else:
        assert drop == pytest.approx(0.5 * G * 0.5 ** 2, rel=0.01)


def _slide_and_stop(model, block, cohesion_weights):
    """Tilt gravity 30 deg so the block's bond (cohesion `cohesion_weights` x its weight
    per metre, friction 10 deg) fails in shear, then bring it to rest under vertical
    gravity: its contacts are closed and BROKEN."""
    model.gravity = np.array(tilted_gravity(30.0))
    model.run(time=0.05)
    model.gravity = np.array([0.0, -G])
    model.solve(ratio=1e-6)
    c = model.contacts
    assert c.has(bd.ContactState.BROKEN).all() and not c.has(bd.ContactState.BONDED).any()
    assert not c.has(bd.ContactState.OPEN).any()


def test_a_broken_joint_given_more_cohesion_is_bonded_again():
    """A bond broken by slip, then its law replaced by one with more cohesion: the
    contacts that touch are bonded again (BROKEN cleared) and hold the block at 30 deg,
    where friction alone (10 deg) lets it slide.  Before, the new cohesion was never
    given to these contacts and the block slid 0.15 m in 0.3 s."""
    weight = 2600.0 * G                                  # 1 m x 1 m block, N per metre
    weak = bd.Coulomb(kn=1e9, ks=1e9, friction=10.0, cohesion=0.1 * weight)
    model, _, block = block_on_base(weak)
    model.cycle(1)
    assert model.contacts.has(bd.ContactState.BONDED).all()
    _slide_and_stop(model, block, 0.1)
    model.joints[0] = bd.Coulomb(kn=1e9, ks=1e9, friction=10.0, cohesion=3.0 * weight)
    model.cycle(1)
    c = model.contacts
    assert c.has(bd.ContactState.BONDED).all() and not c.has(bd.ContactState.BROKEN).any()
    start = model.displacement[block].copy()
    model.gravity = np.array(tilted_gravity(30.0))
    model.run(time=0.3)
    slid = abs(model.displacement[block, 0] - start[0])
    print(f"re-bonded block at 30 deg: slid {slid:.2e} m in 0.3 s")
    assert slid < 5e-4


def test_open_contacts_are_not_bonded():
    """A block hovering 1 mm above the base (a listed contact, open) stays unbonded when
    the joint gains cohesion, and lands without a bond: only closed contacts bond."""
    model = bd.Model(gravity=(0.0, 0.0), joint=bd.Coulomb(friction=30.0))
    model.add_block([(-1.0, -1.0), (2.0, -1.0), (2.0, 0.0), (-1.0, 0.0)], fixed=True)
    model.add_block([(0.0, 1e-3), (1.0, 1e-3), (1.0, 1.001), (0.0, 1.001)])
    model.cycle(2)
    assert len(model.contacts) and model.contacts.has(bd.ContactState.OPEN).all()
    model.joints[0] = bd.Coulomb(friction=30.0, cohesion=1e6, tension=1e6)
    model.cycle(1)
    assert not model.contacts.has(bd.ContactState.BONDED).any()


def test_each_law_object_gets_its_own_entry():
    """Two equal Coulomb objects are two entries (they merged into one before, so a zone
    could not be changed alone); the same object twice, or the model's own joint, is one.
    Replacing one entry then changes only its blocks: at 30 deg, the block whose law
    drops to 10 deg slides, its twin with the equal law at 60 deg stays."""
    default = bd.Coulomb(friction=60.0)
    first, second = bd.Coulomb(friction=60.0), bd.Coulomb(friction=60.0)
    assert first == second == default
    model = bd.Model(gravity=(0.0, -G), joint=default)
    model.add_block([(-1.0, -1.0), (9.0, -1.0), (9.0, 0.0), (-1.0, 0.0)], fixed=True)
    one = model.add_block(UNIT, joint=first)
    two = model.add_block([(3.0, 0.0), (4.0, 0.0), (4.0, 1.0), (3.0, 1.0)], joint=second)
    again = model.add_block([(6.0, 0.0), (7.0, 0.0), (7.0, 1.0), (6.0, 1.0)], joint=first)
    own = model.add_disc((8.0, 0.5), 0.5, joint=default)
    assert len(model.joints) == 3
    assert model.joints[0] is default and model.joints[1] is first and model.joints[2] is second
    joint = model.export_state()["arrays"]["blocks.joint"]
    assert joint[[one, two, again, own]].tolist() == [1, 2, 1, 0]
    model.solve(ratio=1e-6)
    start = model.displacement.copy()
    model.joints[1] = bd.Coulomb(friction=10.0)
    model.gravity = np.array(tilted_gravity(30.0))
    model.run(time=0.2)
    moved = np.abs(model.displacement[:, 0] - start[:, 0])
    print(f"moved in 0.2 s at 30 deg: law 1 (10 deg) {moved[one]:.3f} m, {moved[again]:.3f} m; "
          f"law 2 (60 deg) {moved[two]:.1e} m")
    assert moved[one] > 0.05 and moved[again] > 0.05
    assert moved[two] < 5e-4


@pytest.mark.parametrize("later", ["base", "block"])
def test_a_contact_between_two_joints_takes_the_later_law(later):
    """Base and block of two joints, smooth (10 deg) and rough (60 deg), under gravity
    tilted 30 deg (after settling under its normal part): the contact takes the law added later to model.joints (the larger
    index), whichever is weaker, so the block slides when the later law is the smooth
    one and stays when it is the rough one."""
    smooth, rough = bd.Coulomb(friction=10.0), bd.Coulomb(friction=60.0)
    first, second = (rough, smooth) if later == "base" else (smooth, rough)
    model = bd.Model(gravity=tilted_gravity(30.0), joint=first)
    model.add_block([(-2.0, -1.0), (40.0, -1.0), (40.0, 0.0), (-2.0, 0.0)], fixed=True,
                    joint=second if later == "base" else None)
    block = model.add_block(UNIT, joint=second if later == "block" else None)
    start = settle(model)[block, 0]
    model.run(time=0.2)
    material = model.export_state()["arrays"]["contacts.material"]
    assert len(material) and (material == 1).all()
    slid = model.displacement[block, 0] - start
    expected = 0.5 * G * (math.sin(math.radians(30)) - math.cos(math.radians(30))
                          * math.tan(math.radians(10))) * 0.2 ** 2
    print(f"later law on the {later}: slid {slid:.4f} m (smooth joint: {expected:.4f} m)")
    if later == "base":                      # the later law is the smooth one
        assert slid == pytest.approx(expected, rel=0.05)
    else:
        assert abs(slid) < 5e-4


def test_model_joints_must_stay_a_list_of_laws():
    """Removing an entry that blocks use, or putting something else in the list, is
    refused at the next step with the index named, instead of reading past the table."""
    model = bd.Model()
    model.add_block(UNIT, joint=bd.Coulomb(friction=20.0))
    model.joints.pop()
    with pytest.raises(bd.MaterialError, match="blocks use joint 1"):
        model.cycle(1)
    model.joints.append({"friction": 20.0})
    with pytest.raises(bd.MaterialError, match=r"model.joints\[1\] must be a bd.Coulomb"):
        model.cycle(1)
