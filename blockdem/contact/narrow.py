"""Narrow phase: contacts between the rounded corners and edges of candidate pairs.

Second stage of the cycle, every step.  A block is its core polygon (corner centres)
grown by its rounding radius r, so for a corner centre c of block a the contact with
block b is the nearest point q of b's core outline:

    q inside an edge  -> corner-edge,   gap = (c - q).n_edge - ra - rb, normal = n_edge
    q at a corner     -> corner-corner, gap = |c - q| - ra - rb,        normal = (c - q)/|c - q|

which is UDEC's rounding: one formula, a unique normal that turns continuously as a
corner rolls over another corner.  A disc is a block with one core point and r = its
radius.  An edge against an edge is two corner-edge contacts, one at each end of the
shared segment, each carrying half its length.
"""

from collections import namedtuple

import numpy as np
from numba import njit, prange

from ..jit import parallel
from ..state import BlockFlag, ContactKind

_DISC = int(BlockFlag.DISC)
_CE = int(ContactKind.CORNER_EDGE)
_CC = int(ContactKind.CORNER_CORNER)
# A nearest point within this fraction of an edge's ends counts as the corner: shared
# by both sides of a pair, so a flush corner is found by exactly one of them.
END_TOLERANCE = 1e-9
# Edges within this angle of antiparallel share their overlap as contact length; the
# share fades linearly to zero at this angle, so the stiffness stays continuous.
PARALLEL_DEGREES = 10.0
_COS_PARALLEL = np.cos(np.radians(PARALLEL_DEGREES))
_NONE = (-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)       # what _touch returns for no contact

# What narrow_phase writes, reused from step to step: per candidate row pair, codes
# int64[2k] and floats float64[2k, 6]; per candidate, near int64[k] (scratch) and
# changed_at uint8[k].
NarrowRows = namedtuple("NarrowRows", ("codes", "floats", "near", "changed_at"))


def narrow_rows(k):
    """NarrowRows for k candidates (contents undefined)."""
    return NarrowRows(np.empty(2 * k, dtype=np.int64), np.zeros((2 * k, 6)),
                      np.empty(k, dtype=np.int64), np.empty(k, dtype=np.uint8))


# Helpers that take arrays are inlined by numba itself (inline='always'): a call passes
# each array with a reference count, incremented and decremented atomically.  numba
# compiles an inlined helper again at every call site, so the hot path holds one copy
# of each, and the rare paths call a compiled copy (_touch_apart, _nearest_apart).
# Helpers of scalars alone are plain calls, which LLVM inlines.


@parallel
def place_vertices(pos, angle, vert_local, core_local, vert_start, vert_world, core_world,
                   edge_local, edge_world):
    """World coordinates of polygon and core vertices (m) and the directions of their
    edges, written in place.

    pos: float64[n, 2] (m); angle: float64[n] (rad); *_local, *_world: float64[m, 2] (m);
    edge_local, edge_world: float64[m, 4] unit directions from edge_frames.
    """
    for i in prange(len(angle)):
        c = np.cos(angle[i])
        s = np.sin(angle[i])
        for v in range(vert_start[i], vert_start[i + 1]):
            x, y = vert_local[v, 0], vert_local[v, 1]
            vert_world[v, 0] = pos[i, 0] + c * x - s * y
            vert_world[v, 1] = pos[i, 1] + s * x + c * y
            x, y = core_local[v, 0], core_local[v, 1]
            core_world[v, 0] = pos[i, 0] + c * x - s * y
            core_world[v, 1] = pos[i, 1] + s * x + c * y
            for d in (0, 2):
                x, y = edge_local[v, d], edge_local[v, d + 1]
                edge_world[v, d] = c * x - s * y
                edge_world[v, d + 1] = s * x + c * y


