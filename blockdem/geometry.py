"""Polygon geometry of one block: validation, orientation, exact mass properties and the
rounded-corner core.

The functions on one polygon are plain NumPy; `polygon_properties` is the same
arithmetic compiled over many polygons in CSR form, for adding thousands of blocks at
once.  All of it runs when blocks are built, never inside a time step.  Imports nothing
of blockdem but its errors.
"""

import math

import numpy as np
import shapely
from numba import njit

from .errors import GeometryError

# Largest and smallest extent (m) of a block: beyond them its area and polar moment of
# inertia (extent^2 and extent^4, times density) leave the range of float64.
MAX_EXTENT = 1e30
MIN_EXTENT = 1e-30
# Distance (fraction of the coordinates' size) within which two vertices coincide or a
# vertex lies on its neighbours' chord: a few ulps, what float64 cannot tell apart.
ROUND_OFF = 1e-15


def as_polygon(vertices, name="polygon"):
    """Validated copy of `vertices` as float64[n, 2], counter-clockwise, no repeated or
    collinear points.

    Clockwise input is accepted and reordered.  Raises GeometryError naming the culprit
    for non-finite coordinates, fewer than three distinct vertices, zero area or a
    self-intersecting outline.
    """
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as e:
        raise GeometryError(f"{name}: vertices must be an (n, 2) array of numbers ({e})") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise GeometryError(f"{name}: vertices must have shape (n, 2), got {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise GeometryError(f"{name}: vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    if len(v) > 1 and np.array_equal(v[0], v[-1]):
        v = v[:-1]  # a closed ring repeats its first vertex
    # tolerances below are relative to the polygon's own size, so work about its corner:
    # mine coordinates (x ~ 5e5 m) must not make a 1 m block look degenerate
    origin = v.min(axis=0) if len(v) else np.zeros(2)
    with np.errstate(over="ignore"):
        extent = float(np.ptp(v, axis=0).max()) if len(v) else 0.0
    if not extent <= MAX_EXTENT:
        # beyond it the area and inertia (extent^2, extent^4) overflow float64
        far = int(np.argmax(np.abs(v - origin).max(axis=1)))
        raise GeometryError(f"{name}: extent {extent:g} m (vertex {far} at {v[far].tolist()}) "
                            f"is too large; allowed: at most {MAX_EXTENT:g} m")
    kept = _drop_degenerate(v - origin)
    given, v = v[kept], v[kept] - origin
    if len(v) < 3:
        raise GeometryError(f"{name}: zero area (needs at least 3 distinct, non-collinear "
                            f"vertices)")
    if extent < MIN_EXTENT:
        raise GeometryError(f"{name}: extent {extent:g} m is too small (its inertia underflows); "
                            f"allowed: at least {MIN_EXTENT:g} m")
    # GEOS validity is the fast test; the pairwise scan only runs to name the edges
    if not shapely.is_valid(shapely.Polygon(v)):
        crossing = _first_self_intersection(v)
        if crossing is not None:
            i, j = crossing
            raise GeometryError(f"{name}: self-intersecting, edge {i} crosses edge {j}")
        # GEOS sees what the scan's tolerances miss: never pass an invalid outline on
        reason = shapely.is_valid_reason(shapely.Polygon(v + origin))
        raise GeometryError(f"{name}: not a simple polygon ({reason})")
    area = signed_area(v)
    scale = np.ptp(v, axis=0).max()
    if abs(area) <= 1e-12 * scale * scale:
        raise GeometryError(f"{name}: zero area")
    # the vertices as given, not shifted and back: a vertex two blocks share (cut's
    # output) must stay the same number in both, bit for bit
    return given[::-1].copy() if area < 0 else given.copy()


def _drop_degenerate(v):
    """Indices of the vertices of `v` to keep: repeated vertices and vertices on a
    straight line between neighbours go, both to round-off: within ROUND_OFF of the
    polygon's extent (`v` is taken about its own corner).  A vertex merely near a
    straight line is a real, if flat, corner: dropping it would leave a sliver of gap or
    overlap against a neighbour that has a corner there (a joint ending on this block's
    edge), which next to a thin block is no small part of it."""
    index = np.arange(len(v))
    keep = True
    while keep and len(v) >= 3:
        tiny = ROUND_OFF * max(float(np.abs(v).max()), 1e-300)
        prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
        e1, e2 = v - prev, nxt - v
        cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        chord = np.linalg.norm(nxt - prev, axis=1)
        dup = np.linalg.norm(e1, axis=1) <= tiny
        straight = (np.abs(cross) <= tiny * chord) & (np.einsum("ij,ij->i", e1, e2) > 0)
        drop = dup | straight
        keep = drop.any()
        if keep:
            v, index = (v[~drop], index[~drop]) if not drop.all() else (v[:0], index[:0])
    return index


def _first_self_intersection(v):
    """(i, j) of the first pair of non-adjacent edges that touch, else None."""
    n = len(v)
    a, b = v, np.roll(v, -1, axis=0)
    for i in range(n):
        j = np.arange(i + 2, n)
        if i == 0:
            j = j[j != n - 1]
        if j.size == 0:
            continue
        if _segments_touch(a[i], b[i], a[j], b[j]).any():
            return i, int(j[_segments_touch(a[i], b[i], a[j], b[j])][0])
    return None


def _segments_touch(p, q, r, s):
    """Whether segment pq touches each of the segments r[k]s[k] (closed segments)."""
    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
            c[..., 0] - a[..., 0])

    d1, d2 = orient(r, s, p), orient(r, s, q)
    d3, d4 = orient(p, q, r), orient(p, q, s)
    proper = (d1 * d2 < 0) & (d3 * d4 < 0)
    eps = 1e-14 * max(np.ptp(np.vstack([p, q])), 1.0) ** 2

    def on_segment(a, b, c, d):
        inside = (np.minimum(a[..., 0], b[..., 0]) - 1e-12 <= c[..., 0]) & (
            c[..., 0] <= np.maximum(a[..., 0], b[..., 0]) + 1e-12) & (
            np.minimum(a[..., 1], b[..., 1]) - 1e-12 <= c[..., 1]) & (
            c[..., 1] <= np.maximum(a[..., 1], b[..., 1]) + 1e-12)
        return (np.abs(d) <= eps) & inside

    touch = on_segment(r, s, p, d1) | on_segment(r, s, q, d2) | on_segment(p, q, r, d3) | on_segment(
        p, q, s, d4)
    return proper | touch


