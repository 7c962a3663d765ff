"""Contact histories follow their edge: a corner nested in a reflex corner has two
contacts, and when the nearer edge changes (the two rows swap) each keeps its own
history.  Before this was so, the medium tunnel's initial solve never converged (ratio
stuck at 4e-2 after 30,000 steps): the in situ preload of one edge's contact jumped to
the other edge every few steps."""

import numpy as np

from blockdem.contact.persist import carry_slots, contact_keys, key_width, match_contacts


def test_carry_slots_follows_the_feature_when_sub_rows_swap():
    # candidate 0 (slots 0, 1): corner nested in a reflex corner, edges 10 and 11 swap
    old_slot = np.array([0, 1, 2])
    old_feature = np.array([10, 11, 20])
    points = np.zeros((3, 2))
    new_slot = np.array([0, 1, 2])
    new_feature = np.array([11, 10, 21])      # swapped; candidate 1 slid to the next edge
    groups = np.array([[0, 2], [0, 2]])
    source = carry_slots(old_slot, old_feature, points, new_slot, new_feature, points, groups,
                         np.full(3, 1e-3), 4)
    assert source.tolist() == [1, 0, 2]


def test_match_contacts_follows_the_feature_when_sub_keys_swap():
    vert_start = np.array([0, 4, 10])
    width = key_width(vert_start)
    a = np.array([0, 0]); b = np.array([1, 1]); corner = np.array([2, 2]); sub = np.array([0, 1])
    keys = contact_keys(a, b, corner, sub, vert_start, 2, width)
    points = np.zeros((2, 2))
    source = match_contacts(keys, np.array([6, 7]), points, keys, np.array([7, 6]), points,
                            width, np.full(2, 1e-3))
    assert source.tolist() == [1, 0]
    # an unchanged corner keeps its own row
    same = match_contacts(keys, np.array([6, 7]), points, keys, np.array([6, 7]), points,
                          width, np.full(2, 1e-3))
    assert same.tolist() == [0, 1]


def test_contacts_kept_as_they_are_match_a_full_relisting(monkeypatch):
    """When no candidate's contacts changed, the narrow phase keeps last step's rows and
    refreshes only their geometry: bit for bit what compacting and matching them anew
    gives, over a run where blocks slide, open and close."""
    import blockdem as bd
    from blockdem.model import Model

    def run(reuse):
        monkeypatch.setattr(Model, "REUSE_CONTACTS", reuse)
        model = bd.Model(gravity=(2.0, -9.81), joint=bd.Coulomb(kn=1e9, ks=1e8, friction=25.0))
        model.add_block([(-1, -1), (6, -1), (6, 0), (-1, 0)], fixed=True)
        model.add_blocks(bd.cut(bd.box(0, 0, 4, 3), [bd.JointSet(dip=30, spacing=1.0),
                                                     bd.JointSet(dip=120, spacing=1.3)]))
        model.add_disc((2.0, 3.5), 0.4)
        model.cycle(600)
        return model

    fast, slow = run(True), run(False)
    for name in fast._blocks.names():
        assert np.array_equal(getattr(fast._blocks, name), getattr(slow._blocks, name)), name
    for name in fast._contacts.names():
        assert np.array_equal(getattr(fast._contacts, name), getattr(slow._contacts, name)), name
    assert (fast.contacts.state & int(bd.ContactState.SLIPPED)).any()     # it did slide