@njit(cache=True)
def edge_frames(vert_start, vert_local, core_local):
    """Unit direction and length of the edge from every vertex to the next, of the
    polygon and of its rounded core, in the blocks' own frame (they only turn with the
    block, so the narrow phase needs no square root or division per step for them).

    Returns float64[m, 4] (polygon ux, uy, core ux, uy) and float64[m, 2] (polygon,
    core length, m); a disc's single vertex gets zeros.
    """
    m = len(vert_local)
    direction = np.zeros((m, 4))
    length = np.zeros((m, 2))
    for i in range(len(vert_start) - 1):
        sa, ea = vert_start[i], vert_start[i + 1]
        if ea - sa < 2:
            continue
        for v in range(sa, ea):
            k = _next(v, sa, ea)
            for d, xy in ((0, vert_local), (1, core_local)):
                ex = xy[k, 0] - xy[v, 0]
                ey = xy[k, 1] - xy[v, 1]
                le = np.sqrt(ex * ex + ey * ey)
                length[v, d] = le
                direction[v, 2 * d] = ex / le
                direction[v, 2 * d + 1] = ey / le
    return direction, length


@njit(cache=True, inline='always')
def _param(cx, cy, j, cw, ed, el):
    """Parameter t of the projection of c on core edge j (0 at its start, 1 at its end)."""
    return ((cx - cw[j, 0]) * ed[j, 2] + (cy - cw[j, 1]) * ed[j, 3]) / el[j, 1]


@njit(cache=True)
def _interior(t):
    return END_TOLERANCE < t < 1.0 - END_TOLERANCE


@njit(cache=True)
def _next(v, start, end):
    return v + 1 if v + 1 < end else start


@njit(cache=True)
def _prev(v, start, end):
    return v - 1 if v > start else end - 1


@njit(cache=True, inline='always')
def _side(cx, cy, j, cw, ed):
    """Signed distance of c from the line of core edge j, positive outside a CCW polygon."""
    return (cx - cw[j, 0]) * ed[j, 3] - (cy - cw[j, 1]) * ed[j, 2]


@njit(cache=True, inline='always')
def _shared_length(vw, ed, el, e, f):
    """Overlap (m) of polygon edge e (from vertex e to the next) with the antiparallel
    edge f, weighted by how nearly antiparallel they are (1 when exactly, 0 beyond
    PARALLEL_DEGREES)."""
    ux, uy = ed[f, 0], ed[f, 1]
    cos = -(ed[e, 0] * ux + ed[e, 1] * uy)
    if cos <= _COS_PARALLEL:
        return 0.0
    weight = (cos - _COS_PARALLEL) / (1.0 - _COS_PARALLEL)
    s0 = (vw[e, 0] - vw[f, 0]) * ux + (vw[e, 1] - vw[f, 1]) * uy
    s1 = s0 - el[e, 0] * cos
    overlap = min(max(s0, s1), el[f, 0]) - max(min(s0, s1), 0.0)
    return weight * max(overlap, 0.0)


@njit(cache=True, inline='always')
def _nearest(cx, cy, sb, eb, b_disc, cw, ed, el):
    """Nearest feature of a core outline (vertices sb:eb of cw, edge directions ed and
    lengths el) to the point c: (CORNER_EDGE, edge start) when it lies inside an edge,
    else (CORNER_CORNER, corner)."""
    if b_disc:
        return _CC, sb
    d2_best = np.inf
    feature = sb
    along_best = 0.0        # distance along the best edge of the foot of c
    for j in range(sb, eb):
        dx = cx - cw[j, 0]
        dy = cy - cw[j, 1]
        along = dx * ed[j, 2] + dy * ed[j, 3]
        if along <= 0.0:
            d2 = dx * dx + dy * dy
        elif along >= el[j, 1]:
            k = _next(j, sb, eb)
            d2 = (cx - cw[k, 0]) ** 2 + (cy - cw[k, 1]) ** 2
        else:
            d2 = (dx * ed[j, 3] - dy * ed[j, 2]) ** 2
        if d2 < d2_best:
            d2_best, feature, along_best = d2, j, along
    t_best = along_best / el[feature, 1]
    if _interior(t_best):
        return _CE, feature
    if t_best >= 1.0 - END_TOLERANCE:
        return _CC, _next(feature, sb, eb)
    return _CC, feature


