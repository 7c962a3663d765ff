"""Boundary conditions and in situ stress: loads set up before a stage, not per step.

Outer boundary edges are the polygon edges that lie on a side of the assembly's
bounding box with their outward normal pointing out of it.  A traction boundary turns
a stress tensor into a constant force and moment on each such block (small-rotation
assumption: the loads do not turn with the blocks).  In situ stress sets the force of
every contact to the traction of the stress tensor on the contact's plane.

Stresses here follow solid mechanics and UDEC: tension positive, compression negative.
"""

import numpy as np

from .state import BlockFlag

SIDES = {"left": (0, -1.0), "right": (0, 1.0), "bottom": (1, -1.0), "top": (1, 1.0)}
# An edge is on a side when both ends are this close to it, relative to the model size.
SIDE_TOLERANCE = 1e-6


def side_edges(vert_world, vert_start, flags, side):
    """Edges on one side of the assembly: (block, start vertex, end vertex) int64 arrays.

    vert_world: float64[m, 2] (m); vert_start: int64[n+1]; flags: int64[n];
    side: 'left', 'right', 'bottom' or 'top'.
    """
    if side not in SIDES:
        raise ValueError(f"boundary side {side!r} is not one of {sorted(SIDES)}")
    axis, sign = SIDES[side]
    n = len(flags)
    counts = np.diff(vert_start)
    block = np.repeat(np.arange(n), counts)
    live = ((flags & int(BlockFlag.REMOVED | BlockFlag.DISC)) == 0)[block]
    start = np.arange(len(block))
    end = start + 1
    last = vert_start[1:] - 1
    end[last[counts > 0]] = vert_start[:-1][counts > 0]
    coord = vert_world[:, axis]
    if not live.any():
        return (np.zeros(0, dtype=np.int64),) * 3
    extreme = coord[live].max() if sign > 0 else coord[live].min()
    size = np.ptp(vert_world[live], axis=0).max()
    tol = SIDE_TOLERANCE * size
    on = live & (np.abs(coord[start] - extreme) <= tol) & (np.abs(coord[end] - extreme) <= tol)
    edge = vert_world[end] - vert_world[start]
    outward = np.column_stack([edge[:, 1], -edge[:, 0]])[:, axis] * sign > 0
    keep = on & outward
    return block[keep], start[keep], end[keep]


def traction_loads(vert_world, pos, edges, stress, gradient, datum, n_blocks):
    """Force (N), moment (N m) and dipole (N m: xx, yy, xy of r (outer) f) on each block
    from the traction sigma . n on its side edges: float64[n, 2], [n], [n, 3].  The stress field is evaluated at each edge's
    midpoint (see stress_at)."""
    block, start, end = edges
    mid = 0.5 * (vert_world[start] + vert_world[end])
    sxx, syy, sxy = stress_at(mid, stress, gradient, datum)
    e = vert_world[end] - vert_world[start]
    # outward normal times length, for a counter-clockwise polygon
    nl = np.column_stack([e[:, 1], -e[:, 0]])
    f = np.column_stack([sxx * nl[:, 0] + sxy * nl[:, 1], sxy * nl[:, 0] + syy * nl[:, 1]])
    r = mid - pos[block]
    force = np.zeros((n_blocks, 2))
    moment = np.zeros(n_blocks)
    np.add.at(force, block, f)
    np.add.at(moment, block, r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0])
    dipole = np.zeros((n_blocks, 3))
    np.add.at(dipole, block, np.column_stack(
        [r[:, 0] * f[:, 0], r[:, 1] * f[:, 1], 0.5 * (r[:, 0] * f[:, 1] + r[:, 1] * f[:, 0])]))
    return force, moment, dipole


def stress_at(points, stress, gradient, datum):
    """(sxx, syy, sxy) in Pa at points float64[c, 2]: stress + gradient * (y - datum),
    gradient in Pa/m (e.g. rho g and k0 rho g for a gravitational field)."""
    y = points[:, 1] - datum
    s = np.asarray(stress, dtype=float)[None, :] + np.asarray(gradient, dtype=float)[None, :] * y[:, None]
    return s[:, 0], s[:, 1], s[:, 2]


def contact_forces(normal, sxx, syy, sxy, length):
    """Normal (compression +) and shear force (N) of contacts loaded by a stress field:
    the force on block a is -sigma . n * L, since a's outward normal is -n."""
    nx, ny = normal[:, 0], normal[:, 1]
    tx, ty = -ny, nx
    snx = sxx * nx + sxy * ny
    sny = sxy * nx + syy * ny
    return -(snx * nx + sny * ny) * length, -(snx * tx + sny * ty) * length
