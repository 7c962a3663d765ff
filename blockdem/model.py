"""Model: the user-facing object that holds an assembly and steps it.

`Model._cycle` is the whole calculation cycle of the distinct element method in one
screen (Cundall's cycle): broad phase when due, narrow phase, contact laws, sum forces,
integrate, checks.  Everything else here is bookkeeping around it: adding blocks,
fixing them, choosing the time step, and the three ways to advance (cycle, run, solve).
"""

import math
import time
import warnings
from collections import namedtuple
from dataclasses import dataclass, field

import numba
import numpy as np
import shapely

from .boundary import contact_forces, side_edges, stress_at, traction_loads
from .contact.broad import broad_phase, max_travel, update_bbox
from .contact.narrow import corner_candidates, edge_frames, narrow_phase, place_vertices
from .contact.persist import (carry_slots, compact, contact_keys, inherit, key_width,
                              match_contacts, patch_contacts, put_geometry, slot_rows)
from .errors import BlockdemError, GeometryError, InstabilityError, OverlapError, TimeStepError
from .geometry import as_polygon, as_polygons_and_shapes, first_overlap
from .integrate import SAFETY_FACTOR, WAKE_FACTOR, Sleep, integrate, mass_scaling, stable_dt
from .jit import serial
from .laws import OPENING_TOLERANCE, coulomb, gather_forces
from .materials import Coulomb, Rock, joint_table
from .progress import Stepping
from .stress import block_stress
from .state import BlockFlag, Blocks, Contacts, ContactState, disc_rows, polygon_rows

# Blocks may overlap by this fraction of the median block size (round-off of shared
# edges) before add_block calls it an overlap.
OVERLAP_TOLERANCE = 1e-6
# Verlet skin of the broad phase, as a fraction of the median block size.
SKIN_FRACTION = 0.1
# Gap (fraction of the median block size) below which blocks count as touching.
TOUCH_FRACTION = 1e-10
# A good state is kept every this many steps, to roll back to if a run goes unstable.
CHECKPOINT_EVERY = 1000
# Slots of the energy ledger, Model._ledger (the kernels add to 0-5).
LEDGER = ("gravity_work", "boundary_work", "friction", "damping", "viscous", "bonds",
          "excavated", "reference", "scale")
LEDGER_SIZE = len(LEDGER)
# Energy created beyond this fraction of all that was put in means the run is unstable.
ENERGY_CREATED_LIMIT = 0.1
# Steps between the energy checks of instability.
ENERGY_CHECK_EVERY = 100
# Area fraction of a block across an excavation outline that counts as straddling it.
STRADDLE_FRACTION = 1e-3
# When more than this fraction of the candidates' contacts changed in a step, the
# contacts are compacted anew in parallel rather than patched in place one by one
# (about where the two cost the same, on 190k candidates).
PATCH_FRACTION = 0.25
# Models with fewer live blocks step on one thread (see Model._thread_count).
PARALLEL_MIN_BLOCKS = 2000
# The kernels with a parallel loop, called through Model._kernels: these, or their serial
# twins (blockdem.jit) while the model steps on one thread, so that a small model's first
# run compiles no parallel kernel.  Both give the same results on one thread.
Kernels = namedtuple("Kernels", "place_vertices narrow_phase put_geometry compact coulomb "
                                "integrate")
PARALLEL_KERNELS = Kernels(place_vertices, narrow_phase, put_geometry, compact, coulomb,
                           integrate)
SERIAL_KERNELS = Kernels(*(serial(kernel) for kernel in PARALLEL_KERNELS))
# Loops shorter than this show no progress bar unless asked to.
PROGRESS_MIN_STEPS = 2000
# Steps between checks for blocks that fall or slide away.
DETACH_CHECK_EVERY = 100
# Checks in a row with a growing speed that mark a moving block as sliding away.
RUNAWAY_CHECKS = 5


@dataclass(frozen=True)
class SolveResult:
    """What one `Model.solve` (one stage) did.

    converged: ratio fell below target      steps: steps taken; ratio: final ratio
    ratio_history: ratio after every step   max_displacement: m, largest block
                                            displacement during the stage
    moved: ids of blocks that moved more than the threshold during the stage
    falling: ids of blocks that fall (no contact, speeding up) or slide away (speeding
             up check after check): the unstable key blocks
    slipped, opened: ids of contacts (rows of Model.contacts) that slipped or opened
                     during the stage
    """

    converged: bool
    steps: int
    ratio: float
    target: float
    ratio_history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    max_displacement: float = 0.0
    moved: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    falling: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    slipped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    opened: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def stable(self):
        """Equilibrium reached and no block falling."""
        return self.converged and len(self.falling) == 0

    def __str__(self):
        verdict = "converged" if self.converged else "NOT converged (step cap hit)"
        text = f"{verdict}: ratio {self.ratio:.3g} (target {self.target:.3g}) after {self.steps} steps"
        if len(self.ratio_history):
            text += (f"; max displacement {self.max_displacement:.3g} m, {len(self.moved)} blocks "
                     f"moved, {len(self.falling)} falling, {len(self.slipped)} contacts slipped, "
                     f"{len(self.opened)} opened")
        return text