@njit(cache=True, inline='always')
def _nearest_back(k, sa, ea, a_disc, cw, ed, el, candidates, near, g0, g1):
    """_nearest of corner k of b on a's outline (vertices sa:ea): that of the pair's own
    candidate of corner k (candidates g0:g1, nearest features in `near`) when it has
    one, else computed."""
    for q in range(g0, g1):
        if candidates[q, 2] == k:
            return near[q] % 2, near[q] // 2
    return _nearest_apart(cw[k, 0], cw[k, 1], sa, ea, a_disc, cw, ed, el)


@njit(cache=True)
def _nearest_apart(cx, cy, sb, eb, b_disc, cw, ed, el):
    """_nearest as a function of its own, for the few back-queries the pair's candidates
    do not answer: _touch, inlined twice, keeps no copy of it."""
    return _nearest(cx, cy, sb, eb, b_disc, cw, ed, el)


@njit(cache=True, inline='always')
def _crossed(i, edge, cx, cy, reach, sa, ea, sb, eb, a_disc, convex, cw, ed, el, candidates,
             near, g0, g1):
    """Whether corner i (centre c) against b's edge is the same touch as a corner of that
    edge against an edge of a at i: nearly parallel edges crossed by less than the
    rounding, where each corner projects inside the other's edge.

    Only the corner at i's own end counts.  The facing edges run opposite ways (both
    polygons counter-clockwise), so that is the end of b's edge when a's edge starts at
    i and its start when a's edge ends there; the corner at the far end, against a's
    edge from i, is the other end of a shared segment, a touch of its own.  Nearness
    alone cannot tell them apart: both ends of a short edge (a sliver's, under a large
    rounding) lie within `reach` of i, and a block stands on a shared segment only by
    the contacts at both its ends."""
    for k in (edge, _next(edge, sb, eb)):
        if not convex[k]:
            continue
        if np.sqrt((cw[k, 0] - cx) ** 2 + (cw[k, 1] - cy) ** 2) > reach:
            continue
        back_kind, back_feature = _nearest_back(k, sa, ea, a_disc, cw, ed, el, candidates, near,
                                                g0, g1)
        if back_kind != _CE:
            continue
        if k == edge and _next(back_feature, sa, ea) == i:
            return True
        if k != edge and back_feature == i:
            return True
    return False


@njit(cache=True, inline='always')
def _separation(cx, cy, radii, kind, feature, sb, eb, b_disc, convex, cw, ed):
    """(gap, nx, ny) of corner centre c against `feature` of the core outline sb:eb:
    gap = distance to the feature - radii, signed (negative when overlapping)."""
    if kind == _CE:
        nx, ny = ed[feature, 3], -ed[feature, 2]
        return (cx - cw[feature, 0]) * nx + (cy - cw[feature, 1]) * ny - radii, nx, ny
    dx = cx - cw[feature, 0]
    dy = cy - cw[feature, 1]
    d = np.sqrt(dx * dx + dy * dy)
    # c inside the core: only possible at a reflex corner, since the boundary point
    # nearest to a point inside a convex corner's wedge lies on one of its edges
    inside = False
    if not (b_disc or convex[feature]):
        inside = min(_side(cx, cy, _prev(feature, sb, eb), cw, ed),
                     _side(cx, cy, feature, cw, ed)) < 0.0
    if d > 1e-300:
        nx, ny = dx / d, dy / d
    else:
        nx, ny = 1.0, 0.0
    if inside:
        nx, ny, d = -nx, -ny, -d
    return d - radii, nx, ny


