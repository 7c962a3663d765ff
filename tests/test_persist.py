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
