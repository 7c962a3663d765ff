"""The verdict of a static solve: which blocks fall or slide away, and whether the rest
has stopped moving.

Model.solve shows a Watch the blocks every CHECK_EVERY steps (a check window) and asks
it, once the ratio is below the target, whether every other block is at rest; the
Watch works over plain block arrays and keeps what it learns for one solve only.
SolveResult (results.py) reports what it found.
"""

from collections import namedtuple

import numpy as np
import shapely

# Steps of a check window.
CHECK_EVERY = 100
# Windows in a row in which a block moved more than in the one before: it runs away;
# fewer for one that has no loaded contact at the checks (a bounce lasts one window).
RUNAWAY_CHECKS = 5
LOOSE_CHECKS = 2
# A held block (one with a loaded contact) that runs away falls or slides away once it
# has moved this fraction of its own size (the square root of its area) from where it
# was held: blocks that only sway with a neighbour that leaves move less, and come back.
HELD_SIZES = 0.1
# A block not held yet in the solve (placed in the air) falls once it runs away with a
# clear path for this multiple of its own size, or once it has moved that far: one that
# drops onto a support nearer than that lands first, and is held from then on.
AWAY_SIZES = 1.0
# Poses along that path at which the block is placed to look for what it would meet.
PATH_POSES = 8
# What a block sliding on a support may press into it along that path, as a fraction
# of the path's length (a slant of 3 degrees), up to half the two blocks' roundings.
PATH_SLANT = 0.05
# Default of solve's `rest`: the most a block may move over a check window for the
# solve to call it at rest, as a fraction of the median block size.
REST_FRACTION = 1e-5

# The blocks' rounded cores (Blocks' CSR vertex arrays): vert_start int64[n + 1],
# core_local and core_world float64[m, 2] (m), radius float64[n] (m) their rounding,
# live bool[n] the blocks not removed.
Cores = namedtuple("Cores", ("vert_start", "core_local", "core_world", "radius", "live"))


class Watch:
    """What the free blocks of one solve do, check window by check window.

    pos: float64[n, 2] (m), angle: float64[n] (rad), load: float64[n] (N, the contact
    force on each block: 0 when nothing holds it): the blocks where the solve starts;
    reach: float64[n] (m), the farthest point of each block from its centroid; size:
    float64[n] (m), each block's own size; rest: m, the most a block at rest moves over
    a window.  A block's motion over a window is the most any point of it moved: its
    centroid's displacement plus reach x rotation.

    After each check: `away` (bool[n]) marks the blocks found falling or sliding away in
    this solve, `sliding` and `toppling` those of them that touched something when
    found, moving mostly by translation or by rotation (the others fall), `out` those
    that have not come to rest since (left out of the ratio), and `moving` the blocks
    not at rest over the window.
    """

    def __init__(self, pos, angle, load, reach, size, rest):
        n = len(pos)
        self.start = pos.copy()
        self.held = load > 0.0                  # held by a loaded contact, at a check
        self.anchor = pos.copy()                # where each block was first held
        self.last, self.last_angle = pos.copy(), angle.copy()
        self.reach, self.size, self.rest = reach, size, float(rest)
        self.window = np.zeros(n)               # motion over the last whole window (m)
        self.rises = np.zeros(n, dtype=np.int64)  # windows in a row of growing motion
        self.loose = np.zeros(n, dtype=bool)    # no loaded contact at the last check
        self.away = np.zeros(n, dtype=bool)
        self.sliding = np.zeros(n, dtype=bool)
        self.toppling = np.zeros(n, dtype=bool)
        self.out = np.zeros(n, dtype=bool)
        self.moving = np.zeros(n, dtype=bool)
        self.checked = 0                        # step of the last check
        self.failed = -1                        # window in which at_rest last said no

    def motion(self, pos, angle):
        """float64[n] (m): the most any point of each block moved since the last check."""
        return np.hypot(*(pos - self.last).T) + self.reach * np.abs(angle - self.last_angle)

    def travel(self, pos):
        """float64[n] (m): how far each centroid moved since the solve started."""
        return np.hypot(*(pos - self.start).T)

    def check(self, step, pos, angle, load, free, cores):
        """Close the window ending at `step`; returns (found, settled): bool[n], the
        blocks found falling or sliding away now, and those left out that have come to
        rest (they rejoin the ratio).  load: float64[n] (N), the contact force on each
        block (0: nothing holds it); free: bool[n], live blocks that are not fixed;
        cores: Cores, for the paths ahead.

        A block runs away when its motion grows at RUNAWAY_CHECKS windows in a row,
        or at LOOSE_CHECKS with no loaded contact at this check and the last one.  A
        held one is found falling (or sliding away, when it touches something) once it
        has also moved HELD_SIZES of its own size from where it was held.  One not held
        yet (placed in the air) is followed until it lands: it is found once it has
        moved AWAY_SIZES of its size, or, while nothing touches it, once nothing lies
        within that distance along the path its last window's motion carries on
        (clear_ahead)."""
        w = self.motion(pos, angle)
        shift, turn = pos - self.last, angle - self.last_angle
        self.moving = free & (w >= self.rest)
        loose = load == 0.0
        landed = free & ~loose & ~self.held
        self.held |= landed
        self.anchor[landed] = pos[landed]
        growing = self.moving & (w > self.window)
        self.rises = np.where(growing, self.rises + 1, 0)
        running = growing & ((self.rises >= RUNAWAY_CHECKS)
                             | ((self.rises >= LOOSE_CHECKS) & loose & self.loose))
        running &= ~self.out
        found = running & self.held & (np.hypot(*(pos - self.anchor).T)
                                       > HELD_SIZES * self.size)
        placed = running & ~self.held
        ahead = AWAY_SIZES * self.size
        found |= placed & (self.travel(pos) > ahead)
        near = np.flatnonzero(placed & ~found & loose & self.loose)
        if near.size:
            found[near] = clear_ahead(near, pos, angle, shift, turn, ahead, cores)
        turning = self.reach * np.abs(turn) > np.hypot(*shift.T)
        self.sliding |= found & ~loose & ~turning
        self.toppling |= found & ~loose & turning
        self.away |= found
        settled = self.out & free & ~self.moving & ~loose
        self.out = (self.out | found) & ~settled
        self.window, self.loose, self.checked = w, loose, step
        self.last[:], self.last_angle[:] = pos, angle
        return found, settled

    def at_rest(self, step, pos, angle, counted):
        """Whether every block of `counted` (bool[n]) moved less than `rest` over the
        window: the part of it since the last check, scaled to a whole window.  A no is
        kept until the next check (so that a slow block costs one look a window)."""
        if step // CHECK_EVERY == self.failed:
            return False
        scale = CHECK_EVERY / max(step - self.checked, 1)
        still = not np.any(self.motion(pos, angle)[counted] * scale >= self.rest)
        if not still:
            self.failed = step // CHECK_EVERY
        return still