@njit(cache=True, inline='always')
def _touch(ia, ib, i, kind, feature, vert_start, cw, vert_world, ed, el, convex,
           corner_length, radius, flags, tol, candidates, near, g0, g1):
    """The contact of corner i of ia against `feature` of ib if it is within `tol` and
    this side reports it: (code 2 x feature + kind, normal x, y, point x, y, gap,
    length), code -1 if none.  The pair's candidates g0:g1 and their nearest features
    `near` answer the questions asked of b's corners."""
    sa, ea = vert_start[ia], vert_start[ia + 1]
    sb, eb = vert_start[ib], vert_start[ib + 1]
    a_disc = (flags[ia] & _DISC) != 0
    b_disc = (flags[ib] & _DISC) != 0
    ra, rb = radius[ia], radius[ib]
    cx, cy = cw[i, 0], cw[i, 1]
    gap, nx, ny = _separation(cx, cy, ra + rb, kind, feature, sb, eb, b_disc, convex, cw, ed)
    if gap > tol:
        return _NONE
    if kind == _CE and ia > ib and _crossed(i, feature, cx, cy, ra + rb + tol, sa, ea, sb, eb,
                                            a_disc, convex, cw, ed, el, candidates, near, g0,
                                            g1):
        return _NONE                           # the same touch, reported by the lower id
    if kind == _CC and convex[feature]:
        # b's corner sees this touch too: ask it the very same question, so that the
        # two sides agree (round-off cannot make both skip it or both keep it)
        back_kind, back_feature = _nearest_back(feature, sa, ea, a_disc, cw, ed, el, candidates,
                                                near, g0, g1)
        if back_kind == _CE:
            return _NONE                       # b reports it, corner against a's edge
        if back_feature == i and ia > ib:
            return _NONE                       # mutual corner-corner: the lower id keeps it
    # contact length: half the overlap of each edge at this corner (ip into it, i out of
    # it) with b's edge; at a corner-corner touch, the larger with b's two edges there
    length = 0.0
    if not (a_disc or b_disc):
        ip = _prev(i, sa, ea)
        vw = vert_world
        kp = _prev(feature, sb, eb)
        share_ip = 0.0
        for e in (ip, i):
            share = _shared_length(vw, ed, el, e, feature)
            if kind == _CC:
                share = max(_shared_length(vw, ed, el, e, kp), share)
            if e == ip:
                share_ip = share
        length = 0.5 * (share_ip + share)
        if kind == _CE:
            # the edge beyond a reflex corner of b that the corner also touches, without
            # a contact of its own (its foot lies past that edge's end), lends its share
            # too: else a corner nested in a nearly flat reflex corner (both faces of a
            # joint with a vertex at the same place) carries one edge's share or the
            # other's as the nearer edge flips, and its force jumps with no work done
            kn = _next(feature, sb, eb)
            for edge in (kp, kn):
                reflex = feature if edge != kn else edge
                if (convex[reflex] or _interior(_param(cx, cy, edge, cw, ed, el))
                        or _side(cx, cy, edge, cw, ed) - ra - rb > tol):
                    continue
                lent = 0.0
                for e in (ip, i):
                    lent += _shared_length(vw, ed, el, e, edge)
                length += 0.5 * lent
        length = max(length, corner_length[i])
    elif a_disc:
        length = corner_length[i]
    else:
        length = min(corner_length[i], corner_length[sb])
    # the point lies midway across the gap, at the corner's sharp vertex along the
    # surface: the two ends of a shared edge then sit at the edge's true ends, so a
    # uniform traction gives no spurious moment whatever the rounding of each block
    px = cx - nx * (ra + 0.5 * gap)
    py = cy - ny * (ra + 0.5 * gap)
    along = (vert_world[i, 0] - px) * -ny + (vert_world[i, 1] - py) * nx
    return 2 * feature + kind, nx, ny, px - ny * along, py + nx * along, gap, length


@njit(cache=True)
def _touch_apart(ia, ib, i, kind, feature, vert_start, cw, vert_world, ed, el, convex,
                 corner_length, radius, flags, tol, candidates, near, g0, g1):
    """_touch as a function of its own, for the rare second contact of a corner nested in
    a reflex corner: narrow_phase inlines _touch once, for the first."""
    return _touch(ia, ib, i, kind, feature, vert_start, cw, vert_world, ed, el, convex,
                  corner_length, radius, flags, tol, candidates, near, g0, g1)