class History:
    """A quantity recorded every `every` steps: arrays step, time (s) and value."""

    def __init__(self, name, fn, every):
        self.name, self.fn, self.every = name, fn, every
        self._rows = []

    def take(self, model):
        self._rows.append((model.step, model.time, self.fn(model)))

    @property
    def step(self):
        return np.array([r[0] for r in self._rows], dtype=np.int64)

    @property
    def time(self):
        return np.array([r[1] for r in self._rows])

    @property
    def value(self):
        return np.array([r[2] for r in self._rows])

    def __len__(self):
        return len(self._rows)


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

    Settings that can be changed between runs: damping (cycle's local damping),
    viscous (contact dashpots), threads, progress, dt, and sleep (None, or a bd.Sleep:
    blocks at rest stop being integrated until a load or a neighbour moves them; see
    Model.asleep).
    """

    # Contacts that are the same as last step's keep their rows (narrow phase); off only
    # in the test that checks this shortcut changes nothing.
    REUSE_CONTACTS = True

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
        self.progress = None        # progress bars: True, False, None (long loops on a tty)
        self.threads = None         # threads of the parallel kernels; None: by model size
        self.viscous = 0.0          # critical damping ratio of contact dashpots
        self.sleep = None           # bd.Sleep (or True for its defaults): blocks at rest sleep
        self.time = 0.0
        self.step = 0
        self._blocks = Blocks()
        self._contacts = Contacts()
        self._pairs = np.zeros((0, 2), dtype=np.int64)
        self._candidates = np.zeros((0, 3), dtype=np.int64)   # corner a, block b, corner
        self._groups = np.zeros((0, 2), dtype=np.int64)       # candidate range of each pair
        self._relisted = True       # candidates listed anew since the last narrow phase
        # narrow phase output (codes, floats, nearest features, changed_at), reused; and the
        # contact of each of its rows
        self._narrow_out = (np.empty(0, dtype=np.int64), np.empty((0, 6)),
                            np.empty(0, dtype=np.int64), np.empty(0, dtype=np.uint8))
        self._row_of = None
        self._broad_pos = np.zeros((0, 2))
        self._broad_angle = np.zeros(0)
        self._broad_stale = True
        self._skin = 0.0
        self._touch = OPENING_TOLERANCE
        self._user_dt = None
        self._force_c = np.zeros((0, 2))
        self._load = np.zeros(0)
        self._ratio = np.inf
        self._applied = 0.0         # mean applied force of the last step (N), for sleeping
        self._sleep_cap = None      # cap of the sleeping ratio in a solve's last check
        self._ratio_awake = np.inf  # the static ratio of the awake blocks alone
        self._quiet = np.zeros(0, dtype=np.int64)   # quiet steps in a row, per block
        self._edges = None          # edge directions (own frame, world) and lengths, derived
        self._good = None
        self._histories = {}
        self._insitu = None
        self._relax = None          # [force, moment, total steps, steps left] of excavation
        # energy ledger (J): work of gravity, of boundaries; dissipated by friction, local
        # damping, dashpots, breaking bonds; taken out by excavation; reference energy
        self._ledger = np.zeros(LEDGER_SIZE)
        self._stage_times = {}      # seconds per stage of the cycle, when timing
        self._table_key, self._table_cache = None, None   # joint table and the laws it is of
        self._clock = _no_clock
        self._kernels = SERIAL_KERNELS     # set by _loop_threads before each loop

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
        polys, shapes = as_polygons_and_shapes(polygons, first)
        if not polys:
            return np.zeros(0, dtype=np.int64)
        self._check_overlap(shapes, first)
        rows = polygon_rows(polys, rock.density, self.rounding, self._joint_index(joint), fixed)
        return self._append(rows)

    def add_disc(self, center, radius, rock=None, fixed=False, joint=None):
        """Add a disc of `radius` (m) centred at `center`; returns its id."""
        rock = self._rock(rock)
        c = np.asarray(center, dtype=float)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise GeometryError(f"disc {self._blocks.n}: centre must be two finite numbers")
        if not (math.isfinite(_real(radius)) and _real(radius) > 0):
            raise GeometryError(f"disc {self._blocks.n}: radius = {radius!r} must be > 0 (m)")
        radius = float(radius)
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
        self._wake(ids)
        self._changed()

    def set_velocity(self, ids_or_mask, velocity=(0.0, 0.0), spin=0.0):
        """Set the velocity (m/s) and spin (rad/s) of blocks: an initial condition for
        free blocks (the energy ledger counts it as energy put in), a prescribed motion
        for fixed ones."""
        ids = self._ids(ids_or_mask)
        v = np.asarray(velocity, dtype=float)
        if not (np.isfinite(v).all() and v.shape[-1:] == (2,) and math.isfinite(spin)):
            raise BlockdemError(f"set_velocity: velocity {velocity!r} and spin {spin!r} must be "
                                f"finite, velocity as (vx, vy)")
        before = self._kinetic_and_strain()[0]
        self._blocks.vel[ids] = v
        self._blocks.omega[ids] = spin
        self._wake(ids)
        self._ledger[LEDGER.index("reference")] += self._kinetic_and_strain()[0] - before

    def free(self, ids_or_mask):
        """Release fixed blocks: they move under the forces on them again."""
        ids = self._ids(ids_or_mask)
        b = self._blocks
        b.flags[ids] &= ~int(BlockFlag.FIXED)
        b.inv_mass[ids] = 1.0 / b.mass[ids]
        b.inv_inertia[ids] = 1.0 / b.inertia[ids]
        self._wake(ids)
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
        live block of the model by more than OVERLAP_TOLERANCE of the median block size.

        Each outline is shrunk by that tolerance and the shrunk ones must not meet: blocks
        that share an edge (up to round-off) pass, real overlaps do not.  The test runs
        about a common origin, so mine coordinates (x ~ 5e5 m) keep their digits; only
        blocks near a new shape get an outline built (geometry.first_overlap)."""
        b = self._blocks
        live = (b.flags & int(BlockFlag.REMOVED)) == 0
        disc = live & ((b.flags & int(BlockFlag.DISC)) != 0)
        hit = first_overlap(shapes, first, b.vert_world, b.vert_start, live & ~disc, disc,
                            b.pos, b.radius, OVERLAP_TOLERANCE)
        if hit is not None:
            i, j, common = hit
            raise OverlapError(f"block {i} overlaps block {j} (common area {common:.3g} m^2)")

    def _outlines(self, as_added=False):
        """Shapely outlines of the live blocks where they are now (or where they were
        added, unrotated), by id; the polygons are built in one shapely call."""
        b = self._blocks
        pos = b.pos0 if as_added else b.pos
        live = np.flatnonzero((b.flags & int(BlockFlag.REMOVED)) == 0)
        disc = (b.flags[live] & int(BlockFlag.DISC)) != 0
        polygons = live[~disc]
        counts = b.vert_start[polygons + 1] - b.vert_start[polygons]
        owner = np.repeat(np.arange(len(polygons)), counts)
        rows = np.repeat(b.vert_start[polygons], counts) + (
            np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))
        xy = b.vert_local[rows] + pos[polygons][owner] if as_added else b.vert_world[rows]
        shapes = (shapely.polygons(shapely.linearrings(xy, indices=owner)) if len(polygons)
                  else np.empty(0, dtype=object))
        out = dict(zip(polygons.tolist(), shapes))
        for i in live[disc]:
            out[int(i)] = shapely.Point(pos[i]).buffer(b.radius[i], 32)
        return {int(i): out[int(i)] for i in live}

    def _append(self, rows):
        ids = self._blocks.append(rows)
        n = self._blocks.n
        self._load = np.zeros(n)
        self._quiet = np.concatenate([self._quiet, np.zeros(len(ids), dtype=np.int64)])
        self._edges = None
        self._broad_pos = np.zeros((n, 2))
        self._broad_angle = np.zeros(n)
        self._changed()
        return ids

    def _changed(self):
        """Blocks or their fixity changed: redo the broad phase."""
        self._broad_stale = True

    def _wake(self, ids=None):
        """Wake blocks (all when ids is None): their motion was set by hand."""
        if ids is None:
            self._quiet[:] = 0
        else:
            self._quiet[ids] = 0

    @property
    def asleep(self):
        """bool[n]: free blocks that are asleep (Model.sleep), not integrated this step."""
        b = self._blocks
        rule = self._sleep_rule()
        if rule is None or len(self._quiet) != b.n:
            return np.zeros(b.n, dtype=bool)
        free = (b.flags & int(BlockFlag.FIXED | BlockFlag.REMOVED)) == 0
        return _readonly(free & (self._quiet >= rule.steps))

    def _sleep_rule(self):
        """Model.sleep as a Sleep, or None when off."""
        rule = self.sleep
        if rule is None or rule is False:
            return None
        if rule is True:
            return Sleep()
        if not isinstance(rule, Sleep):
            raise BlockdemError(f"Model.sleep must be a bd.Sleep, True or None, got "
                                f"{type(rule).__name__}")
        return rule

    def _sleep_thresholds(self, dt):
        """(force N, speed m/s, steps) of Sleep for this step; steps 0 when off."""
        rule = self._sleep_rule()
        if rule is None:
            return 0.0, 0.0, 0
        if len(self._quiet) != self._blocks.n:        # a checkpoint from before sleeping
            self._quiet = np.zeros(self._blocks.n, dtype=np.int64)
        ratio = rule.ratio
        if self._sleep_cap is not None:
            ratio = min(ratio, self._sleep_cap)
        size = self._skin / SKIN_FRACTION
        closure = self._applied / (self._stiffness() * size)
        return ratio * self._applied, ratio * closure / dt, rule.steps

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
        b = self._blocks   # not cached: joints may be changed in place between runs
        return stable_dt(b.mass, b.inertia, b.reach, b.perimeter, b.flags, self._stiffness())

    def _stiffness(self):
        """The largest joint stiffness (Pa/m), which bounds the stable step."""
        return float(np.max(self._table()[:, :2]))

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
        if not (math.isfinite(_real(value)) and _real(value) > 0):
            raise TimeStepError(f"time step {value!r} s must be > 0")
        value = float(value)
        if value > self.dt_limit:
            raise TimeStepError(f"time step {value:.4g} s is above the stable limit "
                                f"{self.dt_limit:.4g} s (default {SAFETY_FACTOR} x limit = "
                                f"{SAFETY_FACTOR * self.dt_limit:.4g} s)")
        self._user_dt = float(value)

    # ---------------------------------------------------------------- advancing
    def cycle(self, steps, progress=None):
        """Take `steps` plain steps with the model's current damping settings.
        progress: show a progress bar (None: when standard error is a terminal)."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise BlockdemError(f"cycle(steps={steps!r}) needs a whole number of steps >= 0")
        steps = int(steps)
        dt = self.dt
        self._check_histories()
        self._keep_good()
        with Stepping(steps, "cycle", self._show(progress, steps),
                      self._loop_threads()) as stepping:
            for _ in range(steps):
                self._cycle(dt, self.damping)
                if stepping.tick(self.time):
                    break
        self._finish(stepping)

    def run(self, time, damping=None, viscous=None, progress=None):
        """Dynamic run for `time` seconds: no damping unless told (damping = local
        damping fraction, viscous = critical ratio of contact dashpots).  The step is
        shortened slightly so that the run ends exactly at `time`.  progress: show a
        progress bar (None: when standard error is a terminal).  Ctrl-C stops at the end
        of a step with the model intact (then KeyboardInterrupt is raised)."""
        if not (math.isfinite(_real(time)) and _real(time) > 0):
            raise TimeStepError(f"run(time={time!r}) needs a time > 0 (s)")
        time = float(time)
        dt = self.dt
        steps = max(1, math.ceil(time / dt - 1e-9))
        dt = time / steps
        alpha = 0.0 if damping is None else _fraction("damping", damping)
        old_viscous = self.viscous
        if viscous is not None:
            self.viscous = _fraction("viscous", viscous)
        self._check_histories()
        self._keep_good()
        try:
            with Stepping(steps, "run", self._show(progress, steps),
                          self._loop_threads()) as stepping:
                for _ in range(steps):
                    self._cycle(dt, alpha)
                    if stepping.tick(self.time):
                        break
        finally:
            self.viscous = old_viscous
        self._finish(stepping)

    def solve(self, ratio=1e-5, max_steps=200_000, damping=0.8, moved=None, scaling=True,
              progress=None):
        """Cycle to static equilibrium with local damping until the ratio of the largest
        unbalanced force to the mean applied force falls below `ratio`, or `max_steps`
        is reached (then a warning says so and the result reports it).

        Blocks that run away, losing every contact and speeding up, or moving more than
        `moved` and speeding up check after check (RUNAWAY_CHECKS x DETACH_CHECK_EVERY
        steps), are reported as falling and left out of the ratio, so that the rest of
        the model can still reach equilibrium.
        `moved` (m) is the displacement that counts a block as moved in the report;
        default 1 % of the median block size.  `scaling` gives blocks smaller than the
        median extra inertia (integrate.mass_scaling), so the step is set by typical
        blocks: the equilibrium reached is the same, the path to it is not physical
        (use run() for dynamics).  Returns a SolveResult, the stage report.
        progress: show a progress bar with the ratio (None: when standard error is a
        terminal); Ctrl-C stops at the end of a step, model intact (KeyboardInterrupt).
        """
        if not (math.isfinite(_real(ratio)) and _real(ratio) > 0):
            raise BlockdemError(f"solve(ratio={ratio!r}) needs a ratio > 0")
        alpha = _fraction("damping", damping)
        b = self._blocks
        dt = self.dt
        inv_mass, inv_inertia = b.inv_mass, b.inv_inertia
        if scaling and self._user_dt is None:
            factor, target = mass_scaling(b.mass, b.inertia, b.reach, b.perimeter, b.flags,
                                          self._stiffness())
            dt = SAFETY_FACTOR * target
            inv_mass, inv_inertia = b.inv_mass / factor, b.inv_inertia / factor
        self._check_histories()
        self._keep_good()
        start = b.pos.copy()
        self._contacts.state &= ~int(ContactState.SLIPPED | ContactState.OPENED)
        history = np.empty(max_steps)
        watch = None
        moved = self._moved_threshold() if moved is None else moved
        steps = 0
        converged = False
        self._sleep_cap = None
        try:
            with Stepping(None, "solve", self._show(progress, max_steps),
                          self._loop_threads()) as stepping:
                while steps < max_steps and not converged:
                    self._cycle(dt, alpha, inv_mass, inv_inertia)
                    history[steps] = self._ratio
                    steps += 1
                    converged = self._ratio < ratio and self._relax is None
                    if (not converged and self._sleep_cap is None and self._relax is None
                            and self._ratio_awake < ratio and self._sleep_rule() is not None):
                        # the awake blocks are balanced: wake the sleepers, which must now
                        # settle below the target too (sleeping below a quarter of it)
                        self._wake()
                        self._sleep_cap = ratio / (2.0 * WAKE_FACTOR)
                    if steps % DETACH_CHECK_EVERY == 0:
                        watch = self._mark_detached(watch, start, moved)
                    if stepping.tick(self.time, self._ratio):
                        break
        finally:
            self._sleep_cap = None
        self._finish(stepping)
        result = self._report(converged, steps, ratio, history[:steps], start, moved)
        if not converged:
            warnings.warn(f"Model.solve: {result}", RuntimeWarning, stacklevel=2)
        return result

    def _mark_detached(self, watch, start, moved):
        """Flag blocks that run away: free blocks with no loaded contact whose speed grew
        since the last check (falling), or whose speed grew at RUNAWAY_CHECKS checks in
        a row after moving more than `moved` (sliding away, accelerating under the
        damped unbalanced force).  They leave the ratio; the flag clears when a block
        slows down again (it landed).  watch: (last speed, rises in a row) or None."""
        b = self._blocks
        speed = np.hypot(b.vel[:, 0], b.vel[:, 1])
        if watch is None or len(watch[0]) != len(speed):
            return speed, np.zeros(len(speed), dtype=np.int64)
        last, rises = watch
        free = (b.flags & int(BlockFlag.FIXED | BlockFlag.REMOVED)) == 0
        rising = free & (speed > last)
        rises = np.where(rising, rises + 1, 0)
        loose = self._load == 0.0
        travelled = np.hypot(*(b.pos - start).T) > moved
        away = rising & (loose | ((rises >= RUNAWAY_CHECKS) & travelled))
        b.flags[away] |= int(BlockFlag.DETACHED)
        b.flags[free & ~rising & ~loose] &= ~int(BlockFlag.DETACHED)
        return speed, rises

    def _moved_threshold(self):
        """1 % of the median size of the live blocks (m)."""
        b = self._blocks
        live = (b.flags & int(BlockFlag.REMOVED)) == 0
        return 0.01 * float(np.median(np.sqrt(b.area[live]))) if live.any() else 0.0

    def _report(self, converged, steps, target, history, start, moved):
        b, c = self._blocks, self._contacts
        live = (b.flags & int(BlockFlag.REMOVED)) == 0
        travel = np.where(live, np.hypot(*(b.pos - start).T), 0.0)
        return SolveResult(
            converged=converged, steps=steps, ratio=self._ratio, target=target,
            ratio_history=history.copy(), max_displacement=float(travel.max(initial=0.0)),
            moved=np.flatnonzero(travel > moved),
            falling=np.flatnonzero(b.flags & int(BlockFlag.DETACHED)),
            slipped=np.flatnonzero(c.state & int(ContactState.SLIPPED)),
            opened=np.flatnonzero(c.state & int(ContactState.OPENED)))

    # ---------------------------------------------------------------- stages
    def insitu(self, sxx, syy, sxy=0.0, gradient=(0.0, 0.0, 0.0), datum=0.0):
        """Set every touching contact's force to the traction of an in situ stress field
        (Pa, tension positive as in UDEC: compression is negative):

            sigma(y) = (sxx, syy, sxy) + gradient * (y - datum),   gradient in Pa/m,

        e.g. gradient = (k0 rho g, rho g, 0) for a gravitational field below a datum.
        Pair it with boundary conditions that carry the same stress (boundary()), so
        the model starts in equilibrium."""
        stress = np.array([sxx, syy, sxy], dtype=float)
        grad = np.asarray(gradient, dtype=float)
        if not (np.isfinite(stress).all() and grad.shape == (3,) and np.isfinite(grad).all()):
            raise BlockdemError(f"insitu: stresses {stress.tolist()} and gradient {grad.tolist()} "
                                f"must be finite (gradient has 3 components)")
        self._broad_phase()
        self._narrow_phase()
        c = self._contacts
        touching = c.gap <= self._touch
        px, py, pxy = stress_at(c.point[touching], stress, grad, datum)
        fn, fs = contact_forces(c.normal[touching], px, py, pxy, c.length[touching])
        kn = self._table()[c.material[touching], 0] * c.length[touching]
        c.fn[touching], c.fs[touching] = fn, fs
        c.un0[touching] = fn / kn + c.gap[touching]
        c.us[touching] = 0.0
        self._insitu = (stress, grad, float(datum))
        self._restart_ledger()

    def boundary(self, kind, side, stress=None, velocity=(0.0, 0.0)):
        """Condition on one side ('left', 'right', 'bottom', 'top') of the assembly:

        'fixed'    the blocks on that side are fixed (moving with `velocity`, m/s);
        'roller'   they slide along the side: the normal velocity and the spin are held
                   at zero;
        'traction' a stress (sxx, syy, sxy) in Pa, tension positive, acts on their outer
                   edges; stress=None takes the field set by insitu(), gradient included.
        Returns the ids of the blocks on that side."""
        b = self._blocks
        try:
            edges = side_edges(b.vert_world, b.vert_start, b.flags, side)
        except ValueError as err:
            raise BlockdemError(str(err)) from None
        ids = np.unique(edges[0])
        if kind == "fixed":
            self.fix(ids, velocity=velocity)
        elif kind == "roller":
            # a rigid block on rollers neither moves across the side nor turns: the
            # reaction of a real roller is spread along the edge and resists turning
            hold = BlockFlag.HOLD_X if side in ("left", "right") else BlockFlag.HOLD_Y
            b.flags[ids] |= int(hold | BlockFlag.HOLD_SPIN)
            b.vel[ids, 0 if hold == BlockFlag.HOLD_X else 1] = 0.0
            b.omega[ids] = 0.0
        elif kind == "traction":
            if stress is None:
                if self._insitu is None:
                    raise BlockdemError("boundary('traction') needs stress= or a prior insitu()")
                field_, grad, datum = self._insitu
            else:
                field_ = np.asarray(stress, dtype=float)
                grad, datum = np.zeros(3), 0.0
                if field_.shape != (3,) or not np.isfinite(field_).all():
                    raise BlockdemError(f"boundary stress must be (sxx, syy, sxy), got {stress!r}")
            force, moment, dipole = traction_loads(b.vert_world, b.pos, edges, field_, grad,
                                                   datum, b.n)
            b.ext_force += force
            b.ext_moment += moment
            b.ext_dipole += dipole
        else:
            raise BlockdemError(f"boundary kind {kind!r} is not 'fixed', 'roller' or 'traction'")
        return ids

    def excavate(self, shape, fraction=0.5, relax=0):
        """Remove the blocks inside `shape` (a shapely polygon or vertex list): those with
        more than `fraction` of their area inside, where the block was when added (the
        outline was cut into the blocks as they were then; the millimetres they have
        moved since do not make them straddle it).  Warns when nothing is removed, and
        when blocks straddle the outline (cut it into the blocks first: bd.cut(...,
        outlines=[shape])).  Returns the removed ids; their ids stay reserved.

        relax: steps over which the forces the removed blocks exerted on the rest fade
        linearly to zero (stress relaxation), instead of vanishing at once: a sudden
        removal sends a stress wave that can kick small blocks loose, which a real,
        advancing excavation does not.  The next solve() runs at least that long."""
        if isinstance(shape, shapely.Geometry):
            region = shape
            if not (shapely.is_valid(region) and np.isfinite(shapely.get_coordinates(region)).all()):
                raise GeometryError(f"excavate: the outline is not a valid polygon "
                                    f"({shapely.is_valid_reason(region)})")
        else:
            region = shapely.Polygon(as_polygon(shape, name="excavate outline"))
        outlines = self._outlines(as_added=True)
        ids = np.array(list(outlines.keys()), dtype=np.int64)
        polys = np.array(list(outlines.values()), dtype=object)
        if not len(ids):
            warnings.warn("excavate: the model has no blocks", RuntimeWarning, stacklevel=2)
            return ids
        inside = shapely.area(shapely.intersection(polys, region)) / shapely.area(polys)
        # a block that settled by micrometres is not straddling: 0.1 % of its area is
        straddle = ids[(inside > STRADDLE_FRACTION) & (inside < 1.0 - STRADDLE_FRACTION)]
        if len(straddle):
            warnings.warn(f"excavate: {len(straddle)} blocks straddle the outline (e.g. block "
                          f"{straddle[0]}); cut the outline into the blocks first",
                          RuntimeWarning, stacklevel=2)
        gone = ids[inside > fraction]
        if not len(gone):
            warnings.warn("excavate: the region removes no block", RuntimeWarning, stacklevel=2)
        if len(gone):
            if relax:
                self._start_relaxation(gone, int(relax))
            self.remove(gone)
        return gone

    def _start_relaxation(self, gone, steps):
        """Keep the loads the blocks about to go put on the others, to fade them out."""
        b, c = self._blocks, self._contacts
        leaving = np.zeros(b.n, dtype=bool)
        leaving[gone] = True
        force = np.zeros((b.n, 2))
        moment = np.zeros(b.n)
        if len(self._force_c) == c.n:
            for side, other, sign in ((c.a, c.b, 1.0), (c.b, c.a, -1.0)):
                k = np.flatnonzero(leaving[other] & ~leaving[side])
                f = sign * self._force_c[k]
                r = c.point[k] - b.pos[side[k]]
                np.add.at(force, side[k], f)
                np.add.at(moment, side[k], r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0])
        self._relax = [force, moment, steps, steps]

    def remove(self, ids_or_mask):
        """Take blocks out of the model (their ids stay reserved and become stale)."""
        ids = self._ids(ids_or_mask)
        b, c = self._blocks, self._contacts
        b.flags[ids] |= int(BlockFlag.REMOVED)
        b.flags[ids] &= ~int(BlockFlag.DETACHED)
        gone = np.zeros(b.n, dtype=bool)
        gone[ids] = True
        leaving = gone[c.a] | gone[c.b]
        self._ledger[LEDGER.index("excavated")] += sum(self._kinetic_and_strain(gone, leaving))
        for name in ("inv_mass", "inv_inertia", "omega", "ext_moment"):
            getattr(b, name)[ids] = 0.0
        b.vel[ids] = 0.0
        b.ext_force[ids] = 0.0
        b.ext_dipole[ids] = 0.0
        c.select(~leaving)
        self._force_c = np.zeros((c.n, 2))
        self._changed()

    def history(self, name, fn, every=10):
        """Record fn(model) every `every` steps under `name`; returns the History (also
        in model.histories[name])."""
        if not callable(fn):
            raise BlockdemError(f"history {name!r}: fn must be callable")
        if int(every) < 1:
            raise BlockdemError(f"history {name!r}: every = {every!r} must be >= 1")
        record = History(name, fn, int(every))
        self._histories[name] = record
        return record

    @property
    def histories(self):
        """dict name -> History of the recorded quantities."""
        return dict(self._histories)

    def _thread_count(self):
        """Threads for the parallel kernels: the model's choice, else all of numba's for
        models of PARALLEL_MIN_BLOCKS live blocks or more and one below (starting the
        threads of a parallel loop costs more than a small model's whole step)."""
        if self.threads is not None:
            return max(1, min(int(self.threads), numba.config.NUMBA_NUM_THREADS))
        live = int(np.count_nonzero((self._blocks.flags & int(BlockFlag.REMOVED)) == 0))
        return numba.config.NUMBA_NUM_THREADS if live >= PARALLEL_MIN_BLOCKS else 1

    def _loop_threads(self):
        """Threads for the next loop (_thread_count), and the kernels for them: the
        serial twins on one thread."""
        threads = self._thread_count()
        self._kernels = SERIAL_KERNELS if threads == 1 else PARALLEL_KERNELS
        return threads

    def _show(self, progress, steps):
        """Whether to show a bar: the call's choice, else the model's, else for long loops
        on a terminal."""
        choice = self.progress if progress is None else progress
        if choice is None:
            return None if steps >= PROGRESS_MIN_STEPS else False
        return bool(choice)

    def _finish(self, stepping):
        """After a loop: keep the good state; a Ctrl-C becomes KeyboardInterrupt now that
        the last step is complete."""
        self._keep_good()
        if stepping.interrupted:
            raise KeyboardInterrupt(f"stopped by Ctrl-C after step {self.step} (t = "
                                    f"{self.time:.6g} s); the model is intact and can be saved")

    def _check_histories(self):
        """Refuse to step while a history has no function (one loaded from a checkpoint),
        before any step is taken."""
        for name, record in self._histories.items():
            if record.fn is None:
                raise BlockdemError(
                    f"history {name!r} was loaded from a checkpoint without its function "
                    f"(functions cannot be saved): set model.histories[{name!r}].fn = "
                    f"<function of the model> to go on recording (its rows are kept)")

    def _keep_good(self):
        """Remember this state to roll back to, unless it is already broken (a user who
        wrote NaN into the model must not make that the state to return to)."""
        b = self._blocks
        if self._good is not None and not (np.isfinite(b.pos).all() and np.isfinite(b.vel).all()):
            return
        old = (None, None) if self._good is None else self._good
        self._good = (b.snapshot(old[0]), self._contacts.snapshot(old[1]), self.time, self.step,
                      self._ledger.copy())

    def _cycle(self, dt, alpha, inv_mass=None, inv_inertia=None):
        """One step of the distinct element cycle; inv_mass, inv_inertia replace the
        blocks' own for a mass-scaled static solve."""
        b, table, clock = self._blocks, self._table(), self._clock
        if inv_mass is None:
            inv_mass, inv_inertia = b.inv_mass, b.inv_inertia
        # 1. broad phase, when some block may have closed the skin since the last one
        if self._broad_stale or self._travel() > 0.375 * self._skin:
            self._broad_phase()
        clock("broad")
        # 2. narrow phase: this step's contacts, continuing last step's histories
        sleep_force, sleep_speed, sleep_steps = self._sleep_thresholds(dt)
        self._narrow_phase(sleep_steps)
        c = self._contacts
        clock("narrow")
        # 3. contact laws
        deepest = self._kernels.coulomb(
            c.a, c.b, c.normal, c.point, c.gap, c.length, c.material, c.un0, c.us, c.fn, c.fs,
            c.state, b.pos, b.vel, b.omega, b.inv_mass, b.radius, table, dt, self.viscous,
            self._force_c, self._ledger, self._quiet, WAKE_FACTOR * sleep_speed)
        clock("law")
        # 4. sum forces onto blocks
        gather_forces(c.a, c.b, c.point, self._force_c, b.pos, b.force, b.moment, self._load)
        clock("sum")
        # 5. integrate motion
        ext_force, ext_moment = self._external_loads()
        worst, applied, worst_asleep = self._kernels.integrate(
            b.pos, b.vel, b.angle, b.omega, b.force, b.moment, ext_force, ext_moment, b.mass,
            inv_mass, inv_inertia, b.reach, b.flags, self._load, self.gravity, dt, alpha,
            self._ledger, self._quiet, sleep_force, sleep_speed, sleep_steps)
        self._applied = applied
        self._place_vertices()
        self.time += dt
        self.step += 1
        b.flags &= ~int(BlockFlag.FRESH)
        clock("integrate")
        # 6. checks
        self._ratio = max(worst, worst_asleep) / applied if applied > 0 else 0.0
        self._ratio_awake = worst / applied if applied > 0 else 0.0
        if not math.isfinite(worst):
            self._unstable(dt, "non-finite position or velocity")
        if deepest > 1.0:
            self._unstable(dt, "a corner passed through another block's rounded core in one "
                               "step (overlap beyond the rounding)")
        if self.step % ENERGY_CHECK_EVERY == 0 and self._energy_created() > ENERGY_CREATED_LIMIT:
            self._unstable(dt, "energy grew without a source")
        if self.step % CHECKPOINT_EVERY == 0:
            self._keep_good()
        for record in self._histories.values():
            if self.step % record.every == 0:
                record.take(self)
        clock("checks")

    @property
    def stage_times(self):
        """dict stage -> seconds spent in it since `time_stages(True)` (broad, narrow,
        law, sum, integrate, checks), for benchmarks; empty when not timing."""
        return dict(self._stage_times)

    def time_stages(self, on=True):
        """Start (and reset) or stop timing the stages of the cycle (stage_times)."""
        self._stage_times = {}
        self._clock = _StageClock(self._stage_times) if on else _no_clock

    def _table(self):
        """The joint table of the kernels, rebuilt only when model.joints changed (the
        laws are frozen dataclasses, compared by value)."""
        key = tuple(self.joints)
        if self._table_key != key:
            self._table_key, self._table_cache = key, joint_table(self.joints)
        return self._table_cache

    def _external_loads(self):
        """Boundary loads, plus the fading loads of an excavation being relaxed."""
        b = self._blocks
        if self._relax is None:
            return b.ext_force, b.ext_moment
        force, moment, total, left = self._relax
        share = left / total
        self._relax[3] -= 1
        if self._relax[3] <= 0:
            self._relax = None
        return b.ext_force + share * force, b.ext_moment + share * moment

    def _edge_data(self):
        """(own-frame directions, world directions, lengths) of the blocks' edges
        (narrow.edge_frames), derived from the vertices when blocks were added or the
        state was restored."""
        b = self._blocks
        if self._edges is None or len(self._edges[0]) != len(b.vert_local):
            local, length = edge_frames(b.vert_start, b.vert_local, b.core_local)
            self._edges = (local, np.empty_like(local), length)
            self._place_vertices()
        return self._edges

    def _place_vertices(self):
        """World vertices and edge directions where the blocks are now."""
        b = self._blocks
        local, world, _ = self._edge_data()
        self._kernels.place_vertices(b.pos, b.angle, b.vert_local, b.core_local, b.vert_start,
                                     b.vert_world, b.core_world, local, world)

    def _travel(self):
        b = self._blocks
        return max_travel(b.pos, b.angle, self._broad_pos, self._broad_angle, b.reach, b.flags)

    def _broad_phase(self):
        b = self._blocks
        live = (b.flags & int(BlockFlag.REMOVED)) == 0
        size = float(np.median(np.sqrt(b.area[live]))) if live.any() else 1.0
        self._skin = SKIN_FRACTION * size
        # blocks cut from one polygon touch with round-off gaps; this counts as touching
        self._touch = max(OPENING_TOLERANCE, TOUCH_FRACTION * size)
        update_bbox(b.vert_world, b.core_world, b.radius, b.vert_start, b.flags,
                    0.5 * self._skin, b.bbox)
        self._pairs = broad_phase(b.bbox, b.flags)
        # corners close enough to touch before the next broad phase: those within the
        # skin (blocks travel at most 0.375 skin each in the meantime)
        _, edge_world, edge_length = self._edge_data()
        self._candidates, self._groups = corner_candidates(
            self._pairs, b.vert_start, b.core_world, edge_world, edge_length, b.convex, b.radius,
            b.flags, b.bbox, self._skin)
        self._relisted = True
        self._broad_pos = b.pos.copy()
        self._broad_angle = b.angle.copy()
        self._broad_stale = False

    def _narrow_phase(self, sleep_steps=0):
        """This step's contacts; with sleeping on (sleep_steps > 0), the candidates of two
        blocks that did not move keep last step's rows."""
        b, c = self._blocks, self._contacts
        tol = 0.25 * self._skin
        codes, floats, near, changed_at = self._narrow_out
        k = len(self._candidates)
        # in place: the contacts are the rows of last step's narrow phase on these same
        # candidates, so only the candidates whose codes change need redoing
        in_place = self.REUSE_CONTACTS and not self._relisted and len(codes) == 2 * k
        if not in_place and len(codes) != 2 * k:      # the candidates were listed anew
            codes = np.empty(2 * k, dtype=np.int64)
            floats = np.zeros((2 * k, 6))
            near = np.empty(k, dtype=np.int64)
            changed_at = np.empty(k, dtype=np.uint8)
            self._narrow_out = (codes, floats, near, changed_at)
        if in_place and self._row_of is None:          # a loaded checkpoint
            self._row_of = slot_rows(c.slot, 2 * k)
        _, edge_world, edge_length = self._edge_data()
        changed = self._kernels.narrow_phase(
            self._candidates, self._groups, b.vert_start, b.core_world, b.vert_world, edge_world,
            edge_length, b.convex, b.corner_length, b.radius, b.flags, tol, codes, floats, near,
            changed_at, self._quiet, sleep_steps, not in_place,
            self._row_of if in_place else codes,     # (unread if not)
            c.normal, c.point, c.gap, c.length)
        if not (in_place and self._patch(changed, tol)):
            if in_place:        # the unchanged contacts' new geometry is in their rows
                self._kernels.put_geometry(c.slot, c.normal, c.point, c.gap, c.length,
                                           changed_at, floats)
            self._relist_contacts(tol)
        if len(self._force_c) != self._contacts.n:
            self._force_c = np.zeros((self._contacts.n, 2))

    def _patch(self, changed, tol):
        """Update the contacts of the candidates whose contacts changed in place (by the
        rules of the full path; the others' geometry is new already): False when more
        than PATCH_FRACTION of them did, for the parallel full path."""
        if changed > PATCH_FRACTION * len(self._candidates):
            return False
        if changed:
            b, c, table = self._blocks, self._contacts, self._table()
            codes, floats, _, changed_at = self._narrow_out
            ids = np.flatnonzero(changed_at)
            n = -c.n
            while n < 0:
                r = c.room(-n)
                n = patch_contacts(
                    ids, changed_at, codes, floats, self._candidates, self._groups, b.joint,
                    b.radius, tol, self._row_of, c.n, r["a"], r["b"], r["corner"],
                    r["feature"], r["kind"], r["sub"], r["slot"], r["material"], r["normal"],
                    r["point"], r["gap"], r["length"], r["un0"], r["us"], r["fn"], r["fs"],
                    r["state"], b.flags, _bondable(table), self._touch,
                    int(BlockFlag.FRESH), int(ContactState.OPEN), int(ContactState.BONDED))
            c.keep(n)
        return True

    def _relist_contacts(self, tol):
        """All contacts anew from the narrow phase's rows, each continuing the history of
        the contact it was last step."""
        b, old = self._blocks, self._contacts
        codes, floats, _, _ = self._narrow_out
        new = Contacts()
        (new.a, new.b, new.corner, new.feature, new.kind, new.sub, new.slot, new.material,
         new.normal, new.point, new.gap, new.length) = self._kernels.compact(
            codes, floats, self._candidates, b.joint)
        new.n = len(new.a)
        reach = b.radius[new.a] + b.radius[new.b] + tol
        if self._relisted:        # new candidates: find each contact by its key
            width = key_width(b.vert_start)
            source = match_contacts(
                contact_keys(old.a, old.b, old.corner, old.sub, b.vert_start, b.n, width),
                old.feature, old.point,
                contact_keys(new.a, new.b, new.corner, new.sub, b.vert_start, b.n, width),
                new.feature, new.point, width, reach)
            self._relisted = False
        else:                     # same candidates: a contact keeps its slot
            source = carry_slots(old.slot, old.feature, old.point, new.slot, new.feature,
                                 new.point, self._groups, reach, len(codes))
        for name in ("un0", "us", "fn", "fs"):
            setattr(new, name, np.empty(new.n))
        new.state = np.empty(new.n, dtype=np.int64)
        table = self._table()
        inherit(source, old.un0, old.us, old.fn, old.fs, old.state, new.a, new.b, new.gap,
                new.material, b.flags, _bondable(table), self._touch,
                int(BlockFlag.FRESH), int(ContactState.OPEN), int(ContactState.BONDED),
                new.un0, new.us, new.fn, new.fs, new.state)
        self._contacts = new
        self._row_of = slot_rows(new.slot, len(codes))

    def _unstable(self, dt, why):
        """Stop a run that went unstable: name the step, the blocks and the likely cause,
        and roll the model back to its last good state."""
        b, c = self._blocks, self._contacts
        speed = np.hypot(b.vel[:, 0], b.vel[:, 1])
        speed[~np.isfinite(speed)] = np.inf
        bad = np.flatnonzero(~np.isfinite(b.pos).all(axis=1) | ~np.isfinite(b.vel).all(axis=1))
        if not bad.size:
            bad = np.argsort(speed)[::-1][:2]
        step = self.step
        deep = ""
        if c.n:
            k = int(np.argmin(c.gap / (b.radius[c.a] + b.radius[c.b])))
            deep = f"; deepest overlap {-c.gap[k]:.3g} m between blocks {c.a[k]} and {c.b[k]}"
        blocks, contacts, self.time, self.step = self._good[:4]
        self._ledger = self._good[4].copy()
        self._blocks.restore(blocks)
        self._contacts.restore(contacts)
        self._force_c = np.zeros((self._contacts.n, 2))
        self._broad_stale = True
        self._quiet = np.zeros(self._blocks.n, dtype=np.int64)
        self._edges = None
        self._place_vertices()
        raise InstabilityError(
            f"run went unstable at step {step}: {why}; blocks {bad.tolist()} (fastest "
            f"{np.max(speed):.3g} m/s){deep}.  Likely cause: a time step ({dt:.3g} s) too "
            f"close to the stable limit {self.dt_limit:.3g} s, a joint stiffness too high for "
            f"the blocks' masses, or a velocity that moves a block more than its rounding "
            f"in one step.  The model was rolled back to step {self.step}.")

    def _energy_created(self):
        """Energy the run made from nothing, as a fraction of the most energy in play so
        far (a running maximum, so a block at the top of its bounce still counts the
        energy it had at the bottom)."""
        e = self.energy
        slot = LEDGER.index("scale")
        self._ledger[slot] = max(self._ledger[slot], self._energy_scale(e["kinetic"], e["strain"], e))
        return e["balance"]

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
    def stress(self):
        """float64[N, 3] (Pa): average stress (sxx, syy, sxy) of each block from its
        contact forces and boundary loads, tension positive (stress.block_stress)."""
        b, c = self._blocks, self._contacts
        out = np.zeros((b.n, 3))
        if c.n and len(self._force_c) == c.n:
            block_stress(c.a, c.b, c.point, self._force_c, b.pos, b.area, out)
        return out + b.ext_dipole / b.area[:, None]

    def write_vtu(self, path):
        """Write the blocks and contacts to a VTU file ParaView opens (see io.write_vtu)."""
        from .io import write_vtu  # io sits on top of model: imported when used
        return write_vtu(self, path)

    def save(self, path):
        """Save a checkpoint (.npz) from which Model.load continues bit for bit; returns
        the Path.  Histories keep their rows, not their functions (see io.save_model)."""
        from .io import save_model  # io sits on top of model: imported when used
        return save_model(self, path)

    @classmethod
    def load(cls, path):
        """The Model saved by save(path), ready to go on (see io.load_model)."""
        from .io import load_model  # io sits on top of model: imported when used
        return load_model(path)

    @property
    def energy(self):
        """dict of energies (J per metre of thickness):

        kinetic, strain (stored in the contact springs), gravity (potential, -m g . x);
        the ledger since the start (or since insitu()): gravity_work, boundary_work
        (tractions, relaxing excavations, moving fixed blocks), friction, damping
        (local), viscous (dashpots), bonds (released as bonds broke), excavated (taken
        out with removed blocks), reference (kinetic + strain at the start); and balance:
        (kinetic + strain + everything dissipated - reference - work) / (the most energy in
        play so far), which stays near zero (below 1 % in the verification cases).  Kinetic energy uses
        the true masses: during a mass-scaled solve() the balance does not hold."""
        kinetic, strain = self._kinetic_and_strain()
        b = self._blocks
        free = b.inv_mass > 0
        out = {"kinetic": kinetic, "strain": strain,
               "gravity": float(-np.sum(b.mass[free] * (b.pos[free] @ self.gravity)))}
        out.update({name: float(v) for name, v in zip(LEDGER, self._ledger)})
        work = out["gravity_work"] + out["boundary_work"]
        lost = out["friction"] + out["damping"] + out["viscous"] + out["bonds"] + out["excavated"]
        residual = kinetic + strain + lost - out["reference"] - work
        scale = max(out.pop("scale"), self._energy_scale(kinetic, strain, out))
        out["balance"] = residual / scale if scale > 0 else 0.0
        return out

    @staticmethod
    def _energy_scale(kinetic, strain, ledger):
        """The energy in play: reference, work and what is stored or was lost."""
        return (abs(ledger["reference"]) + abs(ledger["gravity_work"]) + abs(ledger["boundary_work"])
                + kinetic + strain + ledger["friction"] + ledger["damping"] + ledger["viscous"]
                + ledger["bonds"] + ledger["excavated"])

    def _kinetic_and_strain(self, blocks=None, contacts=None):
        """Kinetic energy of the free blocks and strain energy of the contacts (J),
        optionally only of the given block mask and contact mask."""
        b, c = self._blocks, self._contacts
        free = b.inv_mass > 0
        if blocks is not None:
            free = free & blocks
        kinetic = 0.5 * np.sum(b.mass[free] * np.sum(b.vel[free] ** 2, axis=1)) + 0.5 * np.sum(
            b.inertia[free] * b.omega[free] ** 2)
        table = self._table()
        sel = slice(None) if contacts is None else contacts
        kn = table[c.material[sel], 0] * c.length[sel]
        ks = table[c.material[sel], 1] * c.length[sel]
        strain = 0.5 * np.sum(c.fn[sel] ** 2 / kn) + 0.5 * np.sum(c.fs[sel] ** 2 / ks)
        return float(kinetic), float(strain)

    def _restart_ledger(self):
        self._ledger[:] = 0.0
        self._ledger[LEDGER.index("reference")] = sum(self._kinetic_and_strain())


def _bondable(table):
    """bool[materials]: joints with a bond to give an intact contact (cohesion or
    tension in materials.JOINT_COLUMNS 3 and 4)."""
    return (table[:, 3] > 0) | (table[:, 4] > 0)


def _no_clock(stage):
    """The stage clock when nobody is timing: does nothing."""


class _StageClock:
    """Adds the time since its last call to the stage named in this call."""

    def __init__(self, totals):
        self.totals = totals
        self.last = time.perf_counter()

    def __call__(self, stage):
        now = time.perf_counter()
        self.totals[stage] = self.totals.get(stage, 0.0) + now - self.last
        self.last = now


def _real(value):
    """value as a float, or nan when it is not a real number (so checks reject it):
    strings and booleans are refused, as the materials do."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _fraction(name, value):
    value = _real(value)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise BlockdemError(f"{name} = {value!r} must be in [0, 1)")
    return float(value)


def _readonly(a):
    v = a.view()
    v.flags.writeable = False
    return v
