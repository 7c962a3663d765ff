"""Contact lifecycle: which contacts of this step continue those of the last.

Runs right after the narrow phase.  A contact is keyed by its block pair and its corner,
so the shear history survives as a corner slides from one edge to the next or over a
corner.  A contact whose key changed but that sits where a contact of the same pair sat
last step (a flush corner handed from one block to the other) inherits that history too.
Unmatched old contacts are gone; unmatched new ones are new.
"""

import numpy as np
from numba import njit


def key_width(vert_start):
    """Room in a key for the local corner numbers of both blocks of a pair, twice (a
    corner's second edge in a reflex corner)."""
    most = int(np.max(np.diff(vert_start))) if len(vert_start) > 1 else 1
    return 4 * (1 << max(most - 1, 0).bit_length())


@njit(cache=True)
def contact_keys(a, b, corner, sub, vert_start, n_blocks, width):
    """int64 key per contact: (pair) * width + corner number within the pair.

    a, b, corner, sub: int64[c]; vert_start: int64[n+1]; width from key_width."""
    keys = np.empty(len(a), dtype=np.int64)
    quarter = width // 4
    for c in range(len(a)):
        lo = min(a[c], b[c])
        hi = max(a[c], b[c])
        local = corner[c] - vert_start[a[c]] + 2 * quarter * sub[c]
        if a[c] != lo:
            local += quarter
        keys[c] = (lo * n_blocks + hi) * width + local
    return keys


@njit(cache=True)
def match_contacts(old_key, old_point, new_key, new_point, width, reach):
    """Row of the old contact each new contact continues, or -1.

    old_key, new_key: int64[c_old], int64[c_new]; *_point: float64[c, 2] (m);
    reach: float64[c_new] (m) how far a contact of the same pair may have moved and
    still be the same one.  Exact keys first, then the nearest unclaimed contact of the
    same pair within reach.
    """
    order = np.argsort(old_key)
    sorted_key = old_key[order]
    source = np.full(len(new_key), -1, dtype=np.int64)
    claimed = np.zeros(len(old_key), dtype=np.bool_)
    n_old = len(old_key)
    for c in range(len(new_key)):
        k = np.searchsorted(sorted_key, new_key[c])
        if k < n_old and sorted_key[k] == new_key[c]:
            source[c] = order[k]
            claimed[order[k]] = True
    for c in range(len(new_key)):
        if source[c] >= 0:
            continue
        pair = new_key[c] - new_key[c] % width
        first = np.searchsorted(sorted_key, pair)
        last = np.searchsorted(sorted_key, pair + width)
        best = -1
        best_d2 = reach[c] * reach[c]
        for k in range(first, last):
            o = order[k]
            if claimed[o]:
                continue
            d2 = (old_point[o, 0] - new_point[c, 0]) ** 2 + (old_point[o, 1] - new_point[c, 1]) ** 2
            if d2 <= best_d2:
                best, best_d2 = o, d2
        if best >= 0:
            source[c] = best
            claimed[best] = True
    return source
