"""Model: the user-facing object that holds an assembly and steps it.

`Model._cycle` is the whole calculation cycle of the distinct element method in one
screen (Cundall's cycle): broad phase when due, narrow phase, contact laws, sum forces,
integrate, checks.  Everything else here is bookkeeping around it: adding blocks,
fixing them, choosing the time step, and the three ways to advance (cycle, run, solve).
"""

import math
import warnings
from dataclasses import dataclass

import numpy as np
import shapely

from .contact.broad import broad_phase, max_travel, update_bbox
from .contact.narrow import narrow_phase, place_vertices
from .contact.persist import contact_keys, key_width, match_contacts
from .errors import BlockdemError, GeometryError, InstabilityError, OverlapError, TimeStepError
from .geometry import as_polygon
from .integrate import SAFETY_FACTOR, integrate, stable_dt
from .laws import OPENING_TOLERANCE, coulomb, gather_forces
from .materials import Coulomb, Rock, joint_table
from .state import BlockFlag, Blocks, Contacts, ContactState, disc_rows, polygon_rows

# Overlap below this fraction of the smaller block's area is a shared edge, not overlap.
OVERLAP_AREA_FRACTION = 1e-9
# Verlet skin of the broad phase, as a fraction of the median block size.
SKIN_FRACTION = 0.1
# A good state is kept every this many steps, to roll back to if a run goes unstable.
CHECKPOINT_EVERY = 1000


@dataclass(frozen=True)
class SolveResult:
    """What `Model.solve` reached: converged or stopped at the step cap."""

    converged: bool
    steps: int
    ratio: float
    target: float

    def __str__(self):
        verdict = "converged" if self.converged else "NOT converged (step cap hit)"
        return f"{verdict}: ratio {self.ratio:.3g} (target {self.target:.3g}) after {self.steps} steps"


@dataclass(frozen=True)
class ContactTable:
    """Snapshot of the live contacts: one row per contact.

    a, b: block ids (a's corner touches b); point, normal: (c, 2) m and unit (b -> a);
    fn (compression +), fs: N; length, gap: m; kind: ContactKind; state: ContactState bits.
    """

    a: np.ndarray
    b: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    length: np.ndarray
    gap: np.ndarray
    kind: np.ndarray
    state: np.ndarray

    def __len__(self):
        return len(self.a)

    def has(self, flag):
        """bool mask of contacts whose state has `flag` (a ContactState)."""
        return (self.state & int(flag)) != 0