def clear_ahead(ids, pos, angle, shift, turn, distance, cores):
    """bool[k]: for each block of ids (int64[k]), whether the motion of its last window
    (shift float64[n, 2] m, turn float64[n] rad), carried on until its centroid has
    moved distance[i] (m), keeps its rounded core clear of every other live block's:
    farther than the sum of the two roundings less PATH_SLANT x distance[i], and than
    half that sum.  A support it slides on stays at the sum of the roundings; a block
    in the way would be reached (two discs are all rounding: their cores are points).

    The path is PATH_POSES + 1 poses of each block; the hulls of each pose with the
    next, of the core's vertices, are the ground it sweeps.  All blocks at once, in
    shapely's vectorised calls."""
    start, local, world, radius, live = cores
    k = len(ids)
    vertex, owner = _vertex_rows(start, ids)
    # windows until the centroid has moved `distance`, the turn carried on alongside up
    # to half a turn (a block spinning in place sweeps its whole surroundings anyway)
    windows = distance[ids] / np.maximum(np.hypot(*shift[ids].T), 1e-300)
    windows = np.minimum(windows, np.pi / np.maximum(np.abs(turn[ids]), 1e-300))
    t = (np.linspace(0.0, 1.0, PATH_POSES + 1) * windows[:, None])[owner]   # [m, poses]
    turned = angle[ids][owner, None] + t * turn[ids][owner, None]
    c, s = np.cos(turned), np.sin(turned)
    x = (pos[ids][owner, 0, None] + t * shift[ids][owner, 0, None]
         + c * local[vertex, 0, None] - s * local[vertex, 1, None])
    y = (pos[ids][owner, 1, None] + t * shift[ids][owner, 1, None]
         + s * local[vertex, 0, None] + c * local[vertex, 1, None])
    # hull h = j * PATH_POSES + p: the vertices of candidate j at poses p and p + 1
    hull_of = (owner[:, None] * PATH_POSES + np.arange(PATH_POSES)).ravel()
    points = np.concatenate([np.stack([x[:, :-1], y[:, :-1]], axis=-1).reshape(-1, 2),
                             np.stack([x[:, 1:], y[:, 1:]], axis=-1).reshape(-1, 2)])
    order = np.argsort(np.tile(hull_of, 2), kind="stable")
    hulls = shapely.convex_hull(shapely.multipoints(points[order],
                                                    indices=np.tile(hull_of, 2)[order]))
    # the cores of the live blocks within reach of any hull
    low = np.minimum.reduceat(world, start[:-1])
    high = np.maximum.reduceat(world, start[:-1])
    margin = radius[ids].max() + radius.max()
    reach_lo = np.stack([x.min(), y.min()]) - margin
    reach_hi = np.stack([x.max(), y.max()]) + margin
    near = np.flatnonzero(live & (low < reach_hi).all(axis=1) & (high > reach_lo).all(axis=1))
    corners = start[near + 1] - start[near]
    discs, polygons = near[corners < 3], near[corners >= 3]
    rows, ring = _vertex_rows(start, polygons)
    obstacles = np.concatenate([shapely.linearrings(world[rows], indices=ring),
                                shapely.points(world[start[discs]])])
    block = np.concatenate([polygons, discs])
    hull, other = shapely.STRtree(obstacles).query(hulls, predicate="dwithin",
                                                   distance=margin)
    mover = ids[hull // PATH_POSES]
    keep = block[other] != mover
    hull, other, mover = hull[keep], other[keep], mover[keep]
    touch = radius[mover] + radius[block[other]]
    near_by = np.maximum(touch - PATH_SLANT * distance[mover], 0.5 * touch)
    hit = shapely.distance(hulls[hull], obstacles[other]) < near_by
    clear = np.ones(k, dtype=bool)
    clear[hull[hit] // PATH_POSES] = False
    return clear


def _vertex_rows(start, ids):
    """(rows, owner): int64[m], the vertex rows of blocks ids in the CSR arrays of
    `start` (int64[n + 1]), block after block, and the place in ids of each one's block."""
    counts = start[ids + 1] - start[ids]
    owner = np.repeat(np.arange(len(ids)), counts)
    rows = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return rows + np.repeat(start[ids], counts), owner