@njit(cache=True)
def corner_candidates(pairs, geometry, blocks, bbox, reach):
    """Corners that may touch the other block of their pair before the next broad phase:
    every convex corner within `reach` (m) of the other block's outline.

    pairs: int64[p, 2]; geometry: state.BlockGeometry (edges from edge_frames and
    place_vertices); blocks: state.BlockArrays (radius, flags); bbox: float64[n, 4] (m)
    grown boxes.  Returns (candidates int64[k, 3]: a, b, corner; groups int64[k, 2]:
    the range of candidates of the same pair), grouped by pair.
    """
    vert_start = geometry.vert_start
    convex = geometry.convex
    core_world = geometry.core_world
    edge_world = geometry.edge_world
    edge_length = geometry.edge_length
    radius = blocks.radius
    flags = blocks.flags
    cw, ed, el = core_world, edge_world, edge_length
    out = np.empty((0, 3), dtype=np.int64)
    pair_of = np.empty(0, dtype=np.int64)
    count = 0
    for sweep in range(2):
        if sweep == 1:
            out = np.empty((count, 3), dtype=np.int64)
            pair_of = np.empty(count, dtype=np.int64)
            count = 0
        for p in range(len(pairs)):
            for ia, ib in ((pairs[p, 0], pairs[p, 1]), (pairs[p, 1], pairs[p, 0])):
                sa, ea = vert_start[ia], vert_start[ia + 1]
                sb, eb = vert_start[ib], vert_start[ib + 1]
                b_disc = (flags[ib] & _DISC) != 0
                slack = radius[ia] + reach
                for i in range(sa, ea):
                    if not convex[i]:
                        continue
                    cx, cy = cw[i, 0], cw[i, 1]
                    if (cx + slack < bbox[ib, 0] or cx - slack > bbox[ib, 2]
                            or cy + slack < bbox[ib, 1] or cy - slack > bbox[ib, 3]):
                        continue
                    kind, feature = _nearest(cx, cy, sb, eb, b_disc, cw, ed, el)
                    gap, nx, ny = _separation(cx, cy, radius[ia] + radius[ib], kind, feature,
                                              sb, eb, b_disc, convex, cw, ed)
                    if gap <= reach:
                        if sweep == 1:
                            out[count, 0] = ia
                            out[count, 1] = ib
                            out[count, 2] = i
                            pair_of[count] = p
                        count += 1
    groups = np.empty((count, 2), dtype=np.int64)
    start = 0
    for k in range(1, count + 1):
        if k == count or pair_of[k] != pair_of[start]:
            groups[start:k, 0] = start
            groups[start:k, 1] = k
            start = k
    return out, groups


@njit(cache=True, inline='always')
def _put(touch, c, normal, point, gap, length):
    """The geometry of a touch into contact row c (none when c < 0)."""
    if c >= 0:
        normal[c, 0], normal[c, 1] = touch[1], touch[2]
        point[c, 0], point[c, 1] = touch[3], touch[4]
        gap[c], length[c] = touch[5], touch[6]


@njit(cache=True, inline='always')
def _put_row(touch, r, out_f):
    """The geometry of a touch into row r of narrow_phase's output."""
    out_f[r, 0], out_f[r, 1], out_f[r, 2] = touch[1], touch[2], touch[3]
    out_f[r, 3], out_f[r, 4], out_f[r, 5] = touch[4], touch[5], touch[6]