class Model:
    """A two-dimensional assembly of rigid blocks and discs joined by Coulomb joints.

    gravity  : (gx, gy) m/s^2, default (0, -9.81).
    joint    : the Coulomb law of every contact (default Coulomb()).
    rounding : corner rounding radius (m); None rounds each block by 2% of its size.
               Capped per block so every edge keeps a straight part.
    """

    def __init__(self, gravity=(0.0, -9.81), joint=None, rounding=None):
        g = np.asarray(gravity, dtype=float)
        if g.shape != (2,) or not np.isfinite(g).all():
            raise BlockdemError(f"Model.gravity must be two finite numbers, got {gravity!r}")
        if rounding is not None and not (math.isfinite(rounding) and rounding > 0):
            raise BlockdemError(f"Model.rounding = {rounding!r} must be > 0 (m) or None")
        self.gravity = g
        self.rounding = rounding
        self.joints = [joint if joint is not None else Coulomb()]
        if not isinstance(self.joints[0], Coulomb):
            raise BlockdemError(f"Model.joint must be a bd.Coulomb, got {type(joint).__name__}")
        self.damping = 0.0          # local damping fraction used by cycle()
        self.viscous = 0.0          # critical damping ratio of contact dashpots
        self.time = 0.0
        self.step = 0
        self._blocks = Blocks()
        self._contacts = Contacts()
        self._pairs = np.zeros((0, 2), dtype=np.int64)
        self._broad_pos = np.zeros((0, 2))
        self._broad_angle = np.zeros(0)
        self._broad_stale = True
        self._skin = 0.0
        self._user_dt = None
        self._dt_limit = None
        self._force_c = np.zeros((0, 2))
        self._load = np.zeros(0)
        self._ratio = np.inf
        self._good = None

    # ---------------------------------------------------------------- building
    def add_block(self, vertices, rock=None, fixed=False, joint=None):
        """Add one polygon block; returns its id.  Vertices may be clockwise (they are
        reordered).  Refuses a polygon that overlaps a block already in the model."""
        return int(self.add_blocks([vertices], rock=rock, fixed=fixed, joint=joint)[0])

    def add_blocks(self, polygons, rock=None, fixed=False, joint=None):
        """Add many polygon blocks at once (e.g. the output of bd.cut); returns their ids.
        All are validated and checked for overlap first: on any error none is added."""
        rock = self._rock(rock)
        first = self._blocks.n
        polys = [as_polygon(_coords(p), name=f"block {first + k}") for k, p in enumerate(polygons)]
        if not polys:
            return np.zeros(0, dtype=np.int64)
        self._check_overlap([shapely.Polygon(p) for p in polys], first)
        rows = polygon_rows(polys, rock.density, self.rounding, self._joint_index(joint), fixed)
        return self._append(rows)

    def add_disc(self, center, radius, rock=None, fixed=False, joint=None):
        """Add a disc of `radius` (m) centred at `center`; returns its id."""
        rock = self._rock(rock)
        c = np.asarray(center, dtype=float)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise GeometryError(f"disc {self._blocks.n}: centre must be two finite numbers")
        if not (math.isfinite(radius) and radius > 0):
            raise GeometryError(f"disc {self._blocks.n}: radius = {radius!r} must be > 0 (m)")
        self._check_overlap([shapely.Point(c).buffer(radius, 32)], self._blocks.n)
        rows = disc_rows([c], [radius], rock.density, self._joint_index(joint), fixed)
        return int(self._append(rows)[0])

    def fix(self, ids_or_mask, velocity=(0.0, 0.0)):
        """Fix blocks (infinite mass); they move only with the prescribed `velocity`."""
        ids = self._ids(ids_or_mask)
        b = self._blocks
        b.flags[ids] |= int(BlockFlag.FIXED)
        b.inv_mass[ids] = 0.0
        b.inv_inertia[ids] = 0.0
        b.vel[ids] = np.asarray(velocity, dtype=float)
        b.omega[ids] = 0.0
        self._changed()

    def free(self, ids_or_mask):
        """Release fixed blocks: they move under the forces on them again."""
        ids = self._ids(ids_or_mask)
        b = self._blocks
        b.flags[ids] &= ~int(BlockFlag.FIXED)
        b.inv_mass[ids] = 1.0 / b.mass[ids]
        b.inv_inertia[ids] = 1.0 / b.inertia[ids]
        self._changed()

    def _rock(self, rock):
        rock = Rock() if rock is None else rock
        if not isinstance(rock, Rock):
            raise BlockdemError(f"rock must be a bd.Rock, got {type(rock).__name__}")
        return rock

    def _joint_index(self, joint):
        if joint is None:
            return 0
        if not isinstance(joint, Coulomb):
            raise BlockdemError(f"joint must be a bd.Coulomb, got {type(joint).__name__}")
        if joint not in self.joints:
            self.joints.append(joint)
        return self.joints.index(joint)

    def _check_overlap(self, shapes, first):
        """Raise OverlapError naming both ids if a new shape overlaps another new one or a
        live block of the model."""
        old = self._outlines()
        everything = list(old.values()) + shapes
        names = list(old.keys()) + list(range(first, first + len(shapes)))
        tree = shapely.STRtree(everything)
        n_old = len(old)
        i_new, j = tree.query(shapes, predicate="intersects")
        i = i_new + n_old
        keep = j < i
        i, j = i[keep], j[keep]
        if not len(i):
            return
        everything = np.asarray(everything, dtype=object)
        common = shapely.area(shapely.intersection(everything[i], everything[j]))
        smaller = np.minimum(shapely.area(everything[i]), shapely.area(everything[j]))
        bad = np.flatnonzero(common > OVERLAP_AREA_FRACTION * smaller)
        if bad.size:
            k = bad[0]
            raise OverlapError(f"block {names[i[k]]} overlaps block {names[j[k]]} "
                               f"(common area {common[k]:.3g} m^2)")

    def _outlines(self):
        """Shapely outlines of the live blocks where they are now, by id."""
        b = self._blocks
        out = {}
        for i in np.flatnonzero((b.flags & int(BlockFlag.REMOVED)) == 0):
            if b.flags[i] & int(BlockFlag.DISC):
                out[int(i)] = shapely.Point(b.pos[i]).buffer(b.radius[i], 32)
            else:
                out[int(i)] = shapely.Polygon(b.vert_world[b.vert_start[i]:b.vert_start[i + 1]])
        return out

    def _append(self, rows):
        ids = self._blocks.append(rows)
        n = self._blocks.n
        self._load = np.zeros(n)
        self._broad_pos = np.zeros((n, 2))
        self._broad_angle = np.zeros(n)
        self._changed()
        return ids

    def _changed(self):
        """Blocks or their fixity changed: redo the broad phase and the time step."""
        self._broad_stale = True
        self._dt_limit = None

    def _ids(self, ids_or_mask):
        """Block rows from ids or a boolean mask; a removed or unknown id raises."""
        x = np.asarray(ids_or_mask)
        n = self._blocks.n
        if x.dtype == bool:
            if x.shape != (n,):
                raise BlockdemError(f"mask has shape {x.shape}, the model has {n} blocks")
            ids = np.flatnonzero(x)
        else:
            ids = np.atleast_1d(x).astype(np.int64)
            bad = ids[(ids < 0) | (ids >= n)]
            if bad.size:
                raise BlockdemError(f"no block with id {int(bad[0])} (the model has {n} blocks)")
        gone = ids[(self._blocks.flags[ids] & int(BlockFlag.REMOVED)) != 0]
        if gone.size:
            raise BlockdemError(f"block {int(gone[0])} was excavated; its id is stale")
        return ids

    # ---------------------------------------------------------------- time step
    @property
    def dt_limit(self):
        """Stable limit of the time step (s) for the current blocks and joints."""
        if self._dt_limit is None:
            b = self._blocks
            table = joint_table(self.joints)
            stiffness = float(np.max(table[:, :2]))
            self._dt_limit = stable_dt(b.mass, b.inertia, b.reach, b.perimeter, b.flags, stiffness)
        return self._dt_limit

    @property
    def dt(self):
        """Time step (s): the user's if set, else SAFETY_FACTOR (0.5) x dt_limit."""
        if self._user_dt is not None:
            if self._user_dt > self.dt_limit:
                raise TimeStepError(f"time step {self._user_dt:.4g} s is above the stable limit "
                                    f"{self.dt_limit:.4g} s")
            return self._user_dt
        return SAFETY_FACTOR * self.dt_limit

    @dt.setter
    def dt(self, value):
        if value is None:
            self._user_dt = None
            return
        if not (math.isfinite(value) and value > 0):
            raise TimeStepError(f"time step {value!r} s must be > 0")
        if value > self.dt_limit:
            raise TimeStepError(f"time step {value:.4g} s is above the stable limit "
                                f"{self.dt_limit:.4g} s (default {SAFETY_FACTOR} x limit = "
                                f"{SAFETY_FACTOR * self.dt_limit:.4g} s)")
        self._user_dt = float(value)

    # ---------------------------------------------------------------- advancing
    def cycle(self, steps):
        """Take `steps` plain steps with the model's current damping settings."""
        steps = int(steps)
        if steps < 0:
            raise BlockdemError(f"cycle(steps={steps}) needs steps >= 0")
        dt = self.dt
        self._keep_good()
        for _ in range(steps):
            self._cycle(dt, self.damping)

    def run(self, time, damping=None, viscous=None):
        """Dynamic run for `time` seconds: no damping unless told (damping = local
        damping fraction, viscous = critical ratio of contact dashpots).  The step is
        shortened slightly so that the run ends exactly at `time`."""
        if not (math.isfinite(time) and time > 0):
            raise TimeStepError(f"run(time={time!r}) needs a time > 0 (s)")
        dt = self.dt
        steps = max(1, math.ceil(time / dt - 1e-9))
        dt = time / steps
        alpha = 0.0 if damping is None else _fraction("damping", damping)
        old_viscous = self.viscous
        if viscous is not None:
            self.viscous = _fraction("viscous", viscous)
        self._keep_good()
        try:
            for _ in range(steps):
                self._cycle(dt, alpha)
        finally:
            self.viscous = old_viscous

    def solve(self, ratio=1e-5, max_steps=200_000, damping=0.8):
        """Cycle to static equilibrium with local damping until the ratio of the largest
        unbalanced force to the mean applied force falls below `ratio`, or `max_steps`
        is reached (then a warning says so and the result reports it)."""
        if not (math.isfinite(ratio) and ratio > 0):
            raise BlockdemError(f"solve(ratio={ratio!r}) needs a ratio > 0")
        alpha = _fraction("damping", damping)
        dt = self.dt
        self._keep_good()
        steps = 0
        while steps < max_steps:
            self._cycle(dt, alpha)
            steps += 1
            if self._ratio < ratio:
                return SolveResult(True, steps, self._ratio, ratio)
        result = SolveResult(False, steps, self._ratio, ratio)
        warnings.warn(f"Model.solve: {result}", RuntimeWarning, stacklevel=2)
        return result

    def _keep_good(self):
        self._good = (self._blocks.snapshot(), self._contacts.snapshot(), self.time, self.step)

    def _cycle(self, dt, alpha):
        """One step of the distinct element cycle."""
        b, table = self._blocks, self._table()
        # 1. broad phase, when some block may have closed the skin since the last one
        if self._broad_stale or self._travel() > 0.375 * self._skin:
            self._broad_phase()
        # 2. narrow phase: this step's contacts, continuing last step's histories
        self._narrow_phase()
        c = self._contacts
        # 3. contact laws
        coulomb(c.a, c.b, c.normal, c.point, c.gap, c.length, c.material, c.un0, c.us, c.fn,
                c.fs, c.state, b.pos, b.vel, b.omega, b.inv_mass, table, dt, self.viscous,
                self._force_c)
        # 4. sum forces onto blocks
        gather_forces(c.a, c.b, c.point, self._force_c, b.pos, b.force, b.moment, self._load)
        # 5. integrate motion
        worst, applied = integrate(b.pos, b.vel, b.angle, b.omega, b.force, b.moment, b.mass,
                                   b.inv_mass, b.inv_inertia, b.flags, self._load, self.gravity,
                                   dt, alpha)
        place_vertices(b.pos, b.angle, b.vert_local, b.core_local, b.vert_start, b.vert_world,
                       b.core_world)
        self.time += dt
        self.step += 1
        b.flags &= ~int(BlockFlag.FRESH)
        # 6. checks
        self._ratio = worst / applied if applied > 0 else 0.0
        if not math.isfinite(worst):
            self._unstable(dt)
        if self.step % CHECKPOINT_EVERY == 0:
            self._keep_good()

    def _table(self):
        return joint_table(self.joints)

    def _travel(self):
        b = self._blocks
        return max_travel(b.pos, b.angle, self._broad_pos, self._broad_angle, b.reach, b.flags)

    def _broad_phase(self):
        b = self._blocks
        live = (b.flags & int(BlockFlag.REMOVED)) == 0
        size = float(np.median(np.sqrt(b.area[live]))) if live.any() else 1.0
        self._skin = SKIN_FRACTION * size
        update_bbox(b.vert_world, b.core_world, b.radius, b.vert_start, b.flags,
                    0.5 * self._skin, b.bbox)
        self._pairs = broad_phase(b.bbox, b.flags)
        self._broad_pos = b.pos.copy()
        self._broad_angle = b.angle.copy()
        self._broad_stale = False

    def _narrow_phase(self):
        b, old = self._blocks, self._contacts
        tol = 0.25 * self._skin
        ints, floats = narrow_phase(self._pairs, b.vert_start, b.core_world, b.vert_world,
                                    b.convex, b.corner_length, b.radius, b.flags, b.bbox, tol)
        new = Contacts(len(ints))
        new.a, new.b, new.corner, new.feature, new.kind = (ints[:, k].copy() for k in range(5))
        new.normal, new.point = floats[:, 0:2].copy(), floats[:, 2:4].copy()
        new.gap, new.length = floats[:, 4].copy(), floats[:, 5].copy()
        new.material = np.maximum(b.joint[new.a], b.joint[new.b])
        width = key_width(b.vert_start)
        source = match_contacts(
            contact_keys(old.a, old.b, old.corner, b.vert_start, b.n, width), old.point,
            contact_keys(new.a, new.b, new.corner, b.vert_start, b.n, width), new.point,
            width, b.radius[new.a] + b.radius[new.b] + tol)
        kept = source >= 0
        for name in ("un0", "us", "fn", "fs", "state"):
            getattr(new, name)[kept] = getattr(old, name)[source[kept]]
        # a new contact that does not touch yet starts open; one that touches at a
        # block's first step is an intact joint and takes the bond
        born = ~kept
        new.state[born & (new.gap > OPENING_TOLERANCE)] = int(ContactState.OPEN)
        fresh = born & (((b.flags[new.a] | b.flags[new.b]) & int(BlockFlag.FRESH)) != 0)
        table = self._table()
        bondable = (table[new.material, 3] > 0) | (table[new.material, 4] > 0)
        new.state[fresh & bondable & (new.gap <= OPENING_TOLERANCE)] = int(ContactState.BONDED)
        self._contacts = new
        if len(self._force_c) != new.n:
            self._force_c = np.zeros((new.n, 2))

    def _unstable(self, dt):
        b = self._blocks
        bad = np.flatnonzero(~np.isfinite(b.pos).all(axis=1) | ~np.isfinite(b.vel).all(axis=1))
        block = int(bad[0]) if bad.size else -1
        step = self.step
        blocks, contacts, self.time, self.step = self._good
        self._blocks.restore(blocks)
        self._contacts.restore(contacts)
        self._force_c = np.zeros((self._contacts.n, 2))
        self._broad_stale = True
        raise InstabilityError(
            f"run went unstable at step {step}: block {block} has non-finite position or "
            f"velocity (time step {dt:.3g} s, stable limit {self.dt_limit:.3g} s); the model "
            f"was rolled back to step {self.step}")

    # ---------------------------------------------------------------- results
    @property
    def n_blocks(self):
        return self._blocks.n

    @property
    def position(self):
        """float64[N, 2] (m): block centroids, row = block id."""
        return _readonly(self._blocks.pos)

    @property
    def angle(self):
        """float64[N] (rad): block rotations since they were added, counter-clockwise."""
        return _readonly(self._blocks.angle)

    @property
    def velocity(self):
        """float64[N, 2] (m/s): centroid velocities (at the last half step)."""
        return _readonly(self._blocks.vel)

    @property
    def spin(self):
        """float64[N] (rad/s): angular velocities."""
        return _readonly(self._blocks.omega)

    @property
    def displacement(self):
        """float64[N, 2] (m): centroid displacement since each block was added."""
        return self._blocks.pos - self._blocks.pos0

    @property
    def mass(self):
        """float64[N] (kg per metre of thickness)."""
        return _readonly(self._blocks.mass)

    @property
    def inertia(self):
        """float64[N] (kg m^2 per metre): polar moment of inertia about the centroid."""
        return _readonly(self._blocks.inertia)

    @property
    def fixed(self):
        """bool[N]: which blocks are fixed."""
        return (self._blocks.flags & int(BlockFlag.FIXED)) != 0

    @property
    def removed(self):
        """bool[N]: which blocks were excavated."""
        return (self._blocks.flags & int(BlockFlag.REMOVED)) != 0

    @property
    def ratio(self):
        """Unbalanced-force ratio of the last step: max |F_unbalanced| / mean applied."""
        return self._ratio

    def vertices(self, block):
        """float64[k, 2] (m): the polygon of `block` where it is now."""
        i = int(self._ids([block])[0])
        b = self._blocks
        return b.vert_world[b.vert_start[i]:b.vert_start[i + 1]].copy()

    @property
    def contacts(self):
        """ContactTable of the live contacts (copies)."""
        c = self._contacts
        return ContactTable(a=c.a.copy(), b=c.b.copy(), point=c.point.copy(),
                            normal=c.normal.copy(), fn=c.fn.copy(), fs=c.fs.copy(),
                            length=c.length.copy(), gap=c.gap.copy(), kind=c.kind.copy(),
                            state=c.state.copy())

    @property
    def energy(self):
        """dict of energies (J per metre of thickness): kinetic, strain (elastic energy
        stored in the contact springs), gravity (potential, -m g . x)."""
        b, c = self._blocks, self._contacts
        free = b.inv_mass > 0
        kinetic = 0.5 * np.sum(b.mass[free] * np.sum(b.vel[free] ** 2, axis=1)) + 0.5 * np.sum(
            b.inertia[free] * b.omega[free] ** 2)
        table = self._table()
        kn = table[c.material, 0] * c.length
        ks = table[c.material, 1] * c.length
        strain = 0.5 * np.sum(c.fn ** 2 / kn) + 0.5 * np.sum(c.fs ** 2 / ks)
        gravity = -np.sum(b.mass[free] * (b.pos[free] @ self.gravity))
        return {"kinetic": float(kinetic), "strain": float(strain), "gravity": float(gravity)}


def _coords(p):
    """Vertex coordinates of a shapely Polygon or an (n, 2) sequence."""
    if isinstance(p, shapely.Polygon):
        return np.asarray(p.exterior.coords)
    return p


def _fraction(name, value):
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise BlockdemError(f"{name} = {value!r} must be in [0, 1)")
    return float(value)


def _readonly(a):
    v = a.view()
    v.flags.writeable = False
    return v
