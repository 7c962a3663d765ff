"""Rows of new blocks for state.Blocks.append, from validated polygons or discs.

Sits beside the geometry: it turns outlines into the mass, inertia, rounded core and
corner data of the block arrays in one compiled pass (geometry.polygon_properties).
"""

import numpy as np

from .errors import GeometryError
from .geometry import mass_properties, max_rounding, polygon_properties, rounded_core
from .state import BlockFlag


# corner rounding of a block when the model gives none: this fraction of sqrt(its area)
AUTO_ROUNDING = 0.02


def polygon_rows(polygons, density, rounding, joint, fixed):
    """Rows for Blocks.append from validated CCW polygons (float64[k, 2] each).

    density: kg/m^3; rounding: corner radius (m), or None for 2% of the block's
    size (sqrt of its area); either is capped so every edge keeps a straight part.
    All polygons go through one compiled pass (geometry.polygon_properties), the same
    arithmetic as the one-polygon functions.
    """
    k = len(polygons)
    counts = np.fromiter((len(v) for v in polygons), dtype=np.int64, count=k)
    start = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    m = int(start[-1])
    vert = (np.ascontiguousarray(np.concatenate(polygons), dtype=np.float64) if k
            else np.zeros((0, 2)))
    mass, inertia, area, radius, perimeter, reach = (np.empty(k) for _ in range(6))
    centroid = np.empty((k, 2))
    local, core = np.empty((m, 2)), np.empty((m, 2))
    convex, corner_length = np.empty(m, dtype=np.bool_), np.empty(m)
    work = np.empty((7, int(counts.max()) if k else 0))
    status = polygon_properties(vert, start, float(density),
                                AUTO_ROUNDING if rounding is None else float(rounding),
                                rounding is None, mass, centroid, inertia, area, radius,
                                perimeter, reach, local, core, convex, corner_length, work)
    bad = np.flatnonzero(status)
    if bad.size:
        # the one-polygon functions raise their own error for it
        v = polygons[bad[0]]
        mass_properties(v, density)
        rounded_core(v, radius[bad[0]])
        raise GeometryError(f"block {bad[0]} of {k}: no mass properties or rounded core "
                            f"(max_rounding {max_rounding(v):g} m)")
    flags = BlockFlag.FRESH | (BlockFlag.FIXED if fixed else 0)
    return _rows(centroid, mass, inertia, area, radius, perimeter, reach, int(flags), joint,
                 fixed, counts, local, core, convex, corner_length)


def disc_rows(centres, radii, density, joint, fixed):
    """Rows for Blocks.append of discs: one core point, rounding = radius; contacts of a
    disc carry its radius as contact length, so kn * r is the disc's spring (N/m)."""
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    r = np.asarray(radii, dtype=float).reshape(-1)
    k = len(r)
    mass = density * np.pi * r * r
    zero = np.zeros((k, 2))
    flags = BlockFlag.FRESH | BlockFlag.DISC | (BlockFlag.FIXED if fixed else 0)
    return _rows(c, mass, 0.5 * mass * r * r, np.pi * r * r, r, 2 * np.pi * r, r, int(flags),
                 joint, fixed, np.ones(k, dtype=np.int64), zero, zero, np.ones(k, dtype=np.bool_),
                 r.copy())


def _rows(centroid, mass, inertia, area, radius, perimeter, reach, flags, joint, fixed, counts,
          local, core, convex, corner_length):
    """The dict Blocks.append takes: k blocks at rest at their centroids (per-block
    arrays of k, per-vertex arrays of sum(counts), vertices about the centroid)."""
    k = len(mass)
    at = np.repeat(centroid, counts, axis=0)
    return dict(pos=centroid.copy(), vel=np.zeros((k, 2)), force=np.zeros((k, 2)),
                ext_force=np.zeros((k, 2)), ext_dipole=np.zeros((k, 3)), pos0=centroid.copy(),
                bbox=np.zeros((k, 4)), angle=np.zeros(k), omega=np.zeros(k), moment=np.zeros(k),
                ext_moment=np.zeros(k), mass=mass, inertia=inertia,
                inv_mass=np.zeros(k) if fixed else 1.0 / mass,
                inv_inertia=np.zeros(k) if fixed else 1.0 / inertia, radius=radius,
                flags=np.full(k, flags, dtype=np.int64), joint=np.full(k, joint, dtype=np.int64),
                area=area, perimeter=perimeter, reach=reach, load=np.zeros(k),
                quiet=np.zeros(k, dtype=np.int64), vert_local=local, core_local=core,
                vert_world=local + at, core_world=core + at, convex=convex,
                corner_length=corner_length, vertex_count=counts)