@parallel
def narrow_phase(candidates, groups, geometry, blocks, tol, out, sleep_steps, everything,
                 row_of, contacts):
    """This step's contacts of the candidate corners: gap below `tol` (m), written into
    out.codes int64[2k] (2 x feature + kind, the feature a vertex row of b) and
    out.floats float64[2k, 6] (normal x, y, point x, y, gap, length), reused from step
    to step.  The blocks and the corner are the candidate's, the sub-contact the row's
    parity.

    candidates: int64[k, 3] (a, b, corner), groups: int64[k, 2] from corner_candidates;
    geometry: state.BlockGeometry where the blocks are now; blocks: state.BlockArrays
    (radius, flags, quiet); out: NarrowRows, whose near (int64[k]) is room for each
    candidate's nearest feature (2 x feature + kind).  Candidate k writes rows 2k (its
    contact) and 2k + 1 (a second edge of a reflex corner of b); a row without a
    contact has code -1.

    Unless `everything`, a candidate whose two blocks did not move in the last step
    (quiet >= sleep_steps > 0: asleep, or fixed and still) keeps its rows of the last
    step: neither block moved, so neither did its contact.

    Returns the number of candidates whose codes changed since the last step (which
    contacts there are, on which features), and marks them in out.changed_at
    (uint8[k]): 0 means the contacts are the same rows as last step's (meaningless when
    `everything`, the rows being new).  Unless `everything`, the other candidates'
    contacts take their new geometry in their own rows of `contacts`
    (state.ContactArrays: normal, point, gap, length), found by row_of
    (persist.slot_rows), and out.floats is written only for the changed candidates
    (persist.put_geometry brings the rest up to date).
    """
    vert_start = geometry.vert_start
    vert_world = geometry.vert_world
    core_world = geometry.core_world
    convex = geometry.convex
    corner_length = geometry.corner_length
    edge_world = geometry.edge_world
    edge_length = geometry.edge_length
    radius = blocks.radius
    flags = blocks.flags
    quiet = blocks.quiet
    out_code = out.codes
    out_f = out.floats
    near = out.near
    changed_at = out.changed_at
    normal = contacts.normal
    point = contacts.point
    gap = contacts.gap
    length = contacts.length
    n = len(candidates)
    cw, ed, el = core_world, edge_world, edge_length
    skip_still = sleep_steps > 0 and not everything
    changed = 0
    # a pair at a time (at its first candidate), so that the question the back-query
    # asks of b's corner is answered from that corner's own candidate
    for g0 in prange(n):
        if groups[g0, 0] != g0:
            continue
        g1 = groups[g0, 1]
        ia, ib = candidates[g0, 0], candidates[g0, 1]
        if skip_still and quiet[ia] >= sleep_steps and quiet[ib] >= sleep_steps:
            for k in range(g0, g1):
                changed_at[k] = 0
            continue
        for k in range(g0, g1):
            ia, ib, i = candidates[k, 0], candidates[k, 1], candidates[k, 2]
            kind, feature = _nearest(cw[i, 0], cw[i, 1], vert_start[ib], vert_start[ib + 1],
                                     (flags[ib] & _DISC) != 0, cw, ed, el)
            near[k] = 2 * feature + kind
        for k in range(g0, g1):
            ia, ib, i = candidates[k, 0], candidates[k, 1], candidates[k, 2]
            sb, eb = vert_start[ib], vert_start[ib + 1]
            cx, cy = cw[i, 0], cw[i, 1]
            kind, feature = near[k] % 2, near[k] // 2
            first = _touch(ia, ib, i, kind, feature, vert_start, cw, vert_world, ed, el, convex,
                           corner_length, radius, flags, tol, candidates, near, g0, g1)
            # a corner nested in a reflex corner of b also touches that corner's other edge
            second = _NONE
            if kind == _CE:
                for edge in (_prev(feature, sb, eb), _next(feature, sb, eb)):
                    reflex = feature if edge != _next(feature, sb, eb) else edge
                    if convex[reflex] or edge == feature:
                        continue
                    if _interior(_param(cx, cy, edge, cw, ed, el)):
                        touch = _touch_apart(ia, ib, i, _CE, edge, vert_start, cw, vert_world, ed,
                                             el, convex, corner_length, radius, flags, tol,
                                             candidates, near, g0, g1)
                        if touch[0] >= 0:
                            second = touch
            same = first[0] == out_code[2 * k] and second[0] == out_code[2 * k + 1]
            changed_at[k] = not same
            changed += not same
            # unchanged contacts take their new geometry in their own rows; the rows of
            # narrow_phase's output are written only for the others
            for r, touch in ((2 * k, first), (2 * k + 1, second)):
                if same and not everything:
                    _put(touch, row_of[r], normal, point, gap, length)
                else:
                    out_code[r] = touch[0]
                    _put_row(touch, r, out_f)
    return changed