def signed_area(v):
    """Signed area of a polygon (m^2); positive when counter-clockwise."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def mass_properties(v, density):
    """Mass (kg), centroid (m) and polar moment of inertia about the centroid (kg m^2)
    of a uniform polygon of `density` (kg/m^2 per metre of thickness), exact for any simple
    polygon, convex or not, in either orientation (sum over the triangles fanned from its
    first vertex, so that far-from-origin coordinates keep their digits).  Raises
    GeometryError for a polygon of zero area."""
    v = np.asarray(v, dtype=float)
    shift = v[0]
    area = signed_area(v - shift)
    if not (math.isfinite(area) and area != 0.0):
        raise GeometryError(f"mass_properties: the polygon's area is {area!r} m^2; "
                            f"validate it with as_polygon first")
    m, c, i = _mass_properties(v - shift, density)
    if area < 0:  # clockwise: the same polygon, its signed sums all change sign
        m, i = -m, -i
    return m, c + shift, i


def _mass_properties(v, density):
    x0, y0 = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    cross = x0 * y1 - x1 * y0
    area = 0.5 * cross.sum()
    cx = ((x0 + x1) * cross).sum() / (6.0 * area)
    cy = ((y0 + y1) * cross).sum() / (6.0 * area)
    # second moments about the origin, then shifted to the centroid (parallel axes)
    ixx = ((y0 * y0 + y0 * y1 + y1 * y1) * cross).sum() / 12.0
    iyy = ((x0 * x0 + x0 * x1 + x1 * x1) * cross).sum() / 12.0
    polar = ixx + iyy - area * (cx * cx + cy * cy)
    return density * area, np.array([cx, cy]), density * polar


def rounded_core(v, radius):
    """Corner centres of `v` rounded by `radius`: each vertex moved inward along its
    bisector so that it lies `radius` from both adjacent edges (UDEC's rounding).

    The block is then the core polygon grown by a disc of `radius` (a Minkowski sum), so
    a corner against an edge and a corner against a corner both have
    gap = distance(core A, core B) - rA - rB, continuous as blocks roll over corners.
    Reflex corners come out sharp, as they should.  Raises GeometryError when `radius`
    is too large for the shortest edge.
    """
    prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
    t_in = (v - prev) / np.linalg.norm(v - prev, axis=1)[:, None]
    t_out = (nxt - v) / np.linalg.norm(nxt - v, axis=1)[:, None]
    # the core corner x solves x.n_in = x.n_out = radius (n: inward unit normals of a
    # counter-clockwise polygon), which is x = r (n_in + n_out) / (1 + n_in.n_out) =
    # r (t_out - t_in) / (t_in x t_out).  The first loses its digits at a needle corner
    # (n_in.n_out near -1: the sliver between near-parallel joints), the second at a
    # nearly straight one, so each corner takes the form that is exact for it
    n_in = np.column_stack([-t_in[:, 1], t_in[:, 0]])
    n_out = np.column_stack([-t_out[:, 1], t_out[:, 0]])
    s = n_in + n_out
    with np.errstate(divide="ignore", invalid="ignore"):
        wide = 2.0 * s / np.einsum("ij,ij->i", s, s)[:, None]   # (1 + n1.n2) = |s|^2 / 2
        sharp = (t_out - t_in) / _cross(t_in, t_out)[:, None]
    core = v + radius * np.where((np.einsum("ij,ij->i", t_in, t_out) >= 0)[:, None], wide, sharp)
    limit = max_rounding(v) / 0.4
    if radius >= limit:
        lengths = np.linalg.norm(nxt - v, axis=1)
        raise GeometryError(f"rounding radius {radius:g} m is too large for an edge of "
                            f"{lengths.min():g} m (limit {limit:g} m); choose a smaller rounding")
    return core


def convex_corners(v):
    """bool[n]: which vertices of a counter-clockwise polygon are convex."""
    prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
    return _cross(v - prev, nxt - v) > 0


def max_rounding(v):
    """Largest rounding radius (m) the polygon's shortest edges allow, with a margin."""
    prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
    e_in, e_out = v - prev, nxt - v
    ni = e_in / np.linalg.norm(e_in, axis=1)[:, None]
    no = e_out / np.linalg.norm(e_out, axis=1)[:, None]
    # tangent length per unit radius = tan(turn/2) = |sin| / (1 + cos) of the turning angle,
    # or (1 - cos) / |sin| where cos < 0: a needle corner (turn near 180 degrees) has
    # 1 + cos below round-off, while its sin, a cross product, keeps its digits
    sin, cos = np.abs(_cross(ni, no)), np.einsum("ij,ij->i", ni, no)
    with np.errstate(divide="ignore"):
        per_r = np.where(cos >= 0, sin / (1.0 + cos), (1.0 - cos) / sin)
    per_r = np.maximum(per_r, 1e-12)
    lengths = np.linalg.norm(e_out, axis=1)
    return 0.4 * float(np.min(lengths / (per_r + np.roll(per_r, -1))))


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


# ---------------------------------------------------------------- many polygons at once
@njit(cache=True, error_model="numpy")
def polygon_properties(vert, start, density, rounding, relative, mass, centroid, inertia,
                       area, radius, perimeter, reach, local, core, convex, corner_length,
                       work):
    """Everything `mass_properties`, `max_rounding`, `rounded_core` and `convex_corners`
    give, for k counter-clockwise polygons at once; returns int64[k]: 0 for a good
    polygon, 1 for zero area (mass_properties would raise), 2 for a rounding too large
    for its edges (rounded_core would raise).

    vert: float64[m, 2] (m) the polygons' vertices, polygon i at start[i]:start[i+1]
    start: int64[k + 1]; density: kg/m^3
    rounding: corner radius (m), or when `relative` its fraction of sqrt(area); either
        is capped by the polygon's max_rounding
    Written in place, per polygon: mass (kg), centroid[k, 2] (m), inertia (kg m^2)
    about the centroid, area (m^2, mass / density), radius (m) the rounding used,
    perimeter (m), reach (m) largest |vertex - centroid| + radius.
    Per vertex: local[m, 2], core[m, 2] (m) polygon and rounded core about the centroid,
    convex (bool), corner_length (m) 0.1 x the shorter adjacent edge.
    work: float64[7, max vertices per polygon] scratch.

    The arithmetic is the one-polygon functions' own, operation for operation, with
    NumPy's pairwise summation for their sums, so both give the same numbers::

          prev ---e_in---> v ---e_out---> next       edge j runs from vertex j to j + 1
    """
    k = len(start) - 1
    status = np.zeros(k, dtype=np.int64)
    cross, sx, sy, sxx, syy, edge, per_r = (work[0], work[1], work[2], work[3], work[4],
                                            work[5], work[6])
    for b in range(k):
        lo, n = start[b], start[b + 1] - start[b]
        # mass properties: triangles fanned from the first vertex (mass_properties);
        # sxx, syy: terms of the second moments about x and y axes (ixx, iyy there)
        x_shift, y_shift = vert[lo, 0], vert[lo, 1]
        for j in range(n):
            q = lo + (j + 1) % n
            x0, y0 = vert[lo + j, 0] - x_shift, vert[lo + j, 1] - y_shift
            x1, y1 = vert[q, 0] - x_shift, vert[q, 1] - y_shift
            c = x0 * y1 - x1 * y0
            cross[j] = c
            sx[j] = (x0 + x1) * c
            sy[j] = (y0 + y1) * c
            sxx[j] = (y0 * y0 + y0 * y1 + y1 * y1) * c
            syy[j] = (x0 * x0 + x0 * x1 + x1 * x1) * c
        a = 0.5 * _pairwise_sum(cross, n)
        if not (math.isfinite(a) and a != 0.0):
            status[b] = 1
            continue
        cx = _pairwise_sum(sx, n) / (6.0 * a)
        cy = _pairwise_sum(sy, n) / (6.0 * a)
        polar = _pairwise_sum(sxx, n) / 12.0 + _pairwise_sum(syy, n) / 12.0 - a * (
            cx * cx + cy * cy)
        m, i = density * a, density * polar
        if a < 0:
            m, i = -m, -i
        cx, cy = cx + x_shift, cy + y_shift
        mass[b], inertia[b], area[b] = m, i, m / density
        centroid[b, 0], centroid[b, 1] = cx, cy
        # edges and the tangent length per unit radius of each corner (max_rounding)
        for j in range(n):
            p, v, q = lo + (j - 1) % n, lo + j, lo + (j + 1) % n
            ex_in, ey_in = vert[v, 0] - vert[p, 0], vert[v, 1] - vert[p, 1]
            ex_out, ey_out = vert[q, 0] - vert[v, 0], vert[q, 1] - vert[v, 1]
            l_in = math.sqrt(ex_in * ex_in + ey_in * ey_in)
            l_out = math.sqrt(ex_out * ex_out + ey_out * ey_out)
            edge[j] = l_out
            corner_length[v] = 0.1 * min(l_out, l_in)
            convex[v] = ex_in * ey_out - ey_in * ex_out > 0
            nx_in, ny_in = ex_in / l_in, ey_in / l_in
            nx_out, ny_out = ex_out / l_out, ey_out / l_out
            sin = abs(nx_in * ny_out - ny_in * nx_out)
            cos = nx_in * nx_out + ny_in * ny_out
            t = sin / (1.0 + cos) if cos >= 0 else (1.0 - cos) / sin
            per_r[j] = t if not t < 1e-12 else 1e-12     # NaN stays NaN, as np.maximum
        shortest = np.inf
        for j in range(n):
            t = edge[j] / (per_r[j] + per_r[(j + 1) % n])
            if t < shortest or t != t:                   # NaN wins, as np.min
                shortest = t
                if t != t:
                    break
        cap = 0.4 * shortest
        r = rounding * math.sqrt(area[b]) if relative else rounding
        r = cap if cap < r else r                        # min(r, cap)
        radius[b] = r
        if r >= cap / 0.4:
            status[b] = 2
        perimeter[b] = _pairwise_sum(edge, n)
        # rounded core: each corner moved in along its bisector (rounded_core)
        far = 0.0
        for j in range(n):
            p, v, q = lo + (j - 1) % n, lo + j, lo + (j + 1) % n
            ex_in, ey_in = vert[v, 0] - vert[p, 0], vert[v, 1] - vert[p, 1]
            ex_out, ey_out = vert[q, 0] - vert[v, 0], vert[q, 1] - vert[v, 1]
            l_in = math.sqrt(ex_in * ex_in + ey_in * ey_in)
            l_out = math.sqrt(ex_out * ex_out + ey_out * ey_out)
            tx_in, ty_in = ex_in / l_in, ey_in / l_in
            tx_out, ty_out = ex_out / l_out, ey_out / l_out
            if tx_in * tx_out + ty_in * ty_out >= 0:
                snx, sny = -ty_in + -ty_out, tx_in + tx_out
                ss = snx * snx + sny * sny
                wx, wy = 2.0 * snx / ss, 2.0 * sny / ss
            else:
                turn = tx_in * ty_out - ty_in * tx_out
                wx, wy = (tx_out - tx_in) / turn, (ty_out - ty_in) / turn
            core[v, 0] = (vert[v, 0] + r * wx) - cx
            core[v, 1] = (vert[v, 1] + r * wy) - cy
            lx, ly = vert[v, 0] - cx, vert[v, 1] - cy
            local[v, 0], local[v, 1] = lx, ly
            d = math.sqrt(lx * lx + ly * ly)
            if d > far or d != d:
                far = d
        reach[b] = far + r
    return status


@njit(cache=True)
def _pairwise_sum(a, n):
    """Sum of a[:n] in NumPy's order, so that sums here and in np.sum agree to the last
    bit: runs of up to 128 summed by `_block_sum`, longer runs halved (at a multiple of
    8) and the halves added, left + right.  The halving runs on an explicit stack, as a
    cached numba function must not call itself."""
    if n <= 128:
        return _block_sum(a, 0, n)
    lo_s = np.empty(192, dtype=np.int64)     # tasks: (start, length, combine?)
    n_s = np.empty(192, dtype=np.int64)
    join_s = np.empty(192, dtype=np.bool_)
    values = np.empty(128)
    top, nv = 1, 0
    lo_s[0], n_s[0], join_s[0] = 0, n, False
    while top:
        top -= 1
        lo, m, join = lo_s[top], n_s[top], join_s[top]
        if join:
            nv -= 1
            values[nv - 1] = values[nv - 1] + values[nv]
        elif m <= 128:
            values[nv] = _block_sum(a, lo, m)
            nv += 1
        else:
            half = m // 2
            half -= half % 8
            # popped in turn: left half, right half, then their sum
            lo_s[top], n_s[top], join_s[top] = lo, m, True
            lo_s[top + 1], n_s[top + 1], join_s[top + 1] = lo + half, m - half, False
            lo_s[top + 2], n_s[top + 2], join_s[top + 2] = lo, half, False
            top += 3
    return values[0]


@njit(cache=True)
def _block_sum(a, lo, n):
    """NumPy's pairwise_sum for n <= 128: in order below 8, else 8 running sums."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res
